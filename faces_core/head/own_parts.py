"""The parts a foreign mesh brings of its own: eyes, teeth, tongue and lashes.

A production head mesh carries them beside its skin, told apart by the OBJ groups (or
objects) its modeller named: "eye", "teeth"/"tooth" (with "upper"/"top" or
"lower"/"bottom"), "tongue", "lash". The importer uses them instead of what it would
make: the eyes place the engine's eyeballs, the teeth and tongue are the mouth inside
(the lower teeth and tongue on the jaw), the lashes follow their lids.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from faces_base.errors import UserError

SIDES = ("l", "r")

Mesh = tuple[np.ndarray, np.ndarray]   # positions (V, 3), triangles (T, 3)


@dataclass
class OwnParts:
    """Parts a mesh brings of its own, in the skin's coordinates: each eye's mesh (its
    centre and size place the engine's eyeball, which turns, and its lids close round it),
    teeth and tongue (the mouth inside, the lower teeth and tongue moving with the jaw) and
    lashes (keyed 'upper_l', 'lower_r' ...: following their lid)."""

    eyes: dict[str, np.ndarray] = field(default_factory=dict)      # side -> (V, 3) eye mesh points
    teeth_upper: Mesh | None = None
    teeth_lower: Mesh | None = None
    tongue: Mesh | None = None
    lashes: dict[str, Mesh] = field(default_factory=dict)


def obj_triangle_groups(path: str | Path) -> list[str]:
    """The OBJ group (or object) name of each triangle, in the order read_mesh gives them
    (each face of n corners is n - 2 triangles); '' outside any group."""
    names: list[str] = []
    group = ""
    for line in Path(path).read_text(errors="replace").splitlines():
        tokens = line.split()
        if not tokens:
            continue
        if tokens[0] in ("g", "o"):
            group = " ".join(tokens[1:])
        elif tokens[0] == "f" and len(tokens) >= 4:
            names.extend([group] * (len(tokens) - 3))
    return names


def _part_kind(name: str) -> str:
    """What a mesh part named `name` is: lashes, eye, teeth, tongue, or skin."""
    n = name.lower()
    if "lash" in n:
        return "lashes"
    if "tongue" in n:
        return "tongue"
    if "teeth" in n or "tooth" in n:
        return "teeth"
    if "eye" in n and not any(w in n for w in ("brow", "lid", "socket")):
        return "eye"
    return "skin"


def split_own_parts(raw: np.ndarray, tris: np.ndarray, names: list[str], lm: dict[str, int],
                    source: object) -> tuple[np.ndarray, np.ndarray, dict[str, int], OwnParts | None]:
    """The skin and the parts a mesh brings of its own, told by their group names (eyes,
    teeth, tongue, lashes; each one's side and upper or lower by the landmarks it lies
    nearest): the skin's positions, triangles and landmarks renumbered, and the parts (None
    when the mesh names none)."""
    kinds = np.array([_part_kind(n) for n in names]) if len(names) == len(tris) else np.full(len(tris), "skin")
    if (kinds == "skin").all():
        return raw, tris, lm, None
    P = {k: raw[v] for k, v in lm.items()}
    sides = {s: np.mean([P[f"eye_inner_{s}"], P[f"eye_outer_{s}"]], axis=0) for s in SIDES}
    own = OwnParts()

    def mesh(sel: np.ndarray) -> Mesh:
        ids, local = np.unique(tris[sel], return_inverse=True)
        return raw[ids], local.reshape(-1, 3).astype(np.int32)

    def nearer(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
        return bool(np.linalg.norm(point - a) <= np.linalg.norm(point - b))

    grouped: dict[tuple[str, str], list[str]] = {}
    for name in dict.fromkeys(names):
        kind = _part_kind(name)
        if kind == "skin":
            continue
        centre = raw[np.unique(tris[np.asarray(names) == name])].mean(axis=0)
        if kind in ("eye", "lashes"):
            side = "l" if nearer(centre, sides["l"], sides["r"]) else "r"
            if kind == "lashes":
                which = "upper" if nearer(centre, P[f"upper_lid_mid_{side}"], P[f"lower_lid_mid_{side}"]) else "lower"
                side = f"{which}_{side}"
        elif kind == "teeth":
            low = name.lower()
            side = "upper" if ("upper" in low or "top" in low) else "lower" if ("lower" in low or "bottom" in low) \
                else ("upper" if nearer(centre, P["upper_lip_mid"], P["lower_lip_mid"]) else "lower")
        else:
            side = ""
        grouped.setdefault((kind, side), []).append(name)
    label = np.asarray(names)
    for (kind, side), members in grouped.items():
        part = mesh(np.isin(label, members))
        if kind == "eye":
            own.eyes[side] = part[0]
        elif kind == "lashes":
            own.lashes[side] = part
        elif kind == "teeth":
            setattr(own, f"teeth_{side}", part)
        else:
            own.tongue = part
    skin_tris = tris[kinds == "skin"]
    keep = np.unique(skin_tris)
    off = [n for n, v in lm.items() if not np.isin(v, keep)]
    if off:
        raise UserError(f"{source}: landmark(s) {', '.join(off)} lie on the mesh's own eyes, teeth, "
                        "tongue or lashes, not on its skin")
    renumber = np.full(len(raw), -1, dtype=np.int64)
    renumber[keep] = np.arange(len(keep))
    return (raw[keep], renumber[skin_tris].astype(np.int32), {n: int(renumber[v]) for n, v in lm.items()}, own)
