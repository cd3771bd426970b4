"""A whole rigged head fitted to digitised points: `faces head fit` [SPEC 11, thesis 3.3.3]."""
from __future__ import annotations

import functools

import numpy as np
import pytest
from PIL import Image

from au_measures import FLOORS, measures
from faces_base.errors import FileFormatError, UserError
from faces_core import Engine, load_head
from faces_core.head.files import read_head, write_head
from faces_core.head.fit import (digitising_points, fit_head_with_report, head_points, point_names,
                                 model_to_photo, procrustes, read_digitised_points, view_misses)
from faces_core.head.photographs import HalfFace, View, build_head, photo_to_model, write_view
from rig.cli import main

FLOOR_IDS = [f"{au}-{name}" for au, name in FLOORS]


def subject(p: np.ndarray) -> np.ndarray:
    """A known face: 1.1 times as wide, with a smooth bulge on the left cheek (mirrored)."""
    p = np.asarray(p, dtype=np.float64)
    out = p * np.array([1.1, 1.0, 1.0])
    out[..., 2] += 0.02 * np.exp(-((np.abs(p[..., 0]) - 0.1) ** 2 + (p[..., 1] + 0.05) ** 2) / 0.01)
    return out


def write_digitised(path, head, count: int | None = None) -> None:
    """The .pts `faces digitise merge` writes for the subject: the half face, then its mirror."""
    own = head_points(head)
    names = digitising_points()[:count]
    half = HalfFace({k + 1: subject(own[n]) for k, n in enumerate(names)})
    facets = [[k, k + 1, k + 2] for k in range(1, len(names) - 1)]
    write_head(build_head("subject", half, facets), path)


@functools.cache
def fitted_default():
    head = load_head()
    points = {n: subject(p) for n, p in head_points(head).items()}
    fitted, report = fit_head_with_report(head, points)
    return head, points, fitted, report


def test_the_digitised_points_are_matched():
    head, points, fitted, report = fitted_default()
    own = head_points(fitted)
    for name in point_names():
        assert np.linalg.norm(own[name] - points[name]) < 2e-4, name  # 0.05 mm
    assert max(report.front, report.side) < 2e-4
    assert 1.0 < report.scale < 1.1


def test_eyes_stay_spheres_and_their_centres_move_with_the_face():
    head, points, fitted, _ = fitted_default()
    for side in ("l", "r"):
        ball = fitted.groups[f"eyeball_{side}"]
        before = np.linalg.norm(head.positions[ball] - head.anchors[f"eye_center_{side}"], axis=1)
        after = np.linalg.norm(fitted.positions[ball] - fitted.anchors[f"eye_center_{side}"], axis=1)
        assert after.max() - after.min() < 1e-5
        assert after.mean() == pytest.approx(before.mean() * fitted_default()[3].scale, rel=1e-4)
        # the pupil sits where the subject's is
        assert np.linalg.norm(fitted.positions[fitted.landmarks[f"pupil_{side}"]] - points[f"pupil_{side}"]) < 2e-4


def lid_clearance(head, side: str) -> float:
    """How far (head units) the lids stay outside the eyeball, at the closest."""
    centre = head.anchors[f"eye_center_{side}"]
    radius = np.linalg.norm(head.positions[head.groups[f"eyeball_{side}"]] - centre, axis=1).max()
    lids = np.r_[head.groups[f"lid_upper_{side}"], head.groups[f"lid_lower_{side}"]]
    return float(np.linalg.norm(head.positions[lids] - centre, axis=1).min() - radius)


@pytest.mark.parametrize("which", ["default", "realistic"])
def test_the_lids_stay_clear_of_the_eyes(which):
    head, fitted_head = load_head(which), fitted(which, "place")
    for side in ("l", "r"):
        assert lid_clearance(head, side) > 0
        assert lid_clearance(fitted_head, side) > 0.5 * lid_clearance(head, side)
        ball = fitted_head.groups[f"eyeball_{side}"]
        radii = np.linalg.norm(fitted_head.positions[ball] - fitted_head.anchors[f"eye_center_{side}"], axis=1)
        assert radii.max() - radii.min() < 1e-5  # a sphere still


def test_away_from_the_points_the_head_keeps_its_proportions():
    head, points, fitted, report = fitted_default()
    names = point_names()
    similarity = procrustes(np.array([head_points(head)[n] for n in names]), np.array([points[n] for n in names]))
    p = head.positions.astype(np.float64)
    back = head.groups["skin"][np.argsort(p[head.groups["skin"], 2])[:50]]  # the back of the head
    assert np.abs(fitted.positions[back] - similarity(p[back])).max() < 1e-5
    # while the face itself took the subject's shape, not just the similarity's
    nose = head.landmarks["cheek_l"]
    assert np.linalg.norm(fitted.positions[nose] - similarity(p[nose])[0]) > 2e-3


def test_teeth_skull_muscles_and_pivots_come_along():
    head, _, fitted, _ = fitted_default()
    for group in ("teeth_upper", "teeth_lower", "lid_upper_l", "brow_l"):
        moved = np.linalg.norm(fitted.positions[head.groups[group]] - head.positions[head.groups[group]], axis=1)
        assert moved.min() > 1e-4, group
    assert fitted.skull_positions.shape == head.skull_positions.shape
    assert not np.allclose(fitted.skull_positions, head.skull_positions)
    assert [m.name for m in fitted.muscles] == [m.name for m in head.muscles]  # placed afresh
    zygomaticus = next(m for m in fitted.muscles if m.name.startswith("zygomaticus_major_l"))
    assert zygomaticus.origin[0] > next(m for m in head.muscles if m.name == zygomaticus.name).origin[0]
    assert not np.allclose(fitted.anchors["jaw_pivot_l"], head.anchors["jaw_pivot_l"])
    assert np.array_equal(fitted.anchors["lid_close_l"], head.anchors["lid_close_l"])  # a setting, not a place


@functools.cache
def fitted(which: str, muscles: str):
    """`which` head fitted to the subject made from the default head's points: for the
    realistic head, a face of quite other proportions (a shorter face, the jaw set back)."""
    points = {n: subject(p) for n, p in head_points(load_head()).items()}
    return fit_head_with_report(load_head(which), points, muscles=muscles)[0]


@functools.cache
def fitted_measures(which: str, muscles: str):
    return measures(Engine(fitted(which, muscles)))


def test_muscles_placed_afresh_keep_the_heads_own_still_middles():
    """The realistic head's orbital rings keep its smaller still middle (importer.toml
    [rings]) when the fit places its muscles again from the data."""
    head = load_head("realistic")
    holes = {m.name: m.params["hole"] for m in fitted("realistic", "place").muscles if "hole" in m.params}
    assert holes and holes == {m.name: m.params["hole"] for m in head.muscles if "hole" in m.params}
    assert holes["orbicularis_oculi_orbital_l"] < 0.25


def test_the_realistic_heads_jaw_keeps_its_hinge_and_lower_lip_through_the_fit():
    """The realistic head's jaw pivots (at its joints) move with the warp and its lower lip
    keeps following the jaw at least importer.toml [jaw] lower_lip when the fit rigs it
    again, and its jaw's turn is calibrated again at least as far as its own went
    (Head.jaw_scale), so the jaw drop still opens the mouth as far (the subject is 1.1
    times wider, the same height)."""
    from faces_core.head.importer import read_settings

    head, out = load_head("realistic"), fitted("realistic", "place")
    floor = out.weights["lip_lower_jaw"]
    assert np.array_equal(floor, head.weights["lip_lower_jaw"])
    assert floor.max() == pytest.approx(read_settings()["jaw"]["lower_lip"])
    assert head.jaw_scale and set(out.jaw_scale) >= set(head.jaw_scale)     # calibrated again
    assert out.weights["jaw"][floor > 0].mean() == pytest.approx(head.weights["jaw"][floor > 0].mean(), abs=0.02)
    for h in (head, out):       # the pivots stay at the joints, under and behind the skin before the ears
        for s in ("l", "r"):
            pivot, joint = h.anchors[f"jaw_pivot_{s}"], h.positions[h.landmarks[f"jaw_joint_{s}"]]
            assert abs(pivot[1] - joint[1]) < 0.005 and joint[2] - 0.04 < pivot[2] < joint[2]
    lip = head.landmarks["lower_lip_mid"]

    def drop(h) -> float:
        return float(np.linalg.norm(np.asarray(Engine(h).evaluate({"AU26": 1.0}).positions)[lip] - h.positions[lip]))
    assert drop(out) == pytest.approx(drop(head), rel=0.1)


@pytest.mark.parametrize("which,muscles", [("default", "place"), ("default", "carry"), ("realistic", "place")])
@pytest.mark.parametrize("au,name", list(FLOORS), ids=FLOOR_IDS)
def test_the_fitted_head_passes_the_action_unit_floors(au, name, which, muscles):
    value = fitted_measures(which, muscles)[au][name]
    assert value >= FLOORS[(au, name)], f"{au} {name}: {value:.1f} mm < {FLOORS[(au, name)]} mm"


def test_carried_muscles_move_with_the_warp():
    head = load_head()
    carried = fitted("default", "carry")
    placed = fitted("default", "place")
    assert [m.name for m in carried.muscles] == [m.name for m in head.muscles] == [m.name for m in placed.muscles]
    names = point_names()
    similarity = procrustes(np.array([head_points(head)[n] for n in names]),
                            np.array([subject(head_points(head)[n]) for n in names]))
    for before, after in zip(head.muscles, carried.muscles):
        if before.kind == "linear":
            assert after.params["rs"] == pytest.approx(before.params["rs"] * similarity.scale)
    # the forehead's muscles, between the brow points, moved with the face
    frontalis = next(i for i, m in enumerate(head.muscles) if m.name == "frontalis_medialis_l")
    assert np.linalg.norm(carried.muscles[frontalis].origin - head.muscles[frontalis].origin) > 1e-3


def test_faces_head_fit_writes_a_head_that_loads_and_animates(tmp_path, capsys):
    pts = tmp_path / "subject.pts"
    write_digitised(pts, load_head())
    out = tmp_path / "me.head"
    assert main(["head", "fit", str(pts), "--to", "realistic", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "wrote" in printed and "largest miss: front view" in printed
    head = load_head(out)
    assert head.name == "me" and len(head.muscles) == len(load_head("realistic").muscles)
    points = read_digitised_points(pts)
    own = head_points(head)
    assert max(np.linalg.norm(own[n] - points[n]) for n in point_names()) < 1e-3  # 0.25 mm
    frame = Engine(head).evaluate({"AU12": 1.0})
    corner = head.landmarks["mouth_corner_l"]
    assert np.linalg.norm(np.asarray(frame.positions)[corner] - head.positions[corner]) * 250.0 > 5.0


def test_reading_digitised_points_mirrors_the_half_face(tmp_path):
    pts = tmp_path / "subject.pts"
    write_digitised(pts, load_head())
    points = read_digitised_points(pts)
    assert set(points) == set(point_names())
    assert points["mouth_corner_r"] == pytest.approx(points["mouth_corner_l"] * np.array([-1, 1, 1]))
    assert read_head(pts).vertex_count == len(point_names())  # merge's mirror, read past


@pytest.mark.parametrize("argv,message", [
    (["few.pts", "--to", "default"], "few.pts: expected at least 18 digitised points"),
    (["missing.pts", "--to", "default"], "digitised points file not found: "),
    (["subject.pts", "--to", "nowhere"], "--to nowhere: unknown head; expected default or realistic"),
    (["subject.pts", "--to", "default", "--out-suffix", ".txt"], "unknown head file type '.txt'"),
])
def test_bad_input_gives_one_line_and_no_file(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    write_digitised(tmp_path / "subject.pts", load_head())
    write_digitised(tmp_path / "few.pts", load_head(), count=5)
    out = "x.txt" if "--out-suffix" in argv else "x.head"
    argv = [a for a in argv if a not in ("--out-suffix", ".txt")]
    assert main(["head", "fit", *argv, "--out", out]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / out).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["few.pts", "subject.pts"]


def test_too_few_points_in_python_name_the_file(tmp_path):
    write_digitised(tmp_path / "few.pts", load_head(), count=5)
    with pytest.raises(FileFormatError, match="found 8"):  # 5 and the mirrors of 3
        read_digitised_points(tmp_path / "few.pts")
    write_digitised(tmp_path / "twelve.pts", load_head(), count=12)  # 12 + 8 mirrored: 20 points
    with pytest.raises(FileFormatError, match="found 20 points that are not"):
        read_digitised_points(tmp_path / "twelve.pts")
    with pytest.raises(UserError, match="at least 4"):
        fit_head_with_report(load_head(), {"nose_tip": np.zeros(3)})


def clicked_views(head, jitter: float = 0.0) -> list[View]:
    """The subject's front and side photographs as clicked: the half face's points at whole
    tablet counts (the click resolution: 1 count is 0.03 mm), each click off by up to
    `jitter` counts as a hand would be."""
    rng = np.random.default_rng(7)
    own = head_points(head)
    views = []
    for name, angle, frame in (("front", 0.0, ((1000.0, 1000.0), (5000.0, 9000.0))),
                               ("side", 90.0, ((1000.0, 1000.0), (9000.0, 9000.0)))):
        view = View(name, angle, frame=frame)
        for k, n in enumerate(digitising_points(), start=1):
            x, y, z = subject(own[n])
            at = model_to_photo(x if angle == 0.0 else z, y, view)
            view.points[k] = tuple(round(c + rng.uniform(-jitter, jitter)) for c in at)
        views.append(view)
    return views


def test_from_clicks_to_a_fitted_head_that_lands_on_the_clicks(tmp_path, capsys):
    """Clicked photographs -> merge -> fit the realistic head -> reprojected into each
    photograph, its points land within the click resolution of the clicks."""
    front, side = clicked_views(load_head())
    for view in (front, side):
        write_view(view, tmp_path / f"{view.name}.view")
    facets = tmp_path / "mask.facets"
    facets.write_text("".join(f"3 {k} {k + 1} {k + 2}\n" for k in range(1, len(digitising_points()) - 1)))
    pts, out, png = tmp_path / "subject.pts", tmp_path / "me.head", tmp_path / "overlay.png"
    assert main(["digitise", "merge", str(tmp_path / "front.view"), str(tmp_path / "side.view"),
                 "--facets", str(facets), "--out", str(pts)]) == 0
    assert main(["head", "fit", str(pts), "--to", "realistic", "--out", str(out), "--overlay", str(png),
                 "--views", str(tmp_path / "front.view"), str(tmp_path / "side.view")]) == 0
    printed = capsys.readouterr().out
    assert "view front: reprojected points land within" in printed and f"wrote {png}" in printed
    head = read_head(out)
    for view in (front, side):
        misses = view_misses(head, view)
        assert len(misses) == len(digitising_points())
        assert max(misses.values()) <= 1.0, view.name  # one tablet count
    image = np.asarray(Image.open(png))
    assert image.shape[1] == 2 * image.shape[0]
    red = (image[..., 0] > 180) & (image[..., 1] < 80) & (image[..., 2] < 80)
    assert red[:, : image.shape[1] // 2].sum() > 50 and red[:, image.shape[1] // 2:].sum() > 50  # crosses in both views


def test_shaky_clicks_still_land_within_the_click_resolution():
    """Clicks off by up to 3 counts each: the two views disagree on the heights, merge
    averages them, and the fitted head lands on what was clicked within the disagreement."""
    from faces_core.head.photographs import merge_views

    front, side = clicked_views(load_head(), jitter=3.0)
    half = merge_views(front, side)
    points = {n: half.points[k] for k, n in enumerate(digitising_points(), start=1)}
    points.update({n[:-2] + "_r": points[n] * np.array([-1.0, 1.0, 1.0])
                   for n in digitising_points() if n.endswith("_l")})
    head = fit_head_with_report(load_head("realistic"), points)[0]
    for view in (front, side):
        misses = view_misses(head, view)
        heights = {k: abs(front.points[k][1] - side.points[k][1]) / 2 for k in misses}  # half the disagreement
        assert all(misses[k] <= heights[k] + 1.0 for k in misses), view.name


def test_reprojection_is_the_inverse_of_the_photograph_mapping():
    view = View("side", 90.0, frame=((100.0, 200.0), (900.0, 1000.0)))
    h, y = photo_to_model((345.0, 678.0), view.frame, view.h_range, view.v_range)
    assert model_to_photo(h, y, view) == pytest.approx((345.0, 678.0))
