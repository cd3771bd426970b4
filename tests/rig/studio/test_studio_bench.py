"""`faces bench studio` in headless chromium: a few moves, with a core kept busy, and where
each move's time went."""
from __future__ import annotations

import argparse
import concurrent.futures
import shutil

import pytest

from rig.benchmarks import studio

pytest.importorskip("playwright")
pytestmark = pytest.mark.skipif(shutil.which("chromium") is None, reason="needs Debian's chromium")


def test_moves_under_load_report_their_breakdown_and_the_pages_own_counts():
    parser = argparse.ArgumentParser()
    studio.register(parser)
    args = parser.parse_args(["--moves", "4", "--drag-seconds", "0.3", "--load", "1"])
    # on a thread of its own: Playwright's sync API refuses a thread where another test's
    # session browser already runs its event loop
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        figures = pool.submit(studio.run, args).result()
    assert figures["moves"] == 4 and figures["load"] == 1
    latency = figures["latency_ms"]
    assert 0 < latency["p50"] <= latency["p95"] <= latency["max"]
    parts = figures["breakdown_p50_ms"]
    assert set(parts) == {"frame", "decode", "wait_to_draw", "draw_calls", "gpu"}
    assert parts["frame"] == latency["p50_frame_arrived"]
    assert all(isinstance(v, float) for v in parts.values())
    assert parts["decode"] >= 0 and parts["gpu"] >= 0
    assert 0 <= figures["gpu_share_of_p50"] <= 1
    # the moves' frames are the quick ones (half the canvas each way, one sample), and say so
    drawn = figures["moved_frame"]
    assert (drawn["width"], drawn["height"], drawn["pixels_p50"], drawn["refined"]) == (256, 256, 256 * 256, 0)
    assert drawn["draw_calls"] >= 3          # skin, eyes, strands
    assert "256x256 px" in figures["measured"] and "compositing onto the screen not included" in figures["measured"]
    page = figures["page_per_move"]
    assert {"RecalcStyleCount", "LayoutCount", "ScriptDuration"} <= set(page)
    assert page["ScriptDuration"] > 0
    if figures["cpu_ms_per_move"]:                 # (Linux: from /proc)
        assert figures["cpu_ms_per_move"]["gpu-process"] > 0 and figures["cpu_ms_per_move"]["renderer"] > 0
    assert "trace_per_move_ms" not in figures      # only with --trace
    assert figures["window"] == [1280, 900] and "diagnostic" not in figures["measured"]
    assert isinstance(figures["p95_within_target"], bool)
    # the browser as Chromium sets itself up here: without a GPU, WebGL in SwiftShader and
    # the window composited in software (not forced into SwiftShader), and it says so
    browser = figures["browser"]
    assert browser["compositing_flag"] == "auto" and browser["compositing"] and browser["webgl"]
    if "SwiftShader" in figures["webgl_renderer"]:
        assert browser["compositing"].startswith("Software only")
        assert '(chrome://gpu: compositing "Software only' in figures["measured"]
    # beside it, the floor: the same moves with nothing drawn but a cleared viewport
    floor = figures["baseline"]["floor"]
    assert "the same 4 moves" in floor["measured"] and "(0 draw calls)" in floor["measured"]
    assert 0 < floor["p50"] <= floor["p95"] <= floor["max"]
    assert figures["ratio"]["p95_to_floor"] == pytest.approx(latency["p95"] / floor["p95"])
    # and the server's own frame is an engine frame that changed, not the held one
    assert figures["baseline"]["server_frame_ms"] > 0.1


def test_trace_says_where_a_moves_time_went():
    parser = argparse.ArgumentParser()
    studio.register(parser)
    # with the window composited in SwiftShader, whose drawing and swap the GPU process does
    args = parser.parse_args(["--moves", "3", "--drag-seconds", "0.2", "--trace", "--compositing", "swiftshader"])
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        figures = pool.submit(studio.run, args).result()
    assert figures["browser"]["compositing"].startswith("Hardware accelerated")
    trace = figures["trace_per_move_ms"]
    main = trace["page_main"]
    assert {"gpu_wait", "style", "layout", "paint", "commit", "script_and_messages", "busy"} == set(main)
    assert main["busy"] > 0 and main["gpu_wait"] > 0          # each move reads a pixel back
    assert trace["gpu_main"]["webgl"] > 0                       # the face's draws, in the GPU process
    assert trace["composited_frames_per_move"] >= 1             # every move reaches the screen
    drawn = trace["compositing"]
    assert drawn["frames_per_move"] >= 1 and drawn["quads_per_frame"] >= 3     # at least page, canvas, panels
    assert drawn["render_passes_per_frame"] == 1       # nothing on the page needs a pass of its own
    assert 0 < drawn["damage_px_p50"] <= drawn["damage_px_max"] <= 1280 * 900
    assert 0 < drawn["gpu_draw_and_swap_ms"] <= drawn["window_ms"]
    layers = {layer["element"]: layer for layer in figures["composited_layers"]}
    assert "Canvas" in layers["canvas#viewport"]["reasons"]
    assert layers["section#panels"]["repaints_per_move"] > 0     # the slider's row, in the panel
    # the page's background holds its colour alone: nothing a move changes repaints it
    assert layers["#document"]["repaints_per_move"] == 0
    assert {"header", "div#stage", "div.row"} <= set(layers)


def test_busy_cores_spin_until_closed():
    with studio.BusyCores(2) as busy:
        assert [p.poll() for p in busy.processes] == [None, None]
    assert all(p.returncode is not None for p in busy.processes)


def test_negative_load_is_refused():
    from faces_base.errors import UserError

    parser = argparse.ArgumentParser()
    studio.register(parser)
    with pytest.raises(UserError, match="--load"):
        studio.run(parser.parse_args(["--load", "-1"]))


def test_trace_summary_counts_each_steps_own_time_per_move():
    from rig.benchmarks import chromium_trace

    def thread(pid, tid, name):
        return {"ph": "M", "name": "thread_name", "pid": pid, "tid": tid, "args": {"name": name}}

    def span(pid, tid, name, ts, dur):
        return {"ph": "X", "name": name, "pid": pid, "tid": tid, "ts": ts, "dur": dur}

    page, gpu = 1, 2
    events = [thread(page, 10, "CrRendererMain"), thread(page, 11, "Compositor"), thread(gpu, 20, "CrGpuMain"),
              thread(gpu, 21, "VizCompositorThread"),
              # two moves: a task of 10 ms each, 2 ms of it style, 1 ms of that a nested layout,
              # 4 ms waiting for the GPU
              span(page, 10, "RunTask", 0, 10_000), span(page, 10, "UpdateLayoutTree", 1_000, 2_000),
              span(page, 10, "Layout", 1_500, 1_000),
              span(page, 10, "CommandBufferProxyImpl::WaitForGetOffset", 5_000, 4_000),
              span(page, 10, "RunTask", 20_000, 10_000),
              span(page, 11, "RunTask", 0, 3_000),
              span(gpu, 20, "RunTask", 0, 9_000), span(gpu, 20, "WebGL", 0, 4_000),
              span(gpu, 20, "SkiaOutputSurfaceImplOnGpu::SwapBuffers", 4_000, 5_000),
              span(gpu, 21, "RunTask", 0, 1_000), span(gpu, 21, "DirectRenderer::DrawFrame", 0, 500)]
    got = chromium_trace.summary(events, moves=2)
    main = got["page_main"]
    assert main["busy"] == 10.0                      # 20 ms over two moves
    assert main["style"] == 0.5 and main["layout"] == 0.5 and main["gpu_wait"] == 2.0
    assert main["script_and_messages"] == 10.0 - 3.0
    assert got["page_compositor"] == 1.5 and got["viz_compositor"] == 0.5
    assert got["gpu_main"]["webgl"] == 2.0 and got["gpu_main"]["composite_swap"] == 2.5
    assert got["composited_frames_per_move"] == 0.5


def test_compositing_counts_the_windows_frames_passes_quads_and_damage():
    from rig.benchmarks import chromium_trace

    def span(name, ts, dur, **args):
        return {"ph": "X", "name": name, "pid": 2, "tid": 21, "ts": ts, "dur": dur, "args": args}

    events = [span("DirectRenderer::DrawFrame", 0, 400),
              span("DirectRenderer::DrawRenderPass", 10, 300, NumberOfQuads=9),
              span("DirectRenderer::DrawFrame ProcessForOverlays", 5, 0, root_damage_rect="8,34 512x512"),
              span("DirectRenderer::DrawFrame", 1000, 600),
              span("DirectRenderer::DrawRenderPass", 1010, 100, NumberOfQuads=3),
              span("DirectRenderer::DrawRenderPass", 1200, 100, NumberOfQuads=4),
              span("DirectRenderer::DrawFrame ProcessForOverlays", 1005, 0, root_damage_rect="742,800 382x18"),
              span("SkiaOutputSurfaceImplOnGpu::SwapBuffers", 500, 20_000)]
    got = chromium_trace.compositing(events, moves=2)
    assert got["frames_per_move"] == 1.0 and got["render_passes_per_frame"] == 1.5
    assert got["quads_per_frame"] == 8.0
    assert got["damage_px_max"] == 512 * 512 and got["damage_px_p50"] in (512 * 512, 382 * 18)
    assert got["viz_draw_ms"] == 0.5 and got["gpu_draw_and_swap_ms"] == 10.0 and got["window_ms"] == 10.5
    assert chromium_trace.compositing([], moves=1)["quads_per_frame"] == 0.0
    # the software compositor: viz draws the frame itself, the GPU process swaps nothing
    software = chromium_trace.compositing(events[:3], moves=1)
    assert software["frames_per_move"] == 1.0 and software["gpu_draw_and_swap_ms"] == 0.0
    assert software["window_ms"] == software["viz_draw_ms"] == 0.4


def test_window_is_width_by_height_and_another_one_says_it_is_a_diagnostic():
    parser = argparse.ArgumentParser()
    studio.register(parser)
    args = parser.parse_args(["--window", "640x560", "--chromium-flag=--disable-gpu-compositing"])
    assert args.window == (640, 560) and args.chromium_flag == ["--disable-gpu-compositing"]
    assert parser.parse_args([]).window == studio.WINDOW == (1280, 900)
    assert parser.parse_args([]).compositing == "auto"
    assert studio.COMPOSITING["swiftshader"] == ["--use-angle=swiftshader"]
    assert not any(flag.startswith("--use-angle") for flag in studio.CHROMIUM_ARGS + studio.COMPOSITING["auto"])
    for bad in ("640", "64x56", "wide"):
        with pytest.raises(argparse.ArgumentTypeError, match="WIDTHxHEIGHT"):
            studio.window_size(bad)


def test_cpu_per_move_is_each_processes_difference_per_move():
    from rig.benchmarks import chromium_trace

    spent = chromium_trace.cpu_per_move({"renderer": 100.0, "gpu-process": 50.0},
                                        {"renderer": 120.0, "gpu-process": 90.0, "browser": 4.0}, moves=4)
    assert spent == {"gpu-process": 10.0, "renderer": 5.0, "browser": 1.0}
    assert list(spent) == ["gpu-process", "renderer", "browser"]       # largest first
