"""The natural look's live tier (no multisampling): culled back faces, cheaper folds,
fold smoothing only near compressed skin - each drawing what the full version draws."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from faces_core import Engine, load_head
from faces_core.render import Renderer
from faces_core.render import natural as natural_module
from faces_core.render.folds import FoldField
from faces_core.render.sides import two_sided_facets

SIZE = (256, 256)
POSES = ({}, {"AU27": 1.0, "AU26": 1.0}, {"happiness": 1.0})


@pytest.fixture(scope="module", params=["default", "realistic"])
def engine(request):
    return Engine(load_head(request.param))


def live_images(engine, ctx, orbits=(0, 35, 70)) -> list[np.ndarray]:
    images = []
    with Renderer(engine.head, size=SIZE, samples=0, ctx=ctx) as r:
        for orbit in orbits:
            r.set_view(orbit_deg=orbit)
            images += [r.render(engine.evaluate(pose)) for pose in POSES]
    return images


def test_culling_back_faces_keeps_the_image(engine, gl_context, monkeypatch):
    """Drawing only the facets found two-sided from behind shows what drawing every
    facet from both sides shows (the neck's inside, the lips' inside when the mouth
    opens), to a few stray pixels."""
    culled = live_images(engine, gl_context)
    monkeypatch.setattr(natural_module, "two_sided_facets",
                        lambda ctx, head: np.ones(len(head.triangles), dtype=bool))
    every = live_images(engine, gl_context)
    for a, b in zip(culled, every):
        differs = np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 8
        assert differs.sum() < 0.002 * differs.size


def test_only_a_small_share_of_facets_is_drawn_twice(engine, gl_context):
    two_sided = two_sided_facets(gl_context, engine.head)
    assert 0 < two_sided.sum() < 0.25 * len(two_sided)


def test_live_folds_bend_the_shading_on_the_brow_only(engine, gl_context):
    creased = engine.evaluate({"AU4": 1.0, "AU2": 1.0})
    plain = dataclasses.replace(creased, compression=np.zeros_like(creased.compression))
    with Renderer(engine.head, size=SIZE, samples=0, ctx=gl_context) as r:
        diff = np.abs(r.render(creased).astype(int) - r.render(plain).astype(int)).max(axis=2)
        rest = engine.evaluate({})
        zero = dataclasses.replace(rest, compression=np.zeros_like(rest.compression))
        assert np.array_equal(r.render(rest), r.render(zero))
    assert (diff > 6).sum() > 40
    assert np.flatnonzero((diff > 6).any(axis=1)).max() < 0.55 * SIZE[1]


def test_smoothing_near_compressed_skin_equals_smoothing_everywhere(engine):
    """Smoothing only within reach of skin compressed so far, and reusing the last
    result for the same compression, gives each frame what a fresh smoothing gives."""
    field = FoldField.of_look(engine.head)
    poses = ({"happiness": 1.0}, {"happiness": 1.0}, {"surprise": 1.0}, {}, {"anger": 0.7, "AU45": 1.0},
             {"happiness": 0.4})
    for pose in poses:
        compression = engine.evaluate(pose).compression
        assert np.array_equal(field.smooth(compression), FoldField.of_look(engine.head).smooth(compression))
