"""Render: frames per second on the default head (with readback), and where a scripted render's time goes.

Figures:
  fps.<mode>        frames per second at --size for shaded, flat and wire with --samples
                    multisample anti-aliasing (4, as `faces render` draws), each including
                    the position/normal upload, multisample resolve and readback to numpy
  fps.shaded_no_msaa  shaded again with anti-aliasing off, measured beside it: on Mesa's
                    software rasteriser multisampling is most of a frame's cost
  live.*            a live frame as the show loop makes it: the engine evaluates a pose, the
                    renderer draws it without multisampling and reads it back; once in the
                    natural look (post-process anti-aliasing) and once in `--look faces`,
                    interleaved in the same run, with natural_to_faces_time (budget 1.3), on
                    the show's head (`realistic`); live_by_head has it for every --live-heads
  baseline          the same framebuffer cleared, resolved and read back with no geometry
                    (the fixed cost any frame pays on this machine)
  script.*          a --frames-long script (the SPEC 7 example stretched to that length)
                    rendered to PNG files one step after another: seconds spent in the
                    engine, the renderer and PNG writing, and each one's share; then
                    pipelined_* as `faces render` does it, PNGs written on background
                    threads while the next frame renders
"""
from __future__ import annotations

import argparse
import re
import tempfile
import time
from pathlib import Path

from rig.benchmarks.report import time_per_call

SPEC7_EXAMPLE = """\
EXPR 4 surprise
START_FRAME 10
END_FRAME 11
START_TENSION 0.3
END_TENSION 0.9
LAW accelerate

AU 5 Upper_Lid_Raiser
START_FRAME 18
END_FRAME 22
START_TENSION 0.0
END_TENSION 0.5
SIDE both
LAW linear

EXPR 0 happiness
START_FRAME 23
END_FRAME 27
START_TENSION 0.1
END_TENSION 1.0
LAW decelerate
"""
SPEC7_LAST_FRAME = 27


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--size", default="512x512", help="image size WxH (default 512x512)")
    parser.add_argument("--frames", type=int, default=250, help="length of the scripted render (default 250)")
    parser.add_argument("--samples", type=int, default=4,
                        help="multisample anti-aliasing samples for the fps figures (default 4)")
    parser.add_argument("--min-time", type=float, default=1.0,
                        help="seconds to spend timing each fps figure (default 1.0)")
    parser.add_argument("--live-heads", default="realistic,default",
                        help="heads whose live frame is measured, comma-separated; the first is `live` "
                             "(default realistic,default)")


def stretched_script(frames: int) -> str:
    """The SPEC 7 example with every frame number scaled so the script spans `frames` frames."""
    scale = (frames - 1) / SPEC7_LAST_FRAME
    return re.sub(r"^(START_FRAME|END_FRAME) (\d+)$",
                  lambda m: f"{m.group(1)} {round(int(m.group(2)) * scale)}", SPEC7_EXAMPLE, flags=re.M)


def live_frames(head, size: tuple[int, int], min_time: float) -> dict:
    """Engine plus no-MSAA render of changing poses, natural look against faces look."""
    from faces_core.engine.engine import Engine
    from faces_core.render import Renderer

    engine = Engine(head)
    poses = [{"happiness": 0.2 + 0.6 * (k % 7) / 6, "surprise": 0.3 * (k % 3) / 2} for k in range(21)]
    times: dict[str, list[float]] = {"natural": [], "faces": []}
    with Renderer(head, size=size, samples=0, look="natural") as natural, \
            Renderer(head, size=size, samples=0, look="faces", ctx=natural.ctx) as faces:
        renderers = {"natural": natural, "faces": faces}
        for renderer in renderers.values():      # warm up: shaders compiled, buffers made
            renderer.render(engine.evaluate(poses[0]))
        count = 0
        start = time.perf_counter()
        while time.perf_counter() - start < 2 * min_time or count < 10:
            for name, renderer in renderers.items():     # interleaved, so load hits both alike
                t0 = time.perf_counter()
                renderer.render(engine.evaluate(poses[count % len(poses)]))
                times[name].append(time.perf_counter() - t0)
            count += 1
    median = {name: float(sorted(t)[len(t) // 2]) for name, t in times.items()}
    return {"frames": count, "natural_ms": 1e3 * median["natural"], "faces_ms": 1e3 * median["faces"],
            "natural_fps": 1.0 / median["natural"], "faces_fps": 1.0 / median["faces"],
            "natural_to_faces_time": median["natural"] / median["faces"]}


def run(args: argparse.Namespace) -> dict:
    from faces_core.animate.animation import load_animation
    from faces_core.engine.engine import Engine
    from faces_core.head.load import load_head
    from faces_core.render import Renderer
    from faces_core.render.frames import frame_tint, parse_size
    from faces_core.render.images import PngSequenceWriter, frame_filename, write_png

    size = parse_size(args.size)
    head = load_head()
    frame = Engine(head).evaluate({"happiness": 0.8})
    figures: dict = {"size": f"{size[0]}x{size[1]}", "vertices": head.vertex_count,
                     "triangles": int(len(head.triangles))}
    figures["samples"] = args.samples
    live_heads = [name.strip() for name in args.live_heads.split(",") if name.strip()]
    figures["live_by_head"] = {name: live_frames(load_head(name), size, args.min_time) for name in live_heads}
    if live_heads:
        figures["live"] = figures["live_by_head"][live_heads[0]]
    with Renderer(head, size=size, samples=0, look="faces") as plain:
        no_msaa = 1.0 / time_per_call(lambda: plain.render(frame), min_time=args.min_time)
    with Renderer(head, size=size, samples=args.samples) as renderer:
        fps = {}
        for mode in ("shaded", "flat", "wire"):
            renderer.mode = mode
            fps[mode] = 1.0 / time_per_call(lambda: renderer.render(frame), min_time=args.min_time)
        fps["shaded_no_msaa"] = no_msaa
        figures["fps"] = fps

        def empty_frame() -> None:
            renderer.msaa_framebuffer.use()
            renderer.msaa_framebuffer.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
            renderer.ctx.copy_framebuffer(renderer.resolve_framebuffer, renderer.msaa_framebuffer)
            renderer.resolve_framebuffer.read(components=3)

        figures["baseline"] = {"clear_resolve_readback_fps": 1.0 / time_per_call(empty_frame, min_time=args.min_time)}
        figures["ratio_shaded_to_baseline_time"] = figures["baseline"]["clear_resolve_readback_fps"] / fps["shaded"]

        renderer.mode = "shaded"
        with tempfile.TemporaryDirectory() as tmp:
            script = Path(tmp) / "stretched.txt"
            script.write_text(stretched_script(args.frames), encoding="utf-8")
            anim = load_animation(script, head=head)
            engine_s = render_s = write_s = 0.0
            count = 0
            for t in range(0, anim.last_frame + 1):
                t0 = time.perf_counter()
                f, state = anim.frame(t)
                t1 = time.perf_counter()
                image = renderer.render(f, tint=frame_tint(state))
                t2 = time.perf_counter()
                write_png(Path(tmp) / frame_filename(t), image)
                t3 = time.perf_counter()
                engine_s += t1 - t0
                render_s += t2 - t1
                write_s += t3 - t2
                count += 1
            # The same frames as `faces render` writes them: PNG compression on two
            # background threads, overlapping the engine and the renderer.
            t0 = time.perf_counter()
            with PngSequenceWriter(Path(tmp) / "pipelined") as writer:
                for t in range(0, anim.last_frame + 1):
                    f, state = anim.frame(t)
                    writer.write(t, renderer.render(f, tint=frame_tint(state)))
            pipelined_s = time.perf_counter() - t0
            pipelined = len(list((Path(tmp) / "pipelined").glob("*.png")))
    total = engine_s + render_s + write_s
    figures["script"] = {
        "frames": count, "total_s": total, "engine_s": engine_s, "render_s": render_s, "png_write_s": write_s,
        "engine_share": engine_s / total, "render_share": render_s / total, "png_write_share": write_s / total,
        "frames_per_s": count / total,
        "pipelined_frames": pipelined, "pipelined_total_s": pipelined_s,
        "pipelined_frames_per_s": pipelined / pipelined_s,
    }
    return figures
