"""What a farm render renders: the inputs (animation scripts or a take folder) and the
view options, exactly as `faces render` reads them, in a form sent to every actor.

Actors rebuild the head, animation and renderer from the same options with the same
functions `faces render` uses (faces_core.render.options), so a change to the renderer or
its options reaches farm renders too and the frames stay pixel-identical.
"""
from __future__ import annotations

import argparse
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from faces_base.errors import UserError
from faces_core.render.frames import FrameSource, parse_frame_range
from faces_core.render.options import (add_head_options, add_view_options, image_size, load_head_for,
                                        load_inputs)

TAKE_MANIFEST = "take.toml"   # a take folder's manifest (rig.takes.take), beside its frames.tsv
TAKE_SCRIPT = "take.scr"      # a take's fitted script, used when the folder has no frames
FARM_OPTIONS = ("out", "chunk", "workers", "address", "resume", "video", "no_video", "fps", "func",
                "command", "farm_command")


@dataclass(frozen=True)
class RenderJob:
    """The render options (an argparse namespace's values) minus the farm's own."""

    options: dict[str, Any]

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RenderJob:
        options = {k: v for k, v in vars(args).items() if k not in FARM_OPTIONS}
        return cls(options)

    def namespace(self) -> argparse.Namespace:
        return argparse.Namespace(**self.options)

    def load(self) -> tuple[Any, FrameSource, range]:
        """Head, animation and frames: a take folder's recorded frames, else the scripts
        (a take folder without frames plays its fitted script)."""
        args = self.namespace()
        image_size(args)                      # a bad --size fails here, not in every actor
        inputs = [Path(p) for p in args.scripts]
        take_dir = inputs[0] if len(inputs) == 1 and inputs[0].is_dir() else None
        if take_dir is not None and (take_dir / TAKE_MANIFEST).is_file():
            from rig.takes.frames import TakeAnimation
            from rig.takes.take import read_take

            take = read_take(take_dir)
            if args.head is None and take.manifest.get("head") not in (None, "", "default"):
                args.head = Path(take.manifest["head"])
            head = load_head_for(args)
            source = TakeAnimation(take, head)
            return head, source, parse_frame_range(args.frames, source.first_frame, source.last_frame)
        scripts = []
        for path in inputs:
            if path.is_dir():
                if len(inputs) > 1 or not (path / TAKE_SCRIPT).is_file():
                    raise UserError(f"{path}: not a take folder (no {TAKE_MANIFEST} nor {TAKE_SCRIPT}), "
                                    "or a take given with other inputs")
                path = path / TAKE_SCRIPT
            scripts.append(path)
        args.scripts = scripts
        return load_inputs(args)

    def fingerprint(self) -> str:
        """A checksum of the options and of every input file's bytes: a resumed run only
        reuses frames of the same job."""
        digest = hashlib.sha256(json.dumps(self.options, sort_keys=True, default=str).encode())
        for key in ("scripts", "head", "defaults"):
            value = self.options.get(key)
            for path in value if isinstance(value, list) else [value]:
                if path is not None:
                    digest.update(_input_bytes(Path(path)))
        return digest.hexdigest()


def _input_bytes(path: Path) -> bytes:
    """A file's bytes, or those of every file in a folder (a take), in name order."""
    if path.is_dir():
        return b"".join(p.name.encode() + p.read_bytes() for p in sorted(path.iterdir()) if p.is_file())
    try:
        return path.read_bytes()
    except OSError:
        return b""


def render_job(argv: list[str]) -> RenderJob:
    """A job from `faces render`-style arguments (SCRIPT... and the head and view options),
    for Python callers such as the benchmark."""
    parser = argparse.ArgumentParser(prog="render job")
    parser.add_argument("scripts", type=Path, nargs="+")
    add_head_options(parser)
    add_view_options(parser)
    return RenderJob.from_args(parser.parse_args(argv))
