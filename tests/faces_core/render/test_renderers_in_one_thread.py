"""Several renderers in one thread, each on its own context: making a context makes it the
thread's current one, so a renderer that did not make its own current before drawing would
draw with (or free) the newest renderer's objects."""
from __future__ import annotations

import numpy as np

from faces_core.render import Renderer


def alone(head, **options) -> np.ndarray:
    with Renderer(head, **options) as renderer:
        return renderer.render(head.positions)


def test_a_second_renderer_made_and_released_leaves_the_first_drawing_the_same(sphere_head):
    shaded = alone(sphere_head, size=(64, 64))
    wire = alone(sphere_head, size=(48, 40), mode="wire", colors={"background": (1.0, 1.0, 1.0)})
    assert not np.array_equal(shaded[:40, :48], wire)
    first = Renderer(sphere_head, size=(64, 64))
    try:
        second = Renderer(sphere_head, size=(48, 40), mode="wire", colors={"background": (1.0, 1.0, 1.0)})
        assert np.array_equal(first.render(sphere_head.positions), shaded)     # made after it
        assert np.array_equal(second.render(sphere_head.positions), wire)
        second.release()
        assert np.array_equal(first.render(sphere_head.positions), shaded)     # released after it
        assert np.array_equal(alone(sphere_head, size=(64, 64)), shaded)       # and a third one, after
        first.set_view(orbit_deg=20.0)
        assert not np.array_equal(first.render(sphere_head.positions), shaded)
    finally:
        first.release()
