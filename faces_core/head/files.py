"""Reading and writing heads; the format follows the file's suffix.

`.head` -- the project's own plain-text format, lossless: everything a `Head` carries.
    One statement per line, keyword first; blank lines and lines starting with `#` are
    free. Floats are written in their shortest exact form, so a file read back gives the
    same numbers bit for bit. In order:

        FACES_HEAD 1
        NAME <the rest of the line>
        ELASTICITY <E>
        MATERIALS <name> <name> ...            (the material index order)
        VERTICES <N>                            then N lines: x y z
        TRIANGLES <M>                           then M lines: a b c   (0-based)
        VERTEX_MATERIAL <N>                     then N material indices, any number a line
        GROUP <name> <count>                    then <count> vertex indices (0-based)
        LANDMARK <name> <vertex>
        ANCHOR <name> <x> <y> <z>
        JAW_SCALE <action> <scale>              (times the AU table's jaw turn for that unit)
        WEIGHT <name> <N>                       then N floats, any number a line
        MUSCLE <name> <kind> <side or -> <group>
          ORIGIN <x> <y> <z>
          INSERTION <x> <y> <z>
          PARAM <key> <value>                   (or three values for a 3-float parameter)
        END_MUSCLE
        SKULL_VERTICES <S>                      then S lines: x y z
        SKULL_TRIANGLES <T>                     then T lines: a b c
        END

    GROUP, LANDMARK, ANCHOR, JAW_SCALE, WEIGHT and MUSCLE blocks repeat; muscles keep their order
    (the order they are applied in). Names are single words (no spaces).

`.pts` -- the thesis's head data file [SPEC 2]: a list of points (index x y z), then
    per facet its number of points followed by their indices. `/* ... */` comments are
    free. Written with count lines, `POINTS <n>` before the points and `FACETS <m>` before
    the facets; on reading these are optional (a bare count line is accepted too), point
    indices may start anywhere, and facets of more than three points are split into a fan
    of triangles. Only geometry travels in this format.

`.obj` -- Wavefront OBJ: `v` and `f` statements (f accepts `i`, `i/t`, `i//n`, `i/t/n`
    and negative, relative indices; polygons are split into fans); texture, normal,
    group, object, smoothing and material statements are read past. Only geometry.

Heads read from `.pts` or `.obj` have every vertex in group `skin`, of material skin.
Bad files raise FileFormatError naming the file, the line and what was expected. Writes
go to a temporary file beside the target, renamed into place when complete.
"""
from __future__ import annotations

import os
import re
from pathlib import Path
from collections.abc import Callable

import numpy as np

from faces_core.head.head import MATERIALS, Head, Muscle
from faces_base.textfile import read_text_file, write_text_atomic
from faces_base.errors import FileFormatError, UserError

SUFFIXES = (".head", ".pts", ".obj")
MUSCLE_KINDS = ("linear", "sphincter", "sheet")
PER_LINE = 16


def read_head(path: str | os.PathLike) -> Head:
    """Read a head from a `.head`, `.pts` or `.obj` file."""
    path = Path(path)
    reader = {".head": _read_head_text, ".pts": _read_pts, ".obj": _read_obj}.get(path.suffix.lower())
    if reader is None:
        raise UserError(f"{path}: unknown head file type {path.suffix!r}; expected one of "
                        f"{', '.join(SUFFIXES)}")
    text = read_text_file(path, "head file", not_found=f"{path}: no such head file")
    return reader(path, text)


def write_head(head: Head, path: str | os.PathLike) -> None:
    """Write a head; the suffix chooses the format. Replaces the file only when complete."""
    path = Path(path)
    writer = {".head": _head_text, ".pts": _pts_text, ".obj": _obj_text}.get(path.suffix.lower())
    if writer is None:
        raise UserError(f"{path}: unknown head file type {path.suffix!r}; expected one of "
                        f"{', '.join(SUFFIXES)}")
    write_text_atomic(path, writer(head), "head file")


# ----------------------------------------------------------------------------- numbers

def _f32(values: np.ndarray) -> list[str]:
    """Shortest decimal forms that read back as the same float32."""
    return [np.format_float_positional(v, unique=True, trim="-")
            for v in np.asarray(values, dtype=np.float32).ravel()]


def _f64(values) -> list[str]:
    return [repr(float(v)) for v in np.asarray(values, dtype=np.float64).ravel()]


def _check_name(kind: str, name: str) -> str:
    if not name or any(ch.isspace() for ch in name):
        raise UserError(f"{kind} name {name!r} cannot be written to a head file: names are single words")
    return name


# --------------------------------------------------------------------------- .head write

def _head_text(head: Head) -> str:
    if "\n" in head.name or "\r" in head.name:
        raise UserError(f"head name {head.name!r} cannot be written: it must fit on one line")
    out: list[str] = ["FACES_HEAD 1", f"NAME {head.name}".rstrip(),
                      f"ELASTICITY {_f64([head.elasticity])[0]}",
                      "MATERIALS " + " ".join(_check_name("material", m) for m in head.material_names)]

    def rows(values: np.ndarray, fmt: Callable) -> None:
        for row in np.asarray(values).reshape(len(values), -1):
            out.append(" ".join(fmt(row)))

    def flat(values: np.ndarray, fmt: Callable) -> None:
        items = fmt(values)
        for k in range(0, len(items), PER_LINE):
            out.append(" ".join(items[k:k + PER_LINE]))

    def ints(v) -> list[str]:
        return [str(int(i)) for i in np.asarray(v).ravel()]

    out.append(f"VERTICES {head.vertex_count}")
    rows(head.positions, _f32)
    out.append(f"TRIANGLES {len(head.triangles)}")
    rows(head.triangles, ints)
    if head.vertex_material is not None:
        out.append(f"VERTEX_MATERIAL {len(head.vertex_material)}")
        flat(head.vertex_material, ints)
    for name, idx in head.groups.items():
        out.append(f"GROUP {_check_name('group', name)} {len(idx)}")
        flat(idx, ints)
    for name, i in head.landmarks.items():
        out.append(f"LANDMARK {_check_name('landmark', name)} {int(i)}")
    for name, point in head.anchors.items():
        out.append(f"ANCHOR {_check_name('anchor', name)} " + " ".join(_f64(point)))
    for action, scale in head.jaw_scale.items():
        out.append(f"JAW_SCALE {_check_name('action', action)} {_f64([scale])[0]}")
    for name, w in head.weights.items():
        out.append(f"WEIGHT {_check_name('weight', name)} {len(w)}")
        flat(w, _f32)
    for m in head.muscles:
        out.append(f"MUSCLE {_check_name('muscle', m.name)} {m.kind} {m.side or '-'} "
                   f"{_check_name('group', m.group)}")
        out.append("ORIGIN " + " ".join(_f64(m.origin)))
        out.append("INSERTION " + " ".join(_f64(m.insertion)))
        for key, value in m.params.items():
            out.append(f"PARAM {_check_name('parameter', key)} " + " ".join(_f64(np.atleast_1d(value))))
        out.append("END_MUSCLE")
    if head.skull_positions is not None:
        out.append(f"SKULL_VERTICES {len(head.skull_positions)}")
        rows(head.skull_positions, _f32)
        tris = head.skull_triangles if head.skull_triangles is not None else np.zeros((0, 3), int)
        out.append(f"SKULL_TRIANGLES {len(tris)}")
        rows(tris, ints)
    out.append("END")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------- .head read

class _Lines:
    """Statements of a text file with their line numbers, comments and blanks skipped."""

    def __init__(self, path: Path, text: str, comment: str = "#"):
        self.path = path
        self._items: list[tuple[int, list[str]]] = []
        for number, line in enumerate(text.splitlines(), start=1):
            stripped = line.strip()
            if stripped and not stripped.startswith(comment):
                self._items.append((number, stripped.split()))
        self._pos = 0
        self.last_line = len(text.splitlines())

    def error(self, line: int | None, message: str) -> FileFormatError:
        return FileFormatError(self.path, line, message)

    def peek(self) -> tuple[int, list[str]] | None:
        return self._items[self._pos] if self._pos < len(self._items) else None

    def next(self, expected: str) -> tuple[int, list[str]]:
        item = self.peek()
        if item is None:
            raise self.error(self.last_line, f"file ends early: expected {expected}")
        self._pos += 1
        return item

    def numbers(self, count: int, width: int, kind: type, what: str) -> np.ndarray:
        """`count` lines of exactly `width` numbers each."""
        items = [self.next(f"{what} {k + 1} of {count}") for k in range(count)]
        for k, (line, tokens) in enumerate(items):
            if len(tokens) != width:
                raise self.error(line, f"expected {width} numbers for {what} {k + 1} of {count}, "
                                       f"found {len(tokens)}")
        return self._convert(items, kind, what).reshape(count, width)

    def stream(self, count: int, kind: type, what: str) -> np.ndarray:
        """`count` numbers spread over as many lines as they take."""
        items: list[tuple[int, list[str]]] = []
        found = 0
        while found < count:
            line, tokens = self.next(f"{count - found} more values of {what}")
            if tokens[0].isalpha() and tokens[0].isupper():
                raise self.error(line, f"expected {count} values of {what}, found {found}")
            items.append((line, tokens))
            found += len(tokens)
            if found > count:
                raise self.error(line, f"expected {count} values of {what}, found more")
        return self._convert(items, kind, what)

    def _convert(self, items: list[tuple[int, list[str]]], kind: type, what: str) -> np.ndarray:
        """All the items' tokens as one array; a bad token is reported at its own line."""
        dtype = np.float64 if kind is float else np.int64
        flat = [t for _, tokens in items for t in tokens]
        try:
            values = np.array(flat, dtype=dtype) if flat else np.zeros(0, dtype=dtype)
            ok = kind is not float or bool(np.isfinite(values).all())
        except (ValueError, OverflowError):
            ok = False
        if not ok:
            for line, tokens in items:
                for t in tokens:
                    self.number(t, kind, line, what)
            raise self.error(items[0][0], f"expected numbers in {what}")
        return values

    def number(self, token: str, kind: type, line: int, what: str):
        try:
            value = kind(token)
        except ValueError:
            raise self.error(line, f"expected {'a number' if kind is float else 'a whole number'} "
                                   f"in {what}, found {token!r}") from None
        if kind is float and not np.isfinite(value):
            raise self.error(line, f"expected a finite number in {what}, found {token!r}")
        return value


def _count(lines: _Lines, line: int, tokens: list[str], at: int, what: str) -> int:
    if len(tokens) <= at:
        raise lines.error(line, f"expected the number of {what} after {tokens[0]}")
    n = lines.number(tokens[at], int, line, what)
    if n < 0:
        raise lines.error(line, f"expected a count >= 0 of {what}, found {n}")
    return n


def _read_head_text(path: Path, text: str) -> Head:
    lines = _Lines(path, text)
    line, tokens = lines.next("the header 'FACES_HEAD 1'")
    if tokens[:1] != ["FACES_HEAD"] or len(tokens) != 2:
        raise lines.error(line, "expected the header 'FACES_HEAD 1'")
    if tokens[1] != "1":
        raise lines.error(line, f"unsupported .head version {tokens[1]!r}; this reads version 1")
    head = Head(name="", positions=np.zeros((0, 3), np.float32), triangles=np.zeros((0, 3), np.int32),
                material_names=MATERIALS)
    seen_vertices = seen_end = False
    name_line = None
    block_line: dict[str, int] = {}
    while True:
        item = lines.peek()
        if item is None:
            break
        line, tokens = lines.next("a statement")
        key = tokens[0]
        if key == "NAME":
            raw = text.splitlines()[line - 1].strip()
            head.name = raw[4:].strip()
            name_line = line
        elif key == "ELASTICITY":
            _arity(lines, line, tokens, 2)
            head.elasticity = lines.number(tokens[1], float, line, "the elasticity")
        elif key == "MATERIALS":
            if len(tokens) < 2:
                raise lines.error(line, "expected material names after MATERIALS")
            head.material_names = tuple(tokens[1:])
        elif key == "VERTICES":
            n = _count(lines, line, tokens, 1, "vertices")
            head.positions = lines.numbers(n, 3, float, "vertex").astype(np.float32)
            seen_vertices = True
            block_line["vertices"] = line
        elif key == "TRIANGLES":
            n = _count(lines, line, tokens, 1, "triangles")
            head.triangles = lines.numbers(n, 3, int, "triangle").astype(np.int32)
            block_line["triangles"] = line
        elif key == "VERTEX_MATERIAL":
            n = _count(lines, line, tokens, 1, "vertex materials")
            head.vertex_material = lines.stream(n, int, "VERTEX_MATERIAL").astype(np.int16)
            block_line["materials"] = line
        elif key == "GROUP":
            _arity(lines, line, tokens, 3)
            n = _count(lines, line, tokens, 2, f"vertices in group {tokens[1]}")
            head.groups[tokens[1]] = lines.stream(n, int, f"group {tokens[1]}").astype(np.int32)
            block_line["group " + tokens[1]] = line
        elif key == "LANDMARK":
            _arity(lines, line, tokens, 3)
            head.landmarks[tokens[1]] = int(lines.number(tokens[2], int, line, "a landmark"))
            block_line["landmark " + tokens[1]] = line
        elif key == "ANCHOR":
            if len(tokens) < 3:
                raise lines.error(line, "expected ANCHOR <name> <x> <y> <z>")
            head.anchors[tokens[1]] = np.array([lines.number(t, float, line, "an anchor")
                                                for t in tokens[2:]], dtype=np.float64)
        elif key == "JAW_SCALE":
            _arity(lines, line, tokens, 3)
            scale = lines.number(tokens[2], float, line, "a jaw scale")
            if not scale > 0.0:
                raise lines.error(line, f"expected a jaw scale above 0 for {tokens[1]}, found {tokens[2]}")
            head.jaw_scale[tokens[1]] = scale
        elif key == "WEIGHT":
            _arity(lines, line, tokens, 3)
            n = _count(lines, line, tokens, 2, f"values of weight {tokens[1]}")
            head.weights[tokens[1]] = lines.stream(n, float, f"weight {tokens[1]}").astype(np.float32)
            block_line["weight " + tokens[1]] = line
        elif key == "MUSCLE":
            head.muscles.append(_read_muscle(lines, line, tokens))
        elif key == "SKULL_VERTICES":
            n = _count(lines, line, tokens, 1, "skull vertices")
            head.skull_positions = lines.numbers(n, 3, float, "skull vertex").astype(np.float32)
        elif key == "SKULL_TRIANGLES":
            n = _count(lines, line, tokens, 1, "skull triangles")
            head.skull_triangles = lines.numbers(n, 3, int, "skull triangle").astype(np.int32)
            block_line["skull"] = line
        elif key == "END":
            seen_end = True
            if lines.peek() is not None:
                raise lines.error(lines.peek()[0], "expected nothing after END")
            break
        else:
            raise lines.error(line, f"unknown statement {key!r}; expected one of NAME, ELASTICITY, "
                                    "MATERIALS, VERTICES, TRIANGLES, VERTEX_MATERIAL, GROUP, LANDMARK, "
                                    "ANCHOR, JAW_SCALE, WEIGHT, MUSCLE, SKULL_VERTICES, SKULL_TRIANGLES, END")
    if not seen_end:
        raise lines.error(lines.last_line, "file ends early: expected END")
    if not seen_vertices:
        raise lines.error(None, "expected a VERTICES block")
    if name_line is None:
        head.name = path.stem
    _validate(head, lines, block_line)
    return head


def _arity(lines: _Lines, line: int, tokens: list[str], n: int) -> None:
    if len(tokens) != n:
        raise lines.error(line, f"expected {n - 1} values after {tokens[0]}, found {len(tokens) - 1}")


def _read_muscle(lines: _Lines, line: int, tokens: list[str]) -> Muscle:
    if len(tokens) != 5:
        raise lines.error(line, "expected MUSCLE <name> <kind> <side or -> <group>")
    _, name, kind, side, group = tokens
    if kind not in MUSCLE_KINDS:
        raise lines.error(line, f"unknown muscle kind {kind!r}; expected one of {', '.join(MUSCLE_KINDS)}")
    origin = insertion = None
    params: dict = {}
    while True:
        ln, tok = lines.next(f"END_MUSCLE for muscle {name}")
        key = tok[0]
        if key in ("ORIGIN", "INSERTION"):
            if len(tok) != 4:
                raise lines.error(ln, f"expected {key} <x> <y> <z>")
            point = np.array([lines.number(t, float, ln, key.lower()) for t in tok[1:]])
            if key == "ORIGIN":
                origin = point
            else:
                insertion = point
        elif key == "PARAM":
            if len(tok) not in (3, 5):
                raise lines.error(ln, "expected PARAM <key> <value> or PARAM <key> <x> <y> <z>")
            values = [lines.number(t, float, ln, f"parameter {tok[1]}") for t in tok[2:]]
            params[tok[1]] = values[0] if len(values) == 1 else tuple(values)
        elif key == "END_MUSCLE":
            break
        else:
            raise lines.error(ln, f"unknown muscle statement {key!r}; expected ORIGIN, INSERTION, "
                                  "PARAM or END_MUSCLE")
    if origin is None or insertion is None:
        raise lines.error(line, f"muscle {name} needs both ORIGIN and INSERTION")
    return Muscle(name=name, kind=kind, origin=origin, insertion=insertion, params=params,
                  group=group, side="" if side == "-" else side)


def _validate(head: Head, lines: _Lines, at: dict[str, int]) -> None:
    """Indices in range and arrays of the right length, reported at their block's line."""
    n = head.vertex_count
    if len(head.triangles) and (head.triangles.min() < 0 or head.triangles.max() >= n):
        raise lines.error(at.get("triangles"), f"triangle vertex index out of range 0..{n - 1}")
    if head.vertex_material is not None:
        if len(head.vertex_material) != n:
            raise lines.error(at.get("materials"), f"expected {n} vertex materials, "
                                                   f"found {len(head.vertex_material)}")
        if len(head.vertex_material) and (head.vertex_material.min() < 0
                                          or head.vertex_material.max() >= len(head.material_names)):
            raise lines.error(at.get("materials"), "vertex material index out of range "
                                                   f"0..{len(head.material_names) - 1}")
    for name, idx in head.groups.items():
        if len(idx) and (idx.min() < 0 or idx.max() >= n):
            raise lines.error(at.get("group " + name), f"group {name} has a vertex index out of range 0..{n - 1}")
    for name, i in head.landmarks.items():
        if not 0 <= i < n:
            raise lines.error(at.get("landmark " + name), f"landmark {name} = {i} is out of range 0..{n - 1}")
    for name, w in head.weights.items():
        if len(w) != n:
            raise lines.error(at.get("weight " + name), f"weight {name} has {len(w)} values, expected {n}")
    if head.skull_triangles is not None and len(head.skull_triangles):
        s = 0 if head.skull_positions is None else len(head.skull_positions)
        if head.skull_triangles.min() < 0 or head.skull_triangles.max() >= s:
            raise lines.error(at.get("skull"), f"skull triangle index out of range 0..{s - 1}")


# ---------------------------------------------------------------------------------- .pts

def _pts_text(head: Head) -> str:
    out = [f"/* FACES head data file: {head.name}. Points (index x y z), then facets"
           " (point count, point indices) */",
           f"POINTS {head.vertex_count}"]
    for i, (x, y, z) in enumerate(head.positions, start=1):
        out.append(f"{i} " + " ".join(_f32([x, y, z])))
    out.append(f"FACETS {len(head.triangles)}")
    for a, b, c in head.triangles:
        out.append(f"3 {a + 1} {b + 1} {c + 1}")
    return "\n".join(out) + "\n"


def _strip_block_comments(path: Path, text: str) -> str:
    """Blank out /* ... */ comments, keeping line numbers."""
    def blank(match: re.Match) -> str:
        return re.sub(r"[^\n]", " ", match.group(0))
    stripped = re.sub(r"/\*.*?\*/", blank, text, flags=re.S)
    if "/*" in stripped:
        line = stripped[:stripped.index("/*")].count("\n") + 1
        raise FileFormatError(path, line, "comment opened with /* is never closed with */")
    return stripped


def _is_int(token: str) -> bool:
    return re.fullmatch(r"[+-]?\d+", token) is not None


def _read_pts(path: Path, text: str) -> Head:
    lines = _Lines(path, _strip_block_comments(path, text), comment="\x00")
    labels: dict[int, int] = {}
    points: list[tuple[float, float, float]] = []
    triangles: list[tuple[int, int, int]] = []
    mode = "points"
    expect_points: int | None = None
    expect_facets: int | None = None
    facets = 0
    while lines.peek() is not None:
        line, tokens = lines.next("a point or a facet")
        key = tokens[0].upper()
        if key in ("POINTS", "FACETS"):
            if len(tokens) != 2 or not _is_int(tokens[1]):
                raise lines.error(line, f"expected {key} <count>")
            if key == "POINTS":
                expect_points, mode = int(tokens[1]), "points"
            else:
                if expect_points is not None and len(points) != expect_points:
                    raise lines.error(line, f"expected {expect_points} points before FACETS, "
                                            f"found {len(points)}")
                expect_facets, mode = int(tokens[1]), "facets"
            continue
        if len(tokens) == 1 and _is_int(tokens[0]):
            # A bare count: the first announces the points, the next the facets.
            if expect_points is None and not points:
                expect_points = int(tokens[0])
            elif expect_facets is None:
                if expect_points is not None and len(points) != expect_points:
                    raise lines.error(line, f"expected {expect_points} points, found {len(points)}")
                expect_facets, mode = int(tokens[0]), "facets"
            else:
                raise lines.error(line, "expected a point or a facet, found a lone number")
            continue
        if mode == "points":
            counted = expect_points is not None
            # Without counts, a line of whole numbers "n i1 .. in" is the first facet when
            # its indices are defined points, or when its first number is already a point.
            looks_like_facet = (len(tokens) >= 4 and bool(points) and all(_is_int(t) for t in tokens)
                                and int(tokens[0]) == len(tokens) - 1
                                and (all(int(t) in labels for t in tokens[1:]) or int(tokens[0]) in labels))
            if (counted and len(points) >= expect_points) or (not counted and looks_like_facet):
                mode = "facets"
            else:
                if len(tokens) != 4:
                    raise lines.error(line, f"expected a point: index x y z, found {len(tokens)} values")
                if not _is_int(tokens[0]):
                    raise lines.error(line, f"expected a whole-number point index, found {tokens[0]!r}")
                label = int(tokens[0])
                if label in labels:
                    raise lines.error(line, f"point index {label} is used twice")
                labels[label] = len(points)
                points.append(tuple(lines.number(t, float, line, "a point") for t in tokens[1:]))
                continue
        # A facet: its point count, then that many point indices.
        if not _is_int(tokens[0]):
            raise lines.error(line, f"expected a facet: point count then indices, found {tokens[0]!r}")
        n = int(tokens[0])
        if n < 3:
            raise lines.error(line, f"expected a facet of at least 3 points, found {n}")
        if len(tokens) != n + 1:
            raise lines.error(line, f"facet announces {n} points but lists {len(tokens) - 1}")
        ids = []
        for t in tokens[1:]:
            if not _is_int(t):
                raise lines.error(line, f"expected a whole-number point index, found {t!r}")
            if int(t) not in labels:
                raise lines.error(line, f"facet uses point {t}, which the file does not define")
            ids.append(labels[int(t)])
        triangles.extend((ids[0], ids[k], ids[k + 1]) for k in range(1, n - 1))
        facets += 1
        if expect_facets is not None and facets > expect_facets:
            raise lines.error(line, f"expected {expect_facets} facets, found more")
    if expect_points is not None and len(points) != expect_points:
        raise lines.error(lines.last_line, f"expected {expect_points} points, found {len(points)}")
    if expect_facets is not None and facets != expect_facets:
        raise lines.error(lines.last_line, f"expected {expect_facets} facets, found {facets}")
    if not points:
        raise lines.error(None, "expected points (index x y z), found none")
    return _geometry_head(path, points, triangles)


def _geometry_head(path: Path, points, triangles) -> Head:
    positions = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    tris = np.asarray(triangles, dtype=np.int32).reshape(-1, 3)
    n = len(positions)
    return Head(name=path.stem, positions=positions, triangles=tris,
                groups={"skin": np.arange(n, dtype=np.int32)},
                vertex_material=np.zeros(n, dtype=np.int16), material_names=MATERIALS)


# ---------------------------------------------------------------------------------- .obj

OBJ_IGNORED = {"vt", "vn", "vp", "g", "o", "s", "usemtl", "mtllib", "l", "p", "cstype", "deg",
               "bmat", "step", "curv", "curv2", "surf", "parm", "trim", "hole", "scrv", "sp",
               "end", "con", "mg", "bevel", "c_interp", "d_interp", "lod", "shadow_obj",
               "trace_obj", "ctech", "stech"}


def _obj_text(head: Head) -> str:
    out = [f"# {head.name}: {head.vertex_count} vertices, {len(head.triangles)} triangles",
           f"o {head.name.replace(' ', '_') or 'head'}"]
    for x, y, z in head.positions:
        out.append("v " + " ".join(_f32([x, y, z])))
    for a, b, c in head.triangles:
        out.append(f"f {a + 1} {b + 1} {c + 1}")
    return "\n".join(out) + "\n"


def _read_obj(path: Path, text: str) -> Head:
    lines = _Lines(path, text)
    points: list = []
    triangles: list = []
    while lines.peek() is not None:
        line, tokens = lines.next("a statement")
        key = tokens[0]
        if key == "v":
            if len(tokens) not in (4, 5, 7):
                raise lines.error(line, f"expected 'v x y z', found {len(tokens) - 1} values")
            points.append(tuple(lines.number(t, float, line, "a vertex") for t in tokens[1:4]))
        elif key == "f":
            if len(tokens) < 4:
                raise lines.error(line, f"expected a face of at least 3 vertices, found {len(tokens) - 1}")
            ids = [_obj_index(lines, line, t, len(points)) for t in tokens[1:]]
            triangles.extend((ids[0], ids[k], ids[k + 1]) for k in range(1, len(ids) - 1))
        elif key in OBJ_IGNORED:
            continue
        else:
            raise lines.error(line, f"unknown OBJ statement {key!r}; expected v, f, vt, vn, g, o, s, "
                                    "usemtl or mtllib")
    if not points:
        raise lines.error(None, "expected vertices ('v x y z'), found none")
    return _geometry_head(path, points, triangles)


def _obj_index(lines: _Lines, line: int, token: str, count: int) -> int:
    first = token.split("/")[0]
    if first.isascii() and first.isdigit() and 0 < int(first) <= count:   # the usual corner, quickly
        return int(first) - 1
    if not _is_int(first):
        raise lines.error(line, f"expected a vertex index in face corner {token!r}")
    i = int(first)
    if i == 0:
        raise lines.error(line, "OBJ vertex indices start at 1 (or count back from -1); found 0")
    index = i - 1 if i > 0 else count + i
    if not 0 <= index < count:
        raise lines.error(line, f"face uses vertex {i}, but only {count} vertices are defined so far")
    return index
