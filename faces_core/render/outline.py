"""The outline's edges: where a frame's image has hard steps along the mesh, found on the
CPU each frame for the anti-aliasing of a single-sample frame (natural.py's `antialias`).
"""
from __future__ import annotations

import numpy as np

from faces_core.render.regions import BLENDED_MATERIALS, eye_vertices


class Outline:
    """The edges along which the image has hard steps: open edges (the neck's cut, the
    lids' margins, the mouth), edges between two materials, and each frame's silhouette
    (an edge whose ends' normals turn to and away from the viewer: `edges`; or one
    between a facet wound to the viewer and one wound away, as the rasteriser culls
    them: `edges_between_facets`, where the drawn outline lies to the pixel, which the
    anti-aliasing by coverage needs). Not the
    eyeballs' own edges (the eye shader draws its circles per pixel) nor the borders
    between skin, lips and brows (blended smooth)."""

    def __init__(self, head):
        tri = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
        edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
        edges.sort(axis=1)
        unique, inverse, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
        material = (np.zeros(head.vertex_count, dtype=np.int64) if head.vertex_material is None
                    else np.asarray(head.vertex_material))
        names = np.asarray(list(head.material_names) or ["skin"], dtype=object)
        blended = np.isin(names, BLENDED_MATERIALS)[material]
        eye = eye_vertices(head)
        a, b = unique[:, 0], unique[:, 1]
        smooth_border = blended[a] & blended[b]
        self.fixed = (((counts == 1) & ~(eye[a] & eye[b]))
                      | ((material[a] != material[b]) & ~smooth_border))
        self.pairs = counts >= 2
        self.unique = unique.astype(np.int32)
        self.edge_count = len(unique)
        # per frame only the edges between two facets that are not outline anyway are tested
        self._fixed_edges = np.ascontiguousarray(self.unique[self.fixed])
        self._candidates = np.ascontiguousarray(self.unique[self.pairs & ~self.fixed])
        self._candidate_ends = (np.ascontiguousarray(self._candidates[:, 0]),
                                np.ascontiguousarray(self._candidates[:, 1]))
        # the two facets on each candidate edge (edges' rows run facet by facet, three times)
        facet = np.tile(np.arange(len(tri)), 3)[np.argsort(inverse.ravel(), kind="stable")]
        first = np.r_[0, np.cumsum(counts)[:-1]]
        candidate = self.pairs & ~self.fixed
        self._candidate_facets = (facet[first[candidate]], facet[first[candidate] + 1])
        self._corners = tuple(np.ascontiguousarray(tri[:, k].astype(np.int32)) for k in range(3))

    def edges_between_facets(self, positions: np.ndarray, view: np.ndarray, perspective: bool) -> np.ndarray:
        """(K, 2) int32 outline edges of a posed head seen through the 4x4 `view` matrix:
        the fixed ones and those between a facet wound one way on the screen and one wound
        the other (the sign of each facet's area in the image plane)."""
        seen = positions @ view[:3, :3].T.astype(np.float32) + view[:3, 3].astype(np.float32)
        x, y = seen[:, 0], seen[:, 1]
        if perspective:
            depth = np.minimum(seen[:, 2], -1e-6)
            x, y = x / depth, y / depth
        a, b, c = self._corners
        area = (x[b] - x[a]) * (y[c] - y[a]) - (y[b] - y[a]) * (x[c] - x[a])
        facing = area > 0
        first, second = self._candidate_facets
        return np.concatenate([self._fixed_edges, self._candidates[facing[first] != facing[second]]])

    def edges(self, positions: np.ndarray, normals: np.ndarray, towards_viewer: np.ndarray,
              eye: np.ndarray | None) -> np.ndarray:
        """(K, 2) int32 outline edges of a posed head; `eye` is the camera's position in
        head coordinates (perspective), else the viewer lies along `towards_viewer`."""
        if eye is None:
            facing = normals @ towards_viewer.astype(np.float32) > 0
        else:
            facing = np.einsum("ij,ij->i", normals, eye.astype(np.float32) - positions) > 0
        first, second = self._candidate_ends
        return np.concatenate([self._fixed_edges, self._candidates[facing[first] != facing[second]]])

