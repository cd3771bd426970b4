"""A quick frame's skin: about a third of the skin's facets, on a subset of its vertices.

Software GL (SwiftShader, the studio's headless browser and many a laptop without a GPU)
pays per facet more than per pixel at a quick frame's 256x256, where the full skin's
facets cover about 3 pixels each. So a quick frame (a held slider) draws a decimated
element buffer instead, made once per head from the rest mesh by meshoptimizer's
simplifier: quadric error, each collapse moving a vertex onto a neighbour that stays, so
every facet left references vertices of the original mesh and the frames' positions and
normals serve it unchanged (no per-frame work). The refined frame draws the full skin.

What reads on a face is kept by locking its vertices (never collapsed away, others may
collapse onto them): the skin's open borders (the mouth opening, the eye openings the
lids' edges run round, the neck), the borders between its materials (the lip line, brows,
teeth, the mouth's inside), the skin within `LID_REACH` of an eyeball (where a lid lies on
it) and the front view's outline (the silhouette's edges, between a facet facing the viewer
and one facing away in the rest pose, at the ends of their row or column of the skin: the
insides of the ears and nostrils are left to the error). The vertex normals and the natural look's albedo and occlusion
weigh in the error too, so the shading's curvature and colour go last.
"""
from __future__ import annotations

import ctypes

import numpy as np
from scipy.spatial import cKDTree

from faces_core.geometry import vertex_normals
from faces_core.head.head import Head
from faces_core.render.regions import eye_vertices

LIGHT_SHARE = 1.0 / 3.0      # of the skin's facets a quick frame draws
LIGHT_ERROR = 0.01           # at most this deformation (of the mesh's extent): a limit, not the aim
LID_REACH = 0.004            # m: skin this near an eyeball (a lid lying on it) is kept
OUTLINE_CELLS = 128          # rows and columns the outline is found in (a quick frame: 256 pixels)
NORMAL_WEIGHT = 0.5          # the vertex normals' weight in the error, against the position's
SHADING_WEIGHT = 1.0         # the shading's (albedo, occlusion: what a quick frame's colour comes from)

_P = ctypes.POINTER
# meshopt_simplifyWithAttributes (meshoptimizer.h). The Python package's own wrapper of it
# leaves the C function's argument types unset (its float arguments fail to convert), so
# it is called through this prototype.
_SIMPLIFY = ctypes.CFUNCTYPE(
    ctypes.c_size_t, _P(ctypes.c_uint), _P(ctypes.c_uint), ctypes.c_size_t, _P(ctypes.c_float), ctypes.c_size_t,
    ctypes.c_size_t, _P(ctypes.c_float), ctypes.c_size_t, _P(ctypes.c_float), ctypes.c_size_t, _P(ctypes.c_ubyte),
    ctypes.c_size_t, ctypes.c_float, ctypes.c_uint, _P(ctypes.c_float))


def _edges(facets: np.ndarray) -> np.ndarray:
    """(3F, 2) int64 each facet's three edges, low index first."""
    e = np.concatenate([facets[:, [0, 1]], facets[:, [1, 2]], facets[:, [2, 0]]]).astype(np.int64)
    return np.sort(e, axis=1)


def _borders(head: Head, facets: np.ndarray) -> np.ndarray:
    """(N,) bool: the vertices on the open borders of `facets` (an edge of one facet only)
    and on the borders between the head's materials."""
    n = head.vertex_count
    kept = np.zeros(n, dtype=bool)
    edges = _edges(facets)
    # each edge once, by one number (np.unique's axis=0 sorts rows several times slower)
    keys, counts = np.unique(edges[:, 0] * n + edges[:, 1], return_counts=True)
    edges = np.stack([keys // n, keys % n], axis=1)
    kept[edges[counts == 1].ravel()] = True                                  # open borders
    if head.vertex_material is not None:
        material = np.asarray(head.vertex_material)
        kept[edges[material[edges[:, 0]] != material[edges[:, 1]]].ravel()] = True    # material borders
    return kept


def kept_vertices(head: Head, facets: np.ndarray) -> np.ndarray:
    """(N,) bool: the vertices of `facets` the light skin keeps (see the module's text)."""
    pos = np.asarray(head.positions, dtype=np.float64)
    n = len(pos)
    kept = _borders(head, facets)
    edges = _edges(facets)
    key = edges[:, 0] * n + edges[:, 1]
    order = np.argsort(key, kind="stable")
    key = key[order]
    first = np.r_[True, key[1:] != key[:-1]]
    vertices = np.unique(facets)
    eye = eye_vertices(head)
    if eye.any():
        distance, _ = cKDTree(pos[eye]).query(pos[vertices])
        kept[vertices[distance < LID_REACH]] = True              # the lids' edges
    normal = np.cross(pos[facets[:, 1]] - pos[facets[:, 0]], pos[facets[:, 2]] - pos[facets[:, 0]])
    facing = np.tile(normal[:, 2] > 0, 3)[order]
    # a shared edge whose two facets face different ways: a silhouette from the front
    silhouette = ~first & (facing != np.r_[False, facing[:-1]])
    on = np.zeros(n, dtype=bool)
    on[edges[order][silhouette].ravel()] = True
    kept |= on & _on_outline(pos, vertices)      # its outer outline, not the ears' or nostrils' insides
    return kept


def _on_outline(pos: np.ndarray, vertices: np.ndarray, cells: int = OUTLINE_CELLS) -> np.ndarray:
    """(N,) bool: which of `vertices` lie on the front view's outline: within a cell of
    the leftmost or rightmost of their row's vertices, or the top or bottom of their
    column's, `cells` rows and columns across the vertices' extent."""
    xy = pos[vertices, :2]
    lo, size = xy.min(axis=0), max(float(np.ptp(xy, axis=0).max()), 1e-12) / cells
    cell = np.minimum(((xy - lo) / size).astype(np.int64), cells)
    out = np.zeros(len(pos), dtype=bool)
    for along, across in ((0, 1), (1, 0)):      # rows (left and right ends), then columns
        band = cell[:, across]
        low = np.full(cells + 1, np.inf)
        high = np.full(cells + 1, -np.inf)
        np.minimum.at(low, band, xy[:, along])
        np.maximum.at(high, band, xy[:, along])
        end = (xy[:, along] <= low[band] + size) | (xy[:, along] >= high[band] - size)
        out[vertices[end]] = True
    return out


def light_skin(head: Head, facets: np.ndarray, shading: np.ndarray | None = None,
               share: float = LIGHT_SHARE) -> np.ndarray:
    """(K, 3) uint32: `facets` (the skin's, (F, 3)) decimated to about `share` of them,
    referencing only their own vertices, nearest the viewer first (as the full skin).
    `shading` ((N, k), at most 29 columns: the natural look's albedo and occlusion) weighs
    in the error with the normals, so where the colour changes keeps its vertices."""
    facets = np.ascontiguousarray(facets, dtype=np.uint32).reshape(-1, 3)
    if len(facets) == 0:
        return facets
    shading = np.zeros((head.vertex_count, 0)) if shading is None else \
        np.asarray(shading).reshape(head.vertex_count, -1)
    return _decimated(head, facets, shading, [SHADING_WEIGHT] * shading.shape[1], kept_vertices(head, facets), share,
                      LIGHT_ERROR)


def _decimated(head: Head, facets: np.ndarray, extra: np.ndarray, extra_weights: list[float], lock: np.ndarray,
               share: float, error_limit: float) -> np.ndarray:
    """(K, 3) uint32: meshoptimizer's simplifier on `facets` ((F, 3) uint32), the `lock`ed
    vertices kept, the rest shape's vertex normals and the `extra` per-vertex attributes
    weighing in the error; nearest the viewer first."""
    from meshoptimizer._loader import lib

    pos = np.ascontiguousarray(head.positions, dtype=np.float32)
    normals = vertex_normals(pos, np.asarray(head.triangles).reshape(-1, 3))
    attributes = np.ascontiguousarray(np.hstack([normals, extra]), dtype=np.float32)
    weights = np.array([NORMAL_WEIGHT] * 3 + list(extra_weights), dtype=np.float32)
    facets = np.ascontiguousarray(facets, dtype=np.uint32)
    lock = np.ascontiguousarray(lock, dtype=np.uint8)
    out = np.zeros(facets.size, dtype=np.uint32)
    error = ctypes.c_float(0.0)
    simplify = _SIMPLIFY(("meshopt_simplifyWithAttributes", lib))
    count = simplify(out.ctypes.data_as(_P(ctypes.c_uint)), facets.ctypes.data_as(_P(ctypes.c_uint)), facets.size,
                     pos.ctypes.data_as(_P(ctypes.c_float)), len(pos), 12,
                     attributes.ctypes.data_as(_P(ctypes.c_float)), attributes.shape[1] * 4,
                     weights.ctypes.data_as(_P(ctypes.c_float)), len(weights), lock.ctypes.data_as(_P(ctypes.c_ubyte)),
                     max(3, int(round(len(facets) * share)) * 3), error_limit, 0, ctypes.byref(error))
    light = out[:count].reshape(-1, 3)
    depth = pos[light][:, :, 2].mean(axis=1)
    return np.ascontiguousarray(light[np.argsort(-depth, kind="stable")])


EYE_SHARE = 0.5              # of the sclera's and the cornea's facets a quick frame draws
EYE_ERROR = 0.005            # their deformation's limit (of the mesh's extent: about a millimetre)
LID_EDGE_REACH = 0.002       # m: eyeball this near a lid's edge (where the eye's outline is) is kept
OPENING_REACH = 0.015        # m: the skin's open borders this near an eyeball are the lids' edges
DIRECTION_WEIGHT = 1.0       # the eye directions' weight (the iris and pupil are drawn from them)


def eye_kept_vertices(head: Head, facets: np.ndarray) -> np.ndarray:
    """(N,) bool: the vertices of the eye `facets` (a sclera's or a cornea's) the light
    eyes keep: their open borders (the limbus, the sclera's rim round the cornea), the
    borders between materials (iris and pupil) and the eyeball along the lids' edges (each
    edge vertex's nearest, and all within `LID_EDGE_REACH`)."""
    pos = np.asarray(head.positions, dtype=np.float64)
    kept = _borders(head, facets)                    # the limbus, the rim, iris and pupil
    eye = eye_vertices(head)
    triangles = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
    around = triangles[~eye[triangles].any(axis=1)]                          # the skin's facets
    skin_edges, skin_counts = np.unique(_edges(around), axis=0, return_counts=True)
    border = np.unique(skin_edges[skin_counts == 1])
    ball = cKDTree(pos[eye])
    opening = border[ball.query(pos[border])[0] < OPENING_REACH]             # the lids' edges
    if len(opening):
        vertices = np.unique(facets)
        kept[vertices[cKDTree(pos[vertices]).query(pos[opening])[1]]] = True        # each's nearest
        kept[vertices[cKDTree(pos[opening]).query(pos[vertices])[0] < LID_EDGE_REACH]] = True
    return kept


def light_eyes(head: Head, facets: np.ndarray, directions: np.ndarray, share: float = EYE_SHARE) -> np.ndarray:
    """(K, 3) uint32: eye `facets` (a sclera's or a cornea's, (F, 3)) decimated to about
    `share` of them, on their own vertices, nearest the viewer first. `directions` ((N, 3):
    where each vertex lies on its eye, what the eye program draws the iris and pupil from)
    weigh in the error with the normals."""
    facets = np.ascontiguousarray(facets, dtype=np.uint32).reshape(-1, 3)
    if len(facets) == 0:
        return facets
    return _decimated(head, facets, np.asarray(directions).reshape(head.vertex_count, 3), [DIRECTION_WEIGHT] * 3,
                      eye_kept_vertices(head, facets), share, EYE_ERROR)
