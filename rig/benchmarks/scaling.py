"""Scaling: how the engine, the renderer and take fitting grow with what they are given.

Three series, each a list of points and the slope of cost against size on log-log axes
(1 = linear, 2 = quadratic; fitted by least squares over the points):
  - vertices: at the default head and heads refined (faces_core.head.subdivide.subdivide_to)
    to about 17k, 50k and 200k vertices, one engine frame (every action active, the
    intensities changing each frame, gaze and pupil set: rig.benchmarks.engine) beside a
    renderable 52-blendshape frame of the same vertex count (positions and normals, the
    engine benchmark's baseline), and one render of the face (no multisampling, the
    thesis look, --render-size) with readback;
  - resolution: one render of the default head at 256x256, 512x512, 1920x1080 and
    3840x2160, beside the same framebuffer cleared and read back with no geometry;
  - take_minutes: a synthetic take (60 fps; eight tracks of intensities, gaze, pupil and
    blush moving all the time, so every minute has as many keys to find as the first)
    fitted to a script (rig.takes.fitting.take_to_sequence), at 1, 5 and 20 minutes by
    default (--take-minutes; fractions of a minute run shorter takes when time is short).
--plot PATH draws the three series on log-log axes into a PNG (Pillow).
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from faces_base.errors import UserError
from rig.benchmarks.report import time_per_call

VERTEX_COUNTS = (17_000, 50_000, 200_000)
RESOLUTIONS = ((256, 256), (512, 512), (1920, 1080), (3840, 2160))
TAKE_FPS = 60
TAKE_TRACKS = ("AU12", "AU1L", "AU4", "happiness", "gaze.x", "gaze.y", "pupil", "blush")


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", default=",".join(str(n) for n in VERTEX_COUNTS),
                        help="vertex counts beside the default head, comma separated (default 17000,50000,200000)")
    parser.add_argument("--take-minutes", default="1,5,20",
                        help="take lengths in minutes, comma separated (default 1,5,20)")
    parser.add_argument("--render-size", default="512x512",
                        help="image size WxH for the renders of the vertex series (default 512x512)")
    parser.add_argument("--min-time", type=float, default=0.3,
                        help="seconds to spend timing each figure (default 0.3)")
    parser.add_argument("--plot", type=Path, default=None,
                        help="write the three series as a log-log plot to this PNG file")


def slope(sizes: list[float], costs: list[float]) -> float | None:
    """Least-squares slope of log(cost) against log(size): the exponent cost ~ size^slope."""
    if len(sizes) < 2:
        return None
    return float(np.polyfit(np.log(sizes), np.log(costs), 1)[0])


def _numbers(text: str, what: str, kind=int) -> list:
    try:
        values = [kind(s) for s in str(text).split(",") if s.strip()]
    except ValueError:
        raise UserError(f"{what} {text!r}: expected numbers separated by commas, like 1,5,20") from None
    if not values or any(not v > 0 for v in values):
        raise UserError(f"{what} {text!r}: expected positive numbers")
    return values


def _vertex_point(head, size: tuple[int, int], min_time: float) -> dict:
    from faces_core.render import Renderer
    from rig.benchmarks.engine import _blendshape_ms, _engine_ms

    engine_ms, engine = _engine_ms(head, min_time)
    _, blendshape_ms = _blendshape_ms(head, min_time)
    frame = engine.evaluate({"happiness": 0.8})
    with Renderer(head, size=size, samples=0, look="faces") as renderer:
        render_ms = 1e3 * time_per_call(lambda: renderer.render(frame), min_time=min_time)
    return {"vertices": head.vertex_count, "engine_ms": engine_ms, "blendshape_normals_ms": blendshape_ms,
            "ratio_engine_to_blendshape_normals": engine_ms / blendshape_ms, "render_ms": render_ms}


def _resolution_point(head, frame, size: tuple[int, int], min_time: float) -> dict:
    from faces_core.render import Renderer

    with Renderer(head, size=size, samples=0, look="faces") as renderer:
        render_ms = 1e3 * time_per_call(lambda: renderer.render(frame), min_time=min_time)

        def empty() -> None:
            renderer.msaa_framebuffer.use()
            renderer.msaa_framebuffer.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
            renderer.ctx.copy_framebuffer(renderer.resolve_framebuffer, renderer.msaa_framebuffer)
            renderer.resolve_framebuffer.read(components=3)

        baseline_ms = 1e3 * time_per_call(empty, min_time=min_time)
    return {"size": f"{size[0]}x{size[1]}", "pixels": size[0] * size[1], "render_ms": render_ms,
            "clear_readback_ms": baseline_ms, "ratio_render_to_clear_readback": render_ms / baseline_ms}


def synthetic_take(minutes: float):
    """A take of `minutes` at 60 fps whose tracks never stop moving (rig.takes.take.Take)."""
    from rig.takes.take import Take

    n = max(2, int(round(minutes * 60 * TAKE_FPS)))
    f = np.arange(n)
    columns = []
    for k, target in enumerate(TAKE_TRACKS):
        wave = 0.5 + 0.45 * np.sin(2 * np.pi * f / (180 + 47 * k) + k) * np.sin(2 * np.pi * f / (1300 + 91 * k))
        columns.append(wave - 0.5 if target.startswith("gaze") else wave)
    return Take(dir=Path("synthetic"), manifest={"fps": TAKE_FPS, "t0": 0.0}, targets=list(TAKE_TRACKS),
                frames=f, times=f / TAKE_FPS, values=np.stack(columns, axis=1), consumed={})


def _take_point(minutes: float) -> dict:
    from rig.takes.fitting import key_count, take_to_sequence

    take = synthetic_take(minutes)
    start = time.perf_counter()
    sequence = take_to_sequence(take)
    seconds = time.perf_counter() - start
    return {"minutes": minutes, "frames": len(take.frames), "fit_s": seconds,
            "keys": key_count(sequence), "fit_s_per_take_minute": seconds / minutes}


def run(args: argparse.Namespace) -> dict:
    from faces_core import load_head
    from faces_core.engine.engine import Engine
    from faces_core.head.subdivide import subdivide_to
    from faces_core.render.frames import parse_size

    sizes = _numbers(args.sizes, "--sizes")
    minutes = _numbers(args.take_minutes, "--take-minutes", float)
    render_size = parse_size(args.render_size)
    head = load_head()

    vertices = [_vertex_point(head, render_size, args.min_time)]
    for size in sizes:
        if size > head.vertex_count:
            vertices.append(_vertex_point(subdivide_to(head, size), render_size, args.min_time))
    frame = Engine(head).evaluate({"happiness": 0.8})
    resolution = [_resolution_point(head, frame, size, args.min_time) for size in RESOLUTIONS]
    takes = [_take_point(m) for m in minutes]

    counts = [p["vertices"] for p in vertices]
    figures = {
        "vertices": {"points": vertices,
                     "slope_engine": slope(counts, [p["engine_ms"] for p in vertices]),
                     "slope_blendshape_normals": slope(counts, [p["blendshape_normals_ms"] for p in vertices]),
                     "slope_render": slope(counts, [p["render_ms"] for p in vertices]),
                     "render_size": f"{render_size[0]}x{render_size[1]}"},
        "resolution": {"points": resolution,
                       "slope_render": slope([p["pixels"] for p in resolution], [p["render_ms"] for p in resolution]),
                       "slope_clear_readback": slope([p["pixels"] for p in resolution],
                                                     [p["clear_readback_ms"] for p in resolution])},
        "take_minutes": {"points": takes,
                         "slope_fit": slope([p["minutes"] for p in takes], [p["fit_s"] for p in takes])},
    }
    if args.plot is not None:
        write_plot(figures, args.plot)
        figures["plot"] = str(args.plot)
    return figures


# ----------------------------------------------------------------- the plot
PANEL = (420, 360)            # pixels per panel
MARGIN = (64, 40, 24, 56)     # left, top, right, bottom inside a panel
COLOURS = ((200, 60, 40), (40, 110, 200), (60, 150, 60))


def write_plot(figures: dict, path: Path) -> None:
    """The three series as log-log panels (cost against size, each line with its slope),
    written to `path` as a PNG (through a temporary file, then renamed)."""
    from PIL import Image, ImageDraw

    v, r, t = figures["vertices"], figures["resolution"], figures["take_minutes"]
    counts = [p["vertices"] for p in v["points"]]
    panels = [
        ("ms per frame against vertices", "vertices", counts,
         [("engine", [p["engine_ms"] for p in v["points"]], v["slope_engine"]),
          ("blendshapes+normals", [p["blendshape_normals_ms"] for p in v["points"]], v["slope_blendshape_normals"]),
          (f"render {v['render_size']}", [p["render_ms"] for p in v["points"]], v["slope_render"])]),
        ("ms per render against pixels", "pixels", [p["pixels"] for p in r["points"]],
         [("render", [p["render_ms"] for p in r["points"]], r["slope_render"]),
          ("clear+readback", [p["clear_readback_ms"] for p in r["points"]], r["slope_clear_readback"])]),
        ("s to fit against take minutes", "minutes", [p["minutes"] for p in t["points"]],
         [("take -> script", [p["fit_s"] for p in t["points"]], t["slope_fit"])]),
    ]
    image = Image.new("RGB", (PANEL[0] * len(panels), PANEL[1]), "white")
    draw = ImageDraw.Draw(image)
    for k, (title, x_label, xs, lines) in enumerate(panels):
        _panel(draw, k * PANEL[0], title, x_label, xs, lines)
    path = Path(path)
    temporary = path.with_name(path.name + ".part")
    image.save(temporary, format="PNG")
    temporary.replace(path)


def _panel(draw, left: int, title: str, x_label: str, xs: list[float], lines: list) -> None:
    x0, y0 = left + MARGIN[0], MARGIN[1]
    x1, y1 = left + PANEL[0] - MARGIN[2], PANEL[1] - MARGIN[3]
    values = [y for _, ys, _ in lines for y in ys if y > 0]
    if not xs or not values:
        return
    lx = (math.log10(min(xs)), math.log10(max(xs)) if max(xs) > min(xs) else math.log10(min(xs)) + 1)
    ly = (math.floor(math.log10(min(values))), math.ceil(math.log10(max(values))))
    ly = (ly[0], ly[1] if ly[1] > ly[0] else ly[0] + 1)

    def point(x: float, y: float) -> tuple[float, float]:
        u = (math.log10(x) - lx[0]) / (lx[1] - lx[0])
        w = (math.log10(y) - ly[0]) / (ly[1] - ly[0])
        return x0 + u * (x1 - x0), y1 - w * (y1 - y0)

    draw.rectangle((x0, y0, x1, y1), outline=(90, 90, 90))
    draw.text((left + 8, 10), title, fill="black")
    for e in range(ly[0], ly[1] + 1):
        y = point(xs[0], 10.0 ** e)[1]
        draw.line((x0 - 4, y, x0, y), fill=(90, 90, 90))
        draw.text((left + 6, y - 6), f"{10.0 ** e:g}", fill="black")
    for x in xs:
        px = point(x, 10.0 ** ly[0])[0]
        draw.line((px, y1, px, y1 + 4), fill=(90, 90, 90))
        tick = f"{x:g}" if x < 1e4 else f"{x / 1e3:.3g}k" if x < 1e6 else f"{x / 1e6:.3g}M"
        draw.text((px - 14, y1 + 6), tick, fill="black")
    draw.text((x0, y1 + 22), f"{x_label} (log scale)", fill="black")
    for i, (name, ys, fitted) in enumerate(lines):
        colour = COLOURS[i % len(COLOURS)]
        points = [point(x, y) for x, y in zip(xs, ys) if y > 0]
        if len(points) > 1:
            draw.line(points, fill=colour, width=2)
        for px, py in points:
            draw.ellipse((px - 3, py - 3, px + 3, py + 3), fill=colour)
        label = name if fitted is None else f"{name}: slope {fitted:.2f}"
        draw.text((x0 + 6, y0 + 6 + 14 * i), label, fill=colour)
