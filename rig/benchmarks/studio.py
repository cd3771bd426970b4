"""studio: slider-to-viewport latency and drag fps of the studio page in headless chromium.

Each move sets the AU12 slider and dispatches its input event; it ends when the page's
WebGL viewport has drawn the frame the server computed for it and the GPU has finished it
(a pixel read back: Chromium's gl.finish does not wait), drawn as a moving slider's frames
are (without multisampling; the still face is refined after). Beside it, the baseline: what
the server spends on one such frame (engine + frame message) alone. The p50 of when each
step was reached after the input: the reply (ok) and values heard, the frame arrived, the
draw started and was issued.
"""
from __future__ import annotations

import argparse
import os
import shutil
import tempfile
from pathlib import Path

from faces_base.errors import UserError

CHROMIUM_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--no-first-run"]
TARGET_P95_MS = 50.0


def register(parser: argparse.ArgumentParser) -> None:
    parser.epilog = 'examples:\n  faces bench studio\n  faces bench studio --moves 50 --json'
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--moves", type=int, default=200, help="slider moves timed (default 200)")
    parser.add_argument("--drag-seconds", type=float, default=2.0,
                        help="seconds of dragging for the fps figure (default 2)")


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def run(args: argparse.Namespace) -> dict:
    from rig.benchmarks.report import time_per_call
    from rig.studio.mesh import frame_message
    from rig.studio.server import ServerThread, StudioServer
    from rig.studio.state import Studio
    from rig.studio.workspace import Workspace

    chromium = shutil.which("chromium")
    if chromium is None:
        raise UserError("faces bench studio needs Debian's chromium (make setup installs it)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise UserError("faces bench studio needs Playwright for Python (pip install playwright)") from None
    if args.moves < 1:
        raise UserError(f"--moves must be >= 1, got {args.moves}")
    with tempfile.TemporaryDirectory(prefix="faces-studio-bench-") as folder:
        studio = Studio(Workspace(folder))
        studio.expressions.editor.set("AU12", 0.5)

        def server_frame() -> bytes:
            frame, tint = studio.frame()
            return frame_message(frame.positions, frame.normals, 0, 0, tint)

        server_ms = time_per_call(server_frame) * 1000.0
        studio.expressions.editor.clear()
        server = ServerThread(StudioServer(studio))
        try:
            with sync_playwright() as playwright:
                context = playwright.chromium.launch_persistent_context(
                    str(Path(folder) / "chromium"), executable_path=chromium, headless=True,
                    args=CHROMIUM_ARGS, viewport={"width": 1280, "height": 900})
                try:
                    page = context.new_page()
                    page.goto(server.url)
                    page.wait_for_function("window.studio && window.studio.readyDone", timeout=60_000)
                    page.evaluate("studio.measureSlider('AU12', 10)")           # warm up
                    latencies = page.evaluate(f"studio.measureSlider('AU12', {int(args.moves)})")
                    arrivals = page.evaluate("studio.arrivals")
                    phases = page.evaluate("studio.phases")
                    fps = page.evaluate(f"studio.dragFps('AU12', {float(args.drag_seconds)})")
                    renderer = page.evaluate("studio.viewport.gl.getParameter(studio.viewport.gl.RENDERER)")
                finally:
                    context.close()
        finally:
            server.close()
    p50, p95 = _percentile(latencies, 0.5), _percentile(latencies, 0.95)
    arrive = _percentile(arrivals, 0.5)
    return {
        "moves": len(latencies),
        "latency_ms": {"p50": p50, "p95": p95, "max": max(latencies),
                       "p50_frame_arrived": arrive, "p50_drawing": p50 - arrive,
                       **{f"p50_{name}": _percentile([p[name] for p in phases], 0.5)
                          for name in ("ok", "values", "values_done", "draw_start", "draw_issued")}},
        "target_p95_ms": TARGET_P95_MS,
        "p95_within_target": p95 <= TARGET_P95_MS,
        "drag_fps": fps,
        "baseline": {"server_frame_ms": server_ms},
        "ratio": {"p50_to_server_frame": p50 / server_ms if server_ms else float("nan")},
        "vertices": studio.head.vertex_count,
        "load_average_1min": os.getloadavg()[0],      # the machine's other work shows here
        "webgl_renderer": renderer,
    }
