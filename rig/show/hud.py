"""The heads-up display drawn over a live frame: what the puppeteer needs at a glance.

One meter per active target (its value over its range), the frame rate, the frame time,
latency p50/p99, each device's connection state (with its drop counter), and the
recording state (REC, take name, elapsed). Drawn with Pillow on the rendered image, so
the window and the video show the same HUD.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

TEXT = (235, 235, 235)
DIM = (150, 150, 150)
OK = (90, 200, 90)
LOST = (230, 70, 60)
REC = (230, 40, 40)
METER = (90, 160, 230)
PANEL = (0, 0, 0)
MAX_METERS = 12


@dataclass(frozen=True)
class HudState:
    """What one HUD shows."""

    values: Mapping[str, float]
    rests: Mapping[str, float]
    fps: float
    frame_ms: float
    latency_p50_ms: float | None
    latency_p99_ms: float | None
    devices: Sequence[tuple[str, bool, int]]      # (name, connected, dropped events)
    recording: bool
    take_name: str = ""
    elapsed: float = 0.0


def active_targets(values: Mapping[str, float], rests: Mapping[str, float], eps: float = 1e-3) -> list[str]:
    """Targets away from their rest value, in the mapping's order."""
    return [t for t, v in values.items() if abs(v - rests.get(t, 0.0)) > eps]


def meter_fraction(target: str, value: float) -> float:
    """Where a value sits on its meter (0..1): gaze axes span -1..1, the rest 0..1."""
    if target.startswith("gaze") and not target.endswith(".z"):
        return min(max((value + 1.0) / 2.0, 0.0), 1.0)
    return min(max(value, 0.0), 1.0)


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def device_label(name: str, up: bool, dropped: int) -> str:
    """One device's state as the HUD and the status line both show it: ``faders:ok``,
    ``box:LOST drop 3`` (a colon, not a space: the HUD's small font draws a space 2 px wide)."""
    return f"{name}:{'ok' if up else 'LOST'}" + (f" drop {dropped}" if dropped else "")


def hud_lines(state: HudState) -> list[str]:
    """The HUD's text lines (also the headless status line's content)."""
    lines = [f"{state.fps:5.1f} fps  frame {state.frame_ms:.1f} ms  latency p50 {_ms(state.latency_p50_ms)} "
             f"p99 {_ms(state.latency_p99_ms)} ms"]
    lines.append("  ".join(device_label(name, up, dropped) for name, up, dropped in state.devices))
    if state.recording:
        lines.append(f"REC {state.take_name} {state.elapsed:.1f}s")
    return lines


@functools.cache
def hud_font() -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """Pillow's default font, loaded once."""
    return ImageFont.load_default()


@functools.lru_cache(maxsize=512)
def text_mask(text: str) -> tuple[Image.Image, int, int]:
    """A text's coverage in the HUD's font (mode L) and where it sits from the point it is
    drawn at. Drawn once: from frame to frame most of the HUD's words are the same, and
    drawing a text costs more than the rest of the HUD."""
    font = hud_font()
    left, top, right, bottom = font.getbbox(text)
    left, top, right, bottom = min(math.floor(left), 0), min(math.floor(top), 0), math.ceil(right), math.ceil(bottom)
    mask = Image.new("L", (max(1, right - left), max(1, bottom - top)))
    ImageDraw.Draw(mask).text((-left, -top), text, fill=255, font=font)
    return mask, left, top


def draw_text(canvas: Image.Image, xy: tuple[int, int], text: str, fill: tuple[int, int, int]) -> None:
    """`ImageDraw.text(xy, text, fill)` in the HUD's font, pixel for pixel, from the text's cached coverage."""
    mask, left, top = text_mask(text)
    canvas.paste(fill, (xy[0] + left, xy[1] + top), mask)


@functools.lru_cache(maxsize=512)
def text_length(text: str) -> int:
    """A text's advance in the HUD's font, whole pixels (as `ImageDraw.textlength`, truncated)."""
    return int(hud_font().getlength(text))


def draw_hud(image: np.ndarray, state: HudState) -> np.ndarray:
    """A copy of `image` (h, w, 3 uint8) with the HUD drawn over it. Only the bands the
    HUD covers (the top, with REC under it; the meters at the bottom) go through Pillow."""
    out = np.array(image, dtype=np.uint8, order="C")
    height, width = out.shape[:2]
    line_h = 12
    # top panel: timing and devices; the recording state top right under it
    top = hud_lines(HudState(**{**state.__dict__, "recording": False}))
    rec_y = line_h * len(top) + 8
    band = Image.fromarray(out[:min(height, rec_y + 2 * line_h)])     # the panel, and REC's row under it
    draw = ImageDraw.Draw(band, "RGBA")
    draw.rectangle((0, 0, width, line_h * len(top) + 4), fill=PANEL + (150,))
    draw_text(band, (4, 2), top[0], TEXT)
    x = 4
    for name, up, dropped in state.devices:
        label = device_label(name, up, dropped)
        draw_text(band, (x, 2 + line_h), label, OK if up else LOST)
        x += text_length(label) + 10
    if state.recording:
        label = f"REC {state.take_name} {state.elapsed:.1f}s"
        w = text_length(label)
        draw.ellipse((width - w - 22, rec_y + 1, width - w - 12, rec_y + 11), fill=REC)
        draw_text(band, (width - w - 6, rec_y), label, REC)
    out[:band.height] = np.asarray(band)
    # meters, bottom left
    active = active_targets(state.values, state.rests)[:MAX_METERS]
    if active:
        bar_w = max(40, width // 4)
        y = height - 4 - line_h * len(active)
        y0 = max(0, y - 2)                      # the meters' band: what they draw, in its own rows
        meters = Image.fromarray(out[y0:])
        draw = ImageDraw.Draw(meters, "RGBA")
        draw.rectangle((0, y - 2 - y0, bar_w + 70, height - y0), fill=PANEL + (120,))
        for target in active:
            fraction = meter_fraction(target, float(state.values[target]))
            draw_text(meters, (4, y - y0), target[:10], TEXT)
            x0 = 66
            draw.rectangle((x0, y + 2 - y0, x0 + bar_w, y + line_h - 2 - y0), outline=DIM)
            draw.rectangle((x0, y + 2 - y0, x0 + int(round(bar_w * fraction)), y + line_h - 2 - y0), fill=METER)
            y += line_h
        out[y0:] = np.asarray(meters)
    return out
