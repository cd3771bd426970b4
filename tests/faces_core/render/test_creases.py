"""Creases and bulges from what the muscles do: the engine's per-vertex compression
(faces_core.engine.compression) is zero at rest, grows with intensity, lies where and
only where the skin is squeezed, on the side(s) acting, and the renderer shows it in
every mode."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from faces_core import Engine, load_head
from faces_core.engine import compiled
from faces_core.geometry import vertex_normals
from faces_core.render.renderer import MODES, Renderer

STRONG = 0.1   # crease strength that clearly shows


@pytest.fixture(scope="module")
def engine() -> Engine:
    return Engine(load_head())


def strength(frame) -> np.ndarray:
    return np.linalg.norm(frame.compression.astype(np.float64), axis=1)


@pytest.mark.parametrize("values", [{}, {"AU12": 0.0, "happiness": 0.0}, {"AU51": 1.0, "AU53": 0.5},
                                    {"AU26": 1.0}, {"AU61": 1.0}], ids=str)
def test_the_rest_face_and_rigid_moves_show_no_creases(engine, values):
    frame = engine.evaluate(values, gaze=(0.2, 0.1, 2.0) if values.get("AU61") else None)
    assert frame.compression.shape == (engine.head.vertex_count, 3)
    assert frame.compression.dtype == np.float32
    assert not frame.compression.any()


@pytest.mark.parametrize("code", ["AU1", "AU2", "AU4", "AU6", "AU9", "AU12", "AU15", "AU17", "AU20", "AU24"])
def test_creases_grow_with_intensity(engine, code):
    totals = [strength(engine.evaluate({code: t})).sum() for t in (0.3, 0.6, 1.0)]
    assert 0.0 < totals[0] < totals[1] < totals[2], totals
    assert strength(engine.evaluate({code: 1.0})).max() > 0.5


def _region(head, code):
    """Where FACS puts each action's wrinkles, from the landmarks (rest positions)."""
    p, lm = head.positions.astype(np.float64), head.landmarks
    at = lambda name: p[lm[name]]  # noqa: E731
    return {
        "AU1": lambda q: q[:, 1] > at("inner_brow_l")[1] - 0.01,          # forehead lines
        "AU2": lambda q: q[:, 1] > at("upper_lid_mid_l")[1],
        "AU4": lambda q: (np.abs(q[:, 0]) < at("eye_outer_l")[0]) & (q[:, 1] > at("eye_inner_l")[1] - 0.02),
        "AU6": lambda q: (q[:, 1] < at("outer_brow_l")[1] + 0.02) & (q[:, 1] > at("nose_tip")[1] - 0.02),
        "AU9": lambda q: (np.abs(q[:, 0]) < at("cheek_l")[0]) & (q[:, 1] < at("inner_brow_l")[1])
        & (q[:, 1] > at("upper_lip_mid")[1] - 0.01),
        "AU12": lambda q: (q[:, 1] < at("lower_lid_mid_l")[1]) & (q[:, 1] > at("chin")[1]),
        "AU17": lambda q: q[:, 1] < at("upper_lip_mid")[1],
    }[code]


@pytest.mark.parametrize("code", ["AU1", "AU2", "AU4", "AU6", "AU9", "AU12", "AU17"])
def test_creases_lie_where_facs_puts_them(engine, code):
    s = strength(engine.evaluate({code: 1.0}))
    rest = engine.head.positions.astype(np.float64)
    inside = _region(engine.head, code)(rest)
    assert s[inside].sum() > 0.9 * s.sum(), f"{code}: {s[inside].sum() / s.sum():.2f} of the creasing in its region"


def test_furrows_run_across_the_squeeze(engine):
    """The brow raisers squeeze the forehead up and down (horizontal lines); the brow
    lowerer squeezes the glabella up and down (transverse lines at the root of the nose)
    and, at the heads of the brows, sideways (the vertical furrows)."""
    head = engine.head
    p = head.positions.astype(np.float64)
    for code in ("AU1", "AU2"):
        c = engine.evaluate({code: 1.0}).compression.astype(np.float64)
        s = np.linalg.norm(c, axis=1)
        strong = s > 0.3 * s.max()
        assert np.median(np.abs(c[strong, 1]) / s[strong]) > 0.7, code
        assert p[strong, 1].min() > p[head.landmarks["eye_inner_l"]][1] - 0.02
    glabella = np.abs(p[:, 0]) < 1.5 * p[head.landmarks["inner_brow_l"]][0]
    c = engine.evaluate({"AU4": 1.0}).compression.astype(np.float64)
    s = np.linalg.norm(c, axis=1)
    strong = glabella & (s > 0.5)
    sideways = np.abs(c[strong, 0]) / s[strong] > 0.5
    vertical = np.abs(c[strong, 1]) / s[strong] > 0.9
    assert sideways.sum() >= 4 and vertical.sum() >= 4


def test_creases_only_where_an_edge_is_squeezed(engine):
    """A vertex creases only if one of its edges got shorter than at rest by more than the
    dead zone, and only if it moved."""
    comp = engine._compression
    for values in ({"AU4": 1.0}, {"happiness": 1.0}, {"AU17": 0.7, "AU24": 1.0}):
        frame = engine.evaluate(values)
        s = strength(frame)
        pos = engine._rest.copy()
        engine._contract_muscles(pos, engine.tensions(engine.intensities(values)))
        for zone in engine._zones:
            amount = float(engine.intensities(values)[zone.side, zone.action])
            pos[zone.indices] += amount * zone.offsets
        e = comp.edges
        length = np.linalg.norm(pos[e[:, 1]] - pos[e[:, 0]], axis=1)
        squeezed = length < comp.rest_length * (1.0 - comp.dead_zone)
        may_crease = np.zeros(engine.head.vertex_count, dtype=bool)
        may_crease[e[squeezed].ravel()] = True
        may_crease &= (pos != engine._rest).any(axis=1)
        assert s[may_crease].max() > 0.0
        assert not s[~may_crease].any()


@pytest.mark.parametrize("code", ["AU2", "AU4", "AU6", "AU12", "AU15", "AU20"])
def test_both_sides_for_both_one_side_for_one(engine, code):
    x = engine.head.positions[:, 0].astype(np.float64)
    both = strength(engine.evaluate({code: 1.0}))
    left, right = both[x > 0.0102].sum(), both[x < -0.0102].sum()
    assert left > 0.0 and abs(left - right) < 0.02 * left
    one = strength(engine.evaluate({code + "L": 1.0}))
    assert one[x > 0.0102].sum() > 0.5 * left
    assert not one[x < -0.0102].any()
    other = strength(engine.evaluate({code + "R": 1.0}))
    assert not other[x > 0.0102].any()


def test_compressed_skin_piles_up_outwards(engine):
    """The cheek over the nasolabial line in a smile and the lower lid's skin under the
    cheek raiser bulge out along their normals; skin left alone does not."""
    head = engine.head
    rest = head.positions.astype(np.float64)
    normals = vertex_normals(rest, head.triangles)
    comp = engine._compression
    for code in ("AU12", "AU6"):
        values = {code: 1.0}
        pos = engine._rest.copy()
        engine._contract_muscles(pos, engine.tensions(engine.intensities(values)))
        before = pos.copy()
        crease = comp.compute(pos)
        comp.bulge(pos, crease)
        s = np.linalg.norm(crease.astype(np.float64), axis=1)
        out = ((pos - before) * normals).sum(axis=1)
        piled = (s > 0.5) & (comp.bulge_weight > 0)
        assert piled.sum() >= 5
        assert out[piled].min() > 0.0 and out[piled].mean() > 0.5 * comp.bulge_height
        assert not (pos - before)[s == 0].any()


@pytest.mark.skipif(not compiled.AVAILABLE, reason="numba not installed: only the numpy path exists")
def test_compiled_compression_agrees_with_numpy(engine):
    comp = engine._compression
    assert comp.use_compiled
    for values in ({"AU4": 1.0}, {"happiness": 1.0, "AU9": 0.6}):
        pos = engine._rest.copy()
        engine._contract_muscles(pos, engine.tensions(engine.intensities(values)))
        assert np.abs(comp.compute(pos) - comp._compute_numpy(pos)).max() < 1e-5
        expected = comp._compute_numpy(pos)
        bulged = pos.copy()
        comp.bulge(bulged, expected)
        got = pos.copy()
        crease = comp.apply(got)            # compression and bulge in one compiled pass
        assert np.abs(crease - expected).max() < 1e-5
        assert np.abs(got - bulged).max() < 1e-5 * comp.bulge_height and (got != pos).any()


def test_refined_and_imported_heads_crease_too(external_dir):
    from faces_core.head.subdivide import subdivide_to

    heads = [subdivide_to(load_head(), 8000)]
    folder = external_dir / "mediapipe-canonical-face"
    if folder.is_dir():
        from faces_core.head.importer import import_face

        heads.append(import_face(folder / "canonical_face_model.obj", folder / "landmarks.toml"))
    for head in heads:
        engine = Engine(head)
        assert not engine.evaluate({}).compression.any()
        for code in ("AU4", "AU12"):
            s = strength(engine.evaluate({code: 1.0}))
            assert s.max() > 0.3, (head.name, code)
    if not folder.is_dir():
        pytest.skip(f"{folder} not found: only the refined head was checked")


# ---------------------------------------------------------------- rendering

@pytest.fixture(scope="module")
def creased(engine):
    return engine.evaluate({"AU4": 1.0, "AU2": 1.0})


@pytest.mark.parametrize("mode", MODES)
def test_every_render_mode_shows_the_creases(engine, creased, mode):
    plain = dataclasses.replace(creased, compression=np.zeros_like(creased.compression))
    with Renderer(engine.head, size=(160, 160), mode=mode, samples=0, look="faces") as r:
        with_creases = r.render(creased).astype(np.int32)
        without = r.render(plain).astype(np.int32)
        differs = np.abs(with_creases - without).max(axis=2) > 8
        assert differs.sum() > 40, mode
        rows = np.flatnonzero(differs.any(axis=1))
        assert rows.max() < 0.55 * 160, "creases in the upper face only"   # brows and forehead
        if mode != "wire":
            assert (with_creases.sum(axis=2) <= without.sum(axis=2) + 3).all()   # folds darken
        # a frame without compression after a creased one shows none: zeros go up again
        assert np.array_equal(r.render(creased.positions, creased.normals).astype(np.int32), without)


def test_the_rest_face_renders_the_same_with_its_zero_compression(engine):
    rest = engine.evaluate({})
    with Renderer(engine.head, size=(96, 96), samples=0) as r:
        assert np.array_equal(r.render(rest), r.render(rest.positions, rest.normals))


@pytest.mark.parametrize("mode", ["shaded", "flat"])
def test_facets_drawn_without_creases_are_those_that_would_show_none(engine, mode, monkeypatch):
    """The renderer draws the facets no compressed skin touches with its plain programs:
    the image is the one every facet drawn creased gives, and only the creased few pay."""
    smile = engine.evaluate({"happiness": 0.8})
    with Renderer(engine.head, size=(192, 192), mode=mode, samples=4) as r:
        split = r.render(smile)
        creased = r._creased_index_count // 3
        assert 0 < creased < 0.5 * len(r._skin_triangles)
        r.render(engine.evaluate({}))
        assert r._creased_index_count == 0                   # the rest face: no creased facet
        brows = engine.evaluate({"AU4": 1.0})
        after_smile = r.render(brows)              # another set of creased facets
        plain_rest = r.render(engine.evaluate({}))
        # Every facet drawn by the creased programs, as if nothing were split.
        monkeypatch.setattr(r, "_order_skin", lambda _c: setattr(r, "_creased_index_count", r._skin_index_count))
        every = r.render(smile)
        every_rest = r.render(engine.evaluate({}))
    assert np.abs(split.astype(np.int32) - every.astype(np.int32)).max() <= 1
    assert np.array_equal(plain_rest, every_rest)
    with Renderer(engine.head, size=(192, 192), mode=mode, samples=4) as fresh:
        assert np.array_equal(after_smile, fresh.render(brows))


def test_compression_of_the_wrong_shape_is_refused(engine, creased):
    from faces_base.errors import UserError

    bad = dataclasses.replace(creased, compression=creased.compression[:10])
    with Renderer(engine.head, size=(32, 32), samples=0) as r, pytest.raises(UserError, match="compression"):
        r.render(bad)
