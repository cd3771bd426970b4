"""An open mouth on the realistic head shows teeth and the mouth's depth: the part mask
(the dataset's ID pass, one flat value per material) inside the opening is teeth, tongue
and mouth, with a good share of teeth, the tongue not filling it, no lip colour across it
and no skin seen through it."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import Engine, load_head
from faces_core.render.renderer import Renderer
from rig.farm.id_pass import IdPass
from rig.farm.parts import part_ids


@pytest.fixture(scope="module")
def masks():
    head = load_head("realistic")
    engine = Engine(head)
    out = {}
    with Renderer(head, size=(512, 512)) as renderer:
        ids = IdPass(renderer)
        for name, pose in (("AU26", {"AU25": 1.0, "AU26": 1.0}), ("AU27", {"AU25": 1.0, "AU27": 1.0})):
            renderer.render(engine.evaluate(pose))
            out[name] = ids.draw()[0]
        ids.release()
    return out


def _opening(mask: np.ndarray) -> np.ndarray:
    """The pixels between the lips: in each column the lips cross, those between the
    upper lip's lowest pixel and the lower lip's highest (the lips found as the rows where
    lip pixels start and stop again)."""
    ids = part_ids()
    lips = mask == ids["lips"]
    rows, cols = np.nonzero(lips)
    top, bottom = rows.min(), rows.max()
    region = np.zeros_like(lips)
    for c in range(cols.min(), cols.max() + 1):
        lip_rows = np.flatnonzero(lips[top:bottom + 1, c]) + top
        if len(lip_rows) >= 2:
            region[lip_rows.min():lip_rows.max() + 1, c] = True
    return region & ~lips


@pytest.mark.parametrize("pose", ["AU26", "AU27"])
def test_an_open_mouth_shows_teeth_not_a_block_of_lip_or_tongue(masks, pose):
    ids = part_ids()
    mask = masks[pose]
    opening = _opening(mask)
    seen = mask[opening]
    share = {name: float(np.mean(seen == ids[name])) for name in ("teeth", "tongue", "mouth_inside", "skin", "lips")}
    assert opening.sum() > 800, share                 # the mouth is open
    assert share["teeth"] >= 0.15, share
    assert share["tongue"] <= 0.5, share                # the tongue lies low, not filling the mouth
    assert share["skin"] <= 0.05, share                 # no skin seen through the mouth
    # the centre column, from the upper lip down: lip, then mouth and teeth (upper), then the lower lip
    column = mask[:, mask.shape[1] // 2]
    lip_rows = np.flatnonzero(column == ids["lips"])
    between = column[lip_rows.min():lip_rows.max() + 1]
    assert np.mean(between == ids["lips"]) < 0.5
    assert (between == ids["teeth"]).sum() >= 3


def test_upper_teeth_stay_with_the_skull_and_lower_teeth_go_with_the_jaw():
    head = load_head("realistic")
    frame = Engine(head).evaluate({"AU25": 1.0, "AU27": 1.0})
    moved = np.asarray(frame.positions) - np.asarray(head.positions)
    upper = np.linalg.norm(moved[head.groups["teeth_upper"]], axis=1)
    lower = moved[head.groups["teeth_lower"]]
    assert upper.max() < 1e-6
    assert lower[:, 1].mean() < -0.02                  # down with the jaw
    tongue, teeth = head.positions[head.groups["tongue"]], head.positions[head.groups["teeth_lower"]]
    front = teeth[np.abs(teeth[:, 0]) < 0.02]
    assert tongue[:, 1].max() < front[:, 1].max()      # the tongue lies below the lower teeth's edge
    assert tongue[:, 2].max() < front[:, 2].min()      # and behind them
    tongue_moved = moved[head.groups["tongue"]][:, 1]
    root = tongue[:, 2] < np.quantile(tongue[:, 2], 0.1)
    tip = tongue[:, 2] > np.quantile(tongue[:, 2], 0.9)
    assert tongue_moved[tip].mean() < -0.02 and abs(tongue_moved[root].mean()) < 0.01   # the tip goes, the root stays
