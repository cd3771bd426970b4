"""The realistic head's two faces side by side: each generic expression played by the
muscles, and the same expression sent through the ARKit -> FACS table backwards (what the
rig's ARKit outputs send) and posed on the head's own 52 ARKit blendshapes.

A unit the table gives no blendshape (AU25 lips part, AU27 mouth stretch, AU68 ...) has
nothing to move on the blendshape row; a unit it does map takes the blendshape at the
unit's intensity, as the Live Link and OSC outputs send it.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from rig.mapping.face_table import FaceTable, load_face_table
from rig.show.arkit_out import blendshape_values

EXPRESSIONS = ("happiness", "sadness", "disgust", "anger", "surprise", "fear")


def expression_blendshapes(actions: Mapping[str, float], table: FaceTable) -> dict[str, float]:
    """An expression's ARKit blendshape weights (0-1) by the table read backwards; only
    the blendshapes that move."""
    return {name: v for name, v in blendshape_values(actions, table.inverse()).items() if v > 0.0}


def arkit_vs_muscles(head, size: tuple[int, int], expressions: Sequence[str] = EXPRESSIONS,
                     table: FaceTable | None = None) -> tuple[list[np.ndarray], list[np.ndarray], list[str]]:
    """Neutral and each expression rendered twice: (muscle images, blendshape images, labels)."""
    from faces_core.engine.engine import Engine
    from faces_core.engine.expressions import ExpressionLibrary
    from faces_core.head.realistic import arkit_rig
    from faces_core.render.renderer import Renderer

    table = table or load_face_table()
    library = ExpressionLibrary.default()
    engine = Engine(head)
    rig = arkit_rig(head)
    muscles, shapes, labels = [], [], []
    with Renderer(head, size=size) as renderer:
        muscles.append(renderer.render(engine.evaluate({})))
        shapes.append(renderer.render(rig.pose({})))
        labels.append("neutral")
        for name in expressions:
            actions = library.get(name).actions
            muscles.append(renderer.render(engine.evaluate({name: 1.0})))
            shapes.append(renderer.render(rig.pose(expression_blendshapes(actions, table))))
            labels.append(name)
    return muscles, shapes, labels


def write_arkit_vs_muscles(out: str | Path, size: tuple[int, int] = (320, 320), head=None) -> Path:
    """The sheet as a PNG: the muscles' row above the ARKit blendshapes' row, neutral then
    the six generic expressions, each labelled; returns the path written."""
    from faces_core.head.load import load_head
    from faces_core.render.images import write_png
    from faces_core.render.storyboard import contact_sheet

    head = head if head is not None else load_head("realistic")
    muscles, shapes, labels = arkit_vs_muscles(head, size)
    sheet = contact_sheet(muscles + shapes, [f"{n} - muscles" for n in labels] + [f"{n} - ARKit" for n in labels],
                          columns=len(labels))
    return write_png(out, sheet)
