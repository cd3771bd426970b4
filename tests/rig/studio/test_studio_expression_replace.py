"""Committing an expression over one of the same name (replace) in the studio: its slider
drives the new actions at once, on the face the page shows."""
from __future__ import annotations

import json

import numpy as np

from faces_core import Engine
from rig.studio.protocol import parse_message
from rig.studio.state import Studio
from rig.studio.workspace import Workspace


def act(studio, **msg):
    return studio.apply(parse_message(json.dumps(msg)))


def test_a_replaced_expression_moves_the_face_by_its_new_actions(tmp_path):
    studio = Studio(Workspace(tmp_path))
    act(studio, action="set", name="AU12", value=0.9)
    act(studio, action="commit", name="grin")
    act(studio, action="reset")
    act(studio, action="set", name="grin", value=1.0)
    smile, _ = studio.frame()
    act(studio, action="set", name="grin", value=0.0)
    act(studio, action="set", name="AU26", value=0.9)
    act(studio, action="commit", name="grin", replace=True)
    act(studio, action="reset")
    act(studio, action="set", name="grin", value=1.0)
    assert studio.library.get("grin").actions == {"AU26": 0.9}
    face, _ = studio.frame()
    fresh = Engine(studio.head, expressions=studio.library).evaluate(
        studio.intensities(), gaze=studio.gaze, pupil=studio.pupil)
    assert np.array_equal(face.positions, fresh.positions)        # the new drive, not the old
    assert not np.allclose(face.positions, smile.positions)
