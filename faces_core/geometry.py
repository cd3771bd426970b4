"""Small geometric helpers shared by the engine, the modeller and the renderer."""
from __future__ import annotations

import numpy as np


def vertex_normals(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (float32); isolated vertices get +z."""
    p = positions.astype(np.float32, copy=False)
    a, b, c = p[triangles[:, 0]], p[triangles[:, 1]], p[triangles[:, 2]]
    face = np.cross(b - a, c - a)
    n = np.zeros_like(p)
    for k in range(3):
        idx = triangles[:, k]
        for axis in range(3):
            n[:, axis] += np.bincount(idx, weights=face[:, axis], minlength=len(p))
    length = np.linalg.norm(n, axis=1)
    flat = length < 1e-12
    n[flat] = (0.0, 0.0, 1.0)
    length[flat] = 1.0
    return (n / length[:, None]).astype(np.float32)


def rotation_matrix(axis: np.ndarray | tuple[float, float, float], angle: float) -> np.ndarray:
    """3x3 rotation by `angle` radians about `axis` (right-handed)."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    # the products in Python floats: the same IEEE operations as on numpy scalars, cheaper
    x, y, z = axis.tolist()
    c, s = float(np.cos(angle)), float(np.sin(angle))
    C = 1.0 - c
    return np.array([
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ])


def half_ellipsoid(centre: np.ndarray, radii: tuple[float, float, float], axes: tuple[int, int, int],
                   rings: int, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """Half an ellipsoid about `centre`, as (positions, int32 triangles): its pole at
    radii[2] along axis axes[2] (a negative radius points it the other way), then `rings`
    rings of `segments` points, the last the rim, radii[0] and radii[1] along axes[0] and
    axes[1]. The mouth's cavity and the fitted tongue are each one."""
    a, b, c = radii
    pole = np.zeros(3)
    pole[axes[2]] = c
    pts = [centre + pole]
    for i in range(1, rings + 1):
        t = (np.pi / 2) * i / rings
        for j in range(segments):
            phi = 2 * np.pi * j / segments
            offset = np.empty(3)
            offset[list(axes)] = a * np.sin(t) * np.cos(phi), b * np.sin(t) * np.sin(phi), c * np.cos(t)
            pts.append(centre + offset)
    tris = [(0, 1 + (j + 1) % segments, 1 + j) for j in range(segments)]
    for i in range(rings - 1):
        s0, s1 = 1 + i * segments, 1 + (i + 1) * segments
        for j in range(segments):
            k = (j + 1) % segments
            tris += [(s0 + j, s0 + k, s1 + j), (s0 + k, s1 + k, s1 + j)]
    return np.asarray(pts), np.asarray(tris, dtype=np.int32)
