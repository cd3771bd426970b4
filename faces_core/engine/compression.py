"""Surface compression: where and which way the skin is squeezed against its rest shape.

Skin that a muscle compresses folds across the direction of compression (glabellar
furrows under the brow lowerer, forehead lines under the brow raisers, crow's feet under
the cheek raiser, the nasolabial fold in a smile, chin dimpling) and piles up beside the
fold. Both are read off the deformed mesh itself, so they appear on every head, imported
or conformed, from whatever the muscles do:

    compression = SurfaceCompression(head)          # set-up once per head
    crease = compression.compute(positions)          # (N, 3) float32, zero at rest
    crease = compression.apply(positions)            # the same, and the bulges pushed out in place

Each row is the vertex's compression strength (from the edges it shares, for a vertex
that moved: skin a muscle did not reach shows none; 0 where the skin is not squeezed past
the dead zone, about 1 at `full`, more beyond) times the unit direction it is squeezed in,
in the rest shape's frame (head units; its sign is arbitrary, as a fold has no sign).
Settings are data: faces_core/data/skin.toml.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from faces_base.errors import FileFormatError
from faces_base.fields import is_number
from faces_base.textfile import read_toml_file
from faces_core.data import DATA_DIR
from faces_core.engine import compiled
from faces_core.engine.kernels.compression import crease_threaded_into
from faces_core.engine.kernels.jit import THREADED_VERTICES
from faces_core.engine.parts import parts_across, threads_to_use, touching
from faces_core.head.head import Head

SETTINGS_FILE = DATA_DIR / "skin.toml"
AGREEMENT = 1e-5  # largest difference between the compiled and the numpy result accepted
# Edge directions are given one sign (towards this side) so that opposite edges along the
# same line add up instead of cancelling; the side has no x, so mirror-image edges get
# mirror-image directions and a face acting on both sides creases symmetrically.
SIGN_REFERENCE = np.array([0.0, 0.8, 0.6])


def read_settings(path: Path = SETTINGS_FILE) -> dict[str, dict]:
    """The skin settings: [compression] dead_zone, full, exclude; [bulge] height, exclude."""
    _, data = read_toml_file(path, "skin settings")
    for table, key in (("compression", "dead_zone"), ("compression", "full"), ("bulge", "height")):
        value = data.get(table, {}).get(key)
        if not is_number(value) or value < 0:
            raise FileFormatError(path, None, f"[{table}] {key}: expected a number >= 0, got {value!r}")
    if not 0 <= data["compression"]["dead_zone"] < data["compression"]["full"]:
        raise FileFormatError(path, None, "[compression]: expected 0 <= dead_zone < full")
    reach = data.get("bulge", {}).get("corner_reach", 0.0)
    if not is_number(reach) or reach < 0:
        raise FileFormatError(path, None, f"[bulge] corner_reach: expected a number >= 0, got {reach!r}")
    for table in ("compression", "bulge"):
        groups = data[table].get("exclude", [])
        if not isinstance(groups, list) or not all(isinstance(g, str) for g in groups):
            raise FileFormatError(path, None, f"[{table}] exclude: expected a list of group names, got {groups!r}")
    return data


def corner_fade(head: Head, reach: float) -> np.ndarray:
    """Per vertex 0 at the mouth's corners, rising smoothly to 1 at `reach` (head units)
    from them: at the commissure the skin turns from the lips into the mouth, its rest
    normals face up or down rather than out, and a push along them folds its small facets
    over each other (a kink in the lower lip beside the corner when AU15 pulls it down)."""
    fade = np.ones(head.vertex_count)
    if reach <= 0.0:
        return fade
    rest = np.asarray(head.positions, dtype=np.float64)
    for name in ("mouth_corner_l", "mouth_corner_r"):
        if name in head.landmarks:
            t = np.clip(np.linalg.norm(rest - rest[head.landmarks[name]], axis=1) / reach, 0.0, 1.0)
            fade *= t * t * (3.0 - 2.0 * t)
    return fade


class SurfaceCompression:
    """Per-vertex compression of one head's skin, with the set-up done once."""

    def __init__(self, head: Head, settings: dict | None = None, movable: np.ndarray | None = None,
                 threads: int = 1):
        """`movable` lists the vertices the deformations measured can move (None: all);
        only the edges touching them are measured each frame. `threads` > 1 splits the
        compiled pass over threads on a dense head (use_threads)."""
        settings = settings or read_settings()
        comp, bulge = settings["compression"], settings["bulge"]
        self.dead_zone = float(comp["dead_zone"])
        self.scale = 1.0 / (float(comp["full"]) - self.dead_zone)
        self.count = head.vertex_count
        rest = np.asarray(head.positions, dtype=np.float64)
        self.rest = rest
        excluded = np.zeros(self.count, dtype=bool)
        for group in comp.get("exclude", []):
            if group in head.groups:
                excluded[np.asarray(head.groups[group], dtype=np.int64)] = True
        tri = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
        tri = tri[~excluded[tri].any(axis=1)]
        pairs = np.sort(tri[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        keys = np.unique(pairs[:, 0] * self.count + pairs[:, 1])   # each edge once, by an integer key
        edges = np.stack([keys // self.count, keys % self.count], axis=1)
        degree = np.bincount(edges.ravel(), minlength=self.count).astype(np.float64)
        if movable is not None:
            can_move = np.zeros(self.count, dtype=bool)
            can_move[np.asarray(movable, dtype=np.int64)] = True
            edges = edges[can_move[edges].any(axis=1)]
        vec = rest[edges[:, 1]] - rest[edges[:, 0]]
        length = np.linalg.norm(vec, axis=1)
        keep = length > 1e-12
        edges, vec, length = edges[keep], vec[keep], length[keep]
        direction = vec / length[:, None]
        side = direction @ SIGN_REFERENCE
        side = np.where(np.abs(side) > 1e-9, side, direction[:, 0])   # edges along x: by x
        direction *= np.where(side < 0.0, -1.0, 1.0)[:, None]
        self.edges = np.ascontiguousarray(edges)
        self.rest_length = np.ascontiguousarray(length)
        self.direction = np.ascontiguousarray(direction)
        self.vertices = np.ascontiguousarray(np.unique(edges.ravel()))  # the ends of those edges
        self.inverse_degree = np.where(degree > 0, 1.0 / np.maximum(degree, 1.0), 0.0)
        # The compiled kernel works on these vertices alone, numbered 0..n-1 in this order.
        n = len(self.vertices)
        # Per edge and per vertex what the pass only reads is kept in 32 bits: in a frame
        # the skin's data competes for the cache with everything else the engine moves.
        self._vertices32 = self.vertices.astype(np.int32)
        self._local_edges = np.searchsorted(self.vertices, edges).astype(np.int32)
        self._local_rest = np.ascontiguousarray(rest[self.vertices])
        self._local_inverse_degree = self.inverse_degree[self.vertices].astype(np.float32)
        self._inverse_length = (1.0 / self.rest_length).astype(np.float32)
        self._onset = ((self.rest_length * (1.0 - self.dead_zone)) ** 2).astype(np.float32)
        self._edge_direction = self.direction.astype(np.float32)
        self._local = np.zeros((n, 3))
        self._moved = np.zeros(n, dtype=np.bool_)
        # The bulge: skin (not the lids, which turn about the eye, nor the lips' edges)
        # pushed out along its rest normal.
        from faces_core.geometry import vertex_normals

        self.bulge_height = float(bulge["height"])
        movable = ~excluded
        for group in bulge.get("exclude", []):
            if group in head.groups:
                movable[np.asarray(head.groups[group], dtype=np.int64)] = False
        if "skin" in head.groups:
            skin = np.zeros(self.count, dtype=bool)
            skin[np.asarray(head.groups["skin"], dtype=np.int64)] = True
            movable &= skin
        fade = corner_fade(head, float(bulge.get("corner_reach", 0.0)))
        self.bulge_weight = np.where(movable, self.bulge_height, 0.0) * fade
        self.rest_normals = np.ascontiguousarray(vertex_normals(rest, tri if len(tri) else head.triangles),
                                                 dtype=np.float64)
        self._sum = np.zeros((len(self.vertices), 4))
        # The bulge of the vertices the compiled pass works on, in its numbering.
        self._local_bulge = self.bulge_weight[self.vertices].astype(np.float32)
        self._no_bulge = np.zeros(len(self.vertices), dtype=np.float32)
        self._local_normals = self.rest_normals[self.vertices].astype(np.float32)
        self.threads = 1
        self.use_compiled = compiled.AVAILABLE and self._compiled_agrees()
        self.use_threads(threads)

    def use_threads(self, threads: int) -> None:
        """Run the compiled pass on up to `threads` threads (numba's at most) on a head of
        THREADED_VERTICES vertices or more, the same numbers bit for bit: the skin cut
        into that many parts across x (the face's left and right for two), each part's
        vertices summed by a thread over the edges that touch them, in their order."""
        self.threads = threads_to_use(threads, self.use_compiled and self.count >= THREADED_VERTICES)
        if self.threads > 1 and getattr(self, "_parts", 0) != self.threads:
            self._cut_in_parts(self.threads)

    def _cut_in_parts(self, parts: int) -> None:
        """Number the pass's vertices part by part (parts of equal size by rest x) and list
        each part's edges: the compiled arrays are permuted, the edges keep their order,
        so the one-thread pass gives the same numbers on them too."""
        n = len(self._vertices32)
        part = parts_across(self._local_rest[:, 0], parts)
        order = np.lexsort((np.arange(n), part))              # part by part, in the old order within
        renumber = np.empty(n, dtype=np.int64)
        renumber[order] = np.arange(n)
        for name in ("_vertices32", "_local_rest", "_local_inverse_degree", "_local_bulge", "_no_bulge",
                     "_local_normals"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[order]))
        self._local_edges = np.ascontiguousarray(renumber[self._local_edges].astype(np.int32))
        self._part_first = np.searchsorted(part[order], np.arange(parts + 1)).astype(np.int64)
        self._edge_first, self._part_edges = touching(part[order][self._local_edges], parts)   # by their ends' parts
        self._parts = parts

    # ------------------------------------------------------------------ per frame
    def apply(self, positions: np.ndarray) -> np.ndarray:
        """The compression of `positions` (float64, C order, head space), which are then
        bulged in place: `compute` and `bulge` in one pass over the skin."""
        if self.use_compiled and positions.dtype == np.float64 and positions.flags.c_contiguous:
            return self._crease(positions, self._local_bulge)
        crease = self.compute(positions)
        self.bulge(positions, crease)
        return crease

    def compute(self, positions: np.ndarray) -> np.ndarray:
        """Compression (N, 3) float32 of `positions` (head space, the head's vertex order)."""
        p = np.ascontiguousarray(positions, dtype=np.float64)
        if self.use_compiled:
            return self._crease(p, self._no_bulge)
        return self._compute_numpy(p)

    def _crease(self, p: np.ndarray, bulge: np.ndarray) -> np.ndarray:
        out = np.zeros((self.count, 3), dtype=np.float32)
        if self.threads > 1:
            crease_threaded_into(p, self._vertices32, self._local_rest, self._local_edges, self._inverse_length,
                                 self._onset, self._edge_direction, self._local_inverse_degree, self.dead_zone,
                                 self.scale, bulge, self._local_normals, self._local, self._moved, self._sum,
                                 self._part_first, self._edge_first, self._part_edges, out)
            return out
        compiled.crease_into(p, self._vertices32, self._local_rest, self._local_edges, self._inverse_length,
                             self._onset, self._edge_direction, self._local_inverse_degree, self.dead_zone, self.scale,
                             bulge, self._local_normals, self._local, self._moved, self._sum, out)
        return out

    def _compute_numpy(self, p: np.ndarray) -> np.ndarray:
        e0, e1 = self.edges[:, 0], self.edges[:, 1]
        d = p[e1] - p[e0]
        length = np.sqrt(np.einsum("ij,ij->i", d, d))
        c = np.maximum(1.0 - length / self.rest_length - self.dead_zone, 0.0) * self.scale
        moved = (p != self.rest).any(axis=1)
        summed = np.zeros((self.count, 3))
        magnitude = np.zeros(self.count)
        for ends in (e0, e1):  # an edge's compression goes to those of its ends that moved
            share = c * moved[ends]
            magnitude += np.bincount(ends, weights=share, minlength=self.count)
            for k in range(3):
                summed[:, k] += np.bincount(ends, weights=share * self.direction[:, k], minlength=self.count)
        magnitude *= self.inverse_degree
        norm = np.sqrt(np.einsum("ij,ij->i", summed, summed))
        unit = np.divide(summed, norm[:, None], out=np.zeros_like(summed), where=norm[:, None] > 1e-12)
        return (unit * magnitude[:, None]).astype(np.float32)

    def bulge(self, positions: np.ndarray, crease: np.ndarray) -> None:
        """Push compressed skin out along its rest normal (tissue piling up), in place."""
        if self.bulge_height <= 0.0:
            return
        strength = np.sqrt(np.einsum("ij,ij->i", crease, crease).astype(np.float64))
        positions += (self.bulge_weight * np.minimum(strength, 1.5))[:, None] * self.rest_normals

    def _compiled_agrees(self) -> bool:
        """The compiled pass gives the numpy result (compression and bulged positions) on
        a squeezed copy of the rest shape."""
        squeezed = self.rest * np.array([0.8, 0.9, 1.0])
        squeezed[::7] = self.rest[::7]  # some vertices left where they were
        expected = self._compute_numpy(squeezed)
        bulged = squeezed.copy()
        self.bulge(bulged, expected)
        out = self._crease(squeezed, self._local_bulge)    # bulges squeezed in place
        return bool(np.abs(out - expected).max(initial=0.0) <= AGREEMENT
                    and np.abs(squeezed - bulged).max(initial=0.0) <= AGREEMENT * self.bulge_height)
