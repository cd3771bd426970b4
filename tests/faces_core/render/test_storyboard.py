"""Storyboards: one labelled cell per frame, in order."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core.render import Renderer
from faces_core.render.frames import parse_frame_range
from faces_core.render.storyboard import GAP, LABEL_HEIGHT, contact_sheet, storyboard
from faces_base.errors import UserError


def cell_count(sheet: np.ndarray, cell: tuple[int, int]) -> tuple[int, int]:
    h, w = cell
    rows = (sheet.shape[0] - GAP) // (h + LABEL_HEIGHT + GAP)
    cols = (sheet.shape[1] - GAP) // (w + GAP)
    return rows, cols


def test_storyboard_has_one_cell_per_frame(sphere_head, nod_animation, gl_context):
    anim = nod_animation(sphere_head, 0, 9)
    with Renderer(sphere_head, size=(48, 48), ctx=gl_context) as r:
        sheet = storyboard(anim, r, range(2, 9), columns=3, progress=False)
    assert anim.calls == list(range(2, 9))
    assert cell_count(sheet, (48, 48)) == (3, 3)          # 7 frames in 3 columns: 3 rows
    # the cells hold the frames in order: the first cell is frame 2 exactly
    with Renderer(sphere_head, size=(48, 48), ctx=gl_context) as r:
        frame2 = r.render(*anim.frame(2)[:1], tint=anim.frame(2)[1])
    assert np.array_equal(sheet[GAP:GAP + 48, GAP:GAP + 48], frame2)
    # the eighth and ninth cells are empty (sheet colour)
    y = GAP + 2 * (48 + LABEL_HEIGHT + GAP)
    x = GAP + 2 * (48 + GAP)
    assert np.all(sheet[y:y + 48, x:x + 48] == sheet[0, 0])


def test_cells_are_labelled(sphere_head, gl_context):
    images = [np.zeros((40, 40, 3), dtype=np.uint8)] * 2
    sheet = contact_sheet(images, ["frame 1", "frame 2"], columns=2)
    label_strip = sheet[GAP + 40:GAP + 40 + LABEL_HEIGHT, GAP:GAP + 40]
    assert (label_strip.max(axis=2) > 150).any()          # text drawn under the cell
    blank = contact_sheet(images, ["", ""], columns=2)
    assert not (blank[GAP + 40:GAP + 40 + LABEL_HEIGHT].max(axis=2) > 150).any()


def test_wireframe_storyboard(sphere_head, nod_animation, gl_context):
    anim = nod_animation(sphere_head, 0, 3)
    with Renderer(sphere_head, size=(48, 48), ctx=gl_context, mode="wire") as r:
        wire = storyboard(anim, r, range(0, 4), progress=False)
    with Renderer(sphere_head, size=(48, 48), ctx=gl_context) as r:
        shaded = storyboard(anim, r, range(0, 4), progress=False)
    assert wire.shape == shaded.shape
    assert cell_count(wire, (48, 48)) == (2, 2)
    assert not np.array_equal(wire, shaded)


def test_default_columns_make_a_squarish_sheet():
    sheet = contact_sheet([np.zeros((10, 10, 3), np.uint8)] * 10, [str(i) for i in range(10)])
    assert cell_count(sheet, (10, 10)) == (3, 4)


def test_frame_ranges():
    assert parse_frame_range("3:5", 0, 10) == range(3, 6)
    assert parse_frame_range(":2", 0, 10) == range(0, 3)
    assert parse_frame_range("8:", 0, 10) == range(8, 11)
    assert parse_frame_range("4", 0, 10) == range(4, 5)
    assert parse_frame_range(None, 2, 4) == range(2, 5)
    for bad in ("5:3", "a:b", "0:20", "1.5:3"):
        with pytest.raises(UserError):
            parse_frame_range(bad, 0, 10)
