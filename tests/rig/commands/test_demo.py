"""`faces demo`: the expression library and a scripted animation, rendered."""
from __future__ import annotations

import imageio.v3 as iio
import numpy as np

from faces_core.engine.expressions import ExpressionLibrary
from rig.cli import main


def test_demo_writes_expressions_animation_and_storyboard(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--size", "64x64"]) == 0
    printed = capsys.readouterr().out
    names = ["neutral", *ExpressionLibrary.default().names]
    assert {"happiness", "sadness", "disgust", "anger", "surprise", "fear", "wink"} <= set(names)
    images = {n: iio.imread(out / "expressions" / f"{n}.png") for n in names}
    for name in names[1:]:
        # every expression changes the face
        assert np.abs(images[name].astype(int) - images["neutral"].astype(int)).max() > 30, name
    assert (out / "expressions.png").is_file() and (out / "storyboard.png").is_file()
    for path in ("expressions.png", "at_a_glance.png", "animation.mp4", "animation.gif", "storyboard.png"):
        assert str(out / path) in printed
    # the page: 4 rows of neutral + the six (front/three-quarter at 1.0/0.5), then neutral
    # and the ten creasing actions in two rows of six, each cell 64 px plus its label
    from faces_core.render.storyboard import GAP, LABEL_HEIGHT

    page = iio.imread(out / "at_a_glance.png")
    cell_w, cell_h = 64 + GAP, 64 + LABEL_HEIGHT + GAP
    assert page.shape[:2] == (GAP + 6 * cell_h, GAP + 7 * cell_w)
    front = page[GAP:GAP + 64, GAP + cell_w:GAP + cell_w + 64].astype(int)          # happiness 1.0
    three_quarter = page[GAP + 2 * cell_h:GAP + 2 * cell_h + 64, GAP + cell_w:GAP + cell_w + 64].astype(int)
    assert np.abs(front - three_quarter).max() > 30
    # the before/after sheet: six rows (the expressions), eight columns (1.0 and 0.5, front
    # and three-quarter, faces look then natural look); the two looks differ
    sheet = iio.imread(out / "look_before_after.png")
    assert str(out / "look_before_after.png") in printed
    assert sheet.shape[:2] == (GAP + 6 * cell_h, GAP + 8 * cell_w)
    faces = sheet[GAP:GAP + 64, GAP:GAP + 64].astype(int)
    natural = sheet[GAP:GAP + 64, GAP + cell_w:GAP + cell_w + 64].astype(int)
    assert np.abs(faces - natural).mean() > 3

    from faces_core.animate.animation import load_animation

    anim = load_animation(out / "demo_script.txt")
    length = anim.last_frame - anim.first_frame + 1
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(out / "animation.mp4"))
    meta = next(reader)
    assert meta["size"] == (64, 64)
    assert sum(1 for _ in reader) == length
    gif = iio.imread(out / "animation.gif", index=None)
    durations = [iio.immeta(out / "animation.gif", index=i)["duration"] for i in range(len(gif))]
    assert gif.shape[1:3] == (32, 32)
    assert sum(durations) == length * 40      # 25 fps; repeated frames merge but keep their time
