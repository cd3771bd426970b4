"""Playback: the window path (SDL's dummy driver, no screen needed) and the video
fallback when there is no display."""
from __future__ import annotations

import pytest

from faces_core.render import Renderer
from faces_core.render.playback import (PlaybackSettings, has_display, play_to_video, play_window,
                                        playback_order)
from faces_base.errors import UserError


@pytest.fixture
def dummy_display(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


def test_ping_pong_order():
    assert playback_order(range(0, 4), reverse=False) == [0, 1, 2, 3]
    assert playback_order(range(0, 4), reverse=True) == [0, 1, 2, 3, 2, 1]
    assert playback_order([5], reverse=True) == [5]


def test_frame_rate_mode_through_the_window(sphere_head, nod_animation, gl_context, dummy_display):
    assert has_display()
    anim = nod_animation(sphere_head, 0, 3)
    shown = []
    with Renderer(sphere_head, size=(64, 64), ctx=gl_context) as r:
        count = play_window(anim, r, range(0, 4), PlaybackSettings(fps=200, reverse=True, cycles=2),
                            on_frame=shown.append)
    assert shown == [0, 1, 2, 3, 2, 1] * 2
    assert count == 12
    assert anim.calls == [0, 1, 2, 3]      # each frame evaluated once, re-rendered per cycle


def test_pause_slows_frame_rate_mode(sphere_head, nod_animation, gl_context, dummy_display):
    import time

    anim = nod_animation(sphere_head, 0, 2)
    with Renderer(sphere_head, size=(32, 32), ctx=gl_context) as r:
        t0 = time.perf_counter()
        play_window(anim, r, range(0, 3), PlaybackSettings(fps=1000, pause=0.05, cycles=1))
        elapsed = time.perf_counter() - t0
    assert elapsed >= 3 * 0.05


def test_single_step_advances_on_keys(sphere_head, nod_animation, gl_context, dummy_display):
    import pygame

    keys = iter([pygame.K_SPACE, pygame.K_RIGHT, pygame.K_LEFT, pygame.K_SPACE, pygame.K_SPACE,
                 pygame.K_ESCAPE])
    shown = []

    def press_next(t):
        shown.append(t)
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=next(keys)))

    anim = nod_animation(sphere_head, 0, 3)
    with Renderer(sphere_head, size=(32, 32), ctx=gl_context) as r:
        play_window(anim, r, range(0, 3), PlaybackSettings(single_step=True), on_frame=press_next)
    # space, right: forward; left: back; then forward twice, wrapping round the cycle
    assert shown == [0, 1, 2, 1, 2, 0]


def test_without_a_display_playback_becomes_a_video(sphere_head, nod_animation, gl_context, tmp_path, monkeypatch):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(name, raising=False)
    assert not has_display()
    anim = nod_animation(sphere_head, 0, 3)
    with Renderer(sphere_head, size=(32, 32), ctx=gl_context) as r:
        path = play_to_video(anim, r, range(0, 4), PlaybackSettings(fps=10, pause=0.2, reverse=True),
                             tmp_path / "playback.gif")
    import imageio.v3 as iio

    frames = iio.imread(path, index=None)
    assert len(frames) == 6                         # ping-pong, each frame once
    durations = [iio.immeta(path, index=i)["duration"] for i in range(len(frames))]
    assert durations == [300] * 6                   # 1/10 s + 0.2 s pause each


def test_bad_settings_are_user_errors():
    with pytest.raises(UserError):
        PlaybackSettings(fps=0)
    with pytest.raises(UserError):
        PlaybackSettings(pause=-1)
