"""Loading heads ready for the engine: the default head, or a head file, rigged.

    from faces_core import load_head
    head = load_head()                  # the default head, built and rigged (a fresh copy)
    head = load_head("faces/man.head")  # a head file (.head, .pts or .obj); rigged if it has no muscles
    head = load_head("realistic")       # a built-in head by name (BUILT_IN_HEADS), as a take's manifest records it
"""
from __future__ import annotations

import copy
from functools import cache
from pathlib import Path

from faces_core.head.head import Head
from faces_core.head.rigging import check_rigable, jaw_weights, neck_weights, rig_head
from faces_base.errors import UserError


#: the built-in heads, by the name a head file could be named with (a take's manifest says
#: head = "realistic"); a file of that name in the current folder is still that file
BUILT_IN_HEADS: tuple[str, ...] = ("default", "realistic")
#: the head the demo, `faces perform` and the studio show when none is named (the generated
#: head stays the FACES look, as "default")
SHOW_HEAD = "realistic"


def is_built_in_head(name: str | Path) -> bool:
    """Whether `name` means a built-in head rather than a head file."""
    return str(name) in BUILT_IN_HEADS and not Path(name).is_file()


@cache
def _default_rigged() -> Head:
    """The default head rigged, built on first use and kept (callers get copies)."""
    from faces_core.head.default import build_default_head

    return rig_head(build_default_head())


def load_head(path: str | Path | None = None) -> Head:
    """A head the engine can drive; callers may modify the copy they get.

    None or "default" gives the default head (built and rigged once per process, then
    copied); "realistic" the MakeHuman head (faces_core/head/realistic.py). A path
    is read by faces_core.head.files.read_head (format by suffix); a head without muscles is
    rigged, which needs its landmarks (a UserError names any that are missing), and a
    rigged head lacking the 'jaw' or 'neck' weight gets it computed.
    """
    if path is None or (is_built_in_head(path) and str(path) == "default"):
        return copy.deepcopy(_default_rigged())
    if str(path) == "realistic" and not Path(path).is_file():
        from faces_core.head.realistic import build_realistic_head

        return build_realistic_head()
    from faces_core.head.files import read_head

    path = Path(path)
    if not path.is_file():
        raise UserError(f"head file not found: {path}")
    head = read_head(path)
    if not head.muscles:
        if not head.landmarks:
            raise UserError(f"{path}: a bare mesh without landmarks cannot be rigged; import it "
                            "with 'faces import-face MESH --landmarks LANDMARKS.toml --out HEAD.head'")
        check_rigable(head, path)
        return rig_head(head)
    if "jaw" not in head.weights:
        check_rigable(head, path)
        head.weights["jaw"] = jaw_weights(head)
    if "neck" not in head.weights:
        head.weights["neck"] = neck_weights(head)
    return head
