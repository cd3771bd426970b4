"""Where each eyeball vertex lies on its eye, for drawing the iris and pupil per pixel.

Each eye (the sclera, iris and pupil vertices on one side of the face) is fitted with a
sphere; its axis runs from the centre through the pupil. Every eye vertex gets its unit
direction from the centre in the eye's own frame (z along the axis), which moves with
the vertex as the eye turns. The eye shader reads the angle from the axis to tell pupil,
iris and sclera apart per pixel, so the limbus is a true circle however coarse the mesh
is, and the angle about the axis for the iris's radial fibres.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from faces_core.head.head import Head
from faces_core.render.regions import eye_vertices


@dataclass(frozen=True)
class EyeSurface:
    directions: np.ndarray   # (N, 3) float32, eye frame; zero off the eyes
    iris_cos: float          # cosine of the angle from the axis to the limbus
    pupil_cos: float         # ... to the pupil's edge


def fit_sphere(points: np.ndarray) -> np.ndarray:
    """Least-squares centre of the sphere through `points`."""
    a = np.c_[2.0 * points, np.ones(len(points))]
    b = (points ** 2).sum(axis=1)
    solution, *_ = np.linalg.lstsq(a, b, rcond=None)
    return solution[:3]


def _frame(axis: np.ndarray) -> np.ndarray:
    """Rows x, y, z of a frame with z along `axis` and x as near the head's x as can be."""
    z = axis / np.linalg.norm(axis)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z])


def eye_surface(head: Head) -> EyeSurface:
    pos = np.asarray(head.positions, dtype=np.float64)
    eye = eye_vertices(head)
    directions = np.zeros((len(pos), 3), dtype=np.float32)
    iris_cos, pupil_cos = [], []
    cx = float(np.median(pos[:, 0]))
    names = list(head.material_names)
    material = (np.zeros(len(pos), dtype=np.int64) if head.vertex_material is None
                else np.asarray(head.vertex_material))
    pupil = material == names.index("pupil") if "pupil" in names else np.zeros(len(pos), bool)
    iris = material == names.index("iris") if "iris" in names else np.zeros(len(pos), bool)
    for side in (pos[:, 0] < cx, pos[:, 0] >= cx):
        part = eye & side
        if part.sum() < 8 or not (pupil & part).any():
            continue
        centre = fit_sphere(pos[part])
        axis = pos[pupil & part].mean(axis=0) - centre
        frame = _frame(axis)
        d = pos[part] - centre
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        local = d @ frame.T
        directions[part] = local
        cos_all = local[:, 2]
        in_pupil, in_iris = pupil[part], iris[part]
        sclera = ~(in_pupil | in_iris)
        if in_iris.any() and sclera.any():
            iris_cos.append(0.5 * (cos_all[in_iris].min() + min(cos_all[sclera].max(), cos_all[in_iris].min())))
        if in_pupil.any():
            edge = cos_all[in_pupil].min()
            inner = cos_all[in_iris].max() if in_iris.any() else edge
            pupil_cos.append(0.5 * (edge + max(min(inner, 1.0), edge)))
    return EyeSurface(directions, float(np.mean(iris_cos)) if iris_cos else 0.9,
                      float(np.mean(pupil_cos)) if pupil_cos else 0.98)
