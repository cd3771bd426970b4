"""Making a labelled dataset: samples 0..N-1 in shards of fixed size over Ray actors
(rig.farm.dispatch), each shard written whole when it arrives, a manifest of finished
shards (DIR/dataset.json) for --resume, and the card (DIR/README.md) at the end.

Sample k depends only on (seed, k) and shard i always holds the same samples, so the
files are the same bytes whatever the number of workers or the order shards finish in.
"""
from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from faces_base.errors import UserError
from rig.farm.card import dataset_card
from rig.farm.dispatch import run_on_actors
from rig.farm.files import sha256_file, write_atomic
from rig.farm.label_stats import merge_stats, shard_stats
from rig.farm.sample_render import DatasetSpec, SampleRenderer
from rig.farm.shards import FORMATS, finish_imagefolder, write_shard

MANIFEST_NAME = "dataset.json"
CARD_NAME = "README.md"
MAX_SIZE = 4096


@dataclass(frozen=True)
class DatasetJob:
    spec: DatasetSpec
    count: int
    format: str = "webdataset"
    shard_size: int = 100

    def __post_init__(self) -> None:
        if self.count <= 0:
            raise UserError(f"--count must be at least 1, got {self.count}")
        if not 0 < self.spec.size <= MAX_SIZE:
            raise UserError(f"--size must be between 1 and {MAX_SIZE} pixels, got {self.spec.size}")
        if self.format not in FORMATS:
            raise UserError(f"--format: expected one of {', '.join(FORMATS)}, got {self.format!r}")
        if self.shard_size <= 0:
            raise UserError(f"--shard-size must be at least 1, got {self.shard_size}")

    @property
    def shards(self) -> list[list[int]]:
        return [list(range(i, min(i + self.shard_size, self.count))) for i in range(0, self.count, self.shard_size)]

    def settings(self) -> dict:
        """What the dataset is, for its card and fingerprint (not how many workers made it)."""
        sampler = self.spec.sampler
        return {"count": self.count, "seed": sampler.seed, "sampler": sampler.kind,
                "aus": ",".join(sampler.aus) if sampler.aus else "all facial",
                "pose": ",".join(f"{k}={a:g}:{b:g}" for k, (a, b) in sampler.pose.items()),
                "gaze": "jitter" if sampler.gaze else "ahead", "lights": "jitter" if sampler.lights else "fixed",
                "heads": ",".join(self.spec.head_names), "size": self.spec.size, "format": self.format,
                "shard_size": self.shard_size, "shards": len(self.shards)}

    def fingerprint(self) -> str:
        data = dict(self.settings(), head_files=[_file_digest(p) for p in self.spec.heads])
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _file_digest(path: str | None) -> str | None:
    return None if path is None else sha256_file(Path(path))


@dataclass
class DatasetResult:
    samples: int
    rendered: int
    shards: int


def make_dataset(job: DatasetJob, out: Path, *, workers: int = 1, resume: bool = False, progress: bool = True,
                 on_shard: Callable[[list, int], None] | None = None) -> DatasetResult:
    """Render `job` into `out` on the Ray instance this process is joined to."""
    fingerprint = job.fingerprint()
    done = _load_manifest(out, fingerprint) if resume else _fresh(out)
    done = {i: entry for i, entry in done.items() if _intact(out, entry)}
    shards = job.shards
    todo = [i for i in range(len(shards)) if i not in done]
    rendered = 0
    bar = tqdm(total=job.count, initial=sum(len(shards[i]) for i in done), unit="sample", desc="dataset",
               file=sys.stderr, disable=not progress, smoothing=0.1)

    def write(shard: int, records: list[dict[str, bytes]]) -> None:
        nonlocal rendered
        files = write_shard(out, job.format, shard, shards[shard], records)
        done[shard] = {"files": files, "stats": shard_stats([json.loads(r["json"]) for r in records])}
        _save_manifest(out, fingerprint, done)
        rendered += len(records)
        bar.update(len(records))

    try:
        run_on_actors(SampleRenderer, (job.spec,), "render_shard_of", [(i, shards[i]) for i in todo],
                      workers, lambda item, records: write(item[0], records), on_shard)
    finally:
        bar.close()
    if job.format == "imagefolder":
        finish_imagefolder(out, len(shards))
    stats = merge_stats([done[i]["stats"] for i in sorted(done)])
    write_atomic(out / CARD_NAME, dataset_card(job.settings(), stats).encode("utf-8"))
    return DatasetResult(job.count, rendered, len(shards))


def _fresh(out: Path) -> dict:
    if out.exists() and any(out.iterdir()):
        raise UserError(f"{out}: the folder is not empty; use --resume to finish the dataset in it, "
                        "or another --out")
    return {}


def _load_manifest(out: Path, fingerprint: str) -> dict[int, dict]:
    path = out / MANIFEST_NAME
    if not path.is_file():
        return _fresh(out)
    try:
        data = json.loads(path.read_text("utf-8"))
        stored, shards = data["fingerprint"], {int(i): entry for i, entry in data["shards"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise UserError(f"{path}: not a dataset manifest; remove the folder to start again") from None
    if stored != fingerprint:
        raise UserError(f"{path}: this folder holds a dataset made with other options; use them again "
                        "to resume, or another --out")
    return shards


def _intact(out: Path, entry: dict) -> bool:
    return all(sha256_file(out / rel) == digest for rel, digest in entry["files"].items())


def _save_manifest(out: Path, fingerprint: str, done: dict[int, dict]) -> None:
    data = {"fingerprint": fingerprint, "shards": {str(i): done[i] for i in sorted(done)}}
    write_atomic(out / MANIFEST_NAME, (json.dumps(data, indent=1, sort_keys=True) + "\n").encode("utf-8"))


