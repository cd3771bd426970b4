"""Conformation: reshaping a head's bone and face, with undo [SPEC 10, thesis 5].

CONSTRUCT (bone) changes are inelastic: they move the skull AND the skin over it, so they
move muscle origins and insertions together. MODIFY (face) changes move the skin and its
features only, so they move muscle insertions but not origins [SPEC 2].

Every change is a displacement field evaluated at the points it moves: skin and feature
vertices, skull vertices, muscle ends and point anchors (eye centres, jaw hinge, neck
pivot). Each eye (eyeball and lids) moves rigidly with its centre, so it stays a sphere the
eye can turn in. Paired bones and features act in mirror on Left, Right or Both: shifting
both cheeks outward widens both sides; rotating both about the depth axis turns one
clockwise and the other anticlockwise.

    from faces_core.construct.conformation import Conformer
    c = Conformer(build_default_head())
    c.skull_proportions((1.0, 1.1, 1.0))          # a longer head
    c.skull_region("middle", "y", at=0.5, to=0.6) # the bar moves up: lower part stretches
    c.bone("zygomatic", shift=(0.01, 0, 0), side="both")   # wider cheekbones
    c.undo()
    head = c.head
"""
from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np

from faces_core.geometry import rotation_matrix
from faces_core.head.head import Head
from faces_base.errors import UserError

Field = Callable[[np.ndarray], np.ndarray]
AXES = {"x": 0, "y": 1, "z": 2}
SIDES = ("l", "r", "both")
REGIONS = ("upper", "middle", "lower")
# Bones [SPEC 10]: name -> (group stem, paired)
BONES = {"frontal": ("bone.frontal", True), "nasal": ("bone.nasal", False),
         "zygomatic": ("bone.zygomatic", True), "mandible": ("bone.mandible", False)}
# Features: name -> (group stem, paired)
# Features: name -> (groups, paired). An eye (eyeball and lids) changes as one, about its
# centre, and only uniformly, so it stays a sphere.
FEATURES = {"eyebrows": (("brow",), True), "eyes": (("eyeball", "lid_upper", "lid_lower"), True),
            "eyelids": (("lid_upper", "lid_lower"), True),
            "lower_nose": (("nose_lower",), False), "upper_lip": (("lip_upper",), False),
            "lower_lip": (("lip_lower",), False), "neck": (("neck_upper",), False)}
MIRROR = np.diag([-1.0, 1.0, 1.0])


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


class Conformer:
    """A head being reshaped, with a stack of undo states."""

    def __init__(self, head: Head, *, falloff: float = 0.08):
        self.head = copy.deepcopy(head)
        self.falloff = falloff            # how far round a bone or feature its change fades out
        self._undo: list[Head] = []
        self._pending = False             # a global change on trial, to Keep or Ignore

    # ------------------------------------------------------------------ history
    def undo(self) -> bool:
        """Go back one change; False when there is nothing to undo."""
        if not self._undo:
            return False
        self.head = self._undo.pop()
        self._pending = False
        return True

    # Global changes (Skull-Proportions, Face-Proportions) made with keep=False are on trial:
    # the head shows them until the user Keeps them (an ordinary step, undoable) or Ignores
    # them (gone) [SPEC 10; thesis 5.5.1, 5.6.1]. Any other change keeps a change on trial.
    @property
    def pending(self) -> bool:
        """True while a global change is on trial."""
        return self._pending

    def keep(self) -> None:
        """Keep the global change on trial."""
        if not self._pending:
            raise UserError("there is no global change to keep")
        self._pending = False

    def ignore(self) -> None:
        """Ignore the global change on trial: the head goes back to before it."""
        if not self._pending:
            raise UserError("there is no global change to ignore")
        self.undo()

    @property
    def undo_depth(self) -> int:
        return len(self._undo)

    def snapshot(self) -> tuple:
        """The head, its undo states and any change on trial, to `restore` if a change made
        after it must not stand (the heads are never changed in place, so this is cheap)."""
        return self.head, tuple(self._undo), self._pending

    def restore(self, snapshot: tuple) -> None:
        """Back to exactly what `snapshot` took."""
        head, undo, pending = snapshot
        self.head, self._undo, self._pending = head, list(undo), pending

    # ------------------------------------------------------------- construct
    def skull_proportions(self, scale: float | tuple[float, float, float], *, keep: bool = True) -> None:
        """Scale the whole head (skull, skin, muscles) in 3D about the head's centre;
        keep=False puts the change on trial (see keep() and ignore())."""
        s = _vector(scale, "skull proportions")
        if np.any(s <= 0):
            raise UserError(f"skull proportions must be positive, got {tuple(s)}")
        self._apply(lambda p: p * s, bone=True)
        self._pending = not keep

    def skull_region(self, region: str, axis: str, at: float, to: float) -> None:
        """Move a valuator bar across a skull region: the region stretches on one side of
        the bar and compresses on the other; the rest of the head is untouched.

        `region` is upper/middle/lower (skull.* groups), `axis` x, y or z, `at` and `to`
        the bar's place as fractions (0..1) of the region's extent along the axis (for x:
        of its half width, mirrored)."""
        self._apply(self._region_field(f"skull.{_choice(region, REGIONS, 'skull region')}",
                                       axis, at, to), bone=True)

    def bone(self, name: str, *, shift=(0.0, 0.0, 0.0), scale=1.0, rotate=(0.0, 0.0, 0.0),
             side: str = "both") -> None:
        """Shift (head units), scale (about the bone's centre) and rotate (degrees about x,
        y, z through its centre) a bone with the skin over it; paired bones act in mirror."""
        stem, paired = BONES[_choice(name, tuple(BONES), "bone")]
        self._apply(self._part_field((stem,), paired, side, shift, scale, rotate, with_skull=True)[0],
                    bone=True)

    # ---------------------------------------------------------------- modify
    def face_proportions(self, factor: float | tuple[float, float, float], *, keep: bool = True) -> None:
        """Scale the skull-to-skin distance (the muscles' thickness) in x, y and z (one
        number: all three); the skull stays. keep=False puts the change on trial."""
        factor = _vector(factor, "face proportions")
        if np.any(factor <= 0):
            raise UserError(f"face proportions must be positive, got {tuple(factor)}")
        head = self.head
        if head.skull_positions is None or not len(head.skull_positions):
            raise UserError(f"head {head.name!r} has no skull to measure the face from")
        skull = head.skull_positions.astype(np.float64)

        def field(p: np.ndarray) -> np.ndarray:
            near = skull[_nearest(skull, p)]
            return near + factor * (p - near)

        self._apply(field, bone=False)
        self._pending = not keep

    def face_region(self, region: str, axis: str, at: float, to: float) -> None:
        """Like skull_region, for the face regions (face.*): skin and features only."""
        self._apply(self._region_field(f"face.{_choice(region, REGIONS, 'face region')}",
                                       axis, at, to), bone=False)

    def feature(self, name: str, *, shift=(0.0, 0.0, 0.0), scale=1.0, side: str = "both") -> None:
        """Scale (about its centre) and place a feature with the skin round it: eyebrows,
        eyes (eyeball and lids, about the eye centre, uniform scale only; paired),
        eyelids (both lids of an eye about its centre, uniform scale only, the eyeball
        staying put; never into the eyeball; paired), lower_nose, upper_lip, lower_lip, neck."""
        key = _choice(name, tuple(FEATURES), "feature")
        groups, paired = FEATURES[key]
        if key == "eyelids":
            self._eyelids(groups, paired, side, shift, scale)
        elif key == "eyes":
            s = _vector(scale, "scale")
            if np.ptp(s) > 0:
                raise UserError("an eye scales by one number (it must stay a sphere)")
            field, centres = self._part_field(groups, paired, side, shift, scale, (0.0, 0.0, 0.0),
                                              about_eye=True)
            self._apply(field, bone=False, eye_centres=centres)
        else:
            field, _ = self._part_field(groups, paired, side, shift, scale, (0.0, 0.0, 0.0))
            self._apply(field, bone=False)

    def _eyelids(self, groups, paired, side, shift, scale) -> None:
        """The lids (and the skin round them) change about the eye centre; the eyeball
        stays, and a change that would put a lid inside its eyeball is refused."""
        s = _vector(scale, "scale")
        if np.ptp(s) > 0:
            raise UserError("eyelids scale by one number (they must stay on their spheres)")
        field, _ = self._part_field(groups, paired, side, shift, scale, (0.0, 0.0, 0.0), about_eye=True)
        head = self.head
        eyeballs = [n for n in ("eyeball_l", "eyeball_r") if n in head.groups]
        fixed = np.unique(np.concatenate([np.asarray(head.group(n)) for n in eyeballs])) if eyeballs else None
        self._apply(field, bone=False, eye_centres={}, fixed=fixed)
        for sd in ("l", "r"):
            centre = head.anchors.get(f"eye_center_{sd}")
            if centre is None or f"eyeball_{sd}" not in head.groups:
                continue
            c = np.asarray(centre, dtype=np.float64)
            ball = np.linalg.norm(head.positions[head.group(f"eyeball_{sd}")] - c, axis=1).max()
            lids = np.concatenate([np.asarray(self.head.group(f"{g}_{sd}")) for g in groups])
            nearest = np.linalg.norm(self.head.positions[lids] - c, axis=1).min()
            if nearest < ball:
                self.undo()
                raise UserError(f"that eyelid change puts the {'left' if sd == 'l' else 'right'} lids "
                                f"inside the eyeball ({nearest:.4f} < radius {ball:.4f}); scale them up "
                                f"or shift them less")

    # -------------------------------------------------------------- machinery
    def _region_field(self, group: str, axis: str, at: float, to: float) -> Field:
        k = AXES[_choice(axis, tuple(AXES), "axis")]
        for value, what in ((at, "at"), (to, "to")):
            if not 0.0 < value < 1.0:
                raise UserError(f"the bar's {what} must lie inside the region (0 < {what} < 1), got {value}")
        pts = self.head.positions[self.head.group(group)].astype(np.float64)
        if not len(pts):
            raise UserError(f"head {self.head.name!r} has an empty group {group!r}")
        if k == 0:
            lo, hi = 0.0, float(np.abs(pts[:, 0]).max())
        else:
            lo, hi = float(pts[:, k].min()), float(pts[:, k].max())
        if hi - lo < 1e-9:
            raise UserError(f"group {group!r} has no extent along {axis}")
        ylo, yhi = float(pts[:, 1].min()), float(pts[:, 1].max())
        bar, moved = lo + at * (hi - lo), lo + to * (hi - lo)
        fade = self.falloff

        def remap(c: np.ndarray) -> np.ndarray:
            inside = (c > lo) & (c < hi)
            below = lo + (c - lo) * (moved - lo) / (bar - lo)
            above = moved + (c - bar) * (hi - moved) / (hi - bar)
            return np.where(inside, np.where(c <= bar, below, above), c)

        def field(p: np.ndarray) -> np.ndarray:
            out = p.copy()
            if k == 1:
                out[:, 1] = remap(p[:, 1])
                return out
            # Across the head: within the region's height, fading out above and below it.
            w = 1.0 - _smoothstep(np.maximum(ylo - p[:, 1], p[:, 1] - yhi) / fade)
            if k == 0:
                target = np.sign(p[:, 0]) * remap(np.abs(p[:, 0]))
            else:
                target = remap(p[:, 2])
            out[:, k] = p[:, k] + w * (target - p[:, k])
            return out

        return field

    def _part_field(self, stems: tuple[str, ...], paired: bool, side: str, shift, scale, rotate,
                    about_eye: bool = False, with_skull: bool = False
                    ) -> tuple[Field, dict[str, np.ndarray]]:
        """The change of a bone or feature (full on its vertices, fading out round them),
        and where each eye centre goes when the part is an eye. A bone is its skin and the
        skull under it (`with_skull`), so origins on that skull move fully with it."""
        side = _choice(side, SIDES, "side")
        shift = _vector(shift, "shift", default=0.0)
        s = _vector(scale, "scale")
        if np.any(s <= 0):
            raise UserError(f"scale must be positive, got {tuple(s)}")
        rx, ry, rz = np.radians(_vector(rotate, "rotate", default=0.0))
        rot = rotation_matrix((0, 0, 1), rz) @ rotation_matrix((0, 1, 0), ry) @ rotation_matrix((1, 0, 0), rx)
        head = self.head
        sides = (["l", "r"] if side == "both" else [side]) if paired else [""]
        parts = []
        for sd in sides:
            names = [f"{stem}_{sd}" if sd else stem for stem in stems]
            idx = np.unique(np.concatenate([np.asarray(head.group(n)) for n in names]))
            members = head.positions[idx].astype(np.float64)
            centre = members.mean(axis=0)
            if with_skull and head.skull_positions is not None and len(head.skull_positions):
                skull = head.skull_positions.astype(np.float64)
                members = np.vstack([members, skull[np.unique(_nearest(skull, members))]])
            if about_eye:
                centre = np.asarray(head.anchors[f"eye_center_{sd}"], dtype=np.float64)
            if sd == "r":  # the mirror image of the left side's change
                parts.append((members, centre, MIRROR @ shift, MIRROR @ rot @ MIRROR))
            else:
                parts.append((members, centre, shift, rot))
        fade = self.falloff

        def field(p: np.ndarray) -> np.ndarray:
            out = p.copy()
            for members, centre, t, r in parts:
                d = np.linalg.norm(members[_nearest(members, p)] - p, axis=1)
                w = 1.0 - _smoothstep(d / fade)
                moved = ((p - centre) * s) @ r.T + centre + t
                out += w[:, None] * (moved - p)
            return out

        centres = {}
        if about_eye:
            for sd, (_, centre, t, _) in zip(sides, parts):
                centres[sd] = centre + t
        return field, centres

    def _apply(self, field: Field, *, bone: bool, eye_centres: dict[str, np.ndarray] | None = None,
               fixed: np.ndarray | None = None) -> None:
        """Move the head by `field`: skin and features always, the skull and muscle origins
        only for bone changes. Eyes move rigidly with their centres, unless the change is
        the eyes' own (`eye_centres` then says where their centres go)."""
        head = copy.deepcopy(self.head)
        p = head.positions.astype(np.float64)
        new = field(p)
        eye_moves: dict[str, np.ndarray] = {}
        for sd in ("l", "r"):
            centre = head.anchors.get(f"eye_center_{sd}")
            if centre is None:
                continue
            c = np.asarray(centre, dtype=np.float64)
            eye = [head.groups[g] for g in (f"eyeball_{sd}", f"lid_upper_{sd}", f"lid_lower_{sd}")
                   if g in head.groups]
            if eye_centres is not None:
                eye_moves[sd] = eye_centres.get(sd, c)
                continue
            moved = field(c[None])[0]
            if eye:
                idx = np.unique(np.concatenate(eye))
                new[idx] = p[idx] + (moved - c)
            eye_moves[sd] = moved
        if fixed is not None:
            new[fixed] = p[fixed]         # vertices this change must not move (an eyeball)
        head.positions = new.astype(np.float32)
        for name, point in list(head.anchors.items()):
            if name.startswith("lid_close"):
                continue  # closing angles, not points
            if name.startswith("eye_center_") and name[-1] in eye_moves:
                head.anchors[name] = eye_moves[name[-1]]
            elif bone:
                head.anchors[name] = field(np.asarray(point, dtype=np.float64)[None])[0]
        if bone and head.skull_positions is not None and len(head.skull_positions):
            head.skull_positions = field(head.skull_positions.astype(np.float64)).astype(np.float32)
        for m in head.muscles:
            m.insertion = field(np.asarray(m.insertion, dtype=np.float64)[None])[0]
            if bone:
                m.origin = field(np.asarray(m.origin, dtype=np.float64)[None])[0]
        self._undo.append(self.head)
        self.head = head
        self._pending = False             # a new change keeps one on trial


# ------------------------------------------------------------------ recipes
# A recipe is a TOML file of [[step]] tables, applied in order; each names one change:
#   skull_proportions = [sx, sy, sz]            (or one number)
#   skull_region = "middle", axis = "y", at = 0.5, to = 0.6
#   bone = "zygomatic", shift = [x, y, z], scale = s or [sx, sy, sz], rotate = [x, y, z], side = "both"
#   face_proportions = 1.2                       (or [fx, fy, fz])
#   keep = false beside skull_ or face_proportions: the change was tried and ignored
#   face_region = "lower", axis = "y", at = 0.5, to = 0.45
#   feature = "eyes", shift = [x, y, z], scale = s, side = "l"
RECIPE_KEYS = {
    "skull_proportions": {"keep"}, "face_proportions": {"keep"},
    "skull_region": {"axis", "at", "to"}, "face_region": {"axis", "at", "to"},
    "bone": {"shift", "scale", "rotate", "side"}, "feature": {"shift", "scale", "side"},
}


def read_recipe(path) -> list[dict]:
    """The steps of a conformation recipe file; a bad step names its file and line."""
    return read_recipe_file(path)[0]


def read_recipe_file(path) -> tuple[list[dict], list[dict]]:
    """The steps of a conformation recipe file and the photographs it was modelled against
    ([[photo]] tables, faces_core/construct/recipe_photos.py); a bad one names file and line.
    A recipe of photographs alone has no steps."""
    from pathlib import Path

    from faces_base.textfile import read_toml_file, toml_line

    from faces_base.errors import FileFormatError
    from faces_core.construct.recipe_photos import photo_tables

    path = Path(path)
    text, data = read_toml_file(path, "recipe file", not_found=f"{path}: no such recipe file")
    unknown = sorted(set(data) - {"step", "photo"})
    if unknown:
        raise FileFormatError(path, None, f"unknown top-level keys {', '.join(unknown)}; expected [[step]] "
                                          "(and [[photo]])")
    photos = photo_tables(path, text, data)
    steps = data.get("step", [] if photos else None)
    if not isinstance(steps, list) or not (steps or photos) or not all(isinstance(s, dict) for s in steps):
        raise FileFormatError(path, None, "expected [[step]] tables, one change each")
    for k, step in enumerate(steps):
        line = toml_line(text, table="step", nth=k)
        ops = [key for key in step if key in RECIPE_KEYS]
        if len(ops) != 1:
            raise FileFormatError(path, line, f"step {k + 1}: expected exactly one of "
                                              f"{', '.join(RECIPE_KEYS)}, found {', '.join(ops) or 'none'}")
        extra = set(step) - {ops[0]} - RECIPE_KEYS[ops[0]]
        if extra:
            raise FileFormatError(path, line, f"step {k + 1}: {ops[0]} does not take "
                                              f"{', '.join(sorted(extra))}")
        step["_line"] = line
    return steps, photos


def apply_recipe(conformer: Conformer, steps: list[dict], source: object = "recipe") -> None:
    """Apply recipe steps in order; a step the head cannot take names the file and line."""
    from faces_base.errors import FileFormatError

    for k, step in enumerate(steps):
        args = {key: value for key, value in step.items() if key != "_line"}
        try:
            keep = args.get("keep", True)
            if not isinstance(keep, bool):
                raise UserError(f"keep must be true or false, got {keep!r}")
            if "skull_proportions" in args:
                conformer.skull_proportions(args["skull_proportions"], keep=keep)
            elif "face_proportions" in args:
                conformer.face_proportions(args["face_proportions"], keep=keep)
            elif "skull_region" in args or "face_region" in args:
                which = "skull_region" if "skull_region" in args else "face_region"
                missing = {"axis", "at", "to"} - set(args)
                if missing:
                    raise UserError(f"{which} needs {', '.join(sorted(missing))}")
                getattr(conformer, which)(args[which], args["axis"], float(args["at"]), float(args["to"]))
            elif "bone" in args:
                name = args.pop("bone")
                conformer.bone(name, **args)
            else:
                name = args.pop("feature")
                conformer.feature(name, **args)
        except (UserError, TypeError, ValueError) as exc:
            raise FileFormatError(source, step.get("_line"), f"step {k + 1}: {exc}") from None
        if conformer.pending:
            conformer.ignore()            # a change the recipe says was tried and ignored


def _nearest(points: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Index of the nearest of `points` to each query (in blocks, to bound memory)."""
    pts = np.asarray(points, dtype=np.float64)
    norms = (pts * pts).sum(axis=1)
    chunk = max(1, 4_000_000 // max(len(pts), 1))
    out = np.empty(len(queries), dtype=np.int64)
    for start in range(0, len(queries), chunk):
        q = np.asarray(queries[start:start + chunk], dtype=np.float64)
        d = norms[None, :] - 2.0 * (q @ pts.T)        # |p|^2 - 2 q.p: same order as |q - p|^2
        out[start:start + chunk] = np.argmin(d, axis=1)
    return out


def _vector(value, what: str, default: float | None = None) -> np.ndarray:
    v = np.asarray(value, dtype=np.float64)
    if v.ndim == 0:
        v = np.full(3, float(v))
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise UserError(f"{what} needs one number or three (x, y, z), got {value!r}")
    return v


def _choice(value: str, options: tuple[str, ...], what: str) -> str:
    key = str(value).lower()
    if key not in options:
        raise UserError(f"unknown {what} {value!r}; expected one of {', '.join(options)}")
    return key
