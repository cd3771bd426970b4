"""Action units at intensity 1.0 move the face as far as a real face does at its maximum
(floors in millimetres, tests/au_measures.py), on the default head, a refined one and an
imported one; AU10 shows the upper teeth."""
from __future__ import annotations

import functools

import numpy as np
import pytest

from au_measures import FLOORS, measures, mm_per_unit
from faces_core import Engine, load_head

FLOOR_IDS = [f"{au}-{name}" for au, name in FLOORS]


@functools.cache
def _measured(which: str, external: str = "") -> dict:
    default = load_head()
    if which == "default":
        return measures(Engine(default))
    if which == "subdivided":
        from faces_core.head.subdivide import subdivide_to

        return measures(Engine(subdivide_to(default, 10000)))
    from faces_core.head.importer import import_face

    folder = f"{external}/mediapipe-canonical-face"
    head = import_face(f"{folder}/canonical_face_model.obj", f"{folder}/landmarks.toml")
    return measures(Engine(head), mm_per_unit(head, default))


@pytest.mark.parametrize("au,name", list(FLOORS), ids=FLOOR_IDS)
def test_default_head_moves_as_far_as_a_real_face(au, name):
    value = _measured("default")[au][name]
    assert value >= FLOORS[(au, name)], f"{au} {name}: {value:.1f} mm < {FLOORS[(au, name)]} mm"


@pytest.mark.parametrize("au,name", list(FLOORS), ids=FLOOR_IDS)
def test_subdivided_head_moves_as_far_as_a_real_face(au, name):
    value = _measured("subdivided")[au][name]
    assert value >= FLOORS[(au, name)], f"{au} {name}: {value:.1f} mm < {FLOORS[(au, name)]} mm"


@pytest.mark.parametrize("au,name", list(FLOORS), ids=FLOOR_IDS)
def test_imported_head_moves_as_far_as_a_real_face(au, name, external_dir):
    if not (external_dir / "mediapipe-canonical-face").is_dir():
        pytest.skip(f"{external_dir / 'mediapipe-canonical-face'} not found")
    value = _measured("imported", str(external_dir))[au][name]
    assert value >= FLOORS[(au, name)], f"{au} {name}: {value:.1f} mm < {FLOORS[(au, name)]} mm"


def test_floors_grow_with_intensity():
    """Half intensity moves the same points clearly less than full intensity."""
    engine = Engine(load_head())
    lm = engine.head.landmarks["mouth_corner_l"]
    rest = engine.head.positions[lm]
    half = np.linalg.norm(engine.evaluate({"AU12": 0.5}).positions[lm] - rest)
    full = np.linalg.norm(engine.evaluate({"AU12": 1.0}).positions[lm] - rest)
    assert 0.3 * full < half < 0.8 * full


def test_upper_lip_raiser_shows_the_upper_teeth():
    """Front view, teeth painted a colour nothing else has: none at rest, many under AU10."""
    from faces_core.render.renderer import Renderer

    head = load_head()
    engine = Engine(head)
    with Renderer(head, size=(128, 128), mode="flat", colors={"teeth": (0.0, 1.0, 0.0)}, samples=0) as r:
        def teeth_pixels(values: dict) -> int:
            image = r.render(engine.evaluate(values)).astype(np.int32)
            return int(((image[..., 1] > 60) & (image[..., 1] > 2 * image[..., 0] + 20)
                        & (image[..., 1] > 2 * image[..., 2] + 20)).sum())

        assert teeth_pixels({}) == 0
        assert teeth_pixels({"AU10": 1.0}) >= 6
