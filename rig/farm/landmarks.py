"""Where a head's landmarks sit on its surface, as barycentric points of its triangles.

The landmarks are the iBUG 68 and the two pupils: on every head with the built-in head's
vertices (the built-in head, its rigged and conformed copies) the vertices placed on it
(faces_core/data/ibug70.toml, by rig.farm.ibug_layout); on a head the importer made (the
realistic head, `faces import-face` heads), the vertices it carried them to (its group
`landmarks.ibug70`, faces_core.head.ibug). Any other head gives its own named landmarks
(head.landmarks: eye corners, lid and lip midpoints, brow ends, pupils, ...).
Each landmark vertex is carried to a point inside one of its own part's
triangles next to it: half way from the vertex towards the middle of the largest such
triangle. A landmark vertex on the border of two parts (a lip corner, a brow's end) then
projects onto its own part's pixels, where the mask puts it, instead of onto the border.
The points move with the mesh, since they are fixed weights of three vertices. A
landmark is visible in an image when the pixel it projects to shows its own triangle or
one touching it (the ID pass says which triangle each pixel shows).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from faces_core.head.head import Head
from faces_core.head.ibug import GROUP as IBUG_GROUP
from faces_core.head.ibug import layout as ibug_layout
from rig.farm.parts import part_names, vertex_parts

TOWARDS_VERTEX = 1.0 / 3.0    # weight of the landmark vertex: the triangle's centre, furthest from other parts


IBUG_NAMES = [f"ibug_{i:02d}" for i in range(68)] + ["pupil_r", "pupil_l"]


def landmark_vertices(head: Head) -> tuple[str, list[str], list[int]]:
    """(scheme, names, vertex indices): 'ibug70' on the built-in head's mesh and on heads
    that carry the points (group landmarks.ibug70), else 'named'."""
    if IBUG_GROUP in head.groups and len(head.groups[IBUG_GROUP]) == len(IBUG_NAMES):
        return "ibug70", list(IBUG_NAMES), [int(v) for v in head.groups[IBUG_GROUP]]
    data = ibug_layout()
    if head.vertex_count == int(data["vertex_count"]):
        return "ibug70", list(IBUG_NAMES), [int(v) for v in data["vertices"]]
    names = sorted(head.landmarks)
    return "named", names, [int(head.landmarks[n]) for n in names]


@dataclass(frozen=True)
class SurfaceLandmarks:
    scheme: str
    names: list[str]
    parts: list[str]
    triangles: np.ndarray       # (n, 3) vertex indices
    weights: np.ndarray         # (n, 3) barycentric weights
    around: list[frozenset[int]]  # the triangles touching each landmark's triangle

    def points(self, positions: np.ndarray) -> np.ndarray:
        """(n, 3) landmark positions on a frame's vertex positions."""
        pos = np.asarray(positions, dtype=np.float64)
        return np.einsum("nk,nkd->nd", self.weights, pos[self.triangles])


def surface_landmarks(head: Head) -> SurfaceLandmarks:
    parts = vertex_parts(head)
    names_of = part_names()
    triangles = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
    rest = np.asarray(head.positions, dtype=np.float64)
    scheme, names, vertices = landmark_vertices(head)
    chosen_tris, chosen_weights, chosen_parts = [], [], []
    for v in vertices:
        part = parts[v]
        around = triangles[(triangles == v).any(axis=1)]
        own = around[(parts[around] == part).all(axis=1)] if len(around) else around
        if len(own) == 0:
            chosen_tris.append([v, v, v])
            chosen_weights.append([1.0, 0.0, 0.0])
        else:
            a, b, c = rest[own[:, 0]], rest[own[:, 1]], rest[own[:, 2]]
            area = np.abs(np.cross(b - a, c - a)[:, 2])     # as seen from the front
            tri = own[int(np.argmax(area))]
            others = (1.0 - TOWARDS_VERTEX) / 3.0
            weights = [TOWARDS_VERTEX + others if t == v else others for t in tri]
            chosen_tris.append(list(tri))
            chosen_weights.append(weights)
        chosen_parts.append(names_of[int(part)])
    around = [frozenset(np.flatnonzero(np.isin(triangles, tri).any(axis=1)).tolist()) for tri in chosen_tris]
    return SurfaceLandmarks(scheme, names, chosen_parts, np.array(chosen_tris, dtype=np.int64),
                            np.array(chosen_weights, dtype=np.float64), around)
