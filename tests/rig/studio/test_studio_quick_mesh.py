"""The quick frame's lighter skin and eyes (rig/studio/light_skin.py) and how the mesh
message sends them: a third of the skin's facets, on the skin's own vertices, covering the
same face, its lip line, mouth opening, lids and borders between materials kept; about half
of the sclera's and the cornea's, the limbus, the pupil's edge and the lids' edges kept."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core.render.palette import Palette
from rig.studio.light_skin import LID_EDGE_REACH, LID_REACH, _edges, light_eyes, light_skin
from rig.studio.mesh import mesh_arrays


@pytest.fixture(scope="module", params=["default", "realistic"])
def head_mesh(request):
    """(head, full skin facets, light skin facets, mesh info, all parts) of a built-in head."""
    if request.param == "default":
        from faces_core.head.default import build_default_head as build
    else:
        from faces_core.head.realistic import build_realistic_head as build
    head = build()
    info, body = mesh_arrays(head, Palette.default())
    ends = np.cumsum([0, *info["lengths"]])
    parts = [body[a:b] for a, b in zip(ends[:-1], ends[1:])]
    full = np.frombuffer(parts[0], dtype=np.uint32).reshape(-1, 3)
    quick = np.frombuffer(parts[10], dtype=np.uint32).reshape(-1, 3)
    skin = full[:(info["skin_indices"] - info["sclera_indices"]) // 3]
    light = quick[:info["light_skin_indices"] // 3]
    return head, skin, light, info, full, quick


def coverage(positions: np.ndarray, facets: np.ndarray, size: int = 200) -> np.ndarray:
    """(size, size) bool: the pixels the facets cover seen from the front (x, y)."""
    xy = positions[:, :2]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    grid = (xy - lo) / (hi - lo).max() * (size - 1)
    covered = np.zeros((size, size), dtype=bool)
    for a, b, c in grid[facets]:
        x0, y0 = np.floor(np.minimum(np.minimum(a, b), c)).astype(int)
        x1, y1 = np.ceil(np.maximum(np.maximum(a, b), c)).astype(int)
        px, py = np.meshgrid(np.arange(x0, x1 + 1), np.arange(y0, y1 + 1))
        d = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1])
        if abs(d) < 1e-12:
            continue
        u = ((b[1] - c[1]) * (px - c[0]) + (c[0] - b[0]) * (py - c[1])) / d
        v = ((c[1] - a[1]) * (px - c[0]) + (a[0] - c[0]) * (py - c[1])) / d
        inside = (u >= 0) & (v >= 0) & (u + v <= 1)
        covered[py[inside], px[inside]] = True
    return covered


def test_the_light_skin_is_a_third_of_the_facets_on_the_skins_own_vertices(head_mesh):
    head, skin, light, info, _, _ = head_mesh
    assert 0.30 < len(light) / len(skin) < 0.37
    assert np.isin(light, skin).all()                        # original vertices, of the skin only
    assert (light[:, 0] != light[:, 1]).all() and (light[:, 1] != light[:, 2]).all() \
        and (light[:, 0] != light[:, 2]).all()               # no degenerate facet
    assert len(np.unique(np.sort(light, axis=1), axis=0)) == len(light)
    # nearest the viewer first, as the full skin
    depth = np.asarray(head.positions)[light][:, :, 2].mean(axis=1)
    assert (np.diff(depth) <= 1e-9).all()


def test_the_light_skin_covers_the_face_the_full_skin_covers(head_mesh):
    head, skin, light, _, _, _ = head_mesh
    pos = np.asarray(head.positions, dtype=np.float64)
    full, quick = coverage(pos, skin), coverage(pos, light)
    assert (full ^ quick).sum() < 0.005 * full.sum()          # the silhouette, within half a percent

    def area(facets):
        p = pos[facets]
        return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()

    assert area(light) == pytest.approx(area(skin), rel=0.02)
    # facets keep their side: as many face the viewer (back faces are culled in a quick frame)
    def front_share(facets):
        p = pos[facets]
        normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        return float(((normal[:, 2] > 0) * np.linalg.norm(normal, axis=1)).sum() / np.linalg.norm(normal, axis=1).sum())

    assert front_share(light) == pytest.approx(front_share(skin), abs=0.02)


def test_the_lip_line_mouth_opening_lids_and_material_borders_are_kept(head_mesh):
    head, skin, light, _, _, _ = head_mesh
    material = np.asarray(head.vertex_material)
    names = list(head.material_names)
    full_edges = np.unique(_edges(skin), axis=0)
    light_edges = {tuple(e) for e in np.unique(_edges(light), axis=0)}
    borders = full_edges[material[full_edges[:, 0]] != material[full_edges[:, 1]]]
    lip_line = borders[(material[borders] == names.index("lip")).any(axis=1)
                       & (material[borders] == names.index("skin")).any(axis=1)]
    assert len(lip_line) > 20
    assert all(tuple(e) in light_edges for e in borders)      # every material border, edge for edge

    def open_edges(facets):
        edges, counts = np.unique(_edges(facets), axis=0, return_counts=True)
        return {tuple(e) for e in edges[counts == 1]}

    assert open_edges(light) == open_edges(skin)              # the mouth opening, the neck: the same borders
    from scipy.spatial import cKDTree

    from faces_core.render.regions import eye_vertices

    pos = np.asarray(head.positions)
    eyeballs = cKDTree(pos[eye_vertices(head)])
    # the lids' edges: the eye openings' borders (within 15 mm of an eyeball), edge for edge
    openings = [e for e in open_edges(skin) if eyeballs.query(pos[list(e)])[0].max() < 0.015]
    assert len(openings) > 40 and all(e in open_edges(light) for e in openings)
    vertices = np.unique(skin)
    touching = vertices[eyeballs.query(pos[vertices])[0] < LID_REACH]    # where a lid lies on the eye
    assert np.isin(touching, light).all()


def eye_parts(full, quick, skin, light, info):
    """(full sclera, full cornea, light sclera, light cornea) facets of the two buffers."""
    sclera = info["sclera_indices"] // 3
    light_sclera = info["light_sclera_indices"] // 3
    return (full[len(skin):len(skin) + sclera], full[len(skin) + sclera:],
            quick[len(light):len(light) + light_sclera], quick[len(light) + light_sclera:])


def test_the_mesh_message_sends_the_light_skin_then_the_light_sclera_and_cornea(head_mesh):
    _, skin, light, info, full, quick = head_mesh
    assert info["light_skin_indices"] == light.size
    assert len(quick) == len(light) + (info["light_sclera_indices"] + info["light_cornea_indices"]) // 3
    assert len(full) == len(skin) + (info["sclera_indices"] + info["cornea_indices"]) // 3
    assert info["lengths"][10] == quick.nbytes


def test_the_light_eyes_are_fewer_facets_on_their_own_eyes_vertices(head_mesh):
    head, skin, light, info, full, quick = head_mesh
    sclera, cornea, light_sclera, light_cornea = eye_parts(full, quick, skin, light, info)
    assert len(light_sclera) < 0.7 * len(sclera) and len(light_cornea) < 0.75 * len(cornea)
    assert np.isin(light_sclera, sclera).all() and np.isin(light_cornea, cornea).all()
    pos = np.asarray(head.positions)
    for part in (light_sclera, light_cornea):
        assert len(np.unique(np.sort(part, axis=1), axis=0)) == len(part)
        assert (np.diff(pos[part][:, :, 2].mean(axis=1)) <= 1e-9).all()     # nearest the viewer first


def test_the_light_eyes_keep_the_limbus_the_pupils_edge_and_the_lids_edges(head_mesh):
    head, skin, light, info, full, quick = head_mesh
    sclera, cornea, light_sclera, light_cornea = eye_parts(full, quick, skin, light, info)

    def open_edges(facets):
        edges, counts = np.unique(_edges(facets), axis=0, return_counts=True)
        return {tuple(e) for e in edges[counts == 1]}

    # the cornea's rim (the limbus) and the sclera's round it, edge for edge
    assert len(open_edges(cornea)) > 20 and open_edges(light_cornea) == open_edges(cornea)
    assert open_edges(light_sclera) == open_edges(sclera)
    material = np.asarray(head.vertex_material)
    pupil = list(head.material_names).index("pupil")
    edges, counts = np.unique(_edges(cornea), axis=0, return_counts=True)
    on_pupil = (material[edges] == pupil).sum(axis=1)
    # the pupil's edge: its own disc's rim, or its border with the iris
    pupil_edge = edges[((on_pupil == 2) & (counts == 1)) | (on_pupil == 1)]
    light_edges = {tuple(e) for e in np.unique(_edges(light_cornea), axis=0)}
    assert len(pupil_edge) > 10 and all(tuple(e) in light_edges for e in pupil_edge)
    # the eyeball along the lids' edges (the eye openings' borders): every vertex kept
    from scipy.spatial import cKDTree

    pos = np.asarray(head.positions)
    eyeball = np.unique(np.concatenate([sclera, cornea]))
    openings = np.unique([v for e in open_edges(skin) for v in e])
    openings = openings[cKDTree(pos[eyeball]).query(pos[openings])[0] < 0.015]
    assert len(openings) > 40
    for part, light_part in ((sclera, light_sclera), (cornea, light_cornea)):
        vertices = np.unique(part)
        near = np.union1d(vertices[cKDTree(pos[vertices]).query(pos[openings])[1]],
                          vertices[cKDTree(pos[openings]).query(pos[vertices])[0] < LID_EDGE_REACH])
        assert len(near) > 10 and np.isin(near, light_part).all()


def test_no_eye_facets_give_no_light_eyes():
    from faces_core.head.default import build_default_head

    head = build_default_head()
    assert light_eyes(head, np.zeros((0, 3), dtype=np.uint32), np.zeros((head.vertex_count, 3))).shape == (0, 3)


def test_no_facets_give_no_light_skin():
    from faces_core.head.default import build_default_head

    assert light_skin(build_default_head(), np.zeros((0, 3), dtype=np.uint32)).shape == (0, 3)


def test_a_head_without_materials_gets_a_light_skin_with_its_borders():
    import dataclasses

    from faces_core.head.default import build_default_head

    head = dataclasses.replace(build_default_head(), vertex_material=None)
    facets = np.asarray(head.triangles, dtype=np.uint32).reshape(-1, 3)
    light = light_skin(head, facets)
    assert 0.30 < len(light) / len(facets) < 0.37 and np.isin(light, facets).all()
    edges, counts = np.unique(_edges(facets), axis=0, return_counts=True)
    light_edges = {tuple(e) for e in np.unique(_edges(light), axis=0)}
    assert all(tuple(e) in light_edges for e in edges[counts == 1])


def test_the_lid_points_come_sorted_by_x_and_split_between_the_eyes(head_mesh):
    head, _, _, info, _, _ = head_mesh
    natural, x = info["natural"], np.asarray(head.positions)[:, 0]
    for name in ("upper", "lower"):
        points = np.asarray(natural[f"{name}_lid"])
        split = natural[f"{name}_split"]
        assert len(points) > 10 and (np.diff(x[points]) >= 0).all()
        # (the eye program's LID_SPLIT: a vertex reads only its own eye's lid points)
        between = natural["eye_split_x"]
        assert (x[points[:split]] < between).all() and (x[points[split:]] >= between).all()
        assert 0 < split < len(points)
