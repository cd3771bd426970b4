"""Waters muscle kernels against the per-vertex reference, and their continuity."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from faces_core.head.head import Muscle
from faces_core.engine.muscles import (contract, contract_all, displacement, prepare_muscle,
                                sphincter_frame)
from rig.benchmarks.muscle_reference import (REFERENCE, reference_apply, reference_linear, reference_sheet,
                              reference_sphincter)

RNG = np.random.default_rng(1234)


def linear(origin=(0.0, 0.0, 0.0), insertion=(0.0, 0.2, 0.05), **params) -> Muscle:
    prm = dict(omega=40.0, rs=0.2, rf=0.35, k=0.8, c=0.5)
    prm.update(params)
    return Muscle("lin", "linear", np.array(origin, float), np.array(insertion, float), prm)


def sphincter(**params) -> Muscle:
    prm = dict(lx=0.2, ly=0.1, k=0.7, axis=(1.0, 0.2, 0.0), depth=0.15)
    prm.update(params)
    return Muscle("sph", "sphincter", np.array([0.0, 0.0, 0.3]), np.array([0.0, 0.1, 1.3]), prm)


def sheet(**params) -> Muscle:
    prm = dict(rf=0.25, width=0.1, xt=0.4, k=0.6, c=0.4, lateral=(1.0, 0.0, 0.0))
    prm.update(params)
    return Muscle("sht", "sheet", np.array([0.0, 0.4, 0.0]), np.array([0.0, 0.1, 0.1]), prm)


def random_points(n: int, centre, spread: float) -> np.ndarray:
    return np.asarray(centre, float) + RNG.uniform(-spread, spread, size=(n, 3))


def curved_sheet(n: int = 40) -> np.ndarray:
    """A face-like curved grid, float32 like a head's positions."""
    x, y = np.meshgrid(np.linspace(-0.4, 0.4, n), np.linspace(-0.45, 0.45, n))
    z = 0.3 - 0.8 * x ** 2 - 0.3 * y ** 2
    return np.stack([x, y, z], axis=-1).reshape(-1, 3).astype(np.float32)


CASES = [
    (linear(), reference_linear, (0.0, 0.2, 0.05)),
    (linear(omega=120.0, rs=0.1, rf=0.4, insertion=(0.1, -0.1, 0.2)), reference_linear, (0.1, -0.1, 0.2)),
    (sphincter(), reference_sphincter, (0.0, 0.0, 0.3)),
    (sphincter(depth=None, lx=0.1, ly=0.25), reference_sphincter, (0.0, 0.0, 0.3)),
    (sphincter(hole=0.3), reference_sphincter, (0.0, 0.0, 0.3)),
    (sheet(), reference_sheet, (0.0, 0.2, 0.05)),
    (sheet(lateral=None), reference_sheet, (0.0, 0.2, 0.05)),
]


@pytest.mark.parametrize("muscle,reference,centre", CASES)
@pytest.mark.parametrize("tension", [0.3, 1.0])
def test_kernel_matches_reference_on_random_points(muscle, reference, centre, tension):
    p = random_points(3000, centre, 0.45)
    expected = reference(p, muscle, tension, 0.9)
    got = p.copy()
    contract(got, prepare_muscle(muscle, p, np.arange(len(p))), tension, 0.9)
    assert np.abs(got - expected).max() < 1e-5
    assert np.abs(expected - p).max() > 1e-3, "the case must move some nodes"


@pytest.mark.parametrize("muscle,reference,centre", CASES)
def test_kernel_matches_reference_on_surface_geometry(muscle, reference, centre):
    p = curved_sheet()
    domain = np.arange(0, len(p), 2)  # every other node may move
    expected = reference(p.astype(np.float64), muscle, 0.8, 1.0, domain=domain)
    got = p.copy()
    contract(got, prepare_muscle(muscle, p, domain), 0.8, 1.0)
    assert got.dtype == np.float32
    assert np.abs(got - expected).max() < 1e-5
    untouched = np.setdiff1d(np.arange(len(p)), domain)
    assert np.array_equal(got[untouched], p[untouched])


def test_sequence_from_current_positions_matches_reference():
    p = curved_sheet()
    a, b = linear(insertion=(0.05, 0.2, 0.3)), linear(origin=(0.1, 0.35, 0.0), insertion=(0.0, 0.15, 0.3))
    b.name = "lin2"
    s, t = sphincter(), sheet()
    muscles = [a, b, s, t]
    tensions = {"lin": 1.0, "lin2": 0.7, "sph": 0.5, "sht": 0.9}
    all_nodes = np.arange(len(p))
    prepared = [prepare_muscle(m, p, all_nodes) for m in muscles]
    got = p.copy()
    contract_all(got, prepared, tensions, 0.8)
    expected = reference_apply(p, [(m, tensions[m.name]) for m in muscles], 0.8)
    assert np.abs(got - expected).max() < 1e-5
    # order matters: pulls are applied to the current positions
    swapped = p.copy()
    contract_all(swapped, prepared[::-1], tensions, 0.8)
    assert np.abs(swapped - got).max() > 1e-6


@pytest.mark.parametrize("muscle,reference,centre", CASES)
def test_zero_tension_moves_nothing(muscle, reference, centre):
    p = random_points(500, centre, 0.3)
    assert np.array_equal(displacement(p, muscle, 0.0, 1.0), np.zeros_like(p))
    got = p.copy()
    contract(got, prepare_muscle(muscle, p, np.arange(len(p))), 0.0, 1.0)
    assert np.array_equal(got, p)


def test_linear_zero_at_bone_and_past_rf_most_near_insertion():
    m = linear()
    v1, v2 = m.origin, m.insertion
    axis = (v2 - v1) / np.linalg.norm(v2 - v1)
    at_bone = displacement(v1[None, :], m, 1.0, 1.0)
    assert np.abs(at_bone).max() == 0.0
    near_bone = displacement((v1 + 1e-6 * axis)[None, :], m, 1.0, 1.0)
    assert np.abs(near_bone).max() < 1e-9
    far = v1 + axis * np.linspace(0.3501, 0.6, 20)[:, None]
    assert np.abs(displacement(far, m, 1.0, 1.0)).max() == 0.0
    at_rf = displacement((v1 + axis * m.params["rf"])[None, :], m, 1.0, 1.0)
    assert np.abs(at_rf).max() < 1e-12
    along = v1 + axis * np.linspace(0.01, 0.34, 200)[:, None]
    mag = np.linalg.norm(displacement(along, m, 1.0, 1.0), axis=1)
    distance = np.linalg.norm(along - v1, axis=1)
    peak = distance[np.argmax(mag)]
    assert m.params["rs"] <= peak < m.params["rf"]
    at_insertion = np.linalg.norm(displacement(v2[None, :], m, 1.0, 1.0))
    assert at_insertion > 0.8 * mag.max()


def test_linear_never_passes_its_origin():
    m = linear(k=1.0, c=1.0)
    p = random_points(2000, m.insertion, 0.3)
    moved = p + displacement(p, m, 5.0, 1.0)
    to_v1_before = m.origin - p
    to_v1_after = m.origin - moved
    assert np.all(np.einsum("ij,ij->i", to_v1_before, to_v1_after) >= -1e-12)


def test_sphincter_centre_and_boundary_fixed_outside_unmoved():
    m = sphincter()
    ax, ay, normal = sphincter_frame(m)
    c = m.origin
    assert np.abs(displacement(c[None, :], m, 1.0, 1.0)).max() == 0.0
    theta = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    ring = c + np.outer(0.2 * np.cos(theta), ax) + np.outer(0.1 * np.sin(theta), ay)
    assert np.abs(displacement(ring, m, 1.0, 1.0)).max() < 1e-12
    outside = c + np.outer(0.25 * np.cos(theta), ax) + np.outer(0.13 * np.sin(theta), ay)
    assert np.abs(displacement(outside, m, 1.0, 1.0)).max() == 0.0
    inside = c + np.outer(0.1 * np.cos(theta), ax) + np.outer(0.05 * np.sin(theta), ay)
    d = displacement(inside, m, 1.0, 1.0)
    assert np.all(np.einsum("ij,ij->i", d, c - inside) > 0), "squeezes towards the centre"
    beyond_depth = c + normal * 0.16
    assert np.abs(displacement(beyond_depth[None, :], m, 1.0, 1.0)).max() == 0.0


def test_sheet_moves_parallel_to_central_vector_towards_head():
    m = sheet()
    u = (m.insertion - m.origin) / np.linalg.norm(m.insertion - m.origin)
    p = random_points(2000, m.insertion, 0.2)
    d = displacement(p, m, 1.0, 1.0)
    moved = np.linalg.norm(d, axis=1) > 0
    assert moved.sum() > 50
    unit = d[moved] / np.linalg.norm(d[moved], axis=1)[:, None]
    assert np.allclose(unit, -u, atol=1e-9)
    past = m.origin + u * 0.25 * 1.41
    assert np.abs(displacement(past[None, :], m, 1.0, 1.0)).max() == 0.0
    behind = m.origin - u * 0.05
    assert np.abs(displacement(behind[None, :], m, 1.0, 1.0)).max() == 0.0


def _jump(muscle: Muscle, point: np.ndarray, direction: np.ndarray, step: float) -> float:
    """Displacement difference between two nodes `step` apart straddling `point`."""
    a = point - direction * step / 2
    b = point + direction * step / 2
    d = displacement(np.stack([a, b]), muscle, 1.0, 1.0)
    return float(np.linalg.norm(d[0] - d[1]))


def _assert_continuous(muscle, point, direction):
    jumps = [_jump(muscle, point, direction, s) for s in (1e-2, 1e-3, 1e-4, 1e-5)]
    assert jumps[-1] < 1e-5, jumps
    assert jumps[-1] < jumps[0] / 50 or jumps[0] < 1e-7, jumps


def _linear_edges():
    m = linear()
    v1 = m.origin
    axis = (m.insertion - v1) / np.linalg.norm(m.insertion - v1)
    perp = np.cross(axis, [1.0, 0.0, 0.0])
    perp /= np.linalg.norm(perp)
    omega = np.radians(m.params["omega"])
    edge_dir = np.cos(omega) * axis + np.sin(omega) * perp
    across = -np.sin(omega) * axis + np.cos(omega) * perp
    return m, [
        (v1 + axis * m.params["rs"], axis),        # Rs
        (v1 + axis * m.params["rf"], axis),        # Rf
        (v1 + edge_dir * 0.25, across),            # cone edge
        (v1 + (0.7 * axis + 0.3 * perp) * m.params["rf"] / np.linalg.norm(0.7 * axis + 0.3 * perp), axis),
    ]


def test_linear_continuous_across_rs_rf_and_cone_edge():
    m, edges = _linear_edges()
    for point, direction in edges:
        _assert_continuous(m, point, direction)


def test_sphincter_continuous_across_ellipse_and_depth():
    m = sphincter()
    ax, ay, normal = sphincter_frame(m)
    for angle in np.linspace(0, 2 * np.pi, 7):
        radial = np.cos(angle) * ax * 0.2 + np.sin(angle) * ay * 0.1
        _assert_continuous(m, m.origin + radial, radial / np.linalg.norm(radial))
    _assert_continuous(m, m.origin + 0.05 * ax + normal * 0.15, normal)
    ring = sphincter(hole=0.3)
    for rho in (0.3, 0.6):                      # the hole's edge and where the pull is full
        _assert_continuous(ring, ring.origin + ax * 0.2 * rho, ax)
        _assert_continuous(ring, ring.origin + ay * 0.1 * rho, ay)
    inner = ring.origin + ax * 0.2 * 0.25
    assert np.abs(displacement(inner[None, :], ring, 1.0, 1.0)).max() == 0.0


def test_sheet_continuous_across_band_edge_rf_and_extension():
    m = sheet()
    u = (m.insertion - m.origin) / np.linalg.norm(m.insertion - m.origin)
    lat = np.array([1.0, 0.0, 0.0])
    rf, w, xt = m.params["rf"], m.params["width"], m.params["xt"]
    h = m.origin
    _assert_continuous(m, h + u * 0.2 + lat * w, lat)              # band edge
    _assert_continuous(m, h + u * rf + lat * 0.03, u)               # Rf
    _assert_continuous(m, h + u * rf * (1 + xt) + lat * 0.03, u)    # end of extension
    _assert_continuous(m, h + lat * 0.03, u)                        # behind the head
    round_band = sheet(lateral=None)
    side = np.cross(u, lat)
    _assert_continuous(round_band, h + u * 0.2 + side * w, side)


@pytest.mark.parametrize("muscle,reference,centre", CASES)
def test_deterministic(muscle, reference, centre):
    p = random_points(800, centre, 0.3)
    a, b = p.copy(), p.copy()
    prepared = prepare_muscle(muscle, p, np.arange(len(p)))
    contract(a, prepared, 0.6, 1.0)
    contract(b, prepared, 0.6, 1.0)
    assert np.array_equal(a, b)


def test_candidates_cover_every_node_the_muscle_moves():
    for muscle, _, centre in CASES:
        p = random_points(4000, centre, 0.5)
        prepared = prepare_muscle(muscle, p, np.arange(len(p)), margin=0.0)
        moved = np.flatnonzero(np.linalg.norm(displacement(p, muscle, 1.0, 1.0), axis=1) > 0)
        assert set(moved) <= set(prepared.indices.tolist())
        assert len(prepared.indices) < len(p), "the zone must exclude far nodes"


unit_floats = st.floats(0.05, 1.0)


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(["linear", "sphincter", "sheet"]), seed=st.integers(0, 2 ** 16),
       tension=st.floats(0.0, 1.5), k=unit_floats, c=unit_floats, a=st.floats(0.05, 0.4),
       b=st.floats(0.05, 0.4), angle=st.floats(5.0, 170.0), xt=st.floats(0.05, 1.0))
def test_kernels_match_reference_for_any_parameters(kind, seed, tension, k, c, a, b, angle, xt):
    rng = np.random.default_rng(seed)
    origin = rng.uniform(-0.2, 0.2, 3)
    insertion = origin + rng.uniform(-0.3, 0.3, 3)
    if np.linalg.norm(insertion - origin) < 0.02:
        insertion = origin + np.array([0.0, 0.1, 0.05])
    if kind == "linear":
        rs, rf = min(a, b), max(a, b) + 0.01
        params = dict(omega=angle, rs=rs, rf=rf, k=k, c=c)
    elif kind == "sphincter":
        params = dict(lx=a, ly=b, k=k, axis=tuple(rng.uniform(-1, 1, 3) + [0.1, 0, 0]),
                      depth=0.5 * (a + b), hole=0.49 * c)
    else:
        params = dict(rf=a, width=b, xt=xt, k=k, c=c, lateral=tuple(rng.uniform(-1, 1, 3) + [0.1, 0, 0]),
                      depth=0.3)
    muscle = Muscle("m", kind, origin, insertion, params)
    p = origin + rng.uniform(-0.5, 0.5, size=(400, 3))
    expected = REFERENCE[kind](p, muscle, tension, 0.8)
    got = p.copy()
    contract(got, prepare_muscle(muscle, p, np.arange(len(p))), tension, 0.8)
    assert np.abs(got - expected).max() < 1e-5
    if kind == "linear":   # no node passes its origin
        assert np.all(np.einsum("ij,ij->i", origin - p, origin - got) >= -1e-12)


def test_soft_domain_scales_each_pull_and_drops_weightless_nodes():
    m = linear()
    p = random_points(2000, m.insertion, 0.3)
    weights = np.clip(p[:, 0] * 4 + 0.5, 0.0, 1.0)          # 0 for x < -0.125, 1 for x > 0.125
    prepared = prepare_muscle(m, p, np.arange(len(p)), domain_weights=weights)
    assert np.all(weights[prepared.indices] > 0)
    got = p.copy()
    contract(got, prepared, 0.9, 1.0)
    expected = reference_linear(p, m, 0.9, 1.0, gain=weights)
    assert np.abs(got - expected).max() < 1e-5
    some = prepared.indices[::7]
    assert np.allclose(prepared.gain_for(some), weights[some])
    hard = prepare_muscle(m, p, np.arange(len(p)))
    assert np.all(hard.gain_for(hard.indices[:5]) == 1.0)
