"""The Digitise tab's state (rig/studio/digitise.py) without a browser: clicks and the tablet
as the same events, merging's disagreements and refusals, view files as the CLI's."""
from __future__ import annotations

import io
import time

import pytest
from PIL import Image

from faces_base.errors import UserError
from faces_core.head.photographs import View, photo_to_model, read_view, write_view
from rig.studio import photos
from rig.studio.state import Studio
from rig.studio.workspace import Workspace
from repo import ROOT

FRAMES = {"front": ((100.0, 100.0), (700.0, 700.0)), "side": ((100.0, 100.0), (700.0, 700.0))}
# six points of a half face, model (x, y, z)
POINTS = [(0.0, 0.3, 0.4), (0.2, 0.3, 0.3), (0.0, 0.0, 0.48), (0.25, 0.05, 0.3), (0.0, -0.3, 0.4),
          (0.3, -0.2, 0.0)]
FACETS = "3 1 3 4\n3 1 4 2\n3 3 5 4\n3 4 5 6\n3 2 4 6\n"


@pytest.fixture
def studio(tmp_path):
    studio = Studio(Workspace(tmp_path))
    yield studio
    studio.stop_rig()


def act(studio, **fields):
    return studio.apply({"action": "digitise", **fields})


def with_photos(studio) -> None:
    out = io.BytesIO()
    Image.new("RGB", (800, 800), (80, 70, 60)).save(out, format="PNG")
    name = photos.store_upload(studio.workspace, out.getvalue(), "photo.png")
    for view in ("front", "side"):
        act(studio, op="photo", view=view, photo=name)


def pixel(view: str, point) -> tuple[float, float]:
    """Where a model point is in the view's photograph: front h = x, side h = z."""
    x, y, z = point
    (ax, ay), (bx, by) = FRAMES[view]
    h, (h0, h1) = (x, (0.0, 0.5)) if view == "front" else (z, (0.5, -0.5))
    return ax + (h - h0) / (h1 - h0) * (bx - ax), ay + (y - 0.5) / -1.0 * (by - ay)


def click_all(studio, lift: dict[int, float] | None = None, hidden: tuple = ()) -> None:
    """Both frames and every point clicked; `lift` raises a point in the side view by some pixels."""
    lift = lift or {}
    for view in ("front", "side"):
        for corner in FRAMES[view]:
            act(studio, op="press", view=view, button="record", x=corner[0], y=corner[1])
        for number, point in enumerate(POINTS, start=1):
            if (view, number) in hidden:
                act(studio, op="press", view=view, button="hidden")
                continue
            x, y = pixel(view, point)
            if view == "side":
                y -= lift.get(number, 0.0)
            act(studio, op="press", view=view, button="record", x=x, y=y)
        act(studio, op="press", view=view, button="finish")


def test_clicks_write_the_view_files_the_cli_reads_and_merge(studio, tmp_path):
    with_photos(studio)
    (tmp_path / "mask.facets").write_text(FACETS)
    click_all(studio, lift={4: 30.0}, hidden={("side", 2)})
    front = read_view(tmp_path / "front.view")
    assert front.frame == FRAMES["front"] and len(front.points) == 6
    assert read_view(tmp_path / "side.view").points[2] is None
    changes = act(studio, op="merge", facets="mask.facets", path="subject.pts", tolerance=0.02)
    assert changes.reply == {"saved": "subject.pts"} and (tmp_path / "subject.pts").is_file()
    merged = studio.snapshot()["digitise"]["merged"]
    assert [d["number"] for d in merged["disagreements"]] == [4] and merged["worst"] == [4]
    assert merged["disagreements"][0]["apart"] == pytest.approx(0.05, abs=1e-3)
    assert merged["estimated"] == [2]
    # `faces digitise merge` reads the same files
    from rig.cli import main

    assert main(["digitise", "merge", str(tmp_path / "front.view"), str(tmp_path / "side.view"),
                 "--facets", str(tmp_path / "mask.facets"), "--out", str(tmp_path / "cli.pts"),
                 "--name", "subject"]) == 0
    assert (tmp_path / "cli.pts").read_text() == (tmp_path / "subject.pts").read_text()


def test_undo_drag_and_a_finished_view_taking_more(studio, tmp_path):
    with_photos(studio)
    for corner in FRAMES["front"]:
        act(studio, op="press", view="front", button="record", x=corner[0], y=corner[1])
    act(studio, op="press", view="front", button="record", x=300.4, y=200.6)
    act(studio, op="press", view="front", button="record", x=350, y=250)
    act(studio, op="press", view="front", button="undo")
    act(studio, op="move", view="front", number=1, x=310, y=210)
    act(studio, op="move", view="front", corner=2, x=690, y=690)
    act(studio, op="press", view="front", button="finish")
    act(studio, op="press", view="front", button="record", x=360, y=260)
    view = read_view(tmp_path / "front.view")
    assert view.frame == ((100.0, 100.0), (690.0, 690.0)) and view.points == {1: (310.0, 210.0), 2: (360.0, 260.0)}
    with pytest.raises(UserError, match="frame corners must differ"):
        act(studio, op="move", view="front", corner=2, x=100, y=500)
    with pytest.raises(UserError, match="point 7 is not placed"):
        act(studio, op="move", view="front", number=7, x=1, y=1)


@pytest.mark.parametrize("case, message", [
    ("disagree", "the views disagree badly: point 3"),
    ("facets", "the facets of mask.facets use points up to 7"),
    ("few", "view side has 4 points"),
    ("no frame", "view side: its frame is not set"),
])
def test_merge_refusals_keep_every_point(studio, tmp_path, case, message):
    with_photos(studio)
    (tmp_path / "mask.facets").write_text(FACETS + ("3 5 6 7\n" if case == "facets" else ""))
    click_all(studio, lift={3: 60.0} if case == "disagree" else None)
    if case == "no frame":
        act(studio, op="clear", view="side")
    if case == "few":
        act(studio, op="press", view="side", button="undo")
        act(studio, op="press", view="side", button="undo")
    before = {v: (tmp_path / f"{v}.view").read_text() for v in ("front", "side") if (tmp_path / f"{v}.view").exists()}
    with pytest.raises(UserError, match=message) as caught:
        act(studio, op="merge", facets="mask.facets", path="subject.pts")
    assert "\n" not in str(caught.value) and not (tmp_path / "subject.pts").exists()
    assert {v: (tmp_path / f"{v}.view").read_text() for v in before} == before


@pytest.mark.parametrize("listened_after_s", [0.0, 0.3])
def test_a_tablet_opened_from_the_tab_drives_the_same_cursor(studio, tmp_path, monkeypatch, listened_after_s):
    """The shipped front scenario played through the simulated puck: once its first two
    presses are on the frame the page set, its points land where the CLI's capture puts them
    on the face. Also when the studio begins listening only after the puck's first place
    and press have come (a loaded machine: they wait in the device's queue)."""
    import devices

    from rig.cli import main

    opened = devices.open_device

    def open_late(url, **options):
        device = opened(url, **options)
        time.sleep(listened_after_s)
        return device

    monkeypatch.setattr(devices, "open_device", open_late)

    scenario = "sim/scenarios/digitise_front.scn"
    assert main(["digitise", "capture", f"sim+summa://?scenario={ROOT / scenario}", "--view", "front",
                 "--out", str(tmp_path / "cli.view")]) == 0
    cli = read_view(tmp_path / "cli.view")
    with_photos(studio)
    for corner in FRAMES["front"]:
        act(studio, op="press", view="front", button="record", x=corner[0], y=corner[1])
    heard = []
    studio.notify = heard.append
    act(studio, op="tablet", url=f"sim+summa://?scenario={scenario}")
    deadline = time.monotonic() + 30
    while not studio.snapshot()["digitise"]["views"]["front"]["finished"] and time.monotonic() < deadline:
        if heard:
            heard.clear()
            studio.apply({"action": "digitise_tablet"})
        time.sleep(0.01)
    view = read_view(tmp_path / "front.view")
    assert sorted(view.points) == sorted(cli.points)
    pixel_h, pixel_v = 0.5 / 600, 1.0 / 600
    for number, (h, v) in cli.model_points().items():
        got = view.model_points()[number]
        assert abs(got[0] - h) <= pixel_h and abs(got[1] - v) <= pixel_v, number
    act(studio, op="tablet_close")
    assert studio.snapshot()["digitise"]["tablet"] is None


def test_tablet_urls_are_checked_as_a_studio_mappings_are(studio):
    with pytest.raises(UserError, match="inside the workspace|absolute path"):
        act(studio, op="tablet", url="sim+summa://?scenario=/etc/passwd")
    with pytest.raises(UserError, match="under /dev/"):
        act(studio, op="tablet", url="summa://../../etc/shadow")


def test_a_view_file_begun_elsewhere_is_placed_on_the_photograph(studio, tmp_path):
    view = View("front", 0.0, frame=((1000.0, 9000.0), (5000.0, 1000.0)))
    view.points = {1: (1000.0, 5000.0), 2: (3000.0, 3000.0), 3: None}
    write_view(view, tmp_path / "puck.view")
    with_photos(studio)
    act(studio, op="open", view="front", path="puck.view")
    with pytest.raises(UserError, match="frame corners on the photograph first"):
        act(studio, op="press", view="front", button="hidden")
    act(studio, op="press", view="front", button="record", x=100, y=100)
    with pytest.raises(UserError, match="frame corner 2 must differ from corner 1 across and down"):
        act(studio, op="press", view="front", button="record", x=500, y=100)
    act(studio, op="press", view="front", button="record", x=500, y=700)
    act(studio, op="press", view="front", button="record", x=300, y=400)
    done = read_view(tmp_path / "puck.view")
    assert done.points[3] is None and done.points[4] == (300.0, 400.0)
    for number in (1, 2):
        assert done.model_points()[number] == pytest.approx(view.model_points()[number])
    assert done.model_points()[4] == pytest.approx(photo_to_model((300, 400), ((100, 100), (500, 700)),
                                                                  (0.0, 0.5), (0.5, -0.5)))


def test_a_merge_of_the_reference_mesh_is_rigged_as_the_studios_head(studio, tmp_path):
    """The reference mesh's points of a wider, shorter face clicked in both views: the merge
    makes them the studio's head (its mesh sent to every page), its landmarks on the points,
    and every action unit moves it the way it should, as far as it should."""
    import numpy as np

    from au_measures import FLOORS, measures
    from faces_core import Engine
    from faces_core.head.fit import digitising_points, fit_report, head_points, read_digitised_points
    from rig.studio.digitise import reference_mesh

    before = studio.head
    own = head_points(before)
    subject = [tuple(own[n] * np.array([1.08, 0.95, 1.0])) for n in digitising_points()]
    facets = reference_mesh(before)["facets"]
    (tmp_path / "mask.facets").write_text("".join(f"3 {a} {b} {c}\n" for a, b, c in facets))
    with_photos(studio)
    for view in ("front", "side"):
        for corner in FRAMES[view]:
            act(studio, op="press", view=view, button="record", x=corner[0], y=corner[1])
        for point in subject:
            x, y = pixel(view, point)
            act(studio, op="press", view=view, button="record", x=x, y=y)
    changes = act(studio, op="merge", facets="mask.facets", path="subject.pts")
    assert changes.head and changes.frame and changes.reply == {"saved": "subject.pts"}
    merged = studio.snapshot()["digitise"]["merged"]
    assert merged["rigged"] == "subject" and merged["unrigged"] is None
    head = studio.head
    assert head is not before and studio.head_loads == 1 and studio.snapshot()["head"] == "subject"
    assert len(head.muscles) == len(before.muscles)
    report = fit_report(head, read_digitised_points(tmp_path / "subject.pts"))
    assert max(report.residuals.values()) < 0.01, report.residuals      # 2.5 mm: a pixel's rounding and the smoothing
    found = measures(Engine(head))
    low = {key: found[key[0]][key[1]] for key, floor in FLOORS.items() if found[key[0]][key[1]] < floor}
    assert not low, low
    assert found["AU12"]["corner_up"] > 0 and found["AU12"]["corner_out"] > 0
    # the sliders move it: the studio's own frame, AU12 pulls the mouth's corner up and out
    corner = head.landmarks["mouth_corner_l"]
    still = np.array(studio.frame()[0].positions[corner])
    studio.apply({"action": "set", "name": "AU12", "value": 1.0})
    smiled = np.array(studio.frame()[0].positions[corner])
    assert smiled[1] > still[1] and smiled[0] > still[0]
    # merged again, the head is warped from the one the first merge began with, not from its own result
    act(studio, op="merge", facets="mask.facets", path="subject.pts")
    assert studio._merged[1] is before and studio.head_loads == 2


def test_a_merge_of_another_mesh_is_not_rigged_and_says_why(studio, tmp_path):
    with_photos(studio)
    (tmp_path / "mask.facets").write_text(FACETS)
    click_all(studio)
    head = studio.head
    changes = act(studio, op="merge", facets="mask.facets", path="subject.pts")
    assert not changes.head and studio.head is head and studio.head_loads == 0
    merged = studio.snapshot()["digitise"]["merged"]
    assert merged["rigged"] is None and "the reference mesh's 18 are needed" in merged["unrigged"]
