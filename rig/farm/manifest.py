"""The manifest of a farm render: the job's fingerprint and each finished frame's file
checksum, kept in DIR/farm.json. A resumed run (--resume) skips every chunk whose frames
are all listed and still match their checksums on disk."""
from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from faces_base.errors import UserError
from faces_core.render.images import frame_filename
from rig.farm.files import sha256_file, write_atomic

MANIFEST_NAME = "farm.json"
FORMAT = 1


@dataclass
class RenderManifest:
    """Frames finished so far (frame number -> sha256 of its PNG) for one job."""

    fingerprint: str
    frames: dict[int, str] = field(default_factory=dict)

    @classmethod
    def load(cls, folder: Path, fingerprint: str) -> RenderManifest:
        """The manifest in `folder` for this job; an empty one when there is none."""
        path = folder / MANIFEST_NAME
        if not path.is_file():
            return cls(fingerprint)
        try:
            data = json.loads(path.read_text("utf-8"))
            frames = {int(t): str(digest) for t, digest in data["frames"].items()}
            stored = str(data["fingerprint"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            raise UserError(f"{path}: not a farm manifest (expected JSON with 'fingerprint' and "
                            "'frames'); remove it to render again") from None
        if stored != fingerprint:
            raise UserError(f"{path}: this folder holds a render of other inputs or options; "
                            "use another --out, or run without --resume to render it again")
        return cls(fingerprint, frames)

    def finished(self, folder: Path, frames: Sequence[int]) -> bool:
        """Whether every frame of a chunk is listed and its file still has that checksum."""
        return all(t in self.frames and sha256_file(folder / frame_filename(t)) == self.frames[t]
                   for t in frames)

    def record(self, t: int, digest: str) -> None:
        self.frames[int(t)] = digest

    def save(self, folder: Path) -> None:
        data = {"format": FORMAT, "fingerprint": self.fingerprint,
                "frames": {str(t): self.frames[t] for t in sorted(self.frames)}}
        write_atomic(folder / MANIFEST_NAME, (json.dumps(data, indent=1) + "\n").encode("utf-8"))
