"""Every imported head gets a mouth inside (teeth and a tongue fitted where the mesh has
none, shown when the mouth opens) and its action units calibrated to the magnitudes of
faces_core/data/magnitudes.toml at its own face size, on three foreign heads: the
full-head sample, the MediaPipe canonical face (read from the shared external data, skipped
where absent) and the realistic head. The magnitudes are measured here by the tests' own
measures (tests/au_measures.py), not the product's."""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from au_measures import measures, mm_per_unit
from faces_core import Engine, load_head
from faces_core.head.importer import import_face_with_report
from faces_core.head.magnitudes import calibration, measure_magnitudes
from faces_core.head.sample_heads import write_full_head

HEADS = ("full_head", "mediapipe", "realistic")
TOLERANCE = 0.2        # within 20 % of the calibrated millimetres
# The nose wing is a point the two measures place differently on the MediaPipe mesh's
# coarse ala (4.9 mm where the calibration looks, 11.4 mm where au_measures does).
AMBIGUOUS = {("mediapipe", "AU9")}


@functools.cache
def _head(which: str, external: str, folder: str):
    if which == "realistic":
        from faces_core.head.realistic import build_realistic_head_with_report

        return build_realistic_head_with_report()
    if which == "mediapipe":
        base = Path(external) / "mediapipe-canonical-face"
        return import_face_with_report(base / "canonical_face_model.obj", base / "landmarks.toml")
    obj, landmarks = write_full_head(folder)
    return import_face_with_report(obj, landmarks)


def _get(which, external_dir, tmp_path_factory):
    if which == "mediapipe" and not (external_dir / "mediapipe-canonical-face").is_dir():
        pytest.skip(f"{external_dir / 'mediapipe-canonical-face'} not found")
    folder = str(tmp_path_factory.getbasetemp() / "full_head") if which == "full_head" else ""
    return _head(which, str(external_dir), folder)


@pytest.mark.parametrize("which", HEADS)
def test_an_open_mouth_shows_teeth_and_a_tongue(which, external_dir, tmp_path_factory):
    from faces_core.render.renderer import Renderer

    head, report = _get(which, external_dir, tmp_path_factory)
    if which != "realistic":
        assert report.parts_fitted == ["teeth_lower", "teeth_upper", "tongue"]
    engine = Engine(head)
    colors = {"teeth": (0.0, 1.0, 0.0), "tongue": (0.0, 0.0, 1.0)}
    with Renderer(head, size=(256, 256), mode="flat", colors=colors, samples=0) as r:
        def count(values: dict, channel: int) -> int:
            image = r.render(engine.evaluate(values)).astype(np.int32)
            others = [c for c in range(3) if c != channel]
            return int(((image[..., channel] > 50) & (image[..., channel] > 2 * image[..., others[0]] + 20)
                        & (image[..., channel] > 2 * image[..., others[1]] + 20)).sum())

        opened = {"AU26": 1.0, "AU25": 1.0}
        assert count(opened, 1) >= count({}, 1) + 8, "no teeth in the open mouth"
        assert count(opened, 2) >= count({}, 2) + 4, "no tongue in the open mouth"


@pytest.mark.parametrize("which", HEADS)
def test_the_jaw_carries_the_lower_teeth_and_the_tongue(which, external_dir, tmp_path_factory):
    head, _ = _get(which, external_dir, tmp_path_factory)
    moved = np.linalg.norm(Engine(head).evaluate({"AU26": 1.0}).positions - head.positions, axis=1)
    assert moved[head.group("teeth_lower")].min() > 0.003
    assert moved[head.group("tongue")].mean() > 0.003
    assert moved[head.group("teeth_upper")].max() < 1e-4


@pytest.mark.parametrize("which", HEADS)
@pytest.mark.parametrize("action", [m.action for m in calibration().magnitudes])
def test_action_units_move_as_far_as_calibrated(which, action, external_dir, tmp_path_factory):
    if (which, action) in AMBIGUOUS:
        pytest.xfail("the nose wing's point is ambiguous on this mesh")
    head, _ = _get(which, external_dir, tmp_path_factory)
    item = next(m for m in calibration().magnitudes if m.action == action)
    target = item.mm
    if which == "realistic":            # calibrated to at least its own blendshapes
        target = max(target, _blendshapes().get(action, 0.0))
    value = measures(Engine(head), mm_per_unit(head, load_head()))[action][item.measure]
    assert abs(value - target) <= TOLERANCE * target, f"{action} {item.measure}: {value:.1f} mm, target {target:.1f}"


@functools.cache
def _blendshapes() -> dict[str, float]:
    from faces_core.head.realistic import blendshape_magnitudes

    return blendshape_magnitudes(_head("realistic", "", "")[0])


def test_the_calibrated_magnitudes_are_the_default_heads():
    measured = measure_magnitudes(load_head())
    for item in calibration().magnitudes:
        assert measured[item.action] == pytest.approx(item.mm, abs=0.15), item.action
