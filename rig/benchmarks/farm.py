"""Farm: dataset samples/s over Ray with 1 and 2 workers at 256 and 512 px, the Ray path's overhead, farm render fps.

A busy machine moves these figures by tens of per cent from run to run: each dataset
measurement is run --repeat times and the best kept.

Figures:
  dataset.<size>.workers_<n>  samples per second with n Ray actors, counted once every
                    actor has finished its first sample (so actor start-up, head building
                    and the GL context are not in it), and seconds for the whole run
  dataset.<size>.plain        samples per second of a plain loop in one process over the
                    same samples (the baseline: no Ray, no shards written), run in a
                    process of its own while Ray is up, so both see the same machine
  dataset.<size>.ray_overhead  1 - (1-worker Ray rate / plain rate): the cost of the
                    actor, the object store and the driver's writes (goal <= 0.10)
  dataset.<size>.scaling_efficiency  2-worker rate / (2 x 1-worker rate)
  render.farm_fps / render.faces_render_fps  frames per second at 256x256 of `faces farm
                    render` (steady state, 2 workers) beside the in-process loop `faces
                    render` runs (after its first frame, which builds the engine)
  cpus              the cores Ray saw; on a 2-core machine shared with other work the
                    2-worker figures cannot exceed what is free
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from rig.benchmarks.render import stretched_script

SHARD = 2      # samples per shard in the measurements


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--count", type=int, default=24, help="samples per measurement (default 24)")
    parser.add_argument("--sizes", default="256,512", help="image sides to measure (default 256,512)")
    parser.add_argument("--frames", type=int, default=24, help="frames of the farm render (default 24)")
    parser.add_argument("--repeat", type=int, default=2,
                        help="runs of each dataset measurement; the best is kept (default 2)")


def _steady_rate(stamps: list[float], workers: int) -> float:
    """Items per second after every worker's first item."""
    if len(stamps) <= workers:
        return float("nan")
    span = stamps[-1] - stamps[workers - 1]
    return (len(stamps) - workers) / span if span > 0 else float("nan")


def _dataset_run(size: int, count: int, workers: int, out: Path) -> tuple[float, float]:
    from rig.farm.dataset import DatasetJob, make_dataset
    from rig.farm.sample_render import DatasetSpec
    from rig.farm.sampler import Sampler

    job = DatasetJob(DatasetSpec((None,), ("default",), size, Sampler(1)), count, shard_size=SHARD)
    stamps: list[float] = []
    start = time.perf_counter()
    make_dataset(job, out, workers=workers, progress=False,
                 on_shard=lambda actors, done: stamps.append(time.perf_counter()))
    return SHARD * _steady_rate(stamps, workers), time.perf_counter() - start


def _farm_render(script: Path, workers: int, out: Path) -> float:
    from rig.farm.render_farm import render_on_farm
    from rig.farm.render_job import render_job

    job = render_job([str(script), "--size", "256x256"])
    stamps: list[float] = []

    def stamp(actors, done):
        stamps.append(time.perf_counter())

    render_on_farm(job, out, chunk=2, workers=workers, progress=False, on_chunk=stamp)
    return 2 * _steady_rate(stamps, workers)


def _plain_in_subprocess(size: int, count: int) -> float:
    """_plain_dataset in a fresh Python process (its GL context never in this one)."""
    import subprocess
    import sys

    code = f"from rig.benchmarks.farm import _plain_dataset; print(_plain_dataset({size}, {count}))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(done.stdout.strip().splitlines()[-1])


def _plain_dataset(size: int, count: int) -> float:
    from rig.farm.sample_render import DatasetSpec, SampleRenderer
    from rig.farm.sampler import Sampler

    spec = DatasetSpec((None,), ("default",), size, Sampler(1))
    worker = SampleRenderer(spec)
    worker.render_sample(spec.sampler.sample(0))           # head, engine, GL context
    start = time.perf_counter()
    for k in range(count):
        worker.render_sample(spec.sampler.sample(k))
    return count / (time.perf_counter() - start)


def _plain_render(script: Path, out: Path) -> float:
    from faces_core.animate.animation import load_animation
    from faces_core.head.load import load_head
    from faces_core.render import Renderer
    from faces_core.render.frames import render_frames
    from faces_core.render.images import PngSequenceWriter

    head = load_head()
    source = load_animation([script], head=head)
    frames = range(int(source.first_frame), int(source.last_frame) + 1)
    with Renderer(head, size=(256, 256)) as renderer, PngSequenceWriter(out) as writer:
        render_frames(source, renderer, frames[:1], progress=False).__next__()   # the engine's set-up
        start = time.perf_counter()
        for t, image in render_frames(source, renderer, frames, progress=False):
            writer.write(t, image)
    return len(frames) / (time.perf_counter() - start)


def run(args: argparse.Namespace) -> dict:
    from rig.farm.cluster import cluster_cpus, ray_session

    sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    figures: dict = {"count": args.count}
    with tempfile.TemporaryDirectory(prefix="farm-bench") as tmp:
        folder = Path(tmp)
        script = folder / "script.txt"
        script.write_text(stretched_script(args.frames))
        os.environ.pop("RAY_ADDRESS", None)
        with ray_session(None, workers=2):
            figures["cpus"] = cluster_cpus()
            for size in sizes:
                entry: dict = {}
                runs: dict[int, list[tuple[float, float]]] = {1: [], 2: []}
                plains: list[float] = []
                for r in range(max(1, args.repeat)):
                    # alternated, so a change in the machine's load falls on both paths alike
                    for workers in (1, 2):
                        runs[workers].append(_dataset_run(size, args.count, workers,
                                                          folder / f"ds{size}_{workers}_{r}"))
                    plains.append(_plain_in_subprocess(size, args.count))
                for workers in (1, 2):
                    rate, seconds = max(runs[workers])
                    entry[f"workers_{workers}"] = {"samples_per_s": round(rate, 3), "seconds": round(seconds, 2)}
                plain = max(plains)
                one, two = entry["workers_1"]["samples_per_s"], entry["workers_2"]["samples_per_s"]
                entry["plain"] = {"samples_per_s": round(plain, 3)}
                entry["ray_overhead"] = round(1.0 - one / plain, 3)
                entry["scaling_efficiency"] = round(two / (2.0 * one), 3)
                figures[f"dataset_{size}"] = entry
            figures["render"] = {"farm_fps": round(_farm_render(script, 2, folder / "farm"), 3)}
        figures["render"]["faces_render_fps"] = round(_plain_render(script, folder / "plain"), 3)
        figures["render"]["farm_over_faces_render"] = round(figures["render"]["farm_fps"]
                                                             / figures["render"]["faces_render_fps"], 3)
    return figures
