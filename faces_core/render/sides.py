"""Which facets of a head can be seen from behind, for drawing with back faces culled.

On a closed surface wound consistently a facet seen from its back always lies behind
another seen from its front, so the live natural look culls back faces: the software
rasteriser then never sets up or depth-tests the far half of the head. A head is not
quite closed: through its open boundaries (the neck's cut, the mouth, the lids, gaps
around an ear) the inside of the skin shows, and an imported mesh may have facets wound
against their neighbours. Those facets are drawn a second time for their back side.

Which they are is found once per head by drawing its rest shape from the views the
camera takes (orbits about the vertical from one side to the other, orthographic and in
perspective) and keeping the facets whose back side is visible in any of them, with every
facet near the mouth's open boundaries (an open mouth shows the inside of the lips).
"""
from __future__ import annotations

from collections import OrderedDict

import moderngl
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from faces_core.geometry import vertex_normals
from faces_core.head.head import Head
from faces_core.render.ao import head_digest
from faces_core.render.camera import Camera
from faces_core.render.regions import eye_vertices

OPEN_REACH = 0.04     # head units (1 cm) from the mouth's open boundaries within which its inside may show
MOUTH_LANDMARKS = ("upper_lip_inner", "lower_lip_inner", "mouth_corner_l", "mouth_corner_r")
MOUTH_SIZE = 0.05     # head units from the mouth's centre within which a boundary loop is the mouth's
MIN_PIXELS = 4        # a facet counts as seen from behind with this many pixels in one view (not
                      # the odd pixel where a silhouette ends on a dense mesh)
ORBITS = np.arange(-90, 91, 10)
BAKE_SIZE = 512
_CACHE: OrderedDict[bytes, np.ndarray] = OrderedDict()
_CACHE_SIZE = 8

_ID_VERTEX = """#version 330
uniform mat4 u_view;
uniform mat4 u_proj;
in vec3 in_position;
void main() { gl_Position = u_proj * (u_view * vec4(in_position, 1.0)); }
"""
_ID_FRAGMENT = """#version 330
out int f_id;   // facet + 1 seen from behind, 0 from the front
void main() { f_id = gl_FrontFacing ? 0 : gl_PrimitiveID + 1; }
"""


def open_boundaries(head: Head) -> list[np.ndarray]:
    """The loops of edges with one facet (vertex indices of each), but not the eyeballs'
    own edges."""
    tri = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    eye = eye_vertices(head)
    open_ = unique[(counts == 1) & ~(eye[unique[:, 0]] & eye[unique[:, 1]])]
    n = head.vertex_count
    graph = coo_matrix((np.ones(len(open_)), (open_[:, 0], open_[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    on_loop = np.unique(open_)
    return [on_loop[label[on_loop] == k] for k in np.unique(label[on_loop])]


def mouth_boundary(head: Head) -> np.ndarray:
    """Vertex indices of the open boundaries that pass near the mouth (all of them, on a
    head without the mouth's landmarks)."""
    loops = open_boundaries(head)
    pos = np.asarray(head.positions, dtype=np.float64)
    mouth = [head.landmarks[name] for name in MOUTH_LANDMARKS if name in head.landmarks]
    if mouth:
        centre = pos[mouth].mean(axis=0)
        loops = [loop for loop in loops if np.linalg.norm(pos[loop] - centre, axis=1).min() < MOUTH_SIZE]
    return np.concatenate(loops) if loops else np.zeros(0, dtype=np.int64)


def flipped_facets(head: Head) -> np.ndarray:
    """(F,) bool: facets wound against the vertex normals around them."""
    pos = np.asarray(head.positions, dtype=np.float64)
    tri = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
    normals = vertex_normals(pos, tri)
    facet = np.cross(pos[tri[:, 1]] - pos[tri[:, 0]], pos[tri[:, 2]] - pos[tri[:, 0]])
    return np.einsum("ij,ij->i", facet, normals[tri].sum(axis=1)) < 0


def seen_from_behind(ctx: moderngl.Context, head: Head) -> np.ndarray:
    """(F,) bool: facets whose back side covers MIN_PIXELS at rest in some camera view."""
    tri = np.ascontiguousarray(head.triangles, dtype=np.int32).reshape(-1, 3)
    program = ctx.program(vertex_shader=_ID_VERTEX, fragment_shader=_ID_FRAGMENT)
    positions = ctx.buffer(np.ascontiguousarray(head.positions, dtype=np.float32).tobytes())
    indices = ctx.buffer(tri.tobytes())
    vao = ctx.vertex_array(program, [(positions, "3f", "in_position")], index_buffer=indices,
                           index_element_size=4)
    ids = ctx.texture((BAKE_SIZE, BAKE_SIZE), 1, dtype="i4")
    depth = ctx.depth_renderbuffer((BAKE_SIZE, BAKE_SIZE))
    framebuffer = ctx.framebuffer(color_attachments=[ids], depth_attachment=depth)
    most = np.zeros(len(tri), dtype=np.int64)
    try:
        framebuffer.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        for projection in ("ortho", "perspective"):
            for orbit in ORBITS:
                camera = Camera(projection, float(orbit), 1.0)
                program["u_view"].write(camera.view_matrix().T.astype("f4").tobytes())
                program["u_proj"].write(camera.projection_matrix().T.astype("f4").tobytes())
                framebuffer.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
                vao.render(moderngl.TRIANGLES)
                found = np.frombuffer(ids.read(), dtype=np.int32)
                pixels = np.bincount(found, minlength=len(tri) + 1)[1:]
                np.maximum(most, pixels, out=most)
    finally:
        for obj in (vao, indices, positions, program, framebuffer, ids, depth):
            obj.release()
    return most >= MIN_PIXELS


def two_sided_facets(ctx: moderngl.Context, head: Head) -> np.ndarray:
    """(F,) bool: the facets to draw from both sides (see the module docstring); kept per
    head geometry, as the occlusion bake is."""
    key = head_digest(head)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    pos = np.asarray(head.positions, dtype=np.float64)
    tri = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
    corners = np.zeros(len(pos), dtype=bool)
    corners[tri[seen_from_behind(ctx, head)].ravel()] = True
    boundary = pos[mouth_boundary(head)]   # the lids and the neck show no more when they move
    if len(boundary):
        distance, _ = cKDTree(boundary).query(pos, distance_upper_bound=OPEN_REACH)
        corners |= np.isfinite(distance)
    result = corners[tri].any(axis=1) | flipped_facets(head)
    _CACHE[key] = result
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return result
