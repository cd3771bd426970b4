"""The ARKit -> FACS table (configs/arkit_to_facs.toml): which action unit each face channel drives.

A face tracker (Live Link Face, a VMC PerfectSync sender) speaks ARKit's 52 blendshapes
and nine head and eye angles; the engine speaks action units. The table is data: every
channel is listed, with the AU it drives (a blendshape) or the pair of AUs its two
directions drive (an angle), or nothing (an unmapped channel). Sources that name sides
differently are fixed by `routes(source)`: ``mirror`` swaps every L/R, ``swap`` swaps
named pairs of channels. `inverse` gives, for the rig's OSC output, the ARKit channels
an action unit's intensity is sent as.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from devices.arkit import ANGLES, BLENDSHAPES
from faces_base.errors import FileFormatError, UserError
from faces_base.shipped import shipped_path
from faces_base.textfile import read_toml_file, toml_line
from rig.mapping import targets as tg

DEFAULT_TABLE = shipped_path("configs/arkit_to_facs.toml")
TABLES = ("table", "sources", "blendshapes", "angles")


@dataclass(frozen=True)
class Route:
    """What one channel drives: `targets` (one AU, a blendshape), or for an angle
    (negative, positive) with `bipolar`; empty when unmapped."""

    channel: str
    targets: tuple[str, ...]
    bipolar: bool = False


@dataclass(frozen=True)
class Source:
    name: str
    mirror: bool
    swap: tuple[tuple[str, str], ...]


def mirrored(target: str) -> str:
    """AU12L <-> AU12R; anything without a side unchanged."""
    if target.startswith("AU") and target[-1] in "LR":
        return target[:-1] + ("R" if target[-1] == "L" else "L")
    return target


@dataclass
class FaceTable:
    path: Path
    name: str
    routes_by_channel: dict[str, Route]
    sources: dict[str, Source]

    def routes(self, source: str | None = None) -> dict[str, Route]:
        """Every channel's route as the named source's data must be read (None: ARKit's own sides)."""
        routes = dict(self.routes_by_channel)
        if source is None:
            return routes
        if source not in self.sources:
            raise UserError(f"{self.path}: no source {source!r}; the table has "
                            + ", ".join(sorted(self.sources)))
        spec = self.sources[source]
        for a, b in spec.swap:
            routes[a], routes[b] = (Route(a, routes[b].targets, routes[b].bipolar),
                                    Route(b, routes[a].targets, routes[a].bipolar))
        if spec.mirror:
            routes = {c: Route(c, tuple(mirrored(t) for t in r.targets), r.bipolar) for c, r in routes.items()}
        return routes

    @property
    def unmapped(self) -> list[str]:
        """Channels that drive no action unit, in ARKit's order."""
        return [c for c, r in self.routes_by_channel.items() if not r.targets]

    def inverse(self, source: str | None = None) -> dict[str, list[str]]:
        """For each target, the blendshapes that drive it (the OSC output sends its value as them).
        An unsided AU12 also reaches AU12L's and AU12R's channels."""
        out: dict[str, list[str]] = {}
        for channel, route in self.routes(source).items():
            if route.bipolar or not route.targets:
                continue
            out.setdefault(route.targets[0], []).append(channel)
        return out


def load_face_table(path: str | Path | None = None) -> FaceTable:
    """Read and check a table; every mistake names the file and the line."""
    return _load(Path(path) if path is not None else DEFAULT_TABLE)


@lru_cache(maxsize=8)
def _load(path: Path) -> FaceTable:
    text, data = read_toml_file(path, "ARKit to FACS table")

    def fail(message: str, table: str | None = None, key: str | None = None) -> FileFormatError:
        return FileFormatError(path, toml_line(text, table=table, key=key) if table or key else None, message)

    for key in data:
        if key not in TABLES:
            raise fail(f"unknown table [{key}]; expected " + ", ".join(f"[{t}]" for t in TABLES), key)
    head = data.get("table", {})
    name = head.get("name", path.stem) if isinstance(head, dict) else path.stem

    def target(value: object, table: str, key: str) -> str:
        if not isinstance(value, str):
            raise fail(f"{key}: expected an action unit name like \"AU12L\", got {value!r}", table, key)
        try:
            return tg.check_target(value)
        except UserError as exc:
            raise fail(f"{key}: {exc}", table, key) from None

    routes: dict[str, Route] = {}
    shapes = data.get("blendshapes", {})
    angles = data.get("angles", {})
    for table, names, row_keys in (("blendshapes", BLENDSHAPES, {"au", "meta", "facs"}),
                                   ("angles", ANGLES, {"positive", "negative", "meta"})):
        rows = shapes if table == "blendshapes" else angles
        if not isinstance(rows, dict):
            raise fail(f"[{table}] must be a table", table)
        missing = [n for n in names if n not in rows]
        if missing:
            raise fail(f"[{table}] lacks {', '.join(missing)}: every channel must be listed (no au: unmapped)",
                       table)
        for key, row in rows.items():
            if key not in names:
                raise fail(f"{key}: not an ARKit {table[:-1] if table == 'angles' else 'blendshape'} name; "
                           f"expected one of {', '.join(names)}", table, key)
            if not isinstance(row, dict) or set(row) - row_keys:
                raise fail(f"{key}: expected an inline table with some of {', '.join(sorted(row_keys))}", table, key)
            if table == "blendshapes":
                routes[key] = Route(key, (target(row["au"], table, key),) if "au" in row else ())
            elif "positive" in row or "negative" in row:
                if not ("positive" in row and "negative" in row):
                    raise fail(f"{key}: an angle needs both positive and negative", table, key)
                routes[key] = Route(key, (target(row["negative"], table, key), target(row["positive"], table, key)),
                                    bipolar=True)
            else:
                routes[key] = Route(key, ())
    ordered = {c: routes[c] for c in (*BLENDSHAPES, *ANGLES)}

    sources: dict[str, Source] = {}
    raw_sources = data.get("sources", {})
    if not isinstance(raw_sources, dict):
        raise fail("[sources] must hold [sources.NAME] tables", "sources")
    for source, spec in raw_sources.items():
        where = f"sources.{source}"
        if not isinstance(spec, dict) or set(spec) - {"mirror", "swap"}:
            raise fail(f"[{where}] takes mirror (true/false) and swap ([[a, b], ...])", where)
        mirror = spec.get("mirror", False)
        if not isinstance(mirror, bool):
            raise fail("mirror: expected true or false", where, "mirror")
        pairs = spec.get("swap", [])
        if not isinstance(pairs, list) or not all(isinstance(p, list) and len(p) == 2 for p in pairs):
            raise fail("swap: expected a list of channel pairs like [[\"mouthLeft\", \"mouthRight\"]]", where, "swap")
        for a, b in pairs:
            for c in (a, b):
                if c not in ordered:
                    raise fail(f"swap: {c!r} is not an ARKit channel", where, "swap")
        sources[source] = Source(source, mirror, tuple((a, b) for a, b in pairs))
    return FaceTable(path, str(name), ordered, sources)
