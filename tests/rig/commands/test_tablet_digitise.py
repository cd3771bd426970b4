"""Digitising photographs with the tablet [SPEC 11]: clicks -> views -> 3D half face -> mirrored head."""
from __future__ import annotations

import math

import numpy as np
import pytest

from devices.base import ControlEvent
from devices.digitiser import Digitiser
from faces_core.head.photographs import (HalfFace, View, build_head, merge_views, mirror_half_face, photo_to_model,
                                         read_facets, read_view, write_view)
from rig.cli import main
from faces_base.errors import FileFormatError, UserError

from repo import ROOT
TRUTH = {1: (0.0, 0.40, 0.30), 2: (0.30, 0.35, 0.15), 3: (0.0, 0.0, 0.48), 4: (0.25, 0.05, 0.30),
         5: (0.0, -0.35, 0.35), 6: (0.30, -0.25, 0.10)}  # the points in sim/scenarios/digitise_*.scn


def move(x, y):
    return [ControlEvent("t", "x", x, 0.0, 0.0), ControlEvent("t", "y", y, 0.0, 0.0)]


def click(button):
    return [ControlEvent.button("t", button, True, 0.0), ControlEvent.button("t", button, False, 0.0)]


def test_clicks_make_a_view_with_frame_undo_hidden_and_finish():
    view = View("front")
    d = Digitiser("front", lambda frame, point: photo_to_model(point, frame, view.h_range, view.v_range))
    messages = []
    script = (click("button:1")                                   # no position yet
              + move(100, 200) + click("button:1")                # corner 1
              + move(1100, 1200) + click("button:1")              # corner 2
              + move(600, 700) + click("button:1")                # point 1
              + move(350, 450) + click("button:1")                # point 2 (wrong)
              + click("button:2")                                 # undo it
              + move(300, 400) + click("button:1")                # point 2
              + click("button:3")                                 # point 3 hidden
              + click("button:4") + move(0, 0) + click("button:1"))  # finish; later clicks ignored
    for event in script:
        message = d.feed(event)
        if message:
            messages.append(message)
    assert messages[0].startswith("no position yet")
    assert messages[1:4] == ["frame corner 1 at 100 200", "frame corner 2 at 1100 1200", "point 1 at 0.2500 0.0000"]
    assert "undid point 2" in messages and "point 3 hidden" in messages
    assert messages[-1] == "view front finished with 3 points"
    assert d.frame == ((100.0, 200.0), (1100.0, 1200.0))
    assert d.points == {1: (600.0, 700.0), 2: (300.0, 400.0), 3: None}
    view.frame, view.points = d.frame, d.points
    assert view.to_model((300.0, 400.0)) == pytest.approx((0.1, 0.3))
    assert d.finished and d.prompt() == "view finished"


def test_a_second_frame_corner_in_line_with_the_first_is_clicked_again():
    d = Digitiser("front")
    said = [d.feed(e) for e in move(100, 200) + click("button:1") + move(100, 900) + click("button:1")]
    assert "frame corner 2 must differ from corner 1 across and down: click it again" in said
    assert d.corners == [(100.0, 200.0)] and d.frame is None
    said = [d.feed(e) for e in move(800, 200) + click("button:1") + move(800, 900) + click("button:1")]
    assert said.count("frame corner 2 must differ from corner 1 across and down: click it again") == 1
    assert d.frame == ((100.0, 200.0), (800.0, 900.0))


def test_view_files_round_trip_and_errors(tmp_path):
    view = View("side", 90.0, frame=((3810.0, 1524.0), (11430.0, 13716.0)),
                points={1: (5334.0, 2743.0), 2: None})
    path = tmp_path / "side.view"
    write_view(view, path)
    back = read_view(path)
    assert (back.name, back.angle, back.h_range, back.frame, back.points) == \
        ("side", 90.0, (0.5, -0.5), view.frame, view.points)
    bad = tmp_path / "bad.view"
    bad.write_text("# faces digitised view 1\nVIEW front\nFRAME 1 2 3\n")
    with pytest.raises(FileFormatError, match="FRAME X1 Y1 X2 Y2") as info:
        read_view(bad)
    assert info.value.line == 3
    bad.write_text("# faces digitised view 1\nVIEW odd\nANGLE 40\n")
    with pytest.raises(FileFormatError, match="needs its horizontal range"):
        read_view(bad)
    bad.write_text("# faces digitised view 1\nVIEW front\nFRAME 0 0 9 9\nPOINT 1 1 1\nPOINT 1 2 2\n")
    with pytest.raises(FileFormatError, match="point 1 given twice"):
        read_view(bad)


def synthetic(name, angle, points, *, hidden=(), y_shift=None, camera=None):
    """A view at `angle` of 3D `points`, in counts of a 1000-count frame (model = counts / 1000)."""
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    out = {}
    for n, (x, y, z) in points.items():
        if n in hidden:
            out[n] = None
            continue
        h, v = x * c + z * s, y + (y_shift or {}).get(n, 0.0)
        if camera is not None:
            depth = -x * s + z * c
            h, v = h * camera / (camera - depth), v * camera / (camera - depth)
        out[n] = (h * 1000, v * 1000)
    return View(name, angle, (0.0, 1.0), (0.0, 1.0), ((0.0, 0.0), (1000.0, 1000.0)), out)


def test_two_views_at_any_usable_angles_recover_the_points():
    for a, b in [(0, 90), (30, 100), (-20, 40)]:
        half = merge_views(synthetic("a", a, TRUTH), synthetic("b", b, TRUTH))
        for n, p in TRUTH.items():
            assert half.points[n] == pytest.approx(np.array(p), abs=1e-9)
        assert half.disagreements == [] and half.estimated == []


def test_heights_seen_twice_report_disagreement():
    half = merge_views(synthetic("front", 0, TRUTH), synthetic("side", 90, TRUTH, y_shift={4: 0.05}),
                       tolerance=0.02)
    assert [(n, round(ya, 4), round(yb, 4)) for n, ya, yb in half.disagreements] == [(4, 0.05, 0.1)]
    assert half.points[4][1] == pytest.approx(0.075)  # the average


def test_a_point_hidden_in_one_view_gets_a_best_estimate():
    flat = {n: (x, y, 0.3) for n, (x, y, _) in TRUTH.items()}  # every point at depth 0.3
    half = merge_views(synthetic("front", 0, flat), synthetic("side", 90, flat, hidden={4}))
    assert half.estimated == [4]
    assert half.points[4] == pytest.approx(np.array(flat[4]), abs=1e-9)


def test_perspective_is_corrected_with_the_camera_distance():
    a = synthetic("front", 0, TRUTH, camera=4.0)
    b = synthetic("side", 90, TRUTH, camera=4.0)
    plain = merge_views(a, b, tolerance=1.0)
    corrected = merge_views(a, b, camera_distance=4.0)
    for n, p in TRUTH.items():
        assert corrected.points[n] == pytest.approx(np.array(p), abs=1e-4)
    assert max(np.abs(plain.points[n] - np.array(p)).max() for n, p in TRUTH.items()) > 0.02
    assert corrected.disagreements == []


def test_merge_refuses_what_it_cannot_do():
    with pytest.raises(UserError, match="differ by 10 degrees"):
        merge_views(synthetic("a", 0, TRUTH), synthetic("b", 10, TRUTH))
    with pytest.raises(UserError, match="differ by 170 degrees"):
        merge_views(synthetic("a", 0, TRUTH), synthetic("b", 170, TRUTH))
    fewer = {n: p for n, p in TRUTH.items() if n != 6}
    with pytest.raises(UserError, match="missing: 6 \\(not in b\\)"):
        merge_views(synthetic("a", 0, TRUTH), synthetic("b", 90, fewer))
    with pytest.raises(UserError, match="hidden in both views cannot be placed: 2"):
        merge_views(synthetic("a", 0, TRUTH, hidden={2}), synthetic("b", 90, TRUTH, hidden={2}))


def test_mirroring_shares_the_symmetry_plane_and_reverses_winding():
    half = merge_views(synthetic("a", 0, TRUTH), synthetic("b", 90, TRUTH))
    facets = [[1, 3, 4], [1, 4, 2], [2, 4, 6, 5]]
    positions, triangles = mirror_half_face(half, facets)
    on_plane = [n for n, p in TRUTH.items() if p[0] == 0.0]
    assert len(positions) == len(TRUTH) * 2 - len(on_plane)
    assert len(triangles) == 2 * (1 + 1 + 2)  # the quad becomes a fan of two
    rows = sorted(TRUTH)
    first, mirrored = triangles[0], triangles[1]
    assert list(first) == [rows.index(1), rows.index(3), rows.index(4)]
    assert positions[mirrored[0]] == pytest.approx(positions[first[0]])       # 1 on the plane: shared
    assert positions[mirrored[1]] == pytest.approx(positions[first[2]] * [-1, 1, 1])  # winding reversed
    head = build_head("mask", half, facets)
    assert head.vertex_count == len(positions) and set(head.groups) == {"skin"}
    with pytest.raises(UserError, match="not digitised: 9"):
        mirror_half_face(half, [[1, 2, 9]])


@pytest.mark.parametrize("text, line, message", [
    ("3 1 2\n", 1, "COUNT \\(3\\) point numbers"),
    ("/* a */\n2 1 2\n", 2, "at least 3 points"),
    ("3 1 1 2\n", 1, "distinct"),
    ("3 a b c\n", 1, "whole numbers"),
    ("/* never closed\n3 1 2 3\n", 1, "never closed"),
])
def test_facet_file_errors(tmp_path, text, line, message):
    path = tmp_path / "mesh.facets"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=message) as info:
        read_facets(path)
    assert info.value.line == line


def test_digitising_with_simulated_tablets_end_to_end(tmp_path, capsys):
    from faces_core.head.files import read_head

    front, side, out = tmp_path / "front.view", tmp_path / "side.view", tmp_path / "subject.pts"
    scn = ROOT / "sim" / "scenarios"
    assert main(["digitise", "capture", f"sim+summa://?scenario={scn / 'digitise_front.scn'}",
                 "--view", "front", "--out", str(front), "--seconds", "20"]) == 0
    assert main(["digitise", "capture", f"sim+wacom4://?scenario={scn / 'digitise_side.scn'}",
                 "--view", "side", "--out", str(side), "--seconds", "20"]) == 0
    text = capsys.readouterr().out
    assert "view front finished with 6 points" in text and "point 6 hidden" in text
    assert main(["digitise", "merge", str(front), str(side), "--facets", str(scn / "digitise.facets"),
                 "--out", str(out)]) == 0
    assert "estimated (hidden in one view): 6" in capsys.readouterr().out
    head = read_head(out)
    assert head.vertex_count == 9 and len(head.triangles) == 10
    for n in range(1, 6):  # point 6 was hidden in the side view: only estimated
        assert head.positions[n - 1] == pytest.approx(np.array(TRUTH[n]), abs=1e-3)
    assert main(["digitise", "merge", str(front), str(front), "--facets", str(scn / "digitise.facets"),
                 "--out", str(out)]) == 2
    assert "differ by 0 degrees" in capsys.readouterr().err


def test_view_files_refuse_non_finite_numbers(tmp_path):
    path = tmp_path / "nan.view"
    path.write_text("# faces digitised view 1\nVIEW front\nFRAME 0 0 9 9\nPOINT 1 nan 1\n")
    with pytest.raises(FileFormatError, match="finite numbers") as info:
        read_view(path)
    assert info.value.line == 4


def test_capture_and_merge_refuse_bad_arguments_before_any_clicking(tmp_path, capsys):
    scenario = ROOT / "sim" / "scenarios" / "digitise_front.scn"
    url = f"sim+summa://?scenario={scenario}"
    missing_dir = tmp_path / "no" / "such"
    for argv, message in [
        (["--out", str(missing_dir / "front.view")], f"{missing_dir} is not a directory that can be written"),
        (["--out", str(tmp_path / "front.view"), "--seconds", "-1"], "--seconds must be a positive number"),
        (["--out", str(tmp_path / "front.view"), "--points", "0"], "--points must be at least 1"),
    ]:
        assert main(["digitise", "capture", url, *argv]) == 2
        captured = capsys.readouterr()
        assert captured.out == "" and message in captured.err  # refused before the tablet was opened
    view = tmp_path / "front.view"
    write_view(View("front", 0.0, frame=((0.0, 0.0), (1.0, 1.0))), view)
    assert main(["digitise", "merge", str(view), str(view), "--facets", str(view), "--out",
                 str(tmp_path / "x.pts"), "--tolerance", "-1"]) == 2
    assert "--tolerance must be a distance of 0 or more" in capsys.readouterr().err


def test_a_point_far_outside_the_head_is_refused_not_written():
    half = HalfFace({1: np.array([0.0, 0.4, 0.3]), 2: np.array([0.3, 1e40, 0.1]), 3: np.array([0.2, 0.0, 0.4])})
    with pytest.raises(UserError, match="point 2 comes out at \\(0.3, 1e\\+40, 0.1\\), far outside the head"):
        mirror_half_face(half, [[1, 2, 3]])
    half.points[2] = np.array([0.3, np.nan, 0.1])
    with pytest.raises(UserError, match="point 2 comes out at"):
        build_head("mask", half, [[1, 2, 3]])


def test_a_digitiser_without_a_placer_reports_tablet_counts():
    d = Digitiser("side")
    clicks = move(0, 0) + click("button:1") + move(10, 10) + click("button:1") + move(4, 7) + click("button:1")
    messages = [m for m in map(d.feed, clicks) if m]
    assert messages[-1] == "point 1 at 4 7" and d.points == {1: (4.0, 7.0)}


def test_view_and_facets_files_read_like_every_other_text_file(tmp_path):
    view = tmp_path / "front.view"
    view.write_bytes(b"\xef\xbb\xbf# faces digitised view 1\nVIEW front\n")  # a BOM from a Windows editor
    assert read_view(view).name == "front"
    with pytest.raises(UserError, match=f"view file {tmp_path / 'none.view'} not found"):
        read_view(tmp_path / "none.view")
    facets = tmp_path / "mask.facets"
    facets.write_bytes(b"\xff\xfe3 1 2 3\n")
    with pytest.raises(FileFormatError, match="not a text file"):
        read_facets(facets)


def test_a_view_begun_on_screen_is_finished_with_the_puck(tmp_path, capsys):
    """A view the studio's Digitise tab began (photograph pixels, two points) goes on with
    `capture --resume`: the puck presses the frame corners again, the begun points keep
    their places on the face and the puck's points follow them."""
    scn = ROOT / "sim" / "scenarios" / "digitise_front.scn"
    fresh = tmp_path / "fresh.view"
    assert main(["digitise", "capture", f"sim+summa://?scenario={scn}", "--view", "front",
                 "--out", str(fresh), "--seconds", "20"]) == 0
    puck = read_view(fresh).model_points()
    begun = View("front", 0.0, frame=((400.0, 100.0), (700.0, 700.0)))
    begun.points = {1: (430.0, 220.0), 2: None}
    write_view(begun, tmp_path / "front.view")
    assert main(["digitise", "capture", f"sim+summa://?scenario={scn}", "--resume", str(tmp_path / "front.view"),
                 "--out", str(tmp_path / "front.view"), "--seconds", "20"]) == 0
    assert "2 points of" in capsys.readouterr().out
    done = read_view(tmp_path / "front.view")
    assert sorted(done.points) == list(range(1, 9)) and done.points[2] is None
    got = done.model_points()
    assert got[1] == pytest.approx(begun.model_points()[1], abs=1e-9)
    for number, place in puck.items():           # the puck's points, numbered after the begun ones
        assert got[number + 2] == (None if place is None else pytest.approx(place, abs=1e-9))


def test_a_digitiser_resumes_a_view_and_moves_its_points():
    d = Digitiser.resume("front", ((0.0, 0.0), (100.0, 100.0)), {1: (10.0, 10.0), 2: None, 3: (30.0, 30.0)})
    assert d.next_point == 4 and d.corners == [(0.0, 0.0), (100.0, 100.0)]
    for event in move(50, 60) + click("button:1"):
        d.feed(event)
    assert d.points[4] == (50.0, 60.0)
    d.move(1, (12.0, 14.0))
    d.move_corner(2, (90.0, 95.0))
    assert d.points[1] == (12.0, 14.0) and d.frame == ((0.0, 0.0), (90.0, 95.0))
    with pytest.raises(ValueError):
        d.move(2, (1.0, 1.0))                 # hidden: nothing to move
    with pytest.raises(ValueError):
        d.move_corner(1, (90.0, 5.0))         # would share corner 2's x
    for event in click("button:2") + click("button:2"):
        d.feed(event)
    assert sorted(d.points) == [1, 2] and d.next_point == 3
