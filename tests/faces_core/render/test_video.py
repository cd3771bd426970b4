"""Video files: written whole, readable back, with the right number of frames."""
from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from faces_core.render import Renderer
from faces_core.render.frames import render_frames
from faces_core.render.images import write_png
from faces_core.render.video import VideoWriter, write_video
from faces_base.errors import UserError
from render_support import read_mp4


@pytest.fixture(scope="module")
def frames(sphere_head, nod_animation, gl_context):
    anim = nod_animation(sphere_head, 0, 4)
    with Renderer(sphere_head, size=(64, 64), ctx=gl_context) as r:
        return [image for _, image in render_frames(anim, r, range(0, 5), progress=False)]


def test_mp4_has_every_frame(tmp_path, frames):
    path = write_video(tmp_path / "take.mp4", frames, fps=25)
    assert path.is_file()
    back = read_mp4(path)
    assert back.shape == (5, 64, 64, 3)
    # lossy, but close to what was rendered
    assert np.abs(back.astype(int) - np.stack(frames).astype(int)).mean() < 12
    assert [p.name for p in tmp_path.iterdir()] == ["take.mp4"]     # no temporary left


def test_gif_has_every_frame_and_its_timing(tmp_path, frames):
    path = write_video(tmp_path / "take.gif", frames, fps=10)
    back = iio.imread(path, index=None)
    assert back.shape[:3] == (5, 64, 64)
    assert iio.immeta(path, index=0)["duration"] == 100


def test_odd_sizes_are_padded_for_mp4(tmp_path):
    images = [np.full((33, 31, 3), v, dtype=np.uint8) for v in (0, 120, 240)]
    path = write_video(tmp_path / "odd.mp4", images, fps=5)
    assert read_mp4(path).shape[:3] == (3, 34, 32)


def test_failed_render_leaves_no_file(tmp_path, frames):
    with pytest.raises(RuntimeError):
        with VideoWriter(tmp_path / "broken.mp4", 25) as writer:
            writer.append(frames[0])
            raise RuntimeError("renderer died")
    assert list(tmp_path.iterdir()) == []


def test_bad_suffix_and_empty_video_are_user_errors(tmp_path, frames):
    with pytest.raises(UserError, match=".mp4 or .gif"):
        VideoWriter(tmp_path / "take.avi", 25)
    with pytest.raises(UserError, match="no frames"):
        write_video(tmp_path / "empty.gif", [], fps=25)
    assert list(tmp_path.iterdir()) == []


def test_png_written_atomically(tmp_path, frames):
    path = write_png(tmp_path / "deep" / "frame_0000.png", frames[0])
    assert np.array_equal(iio.imread(path), frames[0])
    assert [p.name for p in path.parent.iterdir()] == ["frame_0000.png"]


def test_png_sequence_writer_writes_every_frame_in_order(tmp_path, frames):
    from faces_core.render.images import PngSequenceWriter

    with PngSequenceWriter(tmp_path / "seq", workers=2, pending=2) as writer:
        for t, image in enumerate(frames):
            writer.write(10 + t, image)
    assert [p.name for p in writer.written] == [f"frame_{10 + t:04d}.png" for t in range(len(frames))]
    for t, image in enumerate(frames):
        assert np.array_equal(iio.imread(tmp_path / "seq" / f"frame_{10 + t:04d}.png"), image)


def test_png_sequence_writer_reports_a_failed_write(tmp_path, frames):
    from faces_core.render.images import PngSequenceWriter

    blocker = tmp_path / "taken"
    blocker.write_text("a file where the folder should be")
    with pytest.raises(UserError, match="cannot write"):
        with PngSequenceWriter(blocker) as writer:
            for t, image in enumerate(frames):
                writer.write(t, image)


def test_an_encoder_failing_while_a_partial_file_is_discarded_is_logged(tmp_path, frames, caplog):
    with pytest.raises(RuntimeError, match="renderer died"):
        with VideoWriter(tmp_path / "broken.mp4", 25) as writer:
            writer.append(frames[0])
            real_close = writer._mp4.close

            def failing_close():
                real_close()
                raise BrokenPipeError("ffmpeg exited")

            writer._mp4.close = failing_close
            raise RuntimeError("renderer died")
    assert list(tmp_path.iterdir()) == []
    assert "broken.mp4" in caplog.text and "ffmpeg exited" in caplog.text
