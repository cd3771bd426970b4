"""The heads a dataset is rendered on: built-in heads by name (`default`, and the others
faces_core.head.load knows) or head files, each checked in the driver so a head that
cannot be read fails before any work."""
from __future__ import annotations

from pathlib import Path

from faces_base.errors import FileFormatError, UserError

try:                             # the built-in heads load_head knows by name
    from faces_core.head.load import BUILT_IN_HEADS
except ImportError:
    BUILT_IN_HEADS = ("default",)
# name -> what the workers pass to load_head (None: the default head)
BUILT_IN = {name: (None if name == "default" else name) for name in BUILT_IN_HEADS}


def parse_heads(text: str | None) -> tuple[tuple[str | None, ...], tuple[str, ...]]:
    """'default,me.head' -> ((None, '/abs/me.head'), ('default', 'me')): paths for the
    workers and names for the labels."""
    items = [item.strip() for item in (text or "default").split(",") if item.strip()]
    if not items:
        raise UserError("--heads: name at least one head (default, or a head file)")
    paths: list[str | None] = []
    names: list[str] = []
    for item in items:
        if item in BUILT_IN:
            paths.append(BUILT_IN[item])
            names.append(item)
            continue
        path = Path(item)
        if not path.is_file():
            raise UserError(f"--heads: {item}: no such head file (expected {', '.join(BUILT_IN)} "
                            "or a .head, .pts or .obj file)")
        paths.append(str(path.resolve()))
        names.append(path.stem)
    return tuple(paths), tuple(names)


def check_heads(paths: tuple[str | None, ...]) -> None:
    """Read every head file once; one that cannot be read is a one-line error."""
    from faces_core.head.load import load_head

    for path in paths:
        if path is None or path in BUILT_IN:
            continue
        try:
            load_head(path)
        except (UserError, FileFormatError):
            raise
        except (OSError, ValueError, KeyError, IndexError) as exc:
            raise UserError(f"{path}: cannot read this head: {exc}") from None
