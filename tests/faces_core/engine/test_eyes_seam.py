"""The seam between the skin's eye openings and the lids: lids move with the skin over
them and the opening's edge moves as one, for single actions and whole expressions."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import Engine, load_head

BROWS_AND_LIDS = {"AU1": 1.0, "AU4": 1.0, "AU6": 1.0, "AU7": 1.0}
NEIGHBOURS = 4          # skin vertices straight over a lid point, averaged by inverse-square distance


@pytest.fixture(scope="module")
def engine() -> Engine:
    return Engine(load_head())


def _faces(engine: Engine) -> list[dict[str, float]]:
    return [BROWS_AND_LIDS] + [{name: 1.0} for name in engine.expressions.names]


def _ids(values: dict[str, float]) -> str:
    return "+".join(values)


def _seam(engine: Engine, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Lid vertices where the lid meets the skin (closing weight 0), the skin vertices over
    each (nearest in direction from the eye centre) and their inverse-square weights."""
    head = engine.head
    rest = head.positions.astype(np.float64)
    centre = np.asarray(head.anchors[f"eye_center_{side}"], dtype=np.float64)
    seam = []
    for which in ("upper", "lower"):
        group = np.asarray(head.groups[f"lid_{which}_{side}"])
        seam.append(group[np.asarray(head.weights[f"lid_{which}_{side}"])[group] == 0.0])
    seam = np.concatenate(seam)
    eye = set()
    for part in ("lid_upper", "lid_lower", "eyeball"):
        for s in "lr":
            eye.update(int(v) for v in head.groups[f"{part}_{s}"])
    lid_radius = np.linalg.norm(rest[seam] - centre, axis=1).max()
    skin = np.array([int(v) for v in head.groups["skin"] if int(v) not in eye
                     and np.linalg.norm(rest[v] - centre) < 2.0 * lid_radius])

    def unit(points):
        rel = points - centre
        return rel / np.linalg.norm(rel, axis=1)[:, None]
    apart = np.linalg.norm(unit(rest[seam])[:, None] - unit(rest[skin])[None], axis=2)
    nearest = np.argsort(apart, axis=1)[:, :NEIGHBOURS]
    weight = 1.0 / np.take_along_axis(apart, nearest, axis=1) ** 2
    return seam, skin[nearest], weight / weight.sum(axis=1, keepdims=True), centre


@pytest.mark.parametrize("values", [BROWS_AND_LIDS, {"anger": 1.0}, {"sadness": 1.0}, {"surprise": 1.0},
                                    {"fear": 1.0}, {"disgust": 1.0}, {"happiness": 1.0}, {"wink": 1.0}],
                         ids=_ids)
def test_lid_seams_move_with_the_skin_over_them(engine, values):
    """Along the eyeball (the lid may only be held out on its sphere) a seam vertex moves
    as the skin over it does; without the attachment it stayed put while the skin moved
    up to 0.03 head units."""
    rest = engine.head.positions.astype(np.float64)
    frame = engine.evaluate(values).positions.astype(np.float64)
    for side in "lr":
        seam, over, weight, centre = _seam(engine, side)
        skin_moved = (weight[:, :, None] * (frame[over] - rest[over])).sum(axis=1)
        mismatch = (frame[seam] - rest[seam]) - skin_moved
        radial = (frame[seam] - centre) / np.linalg.norm(frame[seam] - centre, axis=1)[:, None]
        along = mismatch - (mismatch * radial).sum(axis=1)[:, None] * radial
        assert np.linalg.norm(along, axis=1).max() < 1e-4, (values, side)
        assert np.abs(skin_moved).max() > 0.0 or values == {"wink": 1.0}


@pytest.mark.parametrize("values", [BROWS_AND_LIDS, {"anger": 1.0}, {"sadness": 1.0}, {"surprise": 1.0},
                                    {"AU45": 1.0, "AU4": 1.0}, {"AU5": 1.0, "AU1": 1.0}], ids=_ids)
def test_lids_stay_on_or_outside_their_spheres_and_under_the_skin(engine, values):
    """Following the skin never takes a lid inside its own sphere, and the skin round the
    opening never comes nearer the eye centre than any lid."""
    rest = engine.head.positions.astype(np.float64)
    frame = engine.evaluate(values).positions.astype(np.float64)
    for eye in engine.eyes:
        lids = eye.seam_lids
        now = np.linalg.norm(frame[lids] - eye.center, axis=1)
        assert (now >= np.linalg.norm(rest[lids] - eye.center, axis=1) - 1e-5).all(), (values, eye.side)
        skin = np.linalg.norm(frame[eye.seam_skin] - eye.center, axis=1)
        assert skin.min() >= eye.seam_lid_radius.max() - 1e-5, (values, eye.side)


def _edge_in_order(engine: Engine, side: str) -> np.ndarray:
    head = engine.head
    centre = np.asarray(head.anchors[f"eye_center_{side}"], dtype=np.float64)
    lid = np.concatenate([head.groups[f"lid_upper_{side}"], head.groups[f"lid_lower_{side}"]])
    reach = 1.25 * np.linalg.norm(head.positions[lid] - centre, axis=1).max()
    on_eye = np.zeros(head.vertex_count, dtype=bool)
    for part in ("lid_upper", "lid_lower", "eyeball"):
        for s in "lr":
            on_eye[head.groups[f"{part}_{s}"]] = True
    tri = head.triangles[~on_eye[head.triangles].any(axis=1)]
    edges, count = np.unique(np.sort(tri[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0, return_counts=True)
    edge = np.unique(edges[count == 1])     # edges of one triangle only: the skin's openings
    edge = edge[np.linalg.norm(head.positions[edge] - centre, axis=1) < reach]
    rel = head.positions[edge] - centre
    return edge[np.argsort(np.arctan2(rel[:, 1], rel[:, 0]))]


def test_the_opening_edge_is_found_round_each_eye(engine):
    for side in "lr":
        edge = _edge_in_order(engine, side)
        assert len(edge) >= 8
        centre = np.asarray(engine.head.anchors[f"eye_center_{side}"])
        angles = np.sort(np.arctan2(*(engine.head.positions[edge] - centre)[:, [1, 0]].T))
        assert np.diff(np.concatenate([angles, [angles[0] + 2 * np.pi]])).max() < np.pi / 2


@pytest.mark.parametrize("values", [BROWS_AND_LIDS, {"anger": 1.0}, {"sadness": 1.0}], ids=_ids)
def test_neighbouring_edge_vertices_move_together(engine, values):
    """The muscles' pull evened out across the opening's edge: next to each other round
    the opening, two edge vertices moved up to 0.018 head units apart before the seam; under
    0.0075 (1.9 mm) now that the brows and the cheek move as far as a real face's (6-10 mm)."""
    rest = engine.head.positions.astype(np.float64)
    frame = engine.evaluate(values).positions.astype(np.float64)
    for side in "lr":
        edge = _edge_in_order(engine, side)
        moved = frame[edge] - rest[edge]
        shear = np.linalg.norm(moved - np.roll(moved, 1, axis=0), axis=1).max()
        assert shear < 0.0075, (values, side, shear)


def test_the_compiled_seam_hold_is_the_numpy_one(engine, monkeypatch):
    """The compiled loop is a speed-up of Eye._hold_seam, never a second definition."""
    from faces_core.engine import compiled
    if not compiled.AVAILABLE:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(7)
    for eye in engine.eyes:
        pulled = engine.head.positions.astype(np.float64)
        pulled[eye.seam_skin] += rng.normal(0.0, 0.006, (len(eye.seam_skin), 3))
        fast = pulled.copy()
        eye._hold_seam(fast)
        monkeypatch.setattr(compiled, "AVAILABLE", False)
        plain = pulled.copy()
        eye._hold_seam(plain)
        monkeypatch.setattr(compiled, "AVAILABLE", True)
        assert np.abs(fast - pulled).max() > 1e-4
        assert np.allclose(fast, plain, atol=1e-12, rtol=0.0)
