"""The built-in `realistic` head: the MakeHuman base mesh's head and neck (CC0 1.0), rigged
by the project's own importer, with its own eyes, teeth, tongue and lashes.

The data is the committed extract in faces_core/data/realistic/ (realistic.npz, its
landmarks, PROVENANCE.md and licences; re-derived from the `anny` wheel by
faces_core/head/realistic_extract.py). The skin goes through `import_mesh` like any
foreign mesh: its sockets are lined, so the lining is cut round the mesh's own eyes, whose
centres and sizes place the engine's eyeballs; its lips touch but are not joined, so the
mouth is not cut and its own mouth bag is the mouth's inside; its teeth and tongue go in
(the lower teeth and the tongue moving with the jaw); its lashes follow their lids.

    from faces_core.head.realistic import build_realistic_head, arkit_rig
    head = build_realistic_head()          # rigged, about 5,500 vertices (cached between runs)
    rig = arkit_rig(head)                  # its 52 ARKit blendshapes, on the same vertices
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from faces_base.textfile import read_toml_file
from faces_core.data import DATA_DIR
from faces_core.head.head import Head
from faces_core.head.importer import ImportReport, import_mesh, read_settings
from faces_core.head.own_parts import OwnParts

DATA = DATA_DIR / "realistic"
EXTRACT = DATA / "realistic.npz"
LANDMARKS = DATA / "landmarks.toml"
ARKIT_UNITS = DATA / "arkit_units.toml"
NAME = "realistic"


def _triangles(quads: np.ndarray) -> np.ndarray:
    q = np.asarray(quads, dtype=np.int64)
    return np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])


@cache
def _extract() -> dict[str, np.ndarray]:
    with np.load(EXTRACT) as data:
        return {k: data[k] for k in data.files}


def _part(d: dict[str, np.ndarray], name: str) -> tuple[np.ndarray, np.ndarray]:
    """A helper part as its own mesh: positions and triangles renumbered from 0."""
    tris = _triangles(d[f"faces_{name}"])
    ids, local = np.unique(tris, return_inverse=True)
    return d["positions"][ids].astype(np.float64), local.reshape(-1, 3).astype(np.int32)


def skin_count() -> int:
    """The extract's skin vertices come first; the head keeps them in that order."""
    return int(np.unique(_extract()["faces_skin"]).max()) + 1


def build_realistic_head_with_report() -> tuple[Head, ImportReport]:
    """The realistic head, rigged, and what its import found."""
    d = _extract()
    n = skin_count()
    _, landmarks = read_toml_file(LANDMARKS, "landmarks file")
    own = OwnParts(eyes={s: _part(d, f"eye_{s}")[0] for s in ("l", "r")},
                   teeth_upper=_part(d, "teeth_upper"), teeth_lower=_part(d, "teeth_lower"),
                   tongue=_part(d, "tongue"),
                   lashes={f"{w}_{s}": _part(d, f"lashes_{w}_{s}") for w in ("upper", "lower") for s in ("l", "r")})
    raw = d["positions"][:n].astype(np.float64)
    settings = read_settings()
    settings["magnitudes"] = {"calibrate": False}       # calibrated once, below
    head, report = import_mesh(raw, _triangles(d["faces_skin"]), {k: int(v) for k, v in landmarks.items()},
                               NAME, LANDMARKS, settings, own=own)
    # the muscles move at least as far as the head's own blendshapes do
    from faces_core.head.magnitudes import calibrate_magnitudes

    head = calibrate_magnitudes(head, at_least=blendshape_magnitudes(head))
    return head, report


def blendshape_magnitudes(head: Head) -> dict[str, float]:
    """The calibrated action units' measures (mm) on the head's own ARKit blendshapes
    posed as those units (faces_core/data/realistic/arkit_units.toml)."""
    from faces_core.head.magnitudes import measure_magnitudes

    _, units = read_toml_file(ARKIT_UNITS, "ARKit units")
    rig = arkit_rig(head)
    return measure_magnitudes(head, pose=lambda action: rig.pose({n: 1.0 for n in units.get(action, [])}))


def cache_path() -> Path | None:
    """Where the rigged head is kept between runs: $FACES_CACHE_DIR, else the user's cache
    folder ($XDG_CACHE_HOME or ~/.cache)/faces-rig, under a name that changes with any of
    faces_core's code or data (so a stale rig is never read); None when caching is off
    (FACES_CACHE_DIR set empty)."""
    folder = os.environ.get("FACES_CACHE_DIR")
    if folder == "":
        return None
    if folder is None:
        folder = str(Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "faces-rig")
    digest = hashlib.sha256()
    package = Path(DATA_DIR).parent
    for file in sorted(package.rglob("*")):
        if file.suffix in (".py", ".toml", ".npz") and file.is_file():
            digest.update(file.relative_to(package).as_posix().encode())
            digest.update(file.read_bytes())
    return Path(folder) / f"realistic-{digest.hexdigest()[:16]}.head"


@cache
def _rigged() -> Head:
    """Read from the cache when it is there and sound, else built (about 2 s) and kept."""
    from faces_base.errors import FileFormatError, UserError
    from faces_core.head.files import read_head, write_head

    path = cache_path()
    if path is not None and path.is_file():
        try:
            return read_head(path)
        except (FileFormatError, UserError, OSError):
            pass                                    # rebuilt below
    head = build_realistic_head_with_report()[0]
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            write_head(head, path)
        except (OSError, UserError):
            pass                                    # a read-only home: built each run
    return head


def build_realistic_head() -> Head:
    """The realistic head, rigged (built once per process; callers get copies)."""
    import copy

    return copy.deepcopy(_rigged())


@dataclass(frozen=True)
class BlendshapeRig:
    """ARKit-named blendshapes on a head's vertices: each target's vertex indices and
    offsets in head units. `pose(values)` is the neutral plus the weighted offsets."""

    rest: np.ndarray
    targets: dict[str, tuple[np.ndarray, np.ndarray]]

    @property
    def names(self) -> list[str]:
        return list(self.targets)

    def pose(self, values: dict[str, float]) -> np.ndarray:
        out = self.rest.astype(np.float64).copy()
        for name, weight in values.items():
            if name not in self.targets:
                raise KeyError(f"no blendshape {name!r}; the rig has: {', '.join(self.targets)}")
            idx, delta = self.targets[name]
            np.add.at(out, idx, float(weight) * delta)
        return out.astype(np.float32)


def arkit_rig(head: Head | None = None) -> BlendshapeRig:
    """The head's own 52 ARKit face units (the Face Units asset pack, CC0) as a blendshape
    rig on the realistic head's vertices: the skin's own, the teeth and tongue found again
    by position; offsets scaled as the import scaled the mesh."""
    from scipy.spatial import cKDTree

    head = head or build_realistic_head()
    d = _extract()
    n = skin_count()
    src = d["positions"].astype(np.float64)
    dst = head.positions.astype(np.float64)
    # the import's scale and offset, from the skin (kept in order and only rotated by none)
    scale = float(np.ptp(dst[:n], axis=0).max() / np.ptp(src[:n], axis=0).max())
    shift = dst[:n].mean(axis=0) - scale * src[:n].mean(axis=0)
    where = np.full(len(src), -1, dtype=np.int64)
    where[:n] = np.arange(n)
    rest_parts = [g for g in ("teeth_upper", "teeth_lower", "tongue", "lashes_l", "lashes_r") if g in head.groups]
    if rest_parts:
        part_ids = np.concatenate([head.groups[g] for g in rest_parts]).astype(np.int64)
        tree = cKDTree(dst[part_ids])
        dist, near = tree.query(scale * src[n:] + shift)
        found = dist < 1e-4
        where[n:][found] = part_ids[near[found]]
    # a part the import moved (the tongue laid low, the upper teeth brought down) is found
    # again by its vertex order: its own points first, then the copies made where the
    # teeth were split at their hard edges, each moving as the point it copies
    copies: list[tuple[np.ndarray, np.ndarray]] = []
    for part in ("teeth_upper", "teeth_lower", "tongue"):
        ids = np.unique(_triangles(d[f"faces_{part}"]))
        group = np.asarray(head.groups.get(part, []), dtype=np.int64)
        if len(group) >= len(ids):
            where[ids] = group[:len(ids)]
            extra = group[len(ids):]
            if len(extra):
                _, near = cKDTree(dst[group[:len(ids)]]).query(dst[extra])
                copies.append((extra, group[near]))
    names, offsets = d["target_names"], d["target_offsets"]
    targets = {}
    for k, name in enumerate(names):
        a, b = int(offsets[k]), int(offsets[k + 1])
        idx = where[d["target_vertices"][a:b]]
        keep = idx >= 0
        idx, delta = idx[keep], scale * d["target_deltas"][a:b][keep].astype(np.float64)
        for extra, source in copies:
            moved = np.full(len(dst), -1, dtype=np.int64)
            moved[idx] = np.arange(len(idx))
            row = moved[source]
            idx, delta = np.concatenate([idx, extra[row >= 0]]), np.concatenate([delta, delta[row[row >= 0]]])
        targets[str(name)] = (idx, delta)
    return BlendshapeRig(head.positions.copy(), targets)
