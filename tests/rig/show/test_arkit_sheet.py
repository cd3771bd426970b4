"""The realistic head's muscles beside its own ARKit blendshapes: each expression's
weights come from the ARKit -> FACS table backwards, and `faces head arkit-sheet` writes
one sheet whose two rows both move away from neutral."""
from __future__ import annotations

import numpy as np
from PIL import Image

from faces_core.engine.expressions import ExpressionLibrary
from faces_core.render.storyboard import GAP, LABEL_HEIGHT
from rig.cli import main
from rig.mapping.face_table import load_face_table
from rig.show.arkit_sheet import EXPRESSIONS, expression_blendshapes


def test_an_expression_s_blendshapes_are_its_units_through_the_table_backwards():
    surprise = ExpressionLibrary.default().get("surprise").actions     # AU1 1.0, AU2 1.0, AU5 0.9, AU26 0.8 ...
    weights = expression_blendshapes(surprise, load_face_table())
    assert weights["browInnerUp"] == 1.0
    assert weights["browOuterUpLeft"] == weights["browOuterUpRight"] == 1.0
    assert weights["eyeWideLeft"] == weights["eyeWideRight"] == 0.9
    assert weights["jawOpen"] == 0.8
    assert "mouthSmileLeft" not in weights


def test_the_sheet_is_written_and_both_rows_move_from_neutral(tmp_path, capsys):
    out = tmp_path / "sheet.png"
    assert main(["head", "arkit-sheet", str(out), "--size", "96x96"]) == 0
    assert "wrote" in capsys.readouterr().out
    sheet = np.asarray(Image.open(out).convert("RGB")).astype(np.int16)
    columns = 1 + len(EXPRESSIONS)
    cell_w, cell_h = 96 + GAP, 96 + LABEL_HEIGHT + GAP
    assert sheet.shape[1] >= columns * cell_w and sheet.shape[0] >= 2 * cell_h

    def cell(row: int, column: int) -> np.ndarray:
        return sheet[GAP + row * cell_h:GAP + row * cell_h + 96, GAP + column * cell_w:GAP + column * cell_w + 96]

    for row in (0, 1):
        neutral = cell(row, 0)
        for column in range(1, columns):
            changed = np.abs(cell(row, column) - neutral).max(axis=2) > 12
            assert changed.mean() > 0.003, (row, EXPRESSIONS[column - 1], changed.mean())
    # the rows are two different faces, not one drawn twice
    assert np.abs(cell(0, 5) - cell(1, 5)).max() > 12


def test_a_sheet_that_is_not_a_png_is_one_line(tmp_path, capsys):
    assert main(["head", "arkit-sheet", str(tmp_path / "sheet.jpg")]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "expected a .png" in err
