"""Engine: ms per frame with every action active, beside dense blendshapes and the per-vertex reference.

At the default head and at heads refined to about 10k and 50k vertices
(faces_core.head.subdivide.subdivide_to), one frame of the muscle engine (every action of the
table active, both eyes on a target, pupils set; positions AND normals) is timed beside,
at the same vertex count and in the same run, on one thread:
  - blendshape_ms: a dense 52-blendshape evaluation in numpy, rest + weights @ deltas
    (random deltas): positions only, the usual figure quoted for blendshapes;
  - blendshape_normals_ms: the same plus the vertex normals of the result, recomputed
    on the head's own triangles with the engine's normals routine
    (faces_core.engine.normals): what a renderable blendshape frame costs.
ratio_muscle_to_blendshape divides by the first, ratio_muscle_to_blendshape_normals by the
second. The per-vertex reference muscles (rig.benchmarks.muscle_reference) are timed for one
frame at the default head only, and so is inbetween_frame_ms: one frame of a
conformation sequence's in-between head from scratch (interpolation, Engine, frame).
held_ms is a frame the same as the two before it (intensities, gaze and pupil: a paused
show, a held expression with the eyes still): the engine copies that frame back.
held_gaze_ms holds the intensities while the gaze moves every frame: the engine then reuses
its muscles, surface drives, compression and jaw (faces_core.engine.engine,
Engine._soft_tissue) and runs only the eyes, pose and normals; muscle_ms changes the
intensities every frame, so it reuses nothing.
threaded_ms (heads of 17k vertices and more, THREADED_VERTICES) is muscle_ms with the
engine's frame on every core numba uses (Engine(head, threads=...)): each large muscle split
over the threads, then the compression and bulges, both eyes (one a thread), the float32
store with the head pose and the normals (docs/engine-speed.md, "The frame on threads");
alternated_threaded and threaded_parts are alternated and parts for that engine. On a
machine whose cores are busy with other work it is slower, not faster: every parallel
region waits for a core.
alternated holds the same two figures measured frame by frame in turn, an engine frame
(intensities changing) then a blendshape frame with normals, for the same time: on a
machine whose load changes from one second to the next, their ratio (of medians, and of
10th percentiles) is the one to read, as both saw the same load.
parts splits a frame by what it does (frame_parts_ms): muscles per kind, compression and
bulges, jaw, eyes and their seam, pose, normals, and the frame's last step as it runs
(store_and_normals: the positions posed as they are stored in float32, then their normals).
compression_ms is the part of a frame that measures the skin's compression and pushes out
its bulges (faces_core.engine.compression; the renderer's creases).
With --gl, gl_floor (rig.benchmarks.gl_floor) times at each head an OpenGL pass over its
vertices that only reads and writes their positions, with the upload and read-back, as a
compute shader and as transform feedback; ratio_gl_floor_to_muscles is the cheaper of the
two over parts.muscles_all_ms: at 1 or more a muscle stage on the GPU would cost more than
the compiled one here before it did any pull.
muscle_path says whether the muscles ran compiled (faces_core.engine.compiled) or, for
which of them, on their numpy kernels: a broken compiled pull shows here, not only as a
slower figure.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from threadpoolctl import threadpool_limits

from faces_core.engine.kernels.jit import THREADED_VERTICES
from rig.benchmarks.report import time_per_call
from faces_base.errors import UserError

BLENDSHAPES = 52


def register(parser: argparse.ArgumentParser) -> None:
    parser.epilog = ('examples:\n  faces bench engine\n  faces bench engine --sizes 50000 --no-reference --json\n'
                     '  faces bench engine --sizes 50000 --no-reference --gl')
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--sizes", default="10000,50000",
                        help="vertex counts to reach by refining the default head (subdivide_to), "
                             "comma separated (default 10000,50000)")
    parser.add_argument("--min-time", type=float, default=0.5,
                        help="seconds to spend timing each figure (default 0.5)")
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the per-vertex reference frame (it takes seconds)")
    parser.add_argument("--gl", action="store_true",
                        help="also time the least a muscle stage on the GPU could cost here: an OpenGL pass "
                             "over each head's vertices that does nothing else (gl_floor)")


def every_action(engine) -> dict[str, float]:
    """Every action of the table at 0.6 (both sides), the neutral face excepted."""
    return {code: 0.6 for code in engine.codes if code != "AU0"}


def _blendshape_frame(head):
    """A renderable dense blendshape frame of the head's vertex count (positions, then
    normals with the engine's normals routine), as a function to call."""
    from faces_core.engine.normals import SurfaceNormals

    rng = np.random.default_rng(0)
    rest = np.ascontiguousarray(head.positions, dtype=np.float32).reshape(-1)
    deltas = (0.01 * rng.standard_normal((BLENDSHAPES, head.vertex_count * 3))).astype(np.float32)
    weights = rng.random(BLENDSHAPES).astype(np.float32)
    normals = SurfaceNormals(head.triangles, head.vertex_count)
    return lambda: normals.compute((rest + weights @ deltas).reshape(-1, 3))


def _alternated(engine, head, min_time: float) -> dict[str, float]:
    """An engine frame (intensities changing) and a blendshape frame with normals, in
    turn, for `min_time` seconds or 20 pairs: each one's median and 10th percentile (ms)
    and their ratios."""
    values = every_action(engine)
    # intensities of no frame measured before (the held ones would be copied back)
    frames = [{code: 0.602 + 0.001 * (k % 2) for code in values} for k in range(2)]
    blendshapes = _blendshape_frame(head)
    engine_s: list[float] = []
    blendshape_s: list[float] = []
    with threadpool_limits(limits=1, user_api="blas"):
        blendshapes()
        start = time.perf_counter()
        while len(engine_s) < 20 or time.perf_counter() - start < min_time:
            t0 = time.perf_counter()
            engine.evaluate(frames[len(engine_s) % 2], gaze=(0.1, 0.05, 1.5), pupil=0.6)
            t1 = time.perf_counter()
            blendshapes()
            t2 = time.perf_counter()
            engine_s.append(t1 - t0)
            blendshape_s.append(t2 - t1)
    muscle, base = np.percentile(engine_s, [50, 10]) * 1e3, np.percentile(blendshape_s, [50, 10]) * 1e3
    return {"pairs": len(engine_s), "muscle_ms": float(muscle[0]), "blendshape_normals_ms": float(base[0]),
            "ratio_muscle_to_blendshape_normals": float(muscle[0] / base[0]),
            "muscle_p10_ms": float(muscle[1]), "blendshape_normals_p10_ms": float(base[1]),
            "ratio_p10": float(muscle[1] / base[1])}


def _blendshape_ms(head, min_time: float) -> tuple[float, float]:
    """One dense blendshape frame of the head's vertex count: (positions only, positions
    and normals), on one thread like the engine (a multi-threaded BLAS on a busy machine
    swings between fast and very slow, which says nothing)."""
    from faces_core.engine.normals import SurfaceNormals

    vertex_count = head.vertex_count
    rng = np.random.default_rng(0)
    rest = np.ascontiguousarray(head.positions, dtype=np.float32).reshape(-1)
    deltas = (0.01 * rng.standard_normal((BLENDSHAPES, vertex_count * 3))).astype(np.float32)
    weights = rng.random(BLENDSHAPES).astype(np.float32)
    normals = SurfaceNormals(head.triangles, vertex_count)

    def renderable() -> np.ndarray:
        return normals.compute((rest + weights @ deltas).reshape(-1, 3))

    with threadpool_limits(limits=1, user_api="blas"):
        plain = 1e3 * time_per_call(lambda: rest + weights @ deltas, min_time=min_time)
        with_normals = 1e3 * time_per_call(renderable, min_time=min_time)
    return plain, with_normals


def _compression_ms(engine, min_time: float) -> float:
    """The skin's compression and bulges (creases) of one every-action frame, part of muscle_ms."""
    values = every_action(engine)
    engine.evaluate(values)
    positions = engine._work.copy()
    compression = engine._compression

    def creases() -> None:
        compression.apply(positions.copy())

    return 1e3 * time_per_call(creases, min_time=min_time)


def _figures(head, min_time: float, gl: bool = False) -> tuple[dict, object]:
    """Muscle engine and both blendshape baselines at one head, with their ratios; with
    `gl`, the GPU floor beside the muscle stage (gl_floor)."""
    ms, engine = _engine_ms(head, min_time)
    base, base_normals = _blendshape_ms(head, min_time)
    held = _held_ms(engine, min_time)
    held_gaze = _held_gaze_ms(engine, min_time)
    parts = frame_parts_ms(engine, min_time)
    threads = _threads()
    threaded, threaded_engine = None, None
    if threads > 1 and head.vertex_count >= THREADED_VERTICES:
        threaded, threaded_engine = _engine_ms(head, min_time, threads)
    return {"vertices": head.vertex_count, "muscle_path": muscle_path(engine), "muscle_ms": ms,
            "compression_ms": _compression_ms(engine, min_time),
            "blendshape_ms": base, "ratio_muscle_to_blendshape": ms / base,
            "blendshape_normals_ms": base_normals,
            "ratio_muscle_to_blendshape_normals": ms / base_normals,
            "held_ms": held, "ratio_held_to_blendshape_normals": held / base_normals,
            "held_gaze_ms": held_gaze, "ratio_held_gaze_to_blendshape_normals": held_gaze / base_normals,
            "threaded_ms": threaded if threaded is not None else "skipped (one thread, or under 17k vertices)",
            "threads": threads, "alternated": _alternated(engine, head, min_time), "parts": parts,
            **({"ratio_threaded_to_blendshape_normals": threaded / base_normals,
                "alternated_threaded": _alternated(threaded_engine, head, min_time),
                "threaded_parts": frame_parts_ms(threaded_engine, min_time)} if threaded else {}),
            **(_gl_figures(head.vertex_count, parts["muscles_all_ms"], min_time) if gl else {})}, engine


def _gl_figures(vertex_count: int, muscles_ms: float, min_time: float) -> dict:
    """gl_floor and the smaller of its passes over the compiled muscle stage: 1 or more
    means a GPU muscle stage would cost more than the CPU's here, before any pull."""
    from rig.benchmarks.gl_floor import gl_floor

    floor = gl_floor(vertex_count, min_time)
    passes = [v for k, v in floor.items() if k.endswith("_ms") and isinstance(v, float)]
    return {"gl_floor": floor, "ratio_gl_floor_to_muscles": min(passes) / muscles_ms}


def _threads() -> int:
    from faces_core.engine import compiled

    return compiled.get_num_threads() if compiled.AVAILABLE else 1


def frame_parts_ms(engine, min_time: float) -> dict[str, float]:
    """Where one every-action frame goes, part by part, each timed on its own from the
    positions it works on in a frame: the muscles by kind (the other kinds at rest), the
    surface drives, compression and bulges, the jaw, the eyes (and of them the seam round
    the lids), the head pose, the normals, and the last step as the frame runs it (the
    positions posed as they are stored, then their normals), on the engine's threads."""
    from faces_core.engine import compiled
    from faces_core.engine.compiled import CompiledStage, SHEET, LINEAR, SPHINCTER

    values = every_action(engine)
    gaze, pupil = (0.1, 0.05, 1.5), 0.6
    engine.evaluate(values, gaze=gaze, pupil=pupil)
    level = engine.intensities(values)
    tension = engine.tensions(level)
    rest, work = engine._rest, engine._work.copy()
    stages = [s for s in engine._segments if isinstance(s, CompiledStage)]
    parts: dict[str, float] = {}

    def timed(fn) -> float:
        return 1e3 * time_per_call(fn, min_time=min_time)

    copy = timed(lambda: rest.copy())
    for kind, name in ((LINEAR, "linear"), (SPHINCTER, "sphincter"), (SHEET, "sheet")):
        only = tension.copy()
        for stage in stages:
            only[stage.order[stage.kinds != kind]] = 0.0
        alone = timed(lambda only=only: engine._contract_muscles(rest.copy(), only))
        parts[f"muscles_{name}_ms"] = max(alone - copy, 0.0)
    parts["muscles_all_ms"] = max(timed(lambda: engine._contract_muscles(rest.copy(), tension)) - copy, 0.0)
    moved = rest.copy()
    engine._contract_muscles(moved, tension)
    parts["compression_and_bulge_ms"] = max(timed(lambda: engine._compression.apply(moved.copy())) - copy, 0.0)
    whole = engine._whole @ np.maximum(level[0], level[1])
    parts["jaw_ms"] = timed(lambda: engine.jaw.apply(work, float(whole[0])))
    per_side = (engine._per_side @ level.T).T.tolist()

    def eyes() -> None:     # as the engine runs them: both in one compiled call where it can
        if engine._eye_pair is not None:
            engine._eye_pair.apply(work, [(gaze, yaw, pitch, pupil + dilation, upper, lower)
                                          for upper, lower, yaw, pitch, dilation in per_side])
            return
        for s, eye in enumerate(engine.eyes):
            upper, lower, yaw, pitch, dilation = per_side[s]
            eye.apply(work, gaze, yaw=yaw, pitch=pitch, pupil=pupil + dilation, upper=upper, lower=lower)

    parts["eyes_ms"] = timed(eyes)
    parts["eye_seam_ms"] = timed(lambda: [eye._hold_seam(work) for eye in engine.eyes])
    parts["pose_ms"] = timed(lambda: engine.pose.apply(work, whole[2:5], whole[5:8]))
    positions = work.astype(np.float32)
    parts["normals_ms"] = timed(lambda: engine._normals.compute(positions))
    pose = engine.pose.compiled_arguments(whole[2:5], whole[5:8]) if compiled.AVAILABLE else None
    parts["store_and_normals_ms"] = timed(lambda: engine._normals.stored_and_normals(work, pose))
    return parts


def muscle_path(engine) -> str:
    """'compiled', or which muscles the engine moves with their numpy kernels."""
    from faces_core.engine import compiled

    slow = engine.numpy_muscles()
    if not slow:
        return "compiled"
    if not compiled.AVAILABLE:
        return "numpy kernels (numba is not installed)"
    return f"numpy kernels for {len(slow)} of {len(engine.head.muscles)} muscles: {', '.join(slow)}"


def _reference_ms(head, engine) -> float:
    from rig.benchmarks import muscle_reference

    tension = engine.tensions(engine.intensities(every_action(engine)))
    pairs = list(zip(head.muscles, tension.tolist()))
    domains = {m.group: head.group(m.group) for m in head.muscles}
    start = time.perf_counter()
    muscle_reference.reference_apply(head.positions, pairs, head.elasticity, domains)
    return 1e3 * (time.perf_counter() - start)


def _engine_ms(head, min_time: float, threads: int = 1) -> tuple[float, object]:
    from faces_core.engine.engine import Engine

    engine = Engine(head, threads=threads)
    values = every_action(engine)
    # Every frame's intensities differ from the last one's (as in a live performance), so
    # nothing the engine keeps from a frame with the same intensities is reused here.
    frames = [{code: 0.6 + 0.001 * (k % 2) for code in values} for k in range(2)]
    turn = iter(range(1, 10**12))
    ms = 1e3 * time_per_call(lambda: engine.evaluate(frames[next(turn) % 2], gaze=(0.1, 0.05, 1.5), pupil=0.6),
                             min_time=min_time)
    return ms, engine


def _held_ms(engine, min_time: float) -> float:
    """One frame of the same intensities as the frame before (a held expression; gaze and
    pupil still applied): the engine copies its soft tissue back instead of recomputing it."""
    values = every_action(engine)
    return 1e3 * time_per_call(lambda: engine.evaluate(values, gaze=(0.1, 0.05, 1.5), pupil=0.6),
                               min_time=min_time)


def _held_gaze_ms(engine, min_time: float) -> float:
    """One frame of the same intensities as the frame before with the gaze moved: the
    engine copies its soft tissue and jaw back and runs the eyes, pose and normals."""
    values = every_action(engine)
    gazes = [(0.1, 0.05, 1.5), (0.12, 0.04, 1.5)]
    turn = iter(range(1, 10**12))
    return 1e3 * time_per_call(lambda: engine.evaluate(values, gaze=gazes[next(turn) % 2], pupil=0.6),
                               min_time=min_time)


def _inbetween_ms(head, min_time: float) -> float:
    """One frame of a conformation sequence's in-between head, from scratch: the head
    interpolated, its Engine built and one frame evaluated (what `faces play` pays per
    frame of a metamorphosis). Each call takes a new fraction, so nothing is reused."""
    from faces_core.construct.conformation import Conformer
    from faces_core.engine.engine import Engine
    from faces_core.construct.metamorphosis import interpolate_heads

    conformer = Conformer(head)
    conformer.skull_proportions((1.06, 0.96, 1.02))
    other = conformer.head
    values = every_action(Engine(head))
    step = iter(range(1, 1_000_000))

    def frame() -> None:
        u = (next(step) * 0.618034) % 1.0
        Engine(interpolate_heads(head, other, u)).evaluate(values, gaze=(0.1, 0.05, 1.5), pupil=0.6)

    return 1e3 * time_per_call(frame, min_time=min_time)


def run(args: argparse.Namespace) -> dict:
    from faces_core import load_head
    from faces_core.head.subdivide import subdivide_to

    try:
        sizes = [int(s) for s in str(args.sizes).split(",") if s.strip()]
    except ValueError:
        raise UserError(f"--sizes {args.sizes!r}: expected vertex counts like 10000,50000") from None
    if any(size <= 0 for size in sizes):
        raise UserError(f"--sizes {args.sizes!r}: vertex counts must be positive")
    head = load_head()
    figures: dict = {}
    figures["default"], engine = _figures(head, args.min_time, args.gl)
    figures["default"]["inbetween_frame_ms"] = _inbetween_ms(head, args.min_time)
    if args.no_reference:
        figures["default"]["reference_ms"] = "skipped (--no-reference)"
    else:
        figures["default"]["reference_ms"] = _reference_ms(head, engine)
        default = figures["default"]
        default["ratio_reference_to_muscle"] = default["reference_ms"] / default["muscle_ms"]

    for size in sizes:
        # A budget below the default head's count times the default head itself.
        current = subdivide_to(head, size) if size > head.vertex_count else head
        figures[f"about_{size}"], _ = _figures(current, args.min_time, args.gl)
        figures[f"about_{size}"]["reference_ms"] = "skipped (timed at the default head only)"
    return figures
