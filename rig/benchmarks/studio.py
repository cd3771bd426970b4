"""studio: slider-to-viewport latency and drag fps of the studio page in headless chromium.

With `--pages N`: a soak instead, no browser. N pages (WebSocket clients) each move
sliders `--rate` times a second for `--seconds`, while `--stalled` more pages never read
what they are sent; every move's reply time is recorded per page, and the process's
resident memory of the studio (`faces studio`, a process of its own) once a second.

Each move sets the AU12 slider and dispatches its input event; it ends when the page's
WebGL viewport has drawn the frame the server computed for it into its canvas and the GPU
has finished it (a pixel read back: Chromium's gl.finish does not wait), drawn as a moving
slider's frames are (the live tier's look, one sample, at the viewport's quick size; the
still face is refined after). The browser's compositing of the page onto the screen, which
follows, is not in it. Beside it, the baseline: what the server spends on one such frame
(engine + frame message) alone. The p50 of when each step was reached after the input: the
frame arrived, the draw started and was issued; and what each moved frame drew (its size,
pixels with samples, draw calls).

Beside it too, the floor: the same number of moves in the same browser under the same
load, with the page showing nothing but its viewport and the viewport cleared instead of
drawn (FLOOR_CSS, FLOOR_DRAW). What is left is the browser's, the server's and the
machine's: the message both ways, a cleared canvas read back, the window composited. No
page that draws the face moves faster than its floor, so the ratio to it says how much of
a move is the page's own.

With `--trace`: where each move's time went (chromium_trace.summary), what the window's
compositor drew per move (frames, render passes, quads, damage; the GPU process's time
drawing and swapping them) and the page's composited layers (each element that has one, its
size, why, how often it was repainted per move, over 10 more moves).

The browser runs as Chromium sets itself up on the machine (`--compositing auto`): with a
GPU, WebGL and the window's compositing on it; without one, as here, WebGL in SwiftShader
(`--enable-unsafe-swiftshader`, which Chromium needs for it since version 139) and the
window composited in software, drawing only what changed (the studio's browser tests run
the same). `--compositing swiftshader` forces the window's compositing into SwiftShader too
(`--use-angle=swiftshader`): headless, that draws the whole window and reads it back for
every frame, a cost no user's browser has (the earlier figures in the benchmarks' docs were
measured so). What the browser chose is printed (`browser`: chrome://gpu's compositing and
WebGL lines, and the WebGL renderer).

`--window WxH` and `--chromium-flag FLAG` change the browser's window and flags, to bound
what the page's compositing costs (a smaller window, `--disable-gpu-compositing`): the
figures are then not the benchmark's own (1280x900, the flags above), and say so.
"""
from __future__ import annotations

import argparse
import itertools
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from faces_base.errors import UserError

CHROMIUM_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
#: `--compositing`: the flags each adds (auto: Chromium's own choice for the machine)
COMPOSITING = {"auto": [], "swiftshader": ["--use-angle=swiftshader"]}
#: chrome://gpu's feature lines ({"Compositing": "Software only. ...", ...}), or null before they show
GPU_FEATURES = """() => {
  const view = document.querySelector("info-view");
  if (!view || !view.shadowRoot) return null;
  const out = {};
  for (const item of view.shadowRoot.querySelectorAll("li")) {
    const spans = item.querySelectorAll("span");
    if (spans.length >= 2) out[spans[spans.length - 2].textContent.trim().replace(/:$/, "")] =
      spans[spans.length - 1].textContent.trim();
  }
  return out.Compositing ? out : null;
}"""
#: the WebGL renderer behind the viewport (the unmasked one where the browser tells it)
WEBGL_RENDERER = """() => {
  const gl = studio.viewport.gl, info = gl.getExtension("WEBGL_debug_renderer_info");
  return info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
}"""
TARGET_P95_MS = 50.0
WINDOW = (1280, 900)


def window_size(text: str) -> tuple[int, int]:
    """`--window WxH`: a size as every other command reads one (parse_size), of at least
    320x240 (the page's panels and viewport do not fit a smaller window)."""
    from faces_core.render.frames import parse_size

    try:
        width, height = parse_size(text)
    except UserError:
        width = height = 0
    if width < 320 or height < 240:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT of at least 320x240, like 1280x900, got {text!r}")
    return width, height


def chromium_and_playwright(needs: str) -> tuple[str, Callable]:
    """Debian's chromium and Playwright's sync_playwright, or a UserError naming what
    `needs` them (the benchmarks that drive a page in the browser)."""
    chromium = shutil.which("chromium")
    if chromium is None:
        raise UserError(f"{needs} needs Debian's chromium (make setup installs it)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise UserError(f"{needs} needs Playwright for Python (pip install playwright)") from None
    return chromium, sync_playwright


def register(parser: argparse.ArgumentParser) -> None:
    parser.epilog = ('examples:\n  faces bench studio\n  faces bench studio --moves 50 --json\n'
                     '  faces bench studio --load 2 --trace --json\n'
                     '  faces bench studio --load 1 --compositing swiftshader\n'
                     '  faces bench studio --window 640x560 --chromium-flag=--disable-gpu-compositing')
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--moves", type=int, default=200, help="slider moves timed (default 200)")
    parser.add_argument("--drag-seconds", type=float, default=2.0,
                        help="seconds of dragging for the fps figure (default 2)")
    parser.add_argument("--load", type=int, default=0, metavar="N",
                        help="keep N more cores busy (N processes spinning) while the moves are timed")
    parser.add_argument("--trace", action="store_true",
                        help="trace the timed moves (Chrome's DevTools trace) and say where each move's time went")
    parser.add_argument("--compositing", choices=sorted(COMPOSITING), default="auto",
                        help="auto (default): the browser set up as Chromium chooses for this machine (without a "
                             "GPU: WebGL in SwiftShader, the window composited in software); swiftshader: the "
                             "window composited in SwiftShader too (--use-angle=swiftshader)")
    parser.add_argument("--window", type=window_size, default=WINDOW, metavar="WxH",
                        help="the browser's window (default 1280x900; another size is a diagnostic, not the benchmark)")
    parser.add_argument("--chromium-flag", action="append", default=[], metavar="FLAG",
                        help="one more chromium flag, like --chromium-flag=--disable-gpu-compositing (a diagnostic)")
    parser.add_argument("--pages", type=int, default=0,
                        help="soak: this many pages moving sliders over WebSockets (no browser)")
    parser.add_argument("--seconds", type=float, default=120.0, help="soak: how long (default 120)")
    parser.add_argument("--rate", type=float, default=5.0, help="soak: moves per second per page (default 5)")
    parser.add_argument("--stalled", type=int, default=1,
                        help="soak: pages that never read what they are sent (default 1)")


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


class BusyCores:
    """N processes that each keep a core busy until closed: the load of `--load N`."""

    def __init__(self, count: int):
        import subprocess
        import sys

        self.processes = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]

    def close(self) -> None:
        for process in self.processes:
            process.terminate()
        for process in self.processes:
            process.wait(20)

    def __enter__(self) -> BusyCores:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


LAYER_MOVES = 10     # --trace: the moves over which the layers' repaints are counted

#: Chromium's own counters (DevTools Performance.getMetrics), per move
PAGE_METRICS = ("RecalcStyleCount", "RecalcStyleDuration", "LayoutCount", "LayoutDuration", "ScriptDuration",
                "TaskDuration")


#: the floor's page: its viewport alone (the header, the panels and the mode row not shown)
FLOOR_CSS = "body > header, #panels, #face > .row { display: none !important; }"
#: the floor's viewport: cleared, not drawn (an own property over the class's method;
#: deleting it draws the face again)
FLOOR_DRAW = """(on) => {
  const viewport = studio.viewport;
  if (!on) { delete viewport.drawScene; return; }
  viewport.drawScene = function () {
    const gl = this.gl;
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    gl.clearColor(0, 0, 0, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  };
}"""


def floor_moves(page, moves: int) -> tuple[list[float], int]:
    """The floor's latencies (ms) over `moves` moves, and the draw calls its frames made;
    the page is as it was afterwards."""
    style = page.add_style_tag(content=FLOOR_CSS)
    page.evaluate(FLOOR_DRAW, True)
    try:
        page.evaluate("studio.measureSlider('AU12', 10)")           # warm up
        latencies = page.evaluate(f"studio.measureSlider('AU12', {int(moves)})")
        draw_calls = max(p["drawCalls"] for p in page.evaluate("studio.phases"))
    finally:
        page.evaluate(FLOOR_DRAW, False)
        style.evaluate("element => element.remove()")
    return latencies, draw_calls


def gpu_features(context, timeout_ms: float = 15_000) -> dict[str, str]:
    """What the browser says it uses (chrome://gpu's feature lines, by name), read in a page
    of its own; empty if the page does not show them in time."""
    from playwright.sync_api import Error as PlaywrightError

    page = context.new_page()
    try:
        page.goto("chrome://gpu")
        return page.wait_for_function(GPU_FEATURES, timeout=timeout_ms).json_value()
    except PlaywrightError:
        return {}
    finally:
        page.close()


def page_metrics(cdp) -> dict[str, float]:
    return {m["name"]: float(m["value"]) for m in cdp.send("Performance.getMetrics")["metrics"]
            if m["name"] in PAGE_METRICS}


def breakdown(phases: list[dict]) -> dict[str, float]:
    """Where a move's time goes, p50 of each step's own share (ms): input to the frame
    arriving (the server's work, the wire both ways, and what the page's main thread did
    before it could read it), decoding it (buffers uploaded), waiting for the draw,
    issuing the draw calls, and the GPU finishing them.

    The server's reply and values follow the frame they go with (server.py's
    publication), so a move reads its own only after it has ended; those a move hears
    are the previous move's, and are not a step of its own way."""
    steps = {"frame": lambda p: p["frame"],
             "decode": lambda p: p["decoded"] - p["frame"], "wait_to_draw": lambda p: p["draw_start"] - p["decoded"],
             "draw_calls": lambda p: p["draw_issued"] - p["draw_start"],
             "gpu": lambda p: p["finished"] - p["draw_issued"]}
    # (as floats: a whole number of milliseconds comes from the page as an int)
    return {name: float(_percentile([step(p) for p in phases], 0.5)) for name, step in steps.items()}


def moved_frames(phases: list[dict]) -> dict:
    """What the moves' frames drew (the page's `viewport.lastDraw`): the size and draw calls
    of most of them, their pixels' p50 (samples counted) and how many were refined."""
    def most(name: str):
        values = [p[name] for p in phases]
        return max(set(values), key=values.count)

    return {"width": most("width"), "height": most("height"), "draw_calls": most("drawCalls"),
            "pixels_p50": _percentile([float(p["pixels"]) for p in phases], 0.5),
            "refined": sum(bool(p["refined"]) for p in phases)}


def run(args: argparse.Namespace) -> dict:
    if args.load < 0:
        raise UserError(f"--load must be >= 0, got {args.load}")
    if args.pages:
        return soak(args.pages, args.seconds, args.rate, args.stalled)
    from rig.benchmarks import chromium_trace
    from rig.benchmarks.report import time_per_call
    from rig.studio.mesh import frame_message
    from rig.studio.server import ServerThread, StudioServer
    from rig.studio.state import Studio
    from rig.studio.workspace import Workspace

    chromium, sync_playwright = chromium_and_playwright("faces bench studio")
    if args.moves < 1:
        raise UserError(f"--moves must be >= 1, got {args.moves}")
    with tempfile.TemporaryDirectory(prefix="faces-studio-bench-") as folder:
        studio = Studio(Workspace(folder))
        calls = itertools.count(1)

        def server_frame() -> bytes:
            # a move's frame: AU12 another value each call, so the engine's held frame
            # (nothing changed) is never what is timed
            studio.expressions.editor.set("AU12", 0.3 + 0.01 * (next(calls) % 40))
            frame, tint = studio.frame()
            return frame_message(frame.positions, frame.normals, 0, 0, tint)

        server_ms = time_per_call(server_frame) * 1000.0
        studio.expressions.editor.clear()
        server = ServerThread(StudioServer(studio))
        try:
            with sync_playwright() as playwright:
                context = playwright.chromium.launch_persistent_context(
                    str(Path(folder) / "chromium"), executable_path=chromium, headless=True,
                    args=CHROMIUM_ARGS + COMPOSITING[args.compositing] + list(args.chromium_flag),
                    viewport={"width": args.window[0], "height": args.window[1]})
                try:
                    page = context.new_page()
                    page.goto(server.url)
                    page.wait_for_function("window.studio && window.studio.readyDone", timeout=60_000)
                    cdp = context.new_cdp_session(page)
                    cdp.send("Performance.enable")
                    profile = str(Path(folder) / "chromium")
                    with BusyCores(args.load):
                        page.evaluate("studio.measureSlider('AU12', 10)")           # warm up
                        tracing = chromium_trace.start(cdp) if args.trace else None
                        before, cpu_before = page_metrics(cdp), chromium_trace.cpu_ms(profile)
                        latencies = page.evaluate(f"studio.measureSlider('AU12', {int(args.moves)})")
                        after, cpu_after = page_metrics(cdp), chromium_trace.cpu_ms(profile)
                        events = chromium_trace.stop(cdp, page, tracing) if args.trace else None
                        load_average = os.getloadavg()[0]
                        arrivals = page.evaluate("studio.arrivals")
                        phases = page.evaluate("studio.phases")
                        layers = None
                        if args.trace:                 # on moves of their own: LayerTree adds work
                            watch = chromium_trace.Layers(cdp)
                            watch.start(page)
                            page.evaluate(f"studio.measureSlider('AU12', {LAYER_MOVES})")
                            layers = watch.stop(page, LAYER_MOVES)
                        floor, floor_draw_calls = floor_moves(page, args.moves)
                        fps = page.evaluate(f"studio.dragFps('AU12', {float(args.drag_seconds)})")
                    renderer = page.evaluate(WEBGL_RENDERER)
                    features = gpu_features(context)
                finally:
                    context.close()
        finally:
            server.close()
    p50, p95 = _percentile(latencies, 0.5), _percentile(latencies, 0.95)
    floor_p50, floor_p95 = _percentile(floor, 0.5), _percentile(floor, 0.95)
    diagnostic = ("" if tuple(args.window) == WINDOW and not args.chromium_flag else
                  f"; a diagnostic, not the benchmark: window {args.window[0]}x{args.window[1]}"
                  + (f", flags {' '.join(args.chromium_flag)}" if args.chromium_flag else ""))
    arrive = _percentile(arrivals, 0.5)
    parts = breakdown(phases)
    drawn = moved_frames(phases)
    return {
        "measured": (f"slider input -> the moved face drawn into the viewport's canvas "
                     f"({drawn['width']}x{drawn['height']} px, {drawn['draw_calls']} draw calls"
                     f"{', refined' if drawn['refined'] else ''}) and finished by the GPU (a pixel read back), "
                     f"compositing onto the screen not included (chrome://gpu: compositing "
                     f"\"{features.get('Compositing') or 'unknown'}\"); {len(latencies)} moves with {args.load} "
                     f"spinning processes, 1-minute load average {load_average:.1f}{diagnostic}"),
        "moves": len(latencies),
        "latency_ms": {"p50": p50, "p95": p95, "max": max(latencies),
                       "p50_frame_arrived": arrive, "p50_drawing": p50 - arrive,
                       **{f"p50_{name}": _percentile([p[name] for p in phases], 0.5)
                          for name in ("draw_start", "draw_issued")}},
        "breakdown_p50_ms": parts,
        "gpu_share_of_p50": parts["gpu"] / p50 if p50 else float("nan"),
        "moved_frame": drawn,
        "page_per_move": {name: (after[name] - before[name]) / len(latencies) * (1000.0 if "Duration" in name else 1.0)
                          for name in PAGE_METRICS if name in before and name in after},
        "cpu_ms_per_move": chromium_trace.cpu_per_move(cpu_before, cpu_after, len(latencies)),
        **({"trace_per_move_ms": chromium_trace.summary(events, len(latencies))} if events is not None else {}),
        **({"composited_layers": layers} if layers is not None else {}),
        "window": list(args.window),
        "chromium_flags": list(args.chromium_flag),
        "target_p95_ms": TARGET_P95_MS,
        "p95_within_target": p95 <= TARGET_P95_MS if not diagnostic else None,
        "load": args.load,
        "drag_fps": fps,
        "baseline": {"server_frame_ms": server_ms,
                     "floor": {"measured": (f"the same {len(floor)} moves with the page showing its viewport "
                                            f"alone, cleared and not drawn ({floor_draw_calls} draw calls)"),
                               "p50": floor_p50, "p95": floor_p95, "max": max(floor)}},
        "ratio": {"p50_to_server_frame": p50 / server_ms if server_ms else float("nan"),
                  "p50_to_floor": p50 / floor_p50 if floor_p50 else float("nan"),
                  "p95_to_floor": p95 / floor_p95 if floor_p95 else float("nan")},
        "vertices": studio.head.vertex_count,
        "load_average_1min": load_average,      # the machine's other work shows here
        "webgl_renderer": renderer,
        "browser": {"compositing_flag": args.compositing, "compositing": features.get("Compositing"),
                    "webgl": features.get("WebGL")},
    }


SOAK_SLIDERS = ("AU1", "AU2", "AU4", "AU12", "AU26")


def _rss_mb(pid: int) -> float:
    """A process's resident memory in MiB (Linux /proc; 0 elsewhere)."""
    try:
        with open(f"/proc/{pid}/statm", encoding="ascii") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return 0.0


class StudioProcess:
    """`faces studio` in a process of its own (its memory alone, its own interpreter), on a
    free loopback port of a fresh workspace."""

    def __init__(self, workspace: str, timeout: float = 120.0):
        import re
        import select
        import subprocess
        import sys
        import time

        import importlib.util

        # the same code as this process runs: the folder holding this `rig` package first
        here = str(Path(next(iter(importlib.util.find_spec("rig").submodule_search_locations))).parent)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([here, *filter(None, [os.environ.get("PYTHONPATH")])])}
        self.process = subprocess.Popen(
            [sys.executable, "-m", "rig", "studio", "--workspace", workspace, "--port", "0", "--no-browser"],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
        deadline, seen = time.monotonic() + timeout, ""
        while time.monotonic() < deadline and self.process.poll() is None:
            ready, _, _ = select.select([self.process.stdout], [], [], 0.5)
            if ready:
                line = self.process.stdout.readline()
                seen += line
                found = re.search(r"serving .* at http://127\.0\.0\.1:(\d+)/", line)
                if found:
                    self.port = int(found.group(1))
                    return
        self.close()
        raise UserError(f"faces studio did not start within {timeout:g} s: {seen.strip()[-200:]}")

    @property
    def rss_mb(self) -> float:
        return _rss_mb(self.process.pid)

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(20)
            except Exception:  # noqa: BLE001 - it would not stop: end it
                self.process.kill()
                self.process.wait(20)
        if self.process.stdout is not None:
            self.process.stdout.close()


def stalled_page(port: int, receive_buffer: int = 4096):
    """A page that connects (4 KB receive buffer) and never reads: a raw socket after the
    WebSocket handshake. Close it when done."""
    import base64
    import socket

    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer)
    sock.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://127.0.0.1:{port}\r\n"
                  f"Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                  "Sec-WebSocket-Version: 13\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = sock.recv(1)
        if not chunk:
            raise UserError("the studio closed the stalled page's connection during its handshake")
        head += chunk
    if b" 101 " not in head.split(b"\r\n", 1)[0]:
        raise UserError(f"the studio refused the stalled page: {head.splitlines()[0]!r}")
    return sock


class SoakPage:
    """One page of the soak: a sender moving sliders at `rate`, a reader timing the replies."""

    def __init__(self, port: int, rate: float, index: int):
        import threading

        from websockets.sync.client import connect

        url = f"ws://127.0.0.1:{port}/ws"
        self.ws = connect(url, additional_headers={"Origin": f"http://127.0.0.1:{port}"}, max_size=None,
                          open_timeout=60, ping_interval=None).__enter__()    # the replies are the measure
        self.rate, self.index = rate, index
        self.sent: dict[int, float] = {}
        self.latencies: list[float] = []
        self.errors = 0
        self.welcomed = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True, name=f"soak page {index} reader")
        self._reader.start()

    def _read(self) -> None:
        import json
        import time

        try:
            for data in self.ws:
                if isinstance(data, bytes):
                    continue
                msg = json.loads(data)
                if msg["type"] == "welcome":
                    self.welcomed.set()
                elif msg["type"] in ("ok", "error") and msg.get("seq") in self.sent:
                    self.latencies.append((time.monotonic() - self.sent.pop(msg["seq"])) * 1000.0)
                    self.errors += msg["type"] == "error"
        except Exception:  # noqa: BLE001 - the connection closed: what was heard is kept
            pass

    def move(self, seq: int, t: float) -> None:
        import json
        import time

        name = SOAK_SLIDERS[(seq + self.index) % len(SOAK_SLIDERS)]
        value = round(0.5 + 0.5 * __import__("math").sin(t * 2.0 + self.index), 3)
        self.sent[seq] = time.monotonic()
        self.ws.send(json.dumps({"action": "set", "name": name, "value": value, "drag": True, "seq": seq}))

    def close(self) -> None:
        self.ws.close()
        self._reader.join(10)


def soak(pages: int, seconds: float, rate: float, stalled: int) -> dict:
    """The soak of `faces bench studio --pages N`; see the module docstring."""
    import threading
    import time

    if pages < 1 or seconds <= 0 or rate <= 0 or stalled < 0:
        raise UserError("--pages, --seconds and --rate must be positive, --stalled >= 0")
    with tempfile.TemporaryDirectory(prefix="faces-studio-soak-") as folder:
        server = StudioProcess(folder)
        rss = [server.rss_mb]
        stalls, clients = [], []
        try:
            stalls = [stalled_page(server.port) for _ in range(stalled)]
            clients = [SoakPage(server.port, rate, i) for i in range(pages)]
            for client in clients:
                if not client.welcomed.wait(60):
                    raise UserError("a soak page had no welcome within 60 s")
            rss.append(server.rss_mb)
            done = threading.Event()

            def drive(client: SoakPage) -> None:
                start, seq = time.monotonic(), 0
                while not done.is_set():
                    seq += 1
                    try:
                        client.move(seq, time.monotonic() - start)
                    except Exception:  # noqa: BLE001 - closed: the reply count shows it
                        return
                    done.wait(max(0.0, start + seq / client.rate - time.monotonic()))

            drivers = [threading.Thread(target=drive, args=(c,), daemon=True) for c in clients]
            start = time.monotonic()
            for thread in drivers:
                thread.start()
            while time.monotonic() - start < seconds:
                time.sleep(min(1.0, max(0.0, seconds - (time.monotonic() - start))))
                rss.append(server.rss_mb)
            done.set()
            for thread in drivers:
                thread.join(10)
            grace = time.monotonic() + 10          # the last moves' replies
            while time.monotonic() < grace and any(c.sent for c in clients):
                time.sleep(0.05)
            elapsed = time.monotonic() - start
        finally:
            for client in clients:
                client.close()
            for sock in stalls:
                sock.close()
            server.close()
    every = [x for c in clients for x in c.latencies]
    moved = sum(len(c.latencies) + len(c.sent) for c in clients)
    per_page = [{"moves": len(c.latencies) + len(c.sent), "answered": len(c.latencies),
                 "p50_ms": _percentile(c.latencies, 0.5) if c.latencies else None,
                 "p95_ms": _percentile(c.latencies, 0.95) if c.latencies else None,
                 "max_ms": max(c.latencies) if c.latencies else None} for c in clients]
    return {
        "pages": pages, "stalled_pages": stalled, "seconds": elapsed, "rate_per_page": rate,
        "moves": moved, "answered": len(every), "errors": sum(c.errors for c in clients),
        "latency_ms": {"p50": _percentile(every, 0.5) if every else None,
                       "p95": _percentile(every, 0.95) if every else None,
                       "p99": _percentile(every, 0.99) if every else None,
                       "max": max(every) if every else None,
                       "worst_page_p95": max((p["p95_ms"] for p in per_page if p["p95_ms"] is not None),
                                             default=None)},
        "rss_mb": {"start": rss[0], "connected": rss[1] if len(rss) > 1 else rss[0], "max": max(rss),
                   "end": rss[-1]},
        "per_page": per_page,
        "load_average_1min": os.getloadavg()[0],
    }
