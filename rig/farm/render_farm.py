"""A farm render: the frames of one job split into chunks over Ray actors, written as
numbered PNGs (the names `faces render` writes) with a manifest of checksums, then
assembled into a video.

Chunks run on actors through rig.farm.dispatch: a worker that dies costs its chunks a
re-run, never a lost or doubled frame.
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
from rig.farm.dispatch import run_on_actors
from rig.farm.files import sha256_bytes, write_atomic
from rig.farm.manifest import RenderManifest
from rig.farm.render_actor import FrameRenderer
from rig.farm.render_job import RenderJob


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
        def write(_chunk: list[int], results: list[tuple[int, bytes]]) -> None:
            nonlocal rendered
            for t, png in results:
                write_atomic(out / frame_filename(t), png)
                manifest.record(t, sha256_bytes(png))
            manifest.save(out)
            rendered += len(results)
            bar.update(len(results))

        run_on_actors(FrameRenderer, (job,), "render_chunk", todo, n_workers, write, on_chunk)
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
