"""The viewport while a slider is held: quick frames (the live tier's look: skin lit per
vertex, a third of the strands; one sample, half the pixels each way), refined (full size)
only once the slider is let go, and the quick frame close to the refined one."""
from __future__ import annotations

import base64
import io

import numpy as np
import pytest
from PIL import Image


def canvas(page) -> np.ndarray:
    url = page.evaluate("document.getElementById('viewport').toDataURL('image/png')")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB")).astype(int)


def hold(page, code: str, value: float) -> None:
    """Move slider `code` to `value` without letting it go, and wait for its quick frame."""
    page.evaluate("([c, v]) => { const i = studio.sliders[c].input; i.value = v; "
                  "i.dispatchEvent(new Event('input')); }", [code, value])
    page.wait_for_function("studio.viewport.lastSeq >= studio.seq && !studio.viewport.refined", timeout=60_000)


@pytest.fixture
def studio_page(browser, studio_server):
    """A page of the studio, its first frame drawn."""
    page = browser.new_page()
    try:
        page.goto(studio_server.url)
        page.wait_for_function("window.studio && window.studio.readyDone", timeout=60_000)
        yield page
    finally:
        page.close()


def test_a_held_slider_is_drawn_quickly_and_refined_on_release(studio_page):
    page = studio_page
    page.evaluate("""() => {
        const i = studio.sliders['AU12'].input;
        for (const v of [0.3, 0.6, 0.8]) { i.value = v; i.dispatchEvent(new Event('input')); }
    }""")
    page.wait_for_function("studio.viewport.lastSeq >= studio.seq", timeout=60_000)
    # still held, and still for longer than the refine delay: not refined
    held_since = page.evaluate("performance.now()")
    page.wait_for_function(f"performance.now() - {held_since} > 400", timeout=60_000)
    page.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    assert page.evaluate("studio.viewport.refined") is False
    quick = canvas(page)
    held = page.evaluate("studio.viewport.lastDraw")
    # its strands are the live tier's, drawn from after the refined frame's: a number of them
    live, natural = page.evaluate("[studio.viewport.mesh.liveHairCount, studio.viewport.mesh.info.natural]")
    assert live == natural["live_strand_indices"] > 0
    assert page.evaluate("studio.viewport.mesh.hairCount") == natural["strand_indices"] > live
    page.evaluate("studio.sliders['AU12'].input.dispatchEvent(new Event('change'))")
    page.wait_for_function("studio.viewport.refined", timeout=60_000)
    refined = canvas(page)
    released = page.evaluate("studio.viewport.lastDraw")
    assert quick.shape == (256, 256, 3) and refined.shape == (512, 512, 3)
    assert held["pixels"] == 256 * 256 and released["pixels"] == 512 * 512 * 4   # (4 samples)
    assert held["drawCalls"] == released["drawCalls"] == 4     # skin, eyes, strands: no extra pass
    # the refined frame at the quick one's size: each 2 x 2 block's mean
    shrunk = refined.reshape(256, 2, 256, 2, 3).mean(axis=(1, 3))
    difference = np.abs(quick - shrunk)
    # the per-vertex skin, the strands and the edges differ a little from the refined frame
    assert 0 < difference.mean() < 4.0


def test_a_page_held_up_by_its_draws_keeps_a_moving_face_quick(studio_page):
    """A face changing without a held slider (the rig's frames, another page's moves) on a
    page whose every draw holds it up for longer than the refine delay, as software GL
    does where showing a frame waits for its draw: the changes read after each wait are
    still a moving face, drawn quickly, and the face is refined once they stop."""
    page = studio_page
    drawn = page.evaluate("""async () => {
        const v = studio.viewport, draw = v.draw.bind(v), kinds = [];
        v.draw = (refined) => {       // each draw holds the page up for 200 ms
            draw(refined);
            kinds.push(refined);
            const t = performance.now();
            while (performance.now() - t < 200) {}
        };
        for (let k = 0; k < 6; k++) {      // a change 30 ms after the last one was drawn
            if (k) await new Promise((r) => setTimeout(r, 30));
            const want = studio.send({action: "set", name: "AU12", side: "both", value: 0.3 + 0.08 * k});
            while (v.lastSeq < want) await new Promise((r) => setTimeout(r, 5));
        }
        const moving = kinds.slice();
        while (!v.refined) await new Promise((r) => setTimeout(r, 20));
        v.draw = draw;
        return {moving, after: kinds.slice(moving.length)};
    }""")
    moving = drawn["moving"]
    assert len(moving) >= 6, moving           # (one frame a change at least)
    # the first change after a still face may be drawn refined; those after it are not
    assert not any(moving[1:]), moving
    assert drawn["after"] == [True]          # refined once the changes stopped


def test_only_a_quick_frame_culls_the_skins_back_faces(studio_page):
    page = studio_page
    hold(page, "AU12", 0.7)
    held = page.evaluate("studio.viewport.lastDraw")
    page.evaluate("studio.sliders['AU12'].input.dispatchEvent(new Event('change'))")
    page.wait_for_function("studio.viewport.refined", timeout=60_000)
    released = page.evaluate("studio.viewport.lastDraw")
    assert held["refined"] is False and held["culled"] is True
    assert released["refined"] is True and released["culled"] is False
    # culling is left off after the skin: the eyes and strands are drawn as before
    assert page.evaluate("studio.viewport.gl.isEnabled(studio.viewport.gl.CULL_FACE)") is False


QUICK = """(light) => { const v = studio.viewport; v.quickLight = light; v.draw(false); v.quickLight = true;
    return [v.canvas.toDataURL('image/png'), v.lastDraw]; }"""
EYES = """(light) => { const v = studio.viewport; v.quickLightEyes = light; v.draw(false); v.quickLightEyes = true;
    return [v.canvas.toDataURL('image/png'), v.lastDraw]; }"""


def image(url: str) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB")).astype(int)


def test_a_quick_frame_draws_the_light_skin_close_to_the_full_one(studio_page):
    page = studio_page
    hold(page, "AU12", 0.9)
    info = page.evaluate("studio.viewport.mesh.info")
    held = page.evaluate("studio.viewport.lastDraw")
    assert held["skinFacets"] * 3 == info["light_skin_indices"]
    assert held["skinFacets"] * 3 < 0.4 * (info["skin_indices"] - info["sclera_indices"])
    light_url, light = page.evaluate(QUICK, True)
    full_url, full = page.evaluate(QUICK, False)
    assert light["skinFacets"] == held["skinFacets"]
    assert full["skinFacets"] * 3 == info["skin_indices"] - info["sclera_indices"]
    assert light["drawCalls"] == full["drawCalls"] == 4 and light["culled"] and full["culled"]
    # the lighter eyes, the same strands, a third of the skin's facets
    eyes = (info["sclera_indices"] + info["cornea_indices"]) // 3
    light_eyes = (info["light_sclera_indices"] + info["light_cornea_indices"]) // 3
    assert full["facets"] - light["facets"] == full["skinFacets"] - light["skinFacets"] + eyes - light_eyes
    light_image, full_image = image(light_url), image(full_url)
    difference = np.abs(light_image - full_image)
    # per-vertex light on larger facets: close to the full quick frame (measured 0.7 of 255 on
    # average), the face's outline the same to a few pixels of 65,536
    assert 0 < difference.mean() < 1.5
    background = light_image[2, 2]
    covered = [np.abs(im - background).sum(axis=2) > 30 for im in (light_image, full_image)]
    assert (covered[0] ^ covered[1]).sum() < 0.002 * covered[1].sum()
    # the refined frame is drawn from the full mesh, as before
    page.evaluate("studio.sliders['AU12'].input.dispatchEvent(new Event('change'))")
    page.wait_for_function("studio.viewport.refined", timeout=60_000)
    released = page.evaluate("studio.viewport.lastDraw")
    assert released["skinFacets"] * 3 == info["skin_indices"] - info["sclera_indices"]
    assert released["facets"] - released["skinFacets"] > full["facets"] - full["skinFacets"]   # all the strands


def test_a_quick_frame_draws_the_light_skins_creased_facets_first(studio_page):
    page = studio_page
    hold(page, "AU4", 1.0)
    full, light = page.evaluate("[studio.viewport.creasedIndexCount, studio.viewport.quickCreasedIndexCount]")
    info = page.evaluate("studio.viewport.mesh.info")
    assert 0 < light < full < info["skin_indices"]            # the brow's creases, on fewer facets
    assert light < info["light_skin_indices"]
    # the light buffer's creased facets each touch compressed skin: a vertex of the full
    # buffer's creased facets (the same compressed vertices split both)
    touching = page.evaluate("""([full, light]) => {
        const v = studio.viewport, m = v.mesh, gl = v.gl;
        const read = (vao, count) => {
            const out = new m.skinTriangles.constructor(count);
            gl.bindVertexArray(vao);
            gl.getBufferSubData(gl.ELEMENT_ARRAY_BUFFER, 0, out);
            gl.bindVertexArray(null);
            return out;
        };
        const creased = new Set(read(m.faceVao, full));
        const quick = read(m.quickVao, light);
        let touching = 0;
        for (let f = 0; f < light; f += 3) {
            if (creased.has(quick[f]) || creased.has(quick[f + 1]) || creased.has(quick[f + 2])) touching += 1;
        }
        return touching * 3;
    }""", [full, light])
    assert touching == light
    # no compression: both buffers back in their plain order
    assert page.evaluate("""() => {
        const v = studio.viewport;
        v.orderSkin(null);
        return [v.creasedIndexCount, v.quickCreasedIndexCount];
    }""") == [0, 0]
    page.evaluate("""() => {
        const i = studio.sliders['AU4'].input;
        i.value = 0; i.dispatchEvent(new Event('input')); i.dispatchEvent(new Event('change'));
    }""")


def test_flat_and_wire_quick_frames_keep_the_full_skin_the_faces_look_draws_the_light_one(studio_page):
    page = studio_page
    drawn = page.evaluate("""() => {
        const v = studio.viewport, out = {};
        for (const [look, mode] of [["faces", "shaded"], ["natural", "flat"], ["natural", "wire"]]) {
            v.look = look; v.mode = mode; v.draw(false);
            out[`${look} ${mode}`] = v.lastDraw;
        }
        v.look = "natural"; v.mode = "shaded";
        return out;
    }""")
    info = page.evaluate("studio.viewport.mesh.info")
    # the faces look draws the sclera with the skin
    assert drawn["faces shaded"]["skinFacets"] * 3 == info["light_skin_indices"] + info["light_sclera_indices"]
    assert drawn["natural flat"]["skinFacets"] * 3 == info["skin_indices"]           # its facets are what it shows
    full_facets = (info["skin_indices"] + info["cornea_indices"]) // 3
    assert drawn["natural wire"]["facets"] == full_facets                          # the depth pass: the full mesh


def test_a_quick_frame_draws_the_lighter_eyes_close_to_the_full_ones(studio_page):
    page = studio_page
    hold(page, "AU12", 0.9)
    info = page.evaluate("studio.viewport.mesh.info")
    light_url, light = page.evaluate(EYES, True)
    full_url, full = page.evaluate(EYES, False)
    eyes = (info["sclera_indices"] + info["cornea_indices"]) // 3
    light_eyes = (info["light_sclera_indices"] + info["light_cornea_indices"]) // 3
    assert light_eyes < 0.8 * eyes
    assert full["facets"] - light["facets"] == eyes - light_eyes
    assert light["skinFacets"] == full["skinFacets"] and light["drawCalls"] == full["drawCalls"] == 4
    light_image, full_image = image(light_url), image(full_url)
    difference = np.abs(light_image - full_image)
    # only the eyes change: the pixels that differ are few, in one small box on each side
    changed = difference.sum(axis=2) > 0
    assert 0 < changed.sum() < 0.02 * changed.size
    ys, xs = np.nonzero(changed)
    middle = (xs.min() + xs.max()) / 2
    for side in (xs < middle, xs >= middle):
        box = (slice(ys[side].min(), ys[side].max() + 1), slice(xs[side].min(), xs[side].max() + 1))
        assert box[0].stop - box[0].start < 40 and box[1].stop - box[1].start < 50
        # per pixel from the same eye directions, on fewer facets: close to the full eyes
        # (measured 1.9 and 2.4 of 255 on average within the default head's boxes)
        assert difference[box].mean() < 5.0
        # the pupil (its darkest pixels) and the highlight (the brightest) still there
        for im in (light_image, full_image):
            luma = im[box].sum(axis=2)
            assert luma.min() < 150 and luma.max() > 450, (luma.min(), luma.max())
