"""A photograph behind the head in a real browser: chosen in Construct & Modify, aligned by
clicking its eye centres, it lies over the viewport's head; the side one shows when the
view is turned to the side. The photographs are the head itself, drawn by the renderer at
a known camera, then scaled, turned and moved, so where their eyes are is known."""
from __future__ import annotations

import io
import math
import os
import tomllib

import numpy as np
import pytest
from PIL import Image

from faces_core.render.camera import Camera

SHOTS = os.environ.get("FACES_TEST_SHOTS")     # a folder to keep the screenshots in, to look at


def rendered(server, orbit: float) -> np.ndarray:
    from faces_core.render.renderer import Renderer

    studio = server.server.studio
    frame, tint = server.call(studio.frame)
    with Renderer(studio.head, size=(512, 512), samples=4, orbit_deg=orbit) as renderer:
        if renderer.natural is not None:
            renderer.natural.strands = None     # the page draws no strands
        return renderer.render(frame, tint=tint)


def photograph(image: np.ndarray, size, scale: float, turn: float, move,
               fill=(60, 50, 45)) -> tuple[Image.Image, np.ndarray]:
    """The rendered image scaled, turned (degrees) and moved onto a photograph of `size`;
    and the 3x3 matrix taking rendered pixels to photograph pixels."""
    c, s = math.cos(math.radians(turn)), math.sin(math.radians(turn))
    forward = np.array([[scale * c, -scale * s, move[0]], [scale * s, scale * c, move[1]], [0, 0, 1]])
    inverse = np.linalg.inv(forward)
    photo = Image.fromarray(image).transform(size, Image.AFFINE, tuple(inverse[:2].ravel()),
                                             resample=Image.BICUBIC, fillcolor=fill)
    return photo, forward


def to_photo(forward: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    return (np.c_[pixels, np.ones(len(pixels))] @ forward.T)[:, :2]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    from studio_support import start_studio

    folder = tmp_path_factory.mktemp("studio")
    server = start_studio(folder)
    studio = server.server.studio
    eyes = np.array([e.center for e in studio.modelling.engine.eyes])          # l, r
    nose = studio.head.positions[studio.head.landmarks["nose_tip"]]
    (folder / "photos").mkdir()
    front, f_matrix = photograph(rendered(server, 0.0), (720, 860), 1.3, 7.0, (150, 40))
    front.save(folder / "photos" / "front.png")
    side, s_matrix = photograph(rendered(server, 90.0), (640, 640), 0.9, -4.0, (60, 90), fill=(70, 110, 160))
    side.save(folder / "photos" / "side.jpg", quality=95)
    server.known = {
        "front": to_photo(f_matrix, Camera(orbit_deg=0.0).project(eyes, (512, 512))),
        "side": to_photo(s_matrix, Camera(orbit_deg=90.0).project(np.array([eyes[0], nose]), (512, 512))),
        "eyes_in_view": Camera(orbit_deg=0.0).project(eyes, (512, 512)),
    }
    server.folder = folder
    yield server
    server.close()


@pytest.fixture(scope="module")
def page(browser, server):
    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(server.url)
    page.wait_for_function("window.studio && window.studio.readyDone", timeout=30_000)
    page.errors = errors
    yield page
    page.close()


def settle(page):
    page.wait_for_function("studio.seq === 0 || studio.lastOk && studio.lastOk.seq >= studio.seq "
                           "|| studio.errors.length", timeout=20_000)
    page.wait_for_function("studio.viewport.refined", timeout=20_000)   # photo messages change no face
    page.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    assert page.evaluate("studio.errors") == []


def choose(page, selector, value):
    page.evaluate("([s, v]) => { const i = document.querySelector(s); i.value = v; "
                  "i.dispatchEvent(new Event('input')); i.dispatchEvent(new Event('change')); }", [selector, value])
    settle(page)


def stage(page, name) -> np.ndarray:
    page.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    png = page.locator("#viewport").screenshot()    # the canvas' box: the head and what lies on it
    if SHOTS:
        os.makedirs(SHOTS, exist_ok=True)
        page.screenshot(path=os.path.join(SHOTS, f"backdrop_{name}.png"))
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(float)


def align(page, name, points):
    page.click("#photo-align")
    page.wait_for_function("n => { const i = document.querySelector(`img.backdrop-photo.aligning`); "
                           "return i && i.dataset.name === n && i.complete && i.style.display === 'block'; }", arg=name)
    for u, v in points:
        at = page.evaluate("([n, u, v]) => studio.backdrop.photoToPage(n, u, v)", [name, float(u), float(v)])
        page.mouse.click(at["x"], at["y"])
    settle(page)
    page.wait_for_function("n => { const p = studio.backdrop.photo(n); return p && p.alignment; }", arg=name)


def pupil(image: np.ndarray, at, reach: int = 14) -> np.ndarray:
    """The centre of the darkest pixels round `at` (a pupil)."""
    x, y = np.round(at).astype(int)
    window = image[y - reach:y + reach + 1, x - reach:x + reach + 1].mean(axis=2)
    dark = window <= window.min() + 0.25 * (np.median(window) - window.min())
    rows, cols = np.nonzero(dark)
    return np.array([x - reach + cols.mean(), y - reach + rows.mean()])


def test_a_front_photograph_aligned_on_its_eyes_lies_over_the_head(page, server):
    page.click("nav [data-panel=construct]")
    page.wait_for_function("document.querySelectorAll('#photo-name option').length >= 3")
    choose(page, "#photo-name", "photos/front.png")
    align(page, "photos/front.png", server.known["front"][::-1])      # in either order
    choose(page, "#photo-opacity", "0.5")
    over = stage(page, "front_over")
    choose(page, "#photo-opacity", "1")
    alone = stage(page, "front_photo")
    page.click("#photo-hide")
    settle(page)
    head = stage(page, "front_head")
    page.click("#photo-hide")
    choose(page, "#photo-opacity", "0.5")
    for eye in server.known["eyes_in_view"]:
        seen = pupil(head, eye)
        assert np.linalg.norm(seen - eye) < 2.0, (seen, eye)               # the viewport's own eye
        for image in (over, alone):
            assert np.linalg.norm(pupil(image, eye) - seen) < 3.0, (pupil(image, eye), seen)
    # the photograph alone matches the head it is a picture of; moved 6 px it would not
    box = (slice(150, 300), slice(130, 380))
    matched = np.abs(alone[box] - head[box]).mean()
    shifted = np.abs(np.roll(alone, 6, axis=1)[box] - head[box]).mean()
    assert matched < 8.0 and shifted > 2 * matched, (matched, shifted)
    # the recipe records the photograph, its view, the two points clicked and the opacity
    page.fill("#recipe-path", "likeness.toml")
    page.click("#recipe-save")
    settle(page)
    photo = tomllib.loads((server.folder / "likeness.toml").read_text())["photo"][0]
    assert (photo["name"], photo["mode"], photo["angle"], photo["opacity"]) == ("photos/front.png", "front", 0.0, 0.5)
    clicked = sorted(server.known["front"].tolist())
    assert np.allclose(photo["points"], clicked, atol=1.5), (photo["points"], clicked)
    assert page.errors == []


def test_a_side_photograph_shows_when_the_view_is_turned_to_the_side(page, server):
    page.click("nav [data-panel=construct]")
    page.wait_for_function("document.querySelectorAll('#photo-name option').length >= 3")
    choose(page, "#photo-name", "photos/front.png")             # laid too (aligned or not): the front one
    choose(page, "#photo-name", "photos/side.jpg")
    choose(page, "#photo-mode", "side")
    assert page.evaluate("studio.backdrop.photo('photos/side.jpg').angle") == 90.0
    align(page, "photos/side.jpg", server.known["side"])
    choose(page, "#photo-opacity", "1")
    page.click("#front")                         # back to the front view: the front photograph shows
    settle(page)
    shown = "n => getComputedStyle(document.querySelector(`img[data-name='${n}']`)).display !== 'none'"
    assert page.evaluate(shown, "photos/front.png") and not page.evaluate(shown, "photos/side.jpg")
    box = page.locator("#viewport").bounding_box()
    page.mouse.move(box["x"] + 400, box["y"] + 450)
    page.mouse.down()
    page.mouse.move(box["x"] + 220, box["y"] + 450, steps=6)   # half a degree a pixel: 90 degrees
    page.mouse.up()
    settle(page)
    assert page.evaluate("studio.viewport.orbit") == 90
    assert page.evaluate(shown, "photos/side.jpg") and not page.evaluate(shown, "photos/front.png")
    alone = stage(page, "side_photo")
    page.click("#photo-hide")
    settle(page)
    head = stage(page, "side_head")
    page.click("#photo-hide")
    settle(page)
    matched = np.abs(alone - head).mean()
    shifted = np.abs(np.roll(alone, 6, axis=0) - head).mean()
    assert matched < 6.0 and shifted > 1.5 * matched, (matched, shifted)
    # behind the head: the photograph round it, the head itself in front
    choose(page, "#photo-place", "behind")
    behind = stage(page, "side_behind")
    background = np.array(page.evaluate("studio.viewport.mesh.info.background")) * 255
    on_head = np.abs(head - background).max(axis=2) > 40
    near_head = np.zeros_like(on_head)                    # the head and 3 px round it (its soft edge)
    for dy in range(-3, 4):
        for dx in range(-3, 4):
            near_head |= np.roll(on_head, (dy, dx), axis=(0, 1))
    around = ~near_head & (np.abs(alone - background).max(axis=2) > 40)    # photograph round the head
    assert np.abs(behind[on_head] - head[on_head]).mean() < 3.0
    assert np.abs(behind[around] - alone[around]).mean() < 3.0
    assert around.sum() > 2000, around.sum()
    choose(page, "#photo-place", "over")
    # turned 20 degrees further, past the fade: the side photograph has gone
    page.mouse.move(box["x"] + 300, box["y"] + 450)
    page.mouse.down()
    page.mouse.move(box["x"] + 260, box["y"] + 450, steps=3)
    page.mouse.up()
    settle(page)
    assert page.evaluate("studio.viewport.orbit") == 110 and not page.evaluate(shown, "photos/side.jpg")
    assert page.errors == []


def test_opening_a_recipe_lays_its_photograph_where_it_was_aligned(page, server):
    from rig.studio.backdrop import landmarks

    studio = server.server.studio
    _, on = landmarks(studio.head, studio.modelling.engine, 0.0)
    clicked = sorted(server.known["front"].tolist())
    (server.folder / "laid.toml").write_text(
        f'[[photo]]\nname = "photos/front.png"\nopacity = 0.7\npoints = {clicked}\non = {on.tolist()}\n')
    page.click("nav [data-panel=construct]")
    page.fill("#recipe-path", "laid.toml")
    page.click("#recipe-open")
    settle(page)
    assert page.evaluate("studio.backdrop.photos.map(p => p.name)") == ["photos/front.png"]
    assert page.evaluate("document.getElementById('photo-opacity').value") == "0.7"
    box = page.locator("#viewport").bounding_box()
    for (u, v), eye in zip(clicked, server.known["eyes_in_view"][::-1]):      # left to right: r, l
        at = page.evaluate("([u, v]) => studio.backdrop.photoToPage('photos/front.png', u, v)", [u, v])
        assert abs(at["x"] - box["x"] - eye[0]) < 1.0 and abs(at["y"] - box["y"] - eye[1]) < 1.0, (at, eye)
    assert page.errors == []
