"""The HUD drawn on the frame says what the headless status line says, word for word."""
from __future__ import annotations

import numpy as np
from PIL import ImageDraw

from rig.show.hud import HudState, draw_text, device_label, draw_hud, hud_font, hud_lines, text_mask

STATE = HudState(values={"AU12": 0.5}, rests={"AU12": 0.0}, fps=60.0, frame_ms=5.0, latency_p50_ms=7.0,
                 latency_p99_ms=9.0, devices=[("faders", True, 0), ("box", False, 3)], recording=False)


def test_device_labels_drawn_are_the_status_lines(monkeypatch):
    drawn: list[str] = []
    text = ImageDraw.ImageDraw.text

    def recording_text(self, xy, words, *args, **kwargs):
        drawn.append(words)
        return text(self, xy, words, *args, **kwargs)

    monkeypatch.setattr(ImageDraw.ImageDraw, "text", recording_text)
    text_mask.cache_clear()                  # each text is drawn the first time it is shown
    draw_hud(np.zeros((120, 160, 3), np.uint8), STATE)
    status = hud_lines(STATE)[1].split("  ")
    assert status == ["faders:ok", "box:LOST drop 3"]
    assert [words for words in drawn if words in status or words.startswith(("faders", "box"))] == status


def test_device_label():
    assert device_label("faders", True, 0) == "faders:ok"
    assert device_label("box", False, 3) == "box:LOST drop 3"


def test_a_text_drawn_once_and_shown_again_is_the_text_pillow_draws():
    from PIL import Image

    background = np.random.default_rng(3).integers(0, 256, (40, 220, 3), dtype=np.uint8)
    for words, colour in (("59.8 fps  frame 9.5 ms", (235, 235, 235)), ("box:LOST drop 3", (230, 70, 60)),
                          ("gaze.y", (90, 200, 90)), ("Qj|_(", (230, 40, 40))):
        for _ in range(2):                   # drawn, then from the cache
            ours = Image.fromarray(background.copy())
            draw_text(ours, (5, 7), words, colour)
            pillow = Image.fromarray(background.copy())
            ImageDraw.Draw(pillow, "RGBA").text((5, 7), words, fill=colour, font=hud_font())
            assert np.array_equal(np.asarray(ours), np.asarray(pillow)), words


def test_the_huds_figures_are_held_a_while_and_its_meters_and_devices_follow_every_frame():
    from collections import deque
    from types import SimpleNamespace

    from rig.show.loop import FrameReport
    from rig.show.output import FIGURES_EVERY_S, Hud

    status = {"box": SimpleNamespace(name="box", connected=True, dropped=0)}
    loop = SimpleNamespace(fps=60.0, status=status, stats=SimpleNamespace(frames=0, recent_latency_ms=deque()))
    hud = Hud()
    shown = []
    for frame in range(31):                              # half a second at 60 fps
        loop.stats.frames += 1
        loop.stats.recent_latency_ms.append(5.0 + frame)
        status["box"].connected = frame < 20
        report = FrameReport(frame=frame, time=frame / 60.0, values={"AU12": frame / 30.0}, engine_ms=0.0,
                             render_ms=0.0, frame_ms=1.0 + frame, latency_ms=None, device_latency_ms={}, missed=0)
        hud.frame_made(report, None, loop)
        shown.append(hud.state)
    assert [s.values["AU12"] for s in shown] == [f / 30.0 for f in range(31)]
    assert [s.devices[0][1] for s in shown] == [f < 20 for f in range(31)]     # LOST at once
    taken = [f for f in range(1, 31) if shown[f].frame_ms != shown[f - 1].frame_ms]
    assert taken == [15, 30] and FIGURES_EVERY_S == 0.25                     # every quarter second
    assert shown[14].frame_ms == 1.0 and shown[15].frame_ms == 16.0
    assert shown[15].latency_p99_ms > shown[14].latency_p99_ms
