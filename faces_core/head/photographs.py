"""Digitised photographs -> a 3D half face -> a mirrored head [SPEC 11, thesis 3.3.3].

A mesh drawn on the subject (the thesis used a theatre mask) is photographed from the
front and from the side; its numbered points are clicked on each photograph laid on the
tablet (devices.digitiser). A `View` is one digitised photograph: the two frame corners
(the bounding box of the half face in that photograph) and the numbered points, in
tablet counts. Views are saved as plain text::

    # faces digitised view 1
    VIEW front
    ANGLE 0                   # degrees about the vertical axis: 0 front, 90 side
    H_RANGE 0 0.5             # model coordinate across the photo at frame corner 1 and 2
    V_RANGE 0.5 -0.5          # model y down the photo at frame corner 1 and 2
    FRAME 1170 585 3510 5265  # the two frame corners, tablet counts
    POINT 1 1755 1170         # point number, tablet counts
    HIDDEN 2                  # point 2 cannot be seen in this photograph

The horizontal model coordinate of a view at angle a is ``h = x cos a + z sin a``: x for
the front (frame corner 1 on the symmetry line, corner 2 at the outer edge of the half
face: H_RANGE 0 0.5), z for the side (corner 1 at the front of the face, corner 2 at the
back of the head: H_RANGE 0.5 -0.5).

Two views at angles differing by more than 15 and less than 165 degrees fix x and z;
y is seen twice, so the two heights are averaged and any disagreement beyond the
tolerance is reported. A point hidden in one view gets a best estimate: its depth in
the view that sees it is interpolated from the nearest points seen in both (inverse
distance in that photograph). With a camera distance the perspective of the
photographs is corrected: photograph coordinates shrink by D / (D - depth) towards the
frame, so the solution is refined a few times with each point's depth.

The half face is then mirrored about the symmetry plane x = 0 (points on the plane are
shared), and the facets of the drawn mesh are copied with their winding reversed. The
facets file lists, thesis style, one facet a line: its number of points, then the point
numbers (``/* ... */`` comments free)::

    /* the half mesh drawn on the mask */
    3 1 2 3
    4 2 5 6 3
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from faces_base.errors import FileFormatError, UserError
from faces_base.textfile import read_text_file, write_text_atomic
from faces_core.head.head import MATERIALS, Head

MAGIC = "# faces digitised view 1"

Point = tuple[float, float]
#: the two frame corners of a photograph, tablet counts
Frame = tuple[Point, Point]


def default_h_range(angle: float) -> tuple[float, float]:
    """The usual horizontal model range of a view: the front's half face, the side's depth."""
    a = angle % 360
    if math.isclose(a, 0.0, abs_tol=1e-9):
        return (0.0, 0.5)
    if math.isclose(a, 90.0, abs_tol=1e-9):
        return (0.5, -0.5)
    raise UserError(f"a view at {angle:g} degrees needs its horizontal range (H_RANGE / --h-range): "
                    "the model coordinate x*cos(a) + z*sin(a) at the two frame corners")


def photo_to_model(point: Point, frame: Frame, h_range: tuple[float, float],
                   v_range: tuple[float, float]) -> tuple[float, float]:
    """A point on a photograph (tablet counts) in model coordinates (h, y): linear between the
    frame corners, which sit at `h_range` across and `v_range` down."""
    (ax, ay), (bx, by) = frame
    u = (point[0] - ax) / (bx - ax)
    v = (point[1] - ay) / (by - ay)
    h0, h1 = h_range
    v0, v1 = v_range
    return h0 + u * (h1 - h0), v0 + v * (v1 - v0)


def carry(point: Point, old: Frame, new: Frame) -> Point:
    """A point within frame `old` as it is within frame `new`: linear between the frame
    corners, across and down."""
    return (new[0][0] + (point[0] - old[0][0]) * (new[1][0] - new[0][0]) / (old[1][0] - old[0][0]),
            new[0][1] + (point[1] - old[0][1]) * (new[1][1] - new[0][1]) / (old[1][1] - old[0][1]))


def reframe(points: dict[int, Point | None], old: Frame, new: Frame) -> dict[int, Point | None]:
    """Points clicked within frame `old` as they are within frame `new`: the same two frame
    corners clicked again in other units (the photograph's pixels, another tablet), so each
    point keeps its model coordinates (hidden points stay hidden)."""
    return {n: (None if p is None else carry(p, old, new)) for n, p in points.items()}


@dataclass
class View:
    """One digitised photograph: its angle, its frame, and its numbered points (None: hidden)."""

    name: str
    angle: float = 0.0
    h_range: tuple[float, float] | None = None
    v_range: tuple[float, float] = (0.5, -0.5)
    frame: Frame | None = None
    points: dict[int, Point | None] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.h_range is None:
            self.h_range = default_h_range(self.angle)

    def to_model(self, point: Point) -> tuple[float, float]:
        """Photograph (tablet counts) -> model (horizontal coordinate of this view, y)."""
        if self.frame is None:
            raise UserError(f"view {self.name}: no frame yet (the first two points set it)")
        return photo_to_model(point, self.frame, self.h_range, self.v_range)  # type: ignore[arg-type]

    def model_points(self) -> dict[int, tuple[float, float] | None]:
        """Every point in model coordinates (None where hidden)."""
        return {i: (None if p is None else self.to_model(p)) for i, p in sorted(self.points.items())}


def view_text(view: View) -> str:
    """The view file text (see the module docstring)."""
    h0, h1 = view.h_range  # type: ignore[misc]
    lines = [MAGIC, f"VIEW {view.name}", f"ANGLE {view.angle:g}", f"H_RANGE {h0!r} {h1!r}",
             f"V_RANGE {view.v_range[0]!r} {view.v_range[1]!r}"]
    if view.frame is not None:
        (ax, ay), (bx, by) = view.frame
        lines.append(f"FRAME {ax:g} {ay:g} {bx:g} {by:g}")
    for number, point in sorted(view.points.items()):
        lines.append(f"HIDDEN {number}" if point is None else f"POINT {number} {point[0]:g} {point[1]:g}")
    return "\n".join(lines) + "\n"


def write_view(view: View, path: str | Path) -> None:
    """Save a view, replacing the file only when it is complete."""
    write_text_atomic(Path(path), view_text(view), "view file")


def _numbers(path: Path, line: int, words: list[str], count: int, what: str) -> list[float]:
    if len(words) != count:
        raise FileFormatError(path, line, f"expected {what}")
    try:
        values = [float(w) for w in words]
    except ValueError:
        raise FileFormatError(path, line, f"expected {what} (numbers)") from None
    if not all(math.isfinite(v) for v in values):
        raise FileFormatError(path, line, f"expected {what} (finite numbers)")
    return values


def _point_number(path: Path, line: int, word: str) -> int:
    if not word.isdigit() or int(word) < 1:
        raise FileFormatError(path, line, f"expected a point number (1, 2, ...), found {word!r}")
    return int(word)


def read_view(path: str | Path) -> View:
    """Read a view file; errors name the file and line."""
    path = Path(path)
    lines = read_text_file(path, "view file").splitlines()
    if not lines or lines[0].strip() != MAGIC:
        raise FileFormatError(path, 1, f"expected the header line {MAGIC!r}")
    name, angle, h_range, v_range, frame = None, 0.0, None, (0.5, -0.5), None
    points: dict[int, Point | None] = {}
    for number, raw in enumerate(lines[1:], start=2):
        text = raw.split("#", 1)[0].strip()
        if not text:
            continue
        keyword, *words = text.split()
        keyword = keyword.upper()
        if keyword == "VIEW":
            if len(words) != 1:
                raise FileFormatError(path, number, "expected 'VIEW NAME' (one word)")
            name = words[0]
        elif keyword == "ANGLE":
            angle = _numbers(path, number, words, 1, "'ANGLE DEGREES'")[0]
        elif keyword == "H_RANGE":
            h_range = tuple(_numbers(path, number, words, 2, "'H_RANGE AT_CORNER_1 AT_CORNER_2'"))
        elif keyword == "V_RANGE":
            v_range = tuple(_numbers(path, number, words, 2, "'V_RANGE AT_CORNER_1 AT_CORNER_2'"))
        elif keyword == "FRAME":
            ax, ay, bx, by = _numbers(path, number, words, 4, "'FRAME X1 Y1 X2 Y2'")
            if ax == bx or ay == by:
                raise FileFormatError(path, number, "the frame corners must differ across and down")
            frame = ((ax, ay), (bx, by))
        elif keyword in ("POINT", "HIDDEN"):
            if not words:
                raise FileFormatError(path, number, f"expected '{keyword} NUMBER ...'")
            index = _point_number(path, number, words[0])
            if index in points:
                raise FileFormatError(path, number, f"point {index} given twice")
            if keyword == "POINT":
                x, y = _numbers(path, number, words[1:], 2, "'POINT NUMBER X Y'")
                points[index] = (x, y)
            else:
                if len(words) != 1:
                    raise FileFormatError(path, number, "expected 'HIDDEN NUMBER'")
                points[index] = None
        else:
            raise FileFormatError(path, number, f"unknown keyword {keyword!r}; expected VIEW, ANGLE, H_RANGE, "
                                  "V_RANGE, FRAME, POINT or HIDDEN")
    if name is None:
        raise FileFormatError(path, None, "no 'VIEW NAME' line")
    if frame is None and points:
        raise FileFormatError(path, None, "points but no FRAME line")
    try:
        return View(name, angle, h_range, v_range, frame, points)  # type: ignore[arg-type]
    except UserError as exc:
        raise FileFormatError(path, None, str(exc)) from None


# -- merging two views -------------------------------------------------------------

MIN_SEPARATION = 15.0
NEIGHBOURS = 4
PERSPECTIVE_ITERATIONS = 8
#: model units beyond which a digitised point is a mistake (the head fits in [-0.5, 0.5])
FAR = 10.0


@dataclass
class HalfFace:
    """Merged 3D points of the half face, by point number, and what the merge had to say."""

    points: dict[int, np.ndarray]
    #: (point, y in view a, y in view b) where the two heights differ by more than the tolerance
    disagreements: list[tuple[int, float, float]] = field(default_factory=list)
    #: points hidden in one view, whose missing coordinate was estimated
    estimated: list[int] = field(default_factory=list)


def _direction(angle: float) -> tuple[float, float]:
    a = math.radians(angle)
    return math.cos(a), math.sin(a)


def merge_views(a: View, b: View, *, tolerance: float = 0.02, camera_distance: float | None = None) -> HalfFace:
    """Merge two views point by point into 3D (see the module docstring)."""
    separation = abs((a.angle - b.angle + 180.0) % 360.0 - 180.0)
    if not MIN_SEPARATION < separation < 180.0 - MIN_SEPARATION:
        raise UserError(f"views {a.name} ({a.angle:g} deg) and {b.name} ({b.angle:g} deg) differ by "
                        f"{separation:g} degrees; they must differ by more than {MIN_SEPARATION:g} and "
                        f"less than {180 - MIN_SEPARATION:g}")
    if camera_distance is not None and camera_distance <= 0.5:
        raise UserError(f"camera distance {camera_distance:g} must be beyond the head (more than 0.5)")
    pa, pb = a.model_points(), b.model_points()
    numbers = sorted(set(pa) | set(pb))
    missing = [n for n in numbers if n not in pa or n not in pb]
    if missing:
        raise UserError("every point must be in both views (clicked, or marked hidden); missing: "
                        + ", ".join(f"{n} (not in {a.name if n not in pa else b.name})" for n in missing))
    lost = [n for n in numbers if pa[n] is None and pb[n] is None]
    if lost:
        raise UserError(f"points hidden in both views cannot be placed: {', '.join(map(str, lost))}")
    da, db = _direction(a.angle), _direction(b.angle)
    system = np.array([da, db])
    both = [n for n in numbers if pa[n] is not None and pb[n] is not None]
    if not both and len(numbers) > 0:
        raise UserError("no point is seen in both views, so nothing fixes the depth")

    def solve(scale_a: dict[int, float], scale_b: dict[int, float]) -> dict[int, np.ndarray]:
        out: dict[int, np.ndarray] = {}
        for n in both:
            (ha, va), (hb, vb) = pa[n], pb[n]
            ha, va = ha * scale_a.get(n, 1.0), va * scale_a.get(n, 1.0)
            hb, vb = hb * scale_b.get(n, 1.0), vb * scale_b.get(n, 1.0)
            x, z = np.linalg.solve(system, [ha, hb])
            out[n] = np.array([x, (va + vb) / 2.0, z])
        for n in numbers:
            if n in out:
                continue
            seen, view, scale = (pa[n], a, scale_a) if pa[n] is not None else (pb[n], b, scale_b)
            h, v = seen[0] * scale.get(n, 1.0), seen[1] * scale.get(n, 1.0)
            out[n] = _estimate(h, v, view, out, both, pa if view is a else pb)
        return out

    scale_a: dict[int, float] = {}
    scale_b: dict[int, float] = {}
    points = solve(scale_a, scale_b)
    if camera_distance is not None:
        for _ in range(PERSPECTIVE_ITERATIONS):
            scale_a = {n: (camera_distance - _depth(p, a.angle)) / camera_distance for n, p in points.items()}
            scale_b = {n: (camera_distance - _depth(p, b.angle)) / camera_distance for n, p in points.items()}
            points = solve(scale_a, scale_b)
    half = HalfFace(points)
    for n in both:
        ya, yb = pa[n][1] * scale_a.get(n, 1.0), pb[n][1] * scale_b.get(n, 1.0)
        if abs(ya - yb) > tolerance:
            half.disagreements.append((n, ya, yb))
    half.estimated = [n for n in numbers if n not in both]
    return half


def _depth(p: np.ndarray, angle: float) -> float:
    """How far a point is towards the camera of a view at `angle`."""
    c, s = _direction(angle)
    return float(-p[0] * s + p[2] * c)


def _estimate(h: float, v: float, view: View, placed: dict[int, np.ndarray], both: list[int],
              seen: dict) -> np.ndarray:
    """A point seen only in `view`: its depth interpolated from the nearest points seen in both."""
    c, s = _direction(view.angle)
    distances = []
    for n in both:
        hn, vn = seen[n]
        distances.append((math.hypot(hn - h, vn - v), n))
    distances.sort()
    weights, depths = [], []
    for d, n in distances[:NEIGHBOURS]:
        if d < 1e-12:
            weights, depths = [1.0], [_depth(placed[n], view.angle)]
            break
        weights.append(1.0 / d)
        depths.append(_depth(placed[n], view.angle))
    depth = float(np.average(depths, weights=weights))
    # h = x c + z s and depth = -x s + z c, a rotation: invert it
    return np.array([h * c - depth * s, v, h * s + depth * c])


def read_facets(path: str | Path) -> list[list[int]]:
    """Facets by point number, one a line: COUNT I1 .. In (``/* */`` comments free)."""
    path = Path(path)
    text = read_text_file(path, "facets file")
    # blank out comments, keeping line numbers
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    if "/*" in text:
        raise FileFormatError(path, text[:text.index("/*")].count("\n") + 1, "comment '/*' is never closed")
    facets = []
    for number, line in enumerate(text.splitlines(), start=1):
        words = line.split()
        if not words:
            continue
        if not all(w.isdigit() for w in words):
            raise FileFormatError(path, number, "expected whole numbers: COUNT then that many point numbers")
        count, *indices = (int(w) for w in words)
        if count < 3 or len(indices) != count:
            raise FileFormatError(path, number, f"a facet needs at least 3 points and COUNT ({count}) "
                                  f"point numbers after it; found {len(indices)}")
        if len(set(indices)) != len(indices) or min(indices) < 1:
            raise FileFormatError(path, number, "a facet's point numbers must be distinct, from 1")
        facets.append(indices)
    if not facets:
        raise FileFormatError(path, None, "no facets")
    return facets


def mirror_half_face(half: HalfFace, facets: list[list[int]], *, plane_tolerance: float = 1e-3
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The whole face: the half and its mirror image about x = 0, as (positions, triangles).

    Points within `plane_tolerance` of the plane are put on it and shared by both halves;
    polygons are split into fans; mirrored facets have their winding reversed.
    """
    unknown = sorted({i for f in facets for i in f if i not in half.points})
    if unknown:
        raise UserError("facets use points that were not digitised: " + ", ".join(map(str, unknown)))
    for number, point in sorted(half.points.items()):
        if not np.all(np.abs(point) <= FAR):  # also catches what is not finite
            raise UserError(f"point {number} comes out at ({', '.join(f'{c:.3g}' for c in point)}), far "
                            f"outside the head (beyond {FAR:g} model units): check its clicks and the "
                            "frame corners in both views")
    numbers = sorted(half.points)
    row = {n: k for k, n in enumerate(numbers)}
    positions = [half.points[n].astype(float).copy() for n in numbers]
    mirror_row = {}
    for n in numbers:
        p = positions[row[n]]
        if abs(p[0]) <= plane_tolerance:
            p[0] = 0.0
            mirror_row[n] = row[n]
        else:
            mirror_row[n] = len(positions)
            positions.append(np.array([-p[0], p[1], p[2]]))
    triangles = []
    for f in facets:
        for k in range(1, len(f) - 1):
            triangles.append((row[f[0]], row[f[k]], row[f[k + 1]]))
            triangles.append((mirror_row[f[0]], mirror_row[f[k + 1]], mirror_row[f[k]]))
    return np.array(positions, dtype=np.float32), np.array(triangles, dtype=np.int32)


def build_head(name: str, half: HalfFace, facets: list[list[int]], *, plane_tolerance: float = 1e-3) -> Head:
    """A Head of the mirrored face (every vertex skin), ready to save as .pts or .head."""
    positions, triangles = mirror_half_face(half, facets, plane_tolerance=plane_tolerance)
    n = len(positions)
    return Head(name=name, positions=positions, triangles=triangles,
                groups={"skin": np.arange(n, dtype=np.int32)},
                vertex_material=np.zeros(n, dtype=np.int16), material_names=MATERIALS)
