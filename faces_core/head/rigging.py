"""Rigging: place the muscles on a head and weight its skin for the jaw and the neck.

Everything is found through the head's landmarks, anchors and vertex groups, so any head
that carries them can be rigged: the default head, an imported foreign face, a head after
conformation changes. Muscle anatomy and parameters are data (faces_core/data/muscles.toml),
the jaw and neck weighting parameters too (faces_core/data/rigging.toml).

    from faces_core.head.rigging import rig_head
    head = rig_head(build_default_head())   # muscles, 'domain.*' groups, 'jaw' and 'neck'
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from faces_core.geometry import vertex_normals
from faces_core.head.head import Head, Muscle
from faces_base.textfile import read_toml_file, toml_line
from faces_base.errors import FileFormatError, UserError
from faces_base.fields import FieldError, Number, is_number
from faces_core.data import DATA_DIR

DATA = DATA_DIR
MUSCLES_FILE = DATA / "muscles.toml"
RIGGING_FILE = DATA / "rigging.toml"

REQUIRED_LANDMARKS: tuple[str, ...] = (
    "inner_brow_l", "inner_brow_r", "outer_brow_l", "outer_brow_r",
    "upper_lid_mid_l", "upper_lid_mid_r", "lower_lid_mid_l", "lower_lid_mid_r",
    "eye_inner_l", "eye_inner_r", "eye_outer_l", "eye_outer_r",
    "nose_tip", "mouth_corner_l", "mouth_corner_r", "upper_lip_mid", "lower_lip_mid",
    "upper_lip_inner", "lower_lip_inner", "chin", "cheek_l", "cheek_r",
    "forehead_mid", "forehead_top", "jaw_angle_l", "jaw_angle_r",
)
REQUIRED_ANCHORS: tuple[str, ...] = ("jaw_pivot_l", "jaw_pivot_r")
LINEAR_KEYS = ("omega", "rs", "rf", "k", "c")
SPHINCTER_KEYS = ("lx", "ly", "k")
SHEET_KEYS = ("rf", "xt", "width", "k", "c")


@dataclass(frozen=True)
class FaceUnits:
    """Face-relative lengths, so muscle data fits a head of any size or conformation."""

    span: float    # distance between the centres of the two eye openings
    height: float  # forehead_mid to chin

    def offset(self, d: list[float] | tuple[float, ...]) -> np.ndarray:
        return np.array([d[0] * self.span, d[1] * self.height, d[2] * self.span])


def point_of(head: Head, name: str) -> np.ndarray:
    """Position of a landmark (a vertex) or an anchor (a point) by name."""
    if name in head.landmarks:
        return head.positions[head.landmarks[name]].astype(np.float64)
    if name in head.anchors:
        return np.asarray(head.anchors[name], dtype=np.float64)
    raise UserError(f"head {head.name!r} has no landmark or anchor {name!r}")


def eye_opening_centre(head: Head, side: str) -> np.ndarray:
    """Mean of the eye corners and lid-margin midpoints of one eye."""
    names = [f"eye_inner_{side}", f"eye_outer_{side}", f"upper_lid_mid_{side}", f"lower_lid_mid_{side}"]
    return np.mean([point_of(head, n) for n in names], axis=0)


def face_units(head: Head) -> FaceUnits:
    """The head's eye span and face height."""
    span = float(np.linalg.norm(eye_opening_centre(head, "l") - eye_opening_centre(head, "r")))
    height = float(np.linalg.norm(point_of(head, "forehead_mid") - point_of(head, "chin")))
    if span <= 0 or height <= 0:
        raise UserError(f"head {head.name!r}: eye corners or forehead/chin landmarks coincide")
    return FaceUnits(span, height)


def missing_landmarks(head: Head) -> list[str]:
    """Landmarks and anchors rigging needs that the head lacks."""
    return ([n for n in REQUIRED_LANDMARKS if n not in head.landmarks]
            + [n for n in REQUIRED_ANCHORS if n not in head.anchors])


def check_rigable(head: Head, source: object = None) -> None:
    """Raise a UserError naming every landmark or anchor the head lacks for rigging."""
    missing = missing_landmarks(head)
    if missing:
        where = f"{source}: " if source is not None else ""
        raise UserError(f"{where}head {head.name!r} cannot be rigged: missing landmarks/anchors: "
                        f"{', '.join(missing)}")


# ---------------------------------------------------------------- muscle data

def mirror_name(name: str) -> str:
    """Swap a trailing _l / _r (the other side's landmark)."""
    if name.endswith("_l"):
        return name[:-2] + "_r"
    if name.endswith("_r"):
        return name[:-2] + "_l"
    return name


KIND_KEYS = {"linear": LINEAR_KEYS, "sphincter": SPHINCTER_KEYS, "sheet": SHEET_KEYS}
RANGES = {  # the muscle parameters with bounds, each as faces_base.fields declares them
    "k": Number(0.0, 1.0, lo_open=True, noun="a spring constant"),
    "c": Number(0.0, 1.0, lo_open=True, noun="a fraction"),
    "omega": Number(0.0, 180.0, lo_open=True, hi_open=True, noun="an angle in degrees"),
    "xt": Number(0.0, 1.0, lo_open=True, noun="a fraction of rf"),
    "hole": Number(0.0, 0.5, lo_open=True, hi_open=True, noun="a fraction of the ellipse"),
}


def _point_problem(key: str, point: Any) -> str | None:
    if not isinstance(point, dict) or "at" not in point:
        return f"{key} must be a table with at = landmark or {{ landmark = weight, ... }}"
    at = point["at"]
    if not (isinstance(at, str) or (isinstance(at, dict) and at and all(is_number(w) for w in at.values())
                                    and sum(at.values()) > 0)):
        return f"{key}.at must be a landmark name or a table of landmark = weight (weights > 0 in all)"
    offset = point.get("offset", [0.0, 0.0, 0.0])
    if not (isinstance(offset, list) and len(offset) == 3 and all(is_number(v) for v in offset)):
        return f"{key}.offset must be [dx, dy, dz], got {offset!r}"
    if not is_number(point.get("depth", 0.0)):
        return f"{key}.depth must be a number of eye spans"
    return None


def _size_problem(key: str, value: Any) -> str | None:
    if is_number(value) and value > 0:
        return None
    if isinstance(value, dict) and isinstance(value.get("span"), list) and len(value["span"]) == 2 \
            and is_number(value.get("times")) and value["times"] > 0:
        return None
    return f"{key} must be a positive number of eye spans or {{ span = [a, b], times = f }}, got {value!r}"


def _spec_problem(spec: dict[str, Any], domains: dict[str, Any]) -> str | None:
    """What is wrong with one [[muscle]] table, or None."""
    kind = spec.get("kind")
    keys = KIND_KEYS.get(kind)
    if keys is None:
        return f"kind must be linear, sphincter or sheet, got {kind!r}"
    points = ("origin",) if kind == "sphincter" else ("origin", "insertion")
    for key in keys + points:
        if key not in spec:
            return f"missing {key!r} (a {kind} muscle needs {', '.join(keys + points)})"
    if spec.get("domain") not in domains:
        return f"domain must be one of {', '.join(sorted(domains))}, got {spec.get('domain')!r}"
    for key in points:
        problem = _point_problem(key, spec[key])
        if problem:
            return problem
    for key in ("lx", "ly", "width", "depth") if kind != "linear" else ():
        if key in spec and (problem := _size_problem(key, spec[key])):
            return problem
    for key, field in RANGES.items():
        if key in spec:
            try:
                field.check(spec[key])
            except FieldError as exc:
                return f"{key}: {exc}"
    if kind == "linear" and not (is_number(spec["rs"]) and is_number(spec["rf"]) and 0 < spec["rs"] < spec["rf"]):
        return f"expected 0 < rs < rf (in muscle lengths), got rs={spec['rs']!r}, rf={spec['rf']!r}"
    if kind == "sheet" and not (is_number(spec["rf"]) and spec["rf"] > 0):
        return f"rf must be a positive number of muscle lengths, got {spec['rf']!r}"
    if kind == "sphincter":
        axis, normal = spec.get("axis"), spec.get("normal")
        if not (isinstance(axis, list) and len(axis) == 2 and all(isinstance(a, str) for a in axis)):
            return "a sphincter needs axis = [from landmark, to landmark]"
        if not (isinstance(normal, list) and len(normal) == 3 and all(is_number(v) for v in normal)):
            return "a sphincter needs normal = [x, y, z]"
    for side in spec.get("sides", []):
        if side not in ("l", "r"):
            return f"sides must list 'l' and/or 'r', got {side!r}"
    return None


@dataclass(frozen=True)
class MuscleData:
    """muscles.toml read and checked: domains and muscle specs in order of application."""

    path: Path
    domains: dict[str, dict[str, list[str]]]
    specs: list[dict[str, Any]]
    lines: dict[str, int | None]


def read_muscle_data(path: str | Path = MUSCLES_FILE) -> MuscleData:
    """Read muscles.toml; every problem names the file, the line and what was expected."""
    path = Path(path)
    text, data = read_toml_file(path, "muscle file")
    domains = data.get("domain", {})
    specs = data.get("muscle", [])
    if not specs:
        raise FileFormatError(path, None, "expected [[muscle]] tables")
    for name, rule in domains.items():
        if rule.get("weight") not in (None, "jaw", "not_jaw"):
            raise FileFormatError(path, toml_line(text, table=f"domain.{name}"),
                                  f"domain {name!r}: weight must be \"jaw\" or \"not_jaw\", "
                                  f"got {rule.get('weight')!r}")
    lines: dict[str, int | None] = {}
    for spec in specs:
        name = spec.get("name")
        if not isinstance(name, str):
            raise FileFormatError(path, None, "every [[muscle]] needs name = \"...\"")
        line = lines[name] = toml_line(text, key="name", value=name)
        problem = _spec_problem(spec, domains)
        if problem:
            raise FileFormatError(path, line, f"muscle {name!r}: {problem}")
    return MuscleData(path, domains, specs, lines)


# ---------------------------------------------------------------- placing points

class SkinSurface:
    """The front of the skin as seen along -z: the height z at a point (x, y)."""

    def __init__(self, head: Head):
        skin = head.groups.get("skin")
        idx = np.arange(head.vertex_count) if skin is None or len(skin) == 0 else np.asarray(skin)
        normals = vertex_normals(head.positions, head.triangles)[idx]
        points = head.positions[idx[normals[:, 2] > 0.2]].astype(np.float64)
        t = np.asarray(head.triangles, dtype=np.int64)
        edge = float(np.median(np.linalg.norm(head.positions[t[:, 0]] - head.positions[t[:, 1]], axis=1))) \
            if len(t) else 0.0
        span = face_units(head).span
        self.points = points[_seen_from_front(points, max(FRONT_RADIUS * span, 1.5 * edge), FRONT_GAP * span)]

    def z_at(self, x: float, y: float) -> float:
        d = np.hypot(self.points[:, 0] - x, self.points[:, 1] - y)
        near = np.argsort(d)[:3]
        w = 1.0 / np.maximum(d[near], 1e-9)
        return float(np.sum(w * self.points[near, 2]) / np.sum(w))


# Skin hidden from the front: another skin point within FRONT_RADIUS (or 1.5 edges, on a
# coarse mesh) across lies more than FRONT_GAP in front of it (both in eye spans), as a
# mouth bag or a socket lining lies behind the face.
FRONT_RADIUS = 0.0225
FRONT_GAP = 0.22


def _seen_from_front(points: np.ndarray, radius: float, gap: float) -> np.ndarray:
    """(P,) bool: the points no other point within `radius` across lies `gap` in front of."""
    from scipy.spatial import cKDTree

    if len(points) == 0:
        return np.zeros(0, bool)
    near = cKDTree(points[:, :2]).query_ball_point(points[:, :2], radius)
    front = np.array([points[n, 2].max() for n in near])
    return front <= points[:, 2] + gap


def _flip(v: list[float] | tuple[float, ...], side: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64).copy()
    if side == "r":
        v[0] = -v[0]
    return v


def _name(n: str, side: str) -> str:
    return mirror_name(n) if side == "r" else n


def resolve_point(head: Head, spec: dict[str, Any], side: str, units: FaceUnits,
                  surface: SkinSurface) -> np.ndarray:
    """A muscle point from its landmark blend, face-unit offset, skin snap and depth."""
    at = spec["at"]
    blend = {at: 1.0} if isinstance(at, str) else dict(at)
    total = sum(float(w) for w in blend.values())
    p = sum(float(w) * point_of(head, _name(n, side)) for n, w in blend.items()) / total
    offset = _flip(spec.get("offset", [0.0, 0.0, 0.0]), side)
    p = p + units.offset(offset)
    snap = spec.get("snap", len(blend) > 1 or bool(offset[0] or offset[1]))
    if snap:
        p[2] = surface.z_at(p[0], p[1]) + offset[2] * units.span
    p[2] -= float(spec.get("depth", 0.0)) * units.span
    return p


def _size(head: Head, value: Any, side: str, units: FaceUnits) -> float:
    if isinstance(value, dict):
        a, b = (_name(n, side) for n in value["span"])
        return float(value["times"]) * float(np.linalg.norm(point_of(head, a) - point_of(head, b)))
    return float(value) * units.span


def place_muscle(head: Head, spec: dict[str, Any], side: str, units: FaceUnits,
                 surface: SkinSurface) -> Muscle:
    """One muscle of the data file on one side of this head."""
    kind = spec["kind"]
    name = f"{spec['name']}_{side}" if side else spec["name"]
    group = f"domain.{spec['domain']}"
    origin = resolve_point(head, spec["origin"], side, units, surface)
    if kind == "sphincter":
        normal = _flip(spec["normal"], side)
        normal /= np.linalg.norm(normal)
        a, b = (point_of(head, _name(n, side)) for n in spec["axis"])
        params: dict[str, Any] = {"k": float(spec["k"]), "axis": tuple(float(v) for v in (b - a)),
                                  "lx": _size(head, spec["lx"], side, units),
                                  "ly": _size(head, spec["ly"], side, units)}
        if "depth" in spec:
            params["depth"] = _size(head, spec["depth"], side, units)
        if "hole" in spec:
            params["hole"] = float(spec["hole"])
        return Muscle(name, "sphincter", origin, origin + normal, params, group, side)
    insertion = resolve_point(head, spec["insertion"], side, units, surface)
    length = float(np.linalg.norm(insertion - origin))
    if kind == "linear":
        params = {"omega": float(spec["omega"]), "rs": float(spec["rs"]) * length,
                  "rf": float(spec["rf"]) * length, "k": float(spec["k"]), "c": float(spec["c"])}
    else:
        params = {"rf": float(spec["rf"]) * length, "xt": float(spec["xt"]),
                  "width": _size(head, spec["width"], side, units), "k": float(spec["k"]),
                  "c": float(spec["c"])}
        if "lateral" in spec:
            params["lateral"] = tuple(float(v) for v in _flip(spec["lateral"], side))
            if "depth" in spec:
                params["depth"] = _size(head, spec["depth"], side, units)
    return Muscle(name, kind, origin, insertion, params, group, side)


def place_muscles(head: Head, data: MuscleData | None = None) -> list[Muscle]:
    """All muscles of the data file on this head, in their order of application."""
    data = data or read_muscle_data()
    units = face_units(head)
    surface = SkinSurface(head)
    muscles = []
    for spec in data.specs:
        for side in spec.get("sides", [""]):
            try:
                muscles.append(place_muscle(head, spec, side, units, surface))
            except UserError as exc:
                line = data.lines.get(spec["name"])
                raise FileFormatError(data.path, line, f"muscle {spec['name']!r}: {exc}") from None
    return muscles


def domain_weights(jaw: np.ndarray, data: MuscleData | None = None) -> dict[str, np.ndarray]:
    """Soft domains ('domain.<name>' weights) from the jaw weight, for domains that ask."""
    data = data or read_muscle_data()
    out = {}
    for name, rule in data.domains.items():
        kind = rule.get("weight")
        if kind == "jaw":
            out[f"domain.{name}"] = np.asarray(jaw, dtype=np.float32).copy()
        elif kind == "not_jaw":
            out[f"domain.{name}"] = (1.0 - np.asarray(jaw, dtype=np.float32)).astype(np.float32)
    return out


def domain_groups(head: Head, data: MuscleData | None = None) -> dict[str, np.ndarray]:
    """The 'domain.<name>' vertex groups: include minus exclude, from the head's groups."""
    data = data or read_muscle_data()
    out = {}
    empty = np.zeros(0, dtype=np.int32)
    for name, rule in data.domains.items():
        inc = np.unique(np.concatenate([head.groups.get(g, empty) for g in rule.get("include", [])] + [empty]))
        exc = np.concatenate([head.groups.get(g, empty) for g in rule.get("exclude", [])] + [empty])
        out[f"domain.{name}"] = np.setdiff1d(inc, exc).astype(np.int32)
    return out


# ---------------------------------------------------------------- jaw and neck

def smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _rigging_params(path: Path = RIGGING_FILE) -> dict[str, Any]:
    return read_toml_file(Path(path), "rigging settings")[1]


def jaw_weights(head: Head, params: dict[str, Any] | None = None) -> np.ndarray:
    """How much each vertex follows the mandible's rotation (float32 in [0, 1]).

    1 below the plane through the temporomandibular axis and the lip line, 0 above it,
    with a smooth band that is narrow mid-mouth, wider at the corners and wider still
    across the cheek; mid-mouth the lower lip follows fully and the upper lip not at all,
    towards the corners both blend into the band; the weight fades out under the
    mandible's border, behind its back edge and up to the joints' height (the skull).
    Lower teeth follow fully, upper teeth not; the tongue from fully at its tip to not at
    all at its root.
    """
    prm = params or _rigging_params()["jaw"]
    units = face_units(head)
    p = head.positions.astype(np.float64)
    piv_l, piv_r = point_of(head, "jaw_pivot_l"), point_of(head, "jaw_pivot_r")
    pivot = 0.5 * (piv_l + piv_r)
    axis = (piv_l - piv_r) / np.linalg.norm(piv_l - piv_r)
    corners = [point_of(head, "mouth_corner_l"), point_of(head, "mouth_corner_r")]
    split = 0.5 * (point_of(head, "upper_lip_inner") + point_of(head, "lower_lip_inner"))
    lip_line = (split + corners[0] + corners[1]) / 3.0
    n = np.cross(axis, lip_line - pivot)
    n /= np.linalg.norm(n)
    if n[1] < 0:
        n = -n
    above = (p - pivot) @ n
    mouth_x = 0.5 * (corners[0][0] + corners[1][0])
    half_width = 0.5 * abs(corners[0][0] - corners[1][0])
    across = np.abs(p[:, 0] - mouth_x) / half_width          # 0 mid-mouth, 1 at the corners
    beyond = np.maximum(across - 1.0, 0.0) * half_width
    corner = smoothstep((across - float(prm["corner_start"])) / (1.0 - float(prm["corner_start"])))
    band = (float(prm["band"]) + float(prm["corner_band"]) * corner
            + float(prm["band_widening"]) * beyond / units.span) * units.span
    # the lips keep to their side of the lip line, fully in mid-mouth and less towards
    # the corners, where both lips meet the band's middle and the weight is continuous
    empty = np.zeros(0, dtype=np.int64)
    upper = np.asarray(head.groups.get("lip_upper", empty))
    lower = np.asarray(head.groups.get("lip_lower", empty))
    keep_out = band * (1.0 - corner)
    side = above.copy()
    side[upper] = np.maximum(above[upper], keep_out[upper])
    side[lower] = np.minimum(above[lower], -keep_out[lower])
    w = smoothstep((band - side) / (2.0 * band))
    chin, ja_l, ja_r = point_of(head, "chin"), point_of(head, "jaw_angle_l"), point_of(head, "jaw_angle_r")
    border = np.cross(ja_l - chin, ja_r - chin)
    border /= np.linalg.norm(border)
    if border[1] < 0:
        border = -border
    below_border = -((p - chin) @ border) - float(prm["border_drop"]) * units.span
    w *= 1.0 - smoothstep(below_border / (float(prm["under_chin"]) * units.span))
    back_edge = min(pivot[2], ja_l[2], ja_r[2])
    behind = back_edge - p[:, 2]
    w *= 1.0 - smoothstep(behind / (float(prm["behind_jaw"]) * units.span))
    # from the joints up is the skull, which never follows the mandible
    w *= 1.0 - smoothstep((p[:, 1] - pivot[1]) / (float(prm["above_joint"]) * units.span) + 1.0)
    # a head hinged at its joints may ask its lower lip to follow more (weight
    # 'lip_lower_jaw', from the import), so the lip keeps in front of the lower teeth
    if "lip_lower_jaw" in head.weights:
        w = np.maximum(w, head.weights["lip_lower_jaw"])
    w[np.intersect1d(upper, lower)] = 0.5
    w[np.asarray(head.groups.get("teeth_upper", empty))] = 0.0
    w[np.asarray(head.groups.get("teeth_lower", empty))] = 1.0
    # the tongue rides the mandible from its tip and stays at its root (on the hyoid,
    # behind the joints' turn, where following the jaw would lift it into the mouth)
    tongue = np.asarray(head.groups.get("tongue", empty))
    if len(tongue):
        z = p[tongue, 2]
        w[tongue] = smoothstep((z - z.min()) / max(float(np.ptp(z)), 1e-9))
    # a mesh's own mouth inside (its lips rolling into a mouth bag) brings its own split:
    # the floor follows the mandible, the roof stays (weight 'mouth_jaw', from the import)
    bag = np.asarray(head.groups.get("mouth_inside", empty))
    if len(bag) and "mouth_jaw" in head.weights:
        w[bag] = head.weights["mouth_jaw"][bag]
    return w.astype(np.float32)


def neck_weights(head: Head) -> np.ndarray:
    """How much each vertex follows the head's turn, nod and tilt (float32 in [0, 1]).

    0 on the lower neck row, 1 on the upper row and everything above it, smooth along the
    neck; the rows' heights are taken at each vertex's angle round the neck so slanted
    rows work. A head without neck rows follows everywhere (1).
    """
    lower = head.groups.get("neck_lower")
    upper = head.groups.get("neck_upper")
    n = head.vertex_count
    if lower is None or upper is None or len(lower) == 0 or len(upper) == 0:
        return np.ones(n, dtype=np.float32)
    p = head.positions.astype(np.float64)
    centre = p[np.concatenate([lower, upper])].mean(axis=0)

    ang = np.arctan2(p[:, 0] - centre[0], p[:, 2] - centre[2])

    def row_height(row: np.ndarray) -> np.ndarray:
        """The height of the row's vertex nearest in angle round the neck, for every vertex."""
        order = np.argsort(ang[row], kind="stable")
        ring = ang[row][order]
        heights = p[row, 1][order]
        wrapped = np.concatenate([ring[-1:] - 2 * np.pi, ring, ring[:1] + 2 * np.pi])
        wrapped_h = np.concatenate([heights[-1:], heights, heights[:1]])
        after = np.clip(np.searchsorted(wrapped, ang), 1, len(wrapped) - 1)
        before = after - 1
        nearer = np.where(ang - wrapped[before] <= wrapped[after] - ang, before, after)
        return wrapped_h[nearer]

    y_lo, y_hi = row_height(np.asarray(lower)), row_height(np.asarray(upper))
    t = (p[:, 1] - y_lo) / np.maximum(y_hi - y_lo, 1e-9)
    w = smoothstep(t)
    w[np.asarray(lower)] = 0.0
    w[np.asarray(upper)] = 1.0
    return w.astype(np.float32)


# ---------------------------------------------------------------- rig

def rig_head(head: Head, muscles_path: str | Path | None = None) -> Head:
    """A rigged copy of `head`: muscles placed, 'domain.*' groups, 'jaw' and 'neck' weights.

    Needs the landmarks in REQUIRED_LANDMARKS and the jaw pivot anchors; a missing one
    raises a UserError naming all that are missing.
    """
    check_rigable(head)
    data = read_muscle_data(muscles_path or MUSCLES_FILE)
    out = copy.deepcopy(head)
    out.groups.update(domain_groups(out, data))
    out.muscles = place_muscles(out, data)
    out.weights["neck"] = neck_weights(out)
    # the jaw fades out down the neck (where the head's turn has faded to half, and below)
    out.weights["jaw"] = (jaw_weights(out) * smoothstep(2.0 * out.weights["neck"])).astype(np.float32)
    out.weights.update(domain_weights(out.weights["jaw"], data))
    return out
