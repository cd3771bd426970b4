"""A farm render: the frames of one job split into chunks over Ray actors, written as
numbered PNGs (the names `faces render` writes) with a manifest of checksums, then
assembled into a video.

Actors are restarted when their worker or node dies, and the chunks they held are run
again (max_restarts / max_task_retries): a frame is written only by the driver, once,
from a finished chunk, so a death loses and duplicates nothing. Results are taken as they
finish (ray.wait), keeping every actor busy with up to two chunks.
"""
from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from faces_base.errors import UserError
from faces_core.render.images import frame_filename
from faces_core.render.video import VideoWriter
from rig.farm.chunks import split_frames
from rig.farm.files import sha256_bytes, write_atomic
from rig.farm.manifest import RenderManifest
from rig.farm.render_actor import FrameRenderer
from rig.farm.render_job import RenderJob

ACTOR_RESTARTS = 4      # a worker or node dying this many times fails the render
CHUNK_RETRIES = 4
IN_FLIGHT_PER_ACTOR = 2


@dataclass
class FarmResult:
    frames: list[int]
    rendered: int          # frames rendered in this run (the rest were finished already)
    video: Path | None
    fps: float


def render_on_farm(job: RenderJob, out: Path, *, chunk: int = 8, workers: int | None = None,
                   resume: bool = False, video: Path | None = None, fps: float | None = None,
                   progress: bool = True,
                   on_chunk: Callable[[list, int], None] | None = None) -> FarmResult:
    """Render `job` into `out` on the Ray instance this process is joined to.

    `on_chunk(actors, done)` is called after each finished chunk (tests kill an actor there)."""
    import ray

    _, source, frames = job.load()          # bad inputs fail here, before any actor starts
    chunks = split_frames(frames, chunk)
    fingerprint = job.fingerprint()
    manifest = RenderManifest.load(out, fingerprint) if resume else RenderManifest(fingerprint)
    todo = [c for c in chunks if not (resume and manifest.finished(out, c))]
    if workers is not None and workers <= 0:
        raise UserError(f"--workers must be at least 1, got {workers}")
    n_workers = max(1, min(int(workers or _cpus()), len(todo) or 1))
    rendered = 0
    bar = tqdm(total=len(frames), initial=len(frames) - sum(len(c) for c in todo), unit="frame",
               desc="farm render", file=sys.stderr, disable=not progress, smoothing=0.1)
    try:
        if todo:
            remote = ray.remote(num_cpus=1, max_restarts=ACTOR_RESTARTS,
                                max_task_retries=CHUNK_RETRIES)(FrameRenderer)
            actors = [remote.remote(job) for _ in range(n_workers)]
            pending: dict = {}
            queue = list(todo)

            def feed(actor) -> None:
                if queue:
                    pending[actor.render_chunk.remote(queue.pop(0))] = actor

            for actor in actors:
                for _ in range(IN_FLIGHT_PER_ACTOR):
                    feed(actor)
            done = 0
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                actor = pending.pop(ready[0])
                try:
                    results = ray.get(ready[0])
                except ray.exceptions.RayError as exc:
                    raise UserError(f"farm render failed: {str(exc).splitlines()[0]}") from None
                feed(actor)
                for t, png in results:
                    write_atomic(out / frame_filename(t), png)
                    manifest.record(t, sha256_bytes(png))
                manifest.save(out)
                rendered += len(results)
                done += 1
                bar.update(len(results))
                if on_chunk is not None:
                    on_chunk(actors, done)
            for actor in actors:
                ray.kill(actor)
        manifest.save(out)
    finally:
        bar.close()
    rate = float(fps) if fps is not None else float(source.fps)
    written = assemble_video(out, list(frames), video, rate) if video is not None else None
    return FarmResult(list(frames), rendered, written, rate)


def assemble_video(folder: Path, frames: list[int], path: Path, fps: float) -> Path:
    """The numbered frames, in order, as one video (MP4 or GIF by suffix)."""
    import numpy as np
    from PIL import Image

    with VideoWriter(path, fps) as writer:
        for t in frames:
            with Image.open(folder / frame_filename(t)) as image:
                writer.append(np.asarray(image.convert("RGB")))
    return path


def _cpus() -> int:
    from rig.farm.cluster import cluster_cpus

    return cluster_cpus()
