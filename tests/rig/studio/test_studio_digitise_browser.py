"""The studio's Digitise tab in a real browser: a known head rendered into a front and a side
photograph, its points clicked where the renderer's camera puts them, merged (the merge
rigged and shown in the viewport, where AU12 moves it) and fitted."""
from __future__ import annotations

import base64
import copy
import io
import os
import shutil

import numpy as np
import pytest
from PIL import Image

from au_measures import FLOORS, measures
from faces_core import Engine, load_head
from faces_core.head.files import read_head
from faces_core.head.fit import digitising_points, head_points
from faces_core.head.photographs import photo_to_model, read_view
from faces_core.render.camera import Camera
from repo import ROOT

RENDER = 600                     # the head box fills this many pixels of the photograph
PAD = 100                        # around it, so the frame corners are inside the photograph
SIZE = RENDER + 2 * PAD
HIDDEN_IN_SIDE = 6               # the inner eye corner, behind the nose from the side
SUBJECT = (1.08, 1.0, 1.0)       # the photographed face: the studio's head, wider


def project(points, orbit: float) -> np.ndarray:
    """Where the renderer's camera puts head points in the photograph (pixels)."""
    return Camera("ortho", orbit, 1.0).project(np.asarray(points, dtype=np.float64), (RENDER, RENDER)) + PAD


def photograph(head, orbit: float, path) -> None:
    """The head as `faces render` draws it, from the front (0) or the side (90), padded."""
    from faces_core.render.renderer import Renderer

    with Renderer(head, size=(RENDER, RENDER), orbit_deg=orbit) as renderer:
        image = renderer.render(head.positions)
    photo = np.full((SIZE, SIZE, 3), 60, dtype=np.uint8)
    photo[PAD:PAD + RENDER, PAD:PAD + RENDER] = image
    Image.fromarray(photo).save(path)


def frame_corners(orbit: float) -> list[tuple[float, float]]:
    """The frame corners the view's ranges put at model (h, y): front h = x, side h = z."""
    if orbit == 0:
        corners = [(0.0, 0.5, 0.0), (0.5, -0.5, 0.0)]
    else:
        corners = [(0.0, 0.5, 0.5), (0.0, -0.5, -0.5)]
    return [tuple(p) for p in project(corners, orbit)]


class Tab:
    """The studio page on its Digitise tab."""

    def __init__(self, browser, server):
        self.server = server
        self.page = browser.new_page()
        self.errors: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(server.url)
        self.page.wait_for_function("window.studio && window.studio.readyDone", timeout=60_000)
        self.page.click("button[data-panel=digitise]")

    def js(self, code, arg=None):
        return self.page.evaluate(code, arg)

    def answered(self, timeout=30_000):
        self.page.wait_for_function("studio.lastOk && studio.lastOk.seq >= studio.seq || studio.errors.length",
                                    timeout=timeout)
        assert not self.js("studio.errors"), self.js("studio.errors")

    def view(self, name: str):
        return self.js(f"studio.state.digitise.views.{name}")

    def select(self, name: str):
        self.page.check(f"input[name=dg-view][value={name}]")
        self.page.wait_for_function(f"studio.state.digitise.current === '{name}'")

    def upload(self, name: str, path) -> str:
        self.page.set_input_files("#dg-upload", str(path))
        self.page.wait_for_function(f"studio.state.digitise.views.{name}.photo || studio.errors.length",
                                    timeout=30_000)
        assert not self.js("studio.errors"), self.js("studio.errors")
        photo = self.view(name)["photo"]["name"]
        self.page.wait_for_function(f"studio.digitise.images[{photo!r}]")
        return photo

    def click(self, point) -> None:
        """A click at the page pixel nearest where the photograph's point is shown."""
        x, y = self.js("([x, y]) => studio.digitise.toPage(x, y)", [float(point[0]), float(point[1])])
        self.page.mouse.click(round(x), round(y))
        self.answered()

    def key(self, key: str) -> None:
        self.page.keyboard.press(key)
        self.answered()

    def scale(self) -> float:
        """Page pixels per photograph pixel, as shown."""
        return self.js("studio.digitise.zoomOf(studio.digitise.work).scale")

    def viewport(self) -> np.ndarray:
        """The viewport's pixels, its latest frame drawn in full."""
        self.page.wait_for_function("studio.viewport.refined", timeout=30_000)
        self.js("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        url = self.js("document.getElementById('viewport').toDataURL('image/png')")
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB"))

    def slide(self, selector: str, value: float) -> None:
        self.js("([s, v]) => { const i = document.querySelector(s); i.value = v; "
                "i.dispatchEvent(new Event('input')); i.dispatchEvent(new Event('change')); }", [selector, value])
        self.answered()
        self.page.wait_for_function("studio.viewport.lastSeq >= studio.seq", timeout=30_000)   # its face drawn

    def shot(self, path):
        self.page.wait_for_timeout(300)          # the merged head turns: a frame of it, for the eye
        self.page.screenshot(path=str(path))
        keep = os.environ.get("FACES_STUDIO_SHOTS")
        if keep:
            shutil.copy(path, os.path.join(keep, os.path.basename(path)))


@pytest.fixture
def workspace(tmp_path):
    folder = tmp_path / "workspace"
    folder.mkdir()
    return folder


@pytest.fixture
def server(workspace):
    from studio_support import start_studio

    thread = start_studio(workspace)
    yield thread
    thread.close()


def mouth_corners(head, image) -> list[np.ndarray]:
    """The viewport's pixels about the head's mouth corners (its orthographic camera, from the front)."""
    points = head.positions[[head.landmarks["mouth_corner_l"], head.landmarks["mouth_corner_r"]]]
    size = (image.shape[1], image.shape[0])
    return [image[y - 6:y + 7, x - 6:x + 7].astype(float)
            for x, y in Camera().project(points, size).round().astype(int)]


def write_mask_facets(workspace, server) -> None:
    """The mesh drawn on the subject: the reference mesh the tab's guide shows."""
    from rig.studio.digitise import reference_mesh

    facets = reference_mesh(server.server.studio.head)["facets"]
    (workspace / "mask.facets").write_text("".join(f"3 {a} {b} {c}\n" for a, b, c in facets))


@pytest.mark.timeout(900)        # two photographs, 38 clicks through a browser, and a whole head's rig made
def test_a_rendered_head_clicked_on_screen_merges_into_that_head_and_fits(browser, server, workspace, tmp_path):
    known = copy.deepcopy(load_head())
    known.positions = known.positions * np.array(SUBJECT, dtype=np.float32)
    own = head_points(known)
    names = digitising_points()
    photograph(known, 0.0, tmp_path / "front.png")
    photograph(known, 90.0, tmp_path / "side.png")
    write_mask_facets(workspace, server)
    tab = Tab(browser, server)
    scales = {}
    for name, orbit in (("front", 0.0), ("side", 90.0)):
        tab.select(name)
        tab.upload(name, tmp_path / f"{name}.png")
        scales[name] = tab.scale()
        for corner in frame_corners(orbit):
            tab.click(corner)
        if name == "front":
            assert tab.js("document.getElementById('dg-next').textContent") == "next: point 1, forehead top"
        places = project([own[n] for n in names], orbit)
        for number, place in enumerate(places, start=1):
            assert tab.view(name)["next"] == number
            if name == "side" and number == HIDDEN_IN_SIDE:
                tab.key("3")                                   # the puck's button 3: hidden here
            else:
                tab.click(place)
        tab.key("4")                                           # finish
        assert tab.view(name)["finished"]
    tab.shot(tmp_path / "digitise_clicked.png")

    # the page wrote the files `faces digitise capture` writes
    front, side = read_view(workspace / "front.view"), read_view(workspace / "side.view")
    assert len(front.points) == len(side.points) == len(names) and side.points[HIDDEN_IN_SIDE] is None

    studio = server.server.studio
    before_merge = tab.viewport()
    tab.page.click("#dg-merge")
    tab.answered(timeout=300_000)
    merged = tab.js("studio.state.digitise.merged")
    assert merged["estimated"] == [HIDDEN_IN_SIDE]
    # the merge is rigged: it is the viewport's head (no drawing over it), and the sliders move it
    assert merged["rigged"] == "subject", merged["unrigged"]
    tab.page.wait_for_function("studio.state.head === 'subject' && studio.viewport.mesh "
                               "&& studio.viewport.headVersion === studio.state.head_version", timeout=60_000)
    assert studio.head.name == "subject" and studio.head_loads == 1
    tab.page.wait_for_function("getComputedStyle(document.getElementById('merged')).display === 'none'")
    merged_still = tab.viewport()
    assert np.abs(merged_still.astype(float) - before_merge).mean() > 1.0      # the wider face
    tab.shot(tmp_path / "digitise_merged.png")
    tab.slide("#slider-AU12", 1.0)
    smiling = tab.viewport()
    for a, b in zip(mouth_corners(studio.head, merged_still), mouth_corners(studio.head, smiling)):
        assert np.abs(a - b).mean() > 4.0
    tab.shot(tmp_path / "digitise_merged_au12.png")
    tab.slide("#slider-AU12", 0.0)
    got = read_head(workspace / "subject.pts").positions.astype(np.float64)
    # a click lands within half a page pixel, and the view file keeps whole photograph pixels
    per_pixel = {"front": 0.5 / (RENDER / 2), "side": 0.5 / (RENDER / 2)}       # model units a pixel
    within = max((0.5 / scales[v] + 0.5) * per_pixel[v] for v in scales) + 1e-6
    for k, n in enumerate(names):
        miss = np.abs(got[k] - own[n])
        if k + 1 == HIDDEN_IN_SIDE:
            assert miss[0] <= within and miss[1] <= within and miss[2] < 0.03, (n, miss)
        else:
            assert np.all(miss <= within), (n, miss, within)

    # a whole head fitted onto the merged points, shown in the viewport: it passes the AU floors
    tab.page.click("#dg-fit-head")
    tab.answered(timeout=300_000)
    assert tab.js("studio.state.digitise.fitted") == "subject.head"
    fitted = read_head(workspace / "subject.head")
    tab.page.wait_for_function(f"studio.state.vertices === {fitted.vertex_count} && studio.viewport.mesh "
                               f"&& studio.viewport.mesh.info.vertices === {fitted.vertex_count}", timeout=60_000)
    tab.page.wait_for_function("getComputedStyle(document.getElementById('merged')).display === 'none'")
    tab.shot(tmp_path / "digitise_fitted.png")
    found = measures(Engine(fitted))
    low = {key: found[key[0]][key[1]] for key, floor in FLOORS.items() if found[key[0]][key[1]] < floor}
    assert not low, low
    assert not tab.errors, tab.errors


def test_a_view_begun_on_the_simulated_tablet_is_finished_on_screen(browser, server, workspace, tmp_path):
    """`faces digitise capture` on the simulated puck clicks the frame and three points of
    the shipped scenario; the tab opens that view file, its frame is clicked on a
    photograph, the rest is clicked and finished there: the puck's points keep their places."""
    from rig.cli import main

    scenario = ROOT / "sim" / "scenarios" / "digitise_front.scn"
    assert main(["digitise", "capture", f"sim+summa://?scenario={scenario}", "--view", "front",
                 "--points", "3", "--out", str(workspace / "front.view")]) == 0
    begun = read_view(workspace / "front.view")
    assert len(begun.points) == 3
    before = begun.model_points()
    photograph(load_head(), 0.0, tmp_path / "front.png")
    tab = Tab(browser, server)
    tab.upload("front", tmp_path / "front.png")
    tab.page.fill("#dg-file", "front.view")
    tab.page.click("#dg-open")
    tab.answered()
    assert tab.view("front")["placing_frame"]
    corners = frame_corners(0.0)
    for corner in corners:
        tab.click(corner)
    work = tab.view("front")
    assert not work["placing_frame"] and work["next"] == 4
    # points 4 and 5 clicked on screen, 6 hidden, then finished
    extra = {4: (550.0, 300.0), 5: (420.0, 600.0)}
    for place in extra.values():
        tab.click(place)
    tab.key("h")
    tab.key("f")
    tab.shot(tmp_path / "digitise_resumed.png")
    done = read_view(workspace / "front.view")
    assert sorted(done.points) == [1, 2, 3, 4, 5, 6] and done.points[6] is None and done.frame is not None
    after = done.model_points()
    unit = 1.0 / RENDER      # a model unit is RENDER pixels: the frame corners were clicked to a pixel
    for number, (h, y) in before.items():
        assert abs(after[number][0] - h) < 2 * unit and abs(after[number][1] - y) < 2 * unit, number
    for number, place in extra.items():
        expect = photo_to_model(place, (corners[0], corners[1]), (0.0, 0.5), (0.5, -0.5))
        assert abs(after[number][0] - expect[0]) < 2 * unit and abs(after[number][1] - expect[1]) < 2 * unit
    assert not tab.errors, tab.errors


def test_refusals_keep_every_point(browser, server, workspace, tmp_path):
    """Merging with too few points, or facets naming points not digitised, or uploading what
    is not a photograph: one line in the page, and the points gathered so far stay."""
    photograph(load_head(), 0.0, tmp_path / "front.png")
    (tmp_path / "notes.png").write_text("not a picture")
    tab = Tab(browser, server)
    tab.upload("front", tmp_path / "front.png")
    for corner in frame_corners(0.0):
        tab.click(corner)
    tab.click((450.0, 300.0))
    tab.click((500.0, 350.0))
    (workspace / "mask.facets").write_text("3 1 2 3\n")
    tab.page.click("#dg-merge")
    tab.page.wait_for_function("studio.errors.length")
    assert "side: its frame is not set" in tab.js("studio.errors[0]")
    tab.page.set_input_files("#dg-upload", str(tmp_path / "notes.png"))
    tab.page.wait_for_function("studio.errors.length > 1")
    assert "not an image" in tab.js("studio.errors[1]")
    assert sorted(read_view(workspace / "front.view").points) == [1, 2]
    assert sorted(tab.view("front")["points"]) == ["1", "2"]


def test_a_tablet_opened_from_the_tab_drives_the_cursor_like_clicks(browser, server, workspace, tmp_path):
    """The shipped front scenario on the simulated puck, opened from the tab after the frame
    is set on screen: its first two presses are that frame's corners, then its points land
    on the photograph where the CLI's capture puts them on the face."""
    from rig.cli import main

    scenario = "sim/scenarios/digitise_front.scn"
    assert main(["digitise", "capture", f"sim+summa://?scenario={ROOT / scenario}", "--view", "front",
                 "--out", str(tmp_path / "cli.view")]) == 0
    cli = read_view(tmp_path / "cli.view").model_points()
    photograph(load_head(), 0.0, tmp_path / "front.png")
    tab = Tab(browser, server)
    tab.upload("front", tmp_path / "front.png")
    for corner in frame_corners(0.0):
        tab.click(corner)
    tab.page.fill("#dg-tablet-url", f"sim+summa://?scenario={scenario}")
    tab.page.click("#dg-tablet-open")
    tab.answered()
    tab.page.wait_for_function("studio.state.digitise.views.front.finished", timeout=30_000)
    assert "sim+summa" in tab.js("document.getElementById('dg-tablet').textContent")
    tab.shot(tmp_path / "digitise_tablet.png")
    got = read_view(workspace / "front.view").model_points()
    assert sorted(got) == sorted(cli)
    for number, place in cli.items():
        if place is None:
            assert got[number] is None
        else:                    # the puck's counts become whole photograph pixels
            assert abs(got[number][0] - place[0]) <= 0.5 / (RENDER / 2)
            assert abs(got[number][1] - place[1]) <= 1.0 / RENDER
    tab.page.click("#dg-tablet-close")
    tab.answered()
    assert tab.js("studio.state.digitise.tablet") is None


def test_zoom_pan_drag_and_the_puck_keys(browser, server, workspace, tmp_path):
    photograph(load_head(), 0.0, tmp_path / "front.png")
    tab = Tab(browser, server)
    tab.upload("front", tmp_path / "front.png")
    for corner in frame_corners(0.0):
        tab.click(corner)
    fit = tab.scale()
    x, y = tab.js("studio.digitise.toPage(500, 400)")
    tab.page.mouse.move(round(x), round(y))
    for _ in range(3):
        tab.page.mouse.wheel(0, -100)                       # zoom in about the mouse
    tab.page.wait_for_function(f"studio.digitise.zoomOf(studio.digitise.work).scale > {fit * 1.5}")
    tab.click((500.0, 400.0))
    tab.click((520.0, 420.0))
    tab.key("2")                                            # undo the second point
    assert list(read_view(workspace / "front.view").points) == [1]
    # drag point 1 to (510, 430)
    start = [round(c) for c in tab.js("studio.digitise.toPage(500, 400)")]
    end = [round(c) for c in tab.js("studio.digitise.toPage(510, 430)")]
    tab.page.mouse.move(*start)
    tab.page.mouse.down()
    tab.page.mouse.move(*end, steps=5)
    tab.page.mouse.up()
    tab.answered()
    moved = read_view(workspace / "front.view").points[1]
    assert abs(moved[0] - 510) <= 1 and abs(moved[1] - 430) <= 1
    # pan: a drag on empty photograph moves it and records nothing
    before = tab.js("({...studio.digitise.zoomOf(studio.digitise.work)})")
    a = [round(c) for c in tab.js("studio.digitise.toPage(560, 300)")]
    tab.page.mouse.move(*a)
    tab.page.mouse.down()
    tab.page.mouse.move(a[0] + 40, a[1] + 30, steps=5)
    tab.page.mouse.up()
    after = tab.js("({...studio.digitise.zoomOf(studio.digitise.work)})")
    assert after["ox"] < before["ox"] and after["oy"] < before["oy"]
    assert list(read_view(workspace / "front.view").points) == [1]
    tab.key("h")                                            # point 2 hidden
    tab.key("f")                                            # finish
    done = read_view(workspace / "front.view")
    assert done.points[2] is None and tab.view("front")["finished"]
    assert not tab.errors, tab.errors


# six points of a half face, model (x, y, z), and its facets: not the reference mesh, so not rigged
HALF_FACE = [(0.0, 0.3, 0.4), (0.2, 0.3, 0.3), (0.0, 0.0, 0.48), (0.25, 0.05, 0.3), (0.0, -0.3, 0.4),
             (0.3, -0.2, 0.0)]
HALF_FACETS = "3 1 3 4\n3 1 4 2\n3 3 5 4\n3 4 5 6\n3 2 4 6\n"


def png_pixels(url: str) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB"))


def test_a_merge_not_rigged_turns_over_the_viewport_and_says_why(browser, server, workspace, tmp_path):
    """Six points of another mesh merged: the studio's head cannot be fitted to them, so the
    merged head turns on a canvas of its own where the viewport is. What the page shows
    there (its composited pixels, not the canvases' own) is that canvas, not the viewport
    beneath it, and the page says why the merge is not rigged."""
    for name in ("front", "side"):
        Image.new("RGB", (800, 800), (80, 70, 60)).save(tmp_path / f"{name}.png")
    (workspace / "mask.facets").write_text(HALF_FACETS)
    tab = Tab(browser, server)
    for name in ("front", "side"):
        tab.select(name)
        tab.upload(name, tmp_path / f"{name}.png")
        tab.click((100.0, 100.0))                      # the frame: model (h, y) (0, 0.5) front, (0.5, 0.5) side,
        tab.click((700.0, 700.0))                      # (0.5, -0.5) front, (-0.5, -0.5) side: h = x, or z
        for x, y, z in HALF_FACE:
            tab.click((100.0 + x * 1200.0 if name == "front" else 100.0 + (0.5 - z) * 600.0, 100.0 + (0.5 - y) * 600.0))
    before = tab.viewport()
    tab.page.click("#dg-merge")
    tab.answered(timeout=60_000)
    merged = tab.js("studio.state.digitise.merged")
    assert merged["rigged"] is None and "the reference mesh's 18 are needed" in merged["unrigged"], merged
    assert tab.js("document.getElementById('dg-rigged').textContent") == f"not rigged: {merged['unrigged']}"
    tab.page.wait_for_function("getComputedStyle(document.getElementById('merged')).display === 'block'")
    viewport = tab.viewport()
    assert np.abs(viewport.astype(float) - before).mean() < 1.0            # the studio's own head, unchanged
    box = tab.page.locator("#viewport").bounding_box()
    assert tab.page.locator("#merged").bounding_box() == box

    def seen() -> np.ndarray:
        """The page's pixels where the viewport is, as the user sees them."""
        tab.js("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        return np.asarray(Image.open(io.BytesIO(tab.page.screenshot(clip=box))).convert("RGB")).astype(float)

    shown = seen()
    overlay = png_pixels(tab.js("document.getElementById('merged').toDataURL('image/png')")).astype(float)
    tab.js("document.getElementById('merged').style.visibility = 'hidden'")
    beneath = seen()
    tab.js("document.getElementById('merged').style.visibility = ''")
    Image.fromarray(np.hstack([shown, overlay, beneath]).astype(np.uint8)).save(tmp_path / "digitise_unrigged_seen.png")
    assert shown.shape == overlay.shape == viewport.shape

    def apart(a, b) -> float:
        return float(np.abs(a - b).mean())

    assert apart(beneath, viewport) < 2.0                   # the place is the viewport's, its head beneath
    assert apart(shown, beneath) > 10.0, "the viewport is seen, not the merged head over it"
    label = np.s_[:24, :160]                                # "merged: subject.pts", still while the head turns
    assert apart(overlay[label], beneath[label]) > 5.0
    assert apart(shown[label], overlay[label]) < 1.0
    # the head turns between the screenshot and the overlay's own pixels: nearer them than the viewport's
    assert apart(shown, overlay) < apart(shown, viewport) / 2, (apart(shown, overlay), apart(shown, viewport))
    tab.shot(tmp_path / "digitise_unrigged.png")
    assert not tab.errors, tab.errors
