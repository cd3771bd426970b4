"""The realistic head's open mouth in the natural look: the teeth read as off-white enamel
in front of a darker mouth, not grey under the shadow the lips cast at rest."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import binary_erosion

from faces_core import Engine, load_head
from faces_core.render import Renderer

SIZE = (384, 384)
MARKS = {"teeth": (0.0, 1.0, 0.0), "mouth": (0.0, 0.0, 1.0), "tongue": (1.0, 0.0, 0.0)}


@pytest.fixture(scope="module")
def engine():
    return Engine(load_head("realistic"))


def _parts(engine, frame, ctx) -> dict[str, np.ndarray]:
    """Where the teeth, the mouth's lining and the tongue are seen: each painted a colour
    of its own, flat, without anti-aliasing, the edges eroded away."""
    with Renderer(engine.head, SIZE, mode="flat", look="faces", colors=MARKS, samples=0, ctx=ctx) as r:
        flat = r.render(frame).astype(int)
    out = {}
    for name, rgb in MARKS.items():
        on = np.array(rgb) > 0.5
        mask = (flat[..., on] > 60).all(axis=-1) & (flat[..., ~on] < 30).all(axis=-1)
        out[name] = binary_erosion(mask, iterations=1)
    return out


# (expression, the teeth's least median luma, their most saturation): disgust bares the
# upper teeth's front; surprise and fear show the incisors' edges under the upper lip,
# which face down, away from the key light (before the teeth were baked apart, the median
# luma was 95, 24 and 28; now about 154, 59 and 70)
TEETH = [("disgust", 140.0, 0.15), ("surprise", 45.0, 0.4), ("fear", 55.0, 0.45)]


@pytest.mark.parametrize("expression,least,saturation", TEETH)
def test_teeth_in_an_open_mouth_are_off_white_and_brighter_than_the_mouth(engine, gl_context, expression,
                                                                          least, saturation):
    frame = engine.evaluate({expression: 1.0})
    parts = _parts(engine, frame, gl_context)
    with Renderer(engine.head, SIZE, ctx=gl_context) as r:
        image = r.render(frame).astype(float)
    teeth, mouth = image[parts["teeth"]], image[parts["mouth"]]
    assert len(teeth) >= 15, f"{expression}: only {len(teeth)} teeth pixels seen"
    assert len(mouth) >= 15
    luma = np.array([0.299, 0.587, 0.114])
    enamel = np.median(teeth, axis=0)
    assert enamel @ luma > least, f"{expression}: teeth median {enamel} is too dark"
    assert enamel.max() - enamel.min() < saturation * enamel.max(), f"{expression}: teeth {enamel} are not off-white"
    assert enamel @ luma > 3 * (np.median(mouth, axis=0) @ luma) + 20


def test_the_tongue_is_pink_red_when_the_mouth_opens_wide(engine, gl_context):
    frame = engine.evaluate({"AU27": 1.0})
    parts = _parts(engine, frame, gl_context)
    with Renderer(engine.head, SIZE, ctx=gl_context) as r:
        tongue = r.render(frame).astype(float)[parts["tongue"]]
    assert len(tongue) >= 15
    red, green, blue = np.median(tongue, axis=0)
    assert red > 1.3 * green and red > 1.3 * blue and red > 60


def test_a_smile_leaves_no_crescent_under_the_eyes(engine, gl_context):
    """Happiness (AU6 with AU12) on the realistic head: the skin from 3 to 14 mm under each
    lower lid stays about as smooth in the image as at rest. (With the default head's
    still middle for the orbital ring the cheek piled a ridge against a still crescent
    there: a pale smear with a sharp lower edge, the mean step 5.4 against 2.6 at rest.)"""
    from faces_core.head.magnitudes import eye_span

    head = engine.head
    mm = eye_span(head) / 56.0

    def pixel(r, point):
        x, y = r.camera.project(np.asarray(point)[None], SIZE)[0]
        return int(round(y)), int(round(x))

    luma = np.array([0.299, 0.587, 0.114])
    with Renderer(head, SIZE, ctx=gl_context) as r:
        rest = r.render(engine.evaluate({})).astype(float) @ luma
        smile = r.render(engine.evaluate({"happiness": 1.0})).astype(float) @ luma
        for side in ("l", "r"):
            lid = head.positions[head.landmarks[f"lower_lid_mid_{side}"]]
            top, left = pixel(r, lid + [-9 * mm, -3 * mm, 0.0])
            bottom, right = pixel(r, lid + [9 * mm, -14 * mm, 0.0])
            box = (slice(top, bottom), slice(min(left, right), max(left, right)))
            now, before = _step(smile, box), _step(rest, box)
            assert now <= 1.3 * before + 1.0, f"side {side}: {now:.2f} against {before:.2f}"


def _step(image: np.ndarray, box: tuple[slice, slice]) -> float:
    """The mean luma step between rows two apart, in the box: how much edge it holds."""
    return float(np.abs(image[2:] - image[:-2])[box].mean())
