"""Per-vertex surface data the renderer uploads once: colour and how each vertex reacts
to light and tint.

Colour comes from the vertex's material (head.vertex_material into head.material_names)
and the palette. Besides colour each vertex carries three numbers: its blush weight (a
smooth bump around the cheek_l / cheek_r landmarks, skin only), whether it is skin
(pallor pales skin only) and whether it is cornea (pupil and iris: the only places with
a specular highlight) [SPEC 9; thesis 7.3.4, 7.5.2].
"""
from __future__ import annotations

import numpy as np

from faces_core.head.head import Head
from faces_core.render.palette import Palette

BLUSH_LANDMARKS: tuple[str, ...] = ("cheek_l", "cheek_r")
CORNEA_MATERIALS: tuple[str, ...] = ("pupil", "iris")


def vertex_colors(head: Head, palette: Palette) -> np.ndarray:
    """(N, 3) float32 base colour of every vertex, by material."""
    table = np.array([palette.color(name) for name in head.material_names], dtype=np.float32)
    if head.vertex_material is None:
        return np.tile(np.asarray(palette.color("skin"), dtype=np.float32), (head.vertex_count, 1))
    return table[np.asarray(head.vertex_material, dtype=np.int64)]


def blush_weights(head: Head, radius: float) -> np.ndarray:
    """(N,) float32 in [0, 1]: 1 on a cheek landmark, falling smoothly (raised cosine) to
    0 at `radius`, skin only. A head without cheek landmarks does not blush."""
    weights = np.zeros(head.vertex_count, dtype=np.float32)
    if radius <= 0:
        return weights
    pos = np.asarray(head.positions, dtype=np.float64)
    for name in BLUSH_LANDMARKS:
        if name not in head.landmarks:
            continue
        d = np.linalg.norm(pos - pos[head.landmarks[name]], axis=1)
        bump = np.where(d < radius, 0.5 * (1.0 + np.cos(np.pi * np.minimum(d / radius, 1.0))), 0.0)
        weights = np.maximum(weights, bump.astype(np.float32))
    return weights * head.material_mask("skin").astype(np.float32)


def cornea_vertices(head: Head) -> np.ndarray:
    """(N,) bool: the vertices under the cornea (pupil and iris), the only shiny ones."""
    return head.materials_mask(CORNEA_MATERIALS)


def surface_flags(head: Head, palette: Palette) -> np.ndarray:
    """(N, 3) float32: blush weight, skin (0/1), cornea (0/1)."""
    flags = np.zeros((head.vertex_count, 3), dtype=np.float32)
    flags[:, 0] = blush_weights(head, palette.blush_radius)
    flags[:, 1] = head.material_mask("skin")
    flags[:, 2] = cornea_vertices(head)
    return flags


def unique_edges(triangles: np.ndarray) -> np.ndarray:
    """(E, 2) int32 edges of a triangle mesh, each once (for the wireframe)."""
    tri = np.asarray(triangles, dtype=np.int64)
    if len(tri) == 0:
        return np.zeros((0, 2), dtype=np.int32)
    edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    edges.sort(axis=1)
    return np.unique(edges, axis=0).astype(np.int32)
