"""The iBUG 68 + pupils layout on the built-in head: the data file is what the layout
places, and each landmark sits on its own part."""
from __future__ import annotations

import tomllib
from importlib import resources

import numpy as np

from faces_core.head.load import load_head
from rig.farm.ibug_layout import data_text, ibug70
from rig.farm.landmarks import surface_landmarks


def test_the_data_file_is_the_layout_of_the_built_in_head():
    head = load_head()
    text = resources.files("faces_core.data").joinpath("ibug70.toml").read_text("utf-8")
    assert text == data_text(head, ibug70(head))
    assert len(tomllib.loads(text)["vertices"]) == 70


def test_the_points_are_where_the_layout_says():
    head = load_head()
    marks = surface_landmarks(head)
    assert marks.scheme == "ibug70"
    p = np.asarray(head.positions)[ibug70(head)]
    x, y = p[:, 0], p[:, 1]
    assert np.all(np.diff(x[0:8]) > 0) and np.all(np.diff(x[9:17]) > 0)      # the jaw, right to left in x
    assert y[8] == y[0:17].min()                                             # the chin lowest
    assert np.all(x[17:22] < 0) and np.all(x[22:27] > 0)                     # brows: right, then left
    assert np.all(np.diff(y[27:31]) < 0)                                     # the nose ridge runs down
    assert x[36] < x[39] < 0 < x[42] < x[45]                                 # eye corners
    assert y[51] > y[62] >= y[66] > y[57]                                    # lips: outer top .. outer bottom
    assert marks.parts[48] == marks.parts[54] == "lips"
    assert marks.parts[68:] == ["pupil", "pupil"] and marks.names[68:] == ["pupil_r", "pupil_l"]
    assert set(marks.parts[17:27]) == {"brows"}
