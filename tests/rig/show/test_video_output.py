"""The live video: written beside the show (never on its thread), keeping the show's time
over slots without a frame, and an encoder's failure told to the show with no file left."""
from __future__ import annotations

import threading

import imageio.v3 as iio
import numpy as np
import pytest

from faces_base.errors import UserError
from faces_core.render.video import VideoWriter
from rig.show.loop import FrameReport
from rig.show.output import LIVE_PRESET, VideoOutput
from render_support import read_mp4


def report(frame: int) -> FrameReport:
    return FrameReport(frame=frame, time=frame / 60.0, values={}, engine_ms=0.0, render_ms=0.0, frame_ms=0.0,
                       latency_ms=None, device_latency_ms={}, missed=0)


def solid(value: int, size: tuple[int, int] = (32, 32)) -> np.ndarray:
    return np.full((*size, 3), value, dtype=np.uint8)


def test_a_slot_without_a_frame_shows_the_frame_before_it(tmp_path):
    video = VideoOutput(tmp_path / "take.mp4", 60.0)
    assert video.writer.preset == LIVE_PRESET
    for frame, value in ((10, 0), (11, 60), (14, 120), (15, 240)):     # slots 12 and 13 missed
        video.frame_made(report(frame), solid(value), None)
    video.stopped(None)
    back = read_mp4(tmp_path / "take.mp4")
    assert back.shape[0] == 6                                           # slots 10..15
    means = [round(float(f.mean())) for f in back]
    assert all(abs(m - v) <= 4 for m, v in zip(means, (0, 60, 60, 60, 120, 240))), means
    assert [p.name for p in tmp_path.iterdir()] == ["take.mp4"]


def test_frames_are_encoded_off_the_show_thread(tmp_path, monkeypatch):
    threads: list[str] = []
    video = VideoOutput(tmp_path / "take.gif", 60.0)
    append = video.writer.append

    def recording_append(image):
        threads.append(threading.current_thread().name)
        append(image)

    monkeypatch.setattr(video.writer, "append", recording_append)
    for frame in range(4):
        video.frame_made(report(frame), solid(frame * 50), None)
    video.stopped(None)
    assert len(threads) == 4 and threading.current_thread().name not in threads
    assert iio.imread(tmp_path / "take.gif", index=None).shape[0] == 4


def test_an_encoder_failure_reaches_the_show_and_leaves_no_file(tmp_path):
    video = VideoOutput(tmp_path / "take.mp4", 60.0)
    video.frame_made(report(0), solid(10), None)
    video.frame_made(report(1), solid(10, (16, 16)), None)   # another size: the encoder refuses it
    with pytest.raises(ValueError, match="must all be"):
        for frame in range(2, 200):                        # told at a later frame, or when it stops
            video.frame_made(report(frame), solid(10), None)
        video.stopped(None)
    with pytest.raises(ValueError, match="must all be"):
        video.stopped(None)
    assert list(tmp_path.iterdir()) == []


def test_an_unknown_x264_preset_is_refused(tmp_path):
    with pytest.raises(UserError, match="veryfast"):
        VideoWriter(tmp_path / "take.mp4", 60.0, preset="fastest")
