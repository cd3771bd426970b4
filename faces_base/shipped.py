"""The data files that ship inside the packages, found the same way from a checkout, an
editable install, a wheel or an sdist: with `importlib.resources`, never by walking up from
a module's own file (an installed package has no repository around it).

A shipped file is named by its path in the repository, whose first folder is the top-level
package holding it: ``configs/demo.toml`` (the mappings, the ARKit table, the DBC files),
``sim/scenarios/demo_puck.scn``, ``faces_core/data/au_table.toml``.
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path, PurePosixPath

from faces_base.errors import UserError

#: the top-level packages that hold data files (``configs`` holds data only)
SHIPPED_PACKAGES = ("configs", "sim", "faces_core", "devices", "rig", "faces_base")


def is_shipped_name(name: str | PurePosixPath) -> bool:
    """Whether `name` is a path inside one of the shipped packages (``configs/x.toml``)."""
    parts = PurePosixPath(name).parts
    return len(parts) >= 2 and parts[0] in SHIPPED_PACKAGES


def shipped_path(name: str | PurePosixPath) -> Path:
    """Where the shipped file or folder `name` (``configs/demo.toml``) is on disk. The path
    is returned whether or not such a file ships: a caller probing for one checks it.
    Installed packages are plain folders (pip unpacks wheels), so the path is a real one."""
    if not is_shipped_name(name):
        raise ValueError(f"{name}: not a path inside a shipped package ({', '.join(SHIPPED_PACKAGES)})")
    package, *rest = PurePosixPath(name).parts
    try:
        found = resources.files(package)
    except ModuleNotFoundError:
        # an install made before the package existed (an old editable install): say so
        raise UserError(f"{name}: the package {package!r} that ships it is not installed; "
                        "reinstall faces-rig (make setup, or pip install .)") from None
    for part in rest:
        found = found.joinpath(part)
    return Path(str(found))


def local_or_shipped(path: str | Path) -> Path:
    """`path` itself when it is there; else, for a relative path naming a shipped file
    (``configs/sliderbox.dbc``, ``sim/scenarios/brows.scn``), the shipped one, so a file the
    docs name is found from any folder; else `path`, for the caller's own 'not found'."""
    path = Path(path)
    if path.exists() or path.is_absolute() or not is_shipped_name(path.as_posix()):
        return path
    shipped = shipped_path(path.as_posix())
    return shipped if shipped.exists() else path
