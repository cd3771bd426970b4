"""Where a page's time goes in Chromium: a DevTools trace of some moves summarised per
move (the page's main thread by step, its compositor, raster, the GPU process's WebGL
commands and its compositing of the window: frames drawn, their render passes, quads and
damage), the page's composited layers (DevTools' LayerTree) and the CPU each Chromium
process spent.

With software GL (SwiftShader) the GPU process's rendering runs on SwiftShader's own worker
threads, which the trace does not see: the GPU main thread only waits for them (the WebGL
commands, the window's swap). The CPU each process and thread spent (Linux /proc) shows
that work; on a machine with other work it is a steadier figure than wall time.
"""
from __future__ import annotations

import collections
import os
import re
import time
from pathlib import Path

#: what the trace records: the DevTools timeline, the compositor, viz and the GPU process
TRACE_CATEGORIES = ["devtools.timeline", "disabled-by-default-devtools.timeline", "toplevel", "blink", "cc", "gpu",
                    "viz", "v8.execute", "benchmark", "__metadata"]

#: the page's main thread, by step: the events whose own time (their children's taken off) counts
MAIN_STEPS = {
    "gpu_wait": ("CommandBufferProxyImpl::WaitForGetOffset", "CommandBufferProxyImpl::WaitForToken",
                 "CommandBufferProxyImpl::WaitSyncToken"),
    "style": ("UpdateLayoutTree", "Document::updateStyle", "Document::RecalcStyle", "ParseAuthorStyleSheet"),
    "layout": ("Layout", "LocalFrameView::performLayout", "LocalFrameView::UpdateLayout"),
    "paint": ("Paint", "PrePaint", "Layerize", "PaintArtifactCompositor::Update", "Blink.Paint.UpdateTime",
              "Blink.PrePaint.UpdateTime", "Blink.CompositingInputs.UpdateTime",
              "LocalFrameView::RunPaintLifecyclePhase", "LocalFrameView::RunPrePaintLifecyclePhase"),
    "commit": ("ProxyMain::BeginMainFrame::commit", "Commit"),
}

#: the GPU process's main thread: what it spent (waiting for SwiftShader included)
GPU_STEPS = {
    "webgl": ("WebGL",),
    "composite_swap": ("SkiaOutputSurfaceImplOnGpu::SwapBuffers",),
    "raster": ("RasterDecoderImpl::DoRasterCHROMIUM", "RasterDecoderImpl::DoEndRasterCHROMIUM"),
}


def start(cdp) -> dict:
    """Start tracing on a page's DevTools session; the returned dict fills when it ends."""
    done: dict = {}
    cdp.on("Tracing.tracingComplete", lambda event: done.update(event))
    cdp.send("Tracing.start", {"transferMode": "ReturnAsStream",
                               "traceConfig": {"includedCategories": TRACE_CATEGORIES}})
    return done


def stop(cdp, page, done: dict, timeout: float = 120.0) -> list[dict]:
    """End the trace and read it back: its events."""
    import json

    cdp.send("Tracing.end")
    deadline = time.monotonic() + timeout
    while "stream" not in done:
        if time.monotonic() > deadline:
            raise TimeoutError("the trace did not complete")
        page.wait_for_timeout(50)             # (the sync API delivers the event while it waits)
    chunks = []
    while True:
        read = cdp.send("IO.read", {"handle": done["stream"], "size": 1 << 20})
        chunks.append(read["data"])
        if read.get("eof"):
            break
    cdp.send("IO.close", {"handle": done["stream"]})
    data = json.loads("".join(chunks))
    return data["traceEvents"] if isinstance(data, dict) else data


def _spans(events: list[dict]) -> tuple[dict, dict]:
    """Each thread's spans (start, end, name) in µs, and the threads' names."""
    names = {(e["pid"], e["tid"]): e["args"]["name"] for e in events
             if e.get("ph") == "M" and e.get("name") == "thread_name"}
    spans: dict = collections.defaultdict(list)
    open_: dict = collections.defaultdict(list)
    for e in events:
        key, ph = (e.get("pid"), e.get("tid")), e.get("ph")
        if ph == "X" and "dur" in e:
            spans[key].append((e["ts"], e["ts"] + e["dur"], e["name"]))
        elif ph == "B":
            open_[key].append(e)
        elif ph == "E" and open_[key]:
            begin = open_[key].pop()
            spans[key].append((begin["ts"], e["ts"], begin["name"]))
    return spans, names


def _self_times(spans: list[tuple]) -> tuple[collections.Counter, float]:
    """Each event name's own time on one thread (children taken off), and the thread's busy
    time (its outermost spans)."""
    own: collections.Counter = collections.Counter()
    busy, stack = 0.0, []
    for start_, end, name in sorted(spans, key=lambda s: (s[0], -s[1])):
        while stack and stack[-1][1] <= start_:
            stack.pop()
        if stack:
            own[stack[-1][2]] -= min(end, stack[-1][1]) - start_
        else:
            busy += end - start_
        own[name] += end - start_
        stack.append((start_, end, name))
    return own, busy


def summary(events: list[dict], moves: int) -> dict:
    """Per move (ms): the page's main thread by step (the rest is script and the
    message handling), the page's compositor thread and raster workers, the GPU process's
    main thread (WebGL commands, the window's composite and swap under GPU compositing,
    raster) and its viz compositor thread; how many frames the window composited per move
    (viz's frames drawn, under either compositing), and what they drew (`compositing`)."""
    spans, names = _spans(events)
    per_move = 1.0 / (1000.0 * moves)
    out: dict = {"page_main": {}, "page_compositor": 0.0, "page_raster_workers": 0.0, "gpu_main": {},
                 "viz_compositor": 0.0}
    pids = collections.defaultdict(set)          # which processes have which threads
    for (pid, _), name in names.items():
        pids[name].add(pid)
    page_pids = {pid for (pid, _), name in names.items() if name == "Compositor"} & pids["CrRendererMain"]
    for key, thread_spans in spans.items():
        name = names.get(key, "")
        own, busy = _self_times(thread_spans)
        if name == "CrRendererMain" and key[0] in page_pids:
            steps = {step: sum(own[e] for e in events_) * per_move for step, events_ in MAIN_STEPS.items()}
            accounted = sum(steps.values())
            steps["script_and_messages"] = max(0.0, busy * per_move - accounted)
            steps["busy"] = busy * per_move
            for step, value in steps.items():
                out["page_main"][step] = out["page_main"].get(step, 0.0) + value
        elif name == "Compositor" and key[0] in page_pids:
            out["page_compositor"] += busy * per_move
        elif name.startswith("ThreadPoolForegroundWorker") and key[0] in page_pids:
            out["page_raster_workers"] += sum(v for n, v in own.items() if "Raster" in n) * per_move
        elif name == "CrGpuMain":
            total = collections.Counter()
            for start_, end, event in thread_spans:      # whole spans: these nest nothing of each other
                total[event] += end - start_
            steps = {step: sum(total[e] for e in events_) * per_move for step, events_ in GPU_STEPS.items()}
            steps["busy"] = busy * per_move
            out["gpu_main"] = steps
        elif name == "VizCompositorThread":
            out["viz_compositor"] += busy * per_move
    out["compositing"] = compositing(events, moves)
    out["composited_frames_per_move"] = out["compositing"]["frames_per_move"]
    return out


def _area(rect: str) -> int:
    """The pixels of a trace's rectangle text, "x,y wxh"."""
    found = re.fullmatch(r"\s*-?\d+,-?\d+ (\d+)x(\d+)\s*", rect or "")
    return int(found.group(1)) * int(found.group(2)) if found else 0


def compositing(events: list[dict], moves: int) -> dict:
    """What the window's compositor (viz) drew: frames per move, render passes and quads
    per frame (its `DirectRenderer` events), the p50 and largest damage (pixels changed)
    of a frame, and the ms per move viz spent drawing them (its thread: recording them
    under GPU compositing, drawing them under software compositing), the GPU process's
    main thread spent drawing and swapping them under GPU compositing (waiting for
    SwiftShader), and both (`window_ms`). Under GPU compositing in headless SwiftShader a
    frame is drawn whole whatever its damage (the window is read back whole each frame);
    the software compositor draws the damage alone."""
    frames = [e for e in events if e.get("name") == "DirectRenderer::DrawFrame" and e.get("ph") == "X"]
    passes = [e for e in events if e.get("name") == "DirectRenderer::DrawRenderPass" and e.get("ph") == "X"]
    damage = sorted(_area(e.get("args", {}).get("root_damage_rect", "")) for e in events
                    if e.get("name") == "DirectRenderer::DrawFrame ProcessForOverlays")
    swaps = [e for e in events if e.get("name") == "SkiaOutputSurfaceImplOnGpu::SwapBuffers" and e.get("ph") == "X"]
    count = len(frames)
    viz_ms = sum(e["dur"] for e in frames) / 1000.0 / moves
    gpu_ms = sum(e["dur"] for e in swaps) / 1000.0 / moves
    return {"frames_per_move": count / moves,
            "render_passes_per_frame": len(passes) / count if count else 0.0,
            "quads_per_frame": sum(e.get("args", {}).get("NumberOfQuads", 0) for e in passes) / count if count else 0.0,
            "damage_px_p50": damage[len(damage) // 2] if damage else 0,
            "damage_px_max": damage[-1] if damage else 0,
            "viz_draw_ms": viz_ms, "gpu_draw_and_swap_ms": gpu_ms, "window_ms": viz_ms + gpu_ms}


def _node_name(cdp, backend_node_id: int | None) -> str:
    """An element as a selector would name it (tag#id.class), or "" for none."""
    if backend_node_id is None:
        return ""
    try:
        node = cdp.send("DOM.describeNode", {"backendNodeId": backend_node_id})["node"]
    except Exception:  # noqa: BLE001 - the node went away: unnamed
        return ""
    attributes = dict(zip(node.get("attributes", [])[::2], node.get("attributes", [])[1::2]))
    name = node.get("localName") or node.get("nodeName", "").lower()
    if attributes.get("id"):
        name += f"#{attributes['id']}"
    if attributes.get("class"):
        name += "".join(f".{c}" for c in attributes["class"].split())
    return name


class Layers:
    """The page's composited layers, from DevTools' LayerTree domain: `start` before some
    moves, `stop` after them gives each layer that draws content (the element it is for,
    its size, why it is composited) and how often it was repainted per move."""

    def __init__(self, cdp):
        self.cdp = cdp
        self.last: list[dict] = []
        self.before: dict[str, int] = {}
        cdp.on("LayerTree.layerTreeDidChange", self._changed)
        cdp.send("LayerTree.enable")

    def _changed(self, event: dict) -> None:
        self.last = event.get("layers") or []

    def _settle(self, page, timeout: float = 5.0) -> list[dict]:
        """The layers once the page has been still a moment (and DevTools has sent them)."""
        deadline = time.monotonic() + timeout
        page.wait_for_timeout(300)            # (the sync API delivers the events while it waits)
        while not self.last and time.monotonic() < deadline:
            page.wait_for_timeout(50)
        return list(self.last)

    def start(self, page) -> None:
        self.before = {layer["layerId"]: layer.get("paintCount", 0) for layer in self._settle(page)}

    def stop(self, page, moves: int) -> list[dict]:
        out = []
        for layer in self._settle(page):
            if not layer.get("drawsContent") or not layer.get("width") or not layer.get("height"):
                continue
            try:
                reasons = self.cdp.send("LayerTree.compositingReasons", {"layerId": layer["layerId"]})
            except Exception:  # noqa: BLE001 - the layer went away
                reasons = {}
            out.append({"element": _node_name(self.cdp, layer.get("backendNodeId")),
                        "width": layer.get("width", 0), "height": layer.get("height", 0),
                        "reasons": reasons.get("compositingReasonIds", []),
                        "repaints_per_move":
                            (layer.get("paintCount", 0) - self.before.get(layer["layerId"], 0)) / moves})
        self.cdp.send("LayerTree.disable")
        return out


def _processes(marker: str) -> dict[int, str]:
    """The Chromium processes whose command line holds `marker` (its profile folder) and
    their descendants: pid -> kind (browser, renderer, gpu-process, utility...)."""
    table: dict[int, tuple[str, int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            command = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            parent = int(Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        table[int(entry)] = (command, parent)
    mine = {pid for pid, (command, _) in table.items() if marker in command}
    while True:
        more = {pid for pid, (_, parent) in table.items() if parent in mine} - mine
        if not more:
            break
        mine |= more
    kinds = {}
    for pid in mine:
        kind = re.search(r"--type=(\S+)", table[pid][0])
        kinds[pid] = kind.group(1) if kind else "browser"
    return kinds


def cpu_ms(marker: str) -> dict[str, float]:
    """CPU time (ms) each Chromium process kind and GPU-process thread has spent so far
    ("gpu-process/<thread>", numbered threads merged); empty where there is no /proc."""
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    out: collections.Counter = collections.Counter()
    if not os.path.isdir("/proc"):
        return {}
    for pid, kind in _processes(marker).items():
        try:
            threads = os.listdir(f"/proc/{pid}/task")
        except OSError:
            continue
        for tid in threads:
            try:
                stat = Path(f"/proc/{pid}/task/{tid}/stat").read_text()
            except OSError:
                continue
            comm = stat.split("(", 1)[1].rsplit(")", 1)[0]
            fields = stat.rsplit(")", 1)[1].split()
            ms = (int(fields[11]) + int(fields[12])) * 1000.0 / tick
            out[kind] += ms
            if kind == "gpu-process":
                out[f"gpu-process/{re.sub(r'[<>0-9]+$', '', comm) or comm}"] += ms
    return dict(out)


def cpu_per_move(before: dict[str, float], after: dict[str, float], moves: int) -> dict[str, float]:
    """What each process kind and GPU-process thread spent per move (ms), largest first."""
    spent = {name: (after[name] - before.get(name, 0.0)) / moves for name in after}
    return dict(sorted(((k, v) for k, v in spent.items() if v > 0), key=lambda kv: -kv[1]))
