"""The studio in a real browser (headless chromium, WebGL2 through SwiftShader)."""
from __future__ import annotations

import base64
import io
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image

from rig.studio.state import slider_groups

from repo import ROOT as _ROOT

ROOT = str(_ROOT)


class Page:
    """One studio page, with its console watched."""

    def __init__(self, browser, server):
        self.server = server
        self.page = browser.new_page()
        self.console_errors: list[str] = []
        self.page.on("console", lambda m: self.console_errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.console_errors.append(str(e)))
        self.page.goto(server.url)
        try:
            self.page.wait_for_function("window.studio && window.studio.readyDone", timeout=30_000)
        except Exception:
            raise AssertionError(f"page not ready: {self.console_errors}") from None

    def js(self, code, arg=None):
        return self.page.evaluate(code, arg)

    def settle(self):
        """Wait until the server has answered everything sent and the viewport drew it."""
        answered = "studio.seq === 0 || studio.lastOk && studio.lastOk.seq >= studio.seq || studio.errors.length"
        self.page.wait_for_function(answered, timeout=20_000)
        drawn = "studio.viewport.lastSeq >= studio.seq && studio.viewport.refined || studio.errors.length"
        self.page.wait_for_function(drawn, timeout=20_000)
        self.page.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")

    def slide(self, selector, value):
        self.js("([s, v]) => { const i = document.querySelector(s); i.value = v; "
                "i.dispatchEvent(new Event('input')); i.dispatchEvent(new Event('change')); }", [selector, value])
        self.settle()

    def canvas(self) -> np.ndarray:
        """The viewport's pixels once its frame is refined (a quick frame is half the size)."""
        self.page.wait_for_function("studio.viewport.refined", timeout=20_000)
        url = self.js("document.getElementById('viewport').toDataURL('image/png')")
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB"))

    def state(self, fn):
        return self.server.call(fn)

    def close(self):
        self.page.close()


@pytest.fixture
def page(browser, studio_server):
    p = Page(browser, studio_server)
    yield p
    p.js("studio.send({action: 'reset'})")
    p.js("studio.send({action: 'mode', mode: 'shaded'})")
    p.settle()
    p.close()


def corner_pixels(server, image):
    from faces_core.render.camera import Camera

    head = server.server.studio.head
    points = head.positions[[head.landmarks["mouth_corner_l"], head.landmarks["mouth_corner_r"]]]
    out = []
    for x, y in Camera().project(points, (image.shape[1], image.shape[0])).round().astype(int):
        out.append(image[y - 6:y + 7, x - 6:x + 7].astype(float))
    return out


def renderer_image(server, mode, look="faces"):
    from faces_core.render.renderer import Renderer

    studio = server.server.studio
    frame, tint = server.call(studio.frame)
    with Renderer(studio.head, size=(512, 512), mode=mode, samples=4, look=look) as renderer:
        return renderer.render(frame, tint=tint)      # the page draws the strands too


def test_page_loads_without_console_errors(page):
    assert page.js("document.querySelectorAll('#groups fieldset').length") == len(slider_groups())
    assert page.js("studio.viewport.drawn") >= 1
    assert page.console_errors == []


def test_au12_slider_moves_the_mouth_corners_and_the_server_state(page):
    before = page.canvas()
    page.slide("#slider-AU12", 1.0)
    assert page.state(lambda: page.server.server.studio.expressions.editor.intensities) == {"AU12": 1.0}
    after = page.canvas()
    for a, b in zip(corner_pixels(page.server, before), corner_pixels(page.server, after)):
        assert np.abs(a - b).mean() > 4.0
    page.js("document.querySelector('input[name=side-AU12][value=l]').click()")
    page.slide("#slider-AU12", 0.3)
    assert page.state(lambda: page.server.server.studio.expressions.editor.intensities) == {"AU12": 1.0, "AU12L": 0.3}
    assert page.console_errors == []


@pytest.mark.parametrize("mode, look", [("shaded", "natural"), ("shaded", "faces"), ("flat", "faces"),
                                        ("wire", "faces")])
def test_viewport_matches_faces_render(page, mode, look):
    page.js(f"studio.viewport.look = '{look}'")
    page.slide("#slider-AU12", 0.8)
    page.slide("#slider-AU26", 0.5)
    page.slide("#blush", 0.6)
    page.js(f"document.querySelector('input[name=mode][value={mode}]').click()")
    page.settle()
    page.page.wait_for_function(f"studio.viewport.mode === '{mode}'")
    page.js("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    shown = page.canvas().astype(float)
    rendered = renderer_image(page.server, mode, look).astype(float)
    page.js("studio.viewport.look = 'natural'")
    difference = np.abs(shown - rendered).mean()
    assert difference < {"shaded": 2.0, "flat": 2.0, "wire": 3.0}[mode], difference
    assert np.abs(shown - rendered.mean()).mean() > 5 * difference   # not a blank match


def test_viewport_draws_the_brows_and_lashes_as_faces_render_does(page):
    """The natural viewport's strands: the brows read as dark as the renderer's, far darker
    than the renderer's face without them."""
    from faces_core.render.camera import Camera
    from faces_core.render.renderer import Renderer

    page.settle()
    shown = page.canvas().astype(float)
    studio = page.server.server.studio
    frame, tint = page.server.call(studio.frame)
    with Renderer(studio.head, size=(512, 512), samples=4) as renderer:
        with_strands = renderer.render(frame, tint=tint).astype(float)
        renderer.natural.strands = None
        bare = renderer.render(frame, tint=tint).astype(float)
    head = studio.head
    brows = []
    for side in ("l", "r"):
        ends = head.positions[[head.landmarks[f"inner_brow_{side}"], head.landmarks[f"outer_brow_{side}"]]]
        (x0, y0), (x1, y1) = Camera().project(ends, (512, 512)).round().astype(int)
        brows.append((slice(min(y0, y1) - 6, max(y0, y1) + 6), slice(min(x0, x1), max(x0, x1))))

    def darkness(image):
        return float(np.mean([(bare[b] - image[b]).mean() for b in brows]))
    assert darkness(with_strands) > 4.0
    assert 0.6 * darkness(with_strands) < darkness(shown) < 1.6 * darkness(with_strands), \
        (darkness(shown), darkness(with_strands))
    assert page.console_errors == []


def test_viewport_draws_creased_facets_only_where_the_skin_is_compressed(page):
    from faces_core.render.renderer import Renderer

    studio = page.server.server.studio
    assert page.js("studio.viewport.creasedIndexCount") == 0          # the rest face: all plain
    page.slide("#slider-AU4", 1.0)
    frame, tint = page.server.call(studio.frame)
    with Renderer(studio.head, size=(512, 512), samples=4) as renderer:
        renderer.natural.strands = None
        rendered = renderer.render(frame, tint=tint).astype(float)
        creased = renderer._creased_index_count
    skin = page.js("studio.viewport.mesh.info.skin_indices")
    assert 0 < creased < skin                                          # the brow's creases only
    assert page.js("studio.viewport.creasedIndexCount") == creased
    assert np.abs(page.canvas().astype(float) - rendered).mean() < 2.0
    page.slide("#slider-AU4", 0.0)
    assert page.js("studio.viewport.creasedIndexCount") == 0          # creases stop: plain again
    assert page.console_errors == []


def test_construct_bars_change_the_head_and_the_saved_head_reloads_equal(page):
    from faces_core.head.files import read_head

    studio = page.server.server.studio
    before = page.canvas()
    page.js("document.querySelector('nav [data-panel=construct]').click()")
    page.slide("#skull-y", 1.1)
    page.js("document.getElementById('feature-name').value = 'lower_nose'")
    page.slide("#feature-scale", 1.2)
    assert page.state(lambda: [dict(s) for s in studio.modelling.steps]) == [
        {"skull_proportions": [1, 1.1, 1]}, {"feature": "lower_nose", "scale": 1.2}]
    assert np.abs(page.canvas().astype(float) - before).mean() > 1.0
    page.page.fill("#head-path", "browser.head")
    page.page.click("#head-save")
    page.page.wait_for_function("studio.lastOk && studio.lastOk.saved === 'browser.head'")
    saved = read_head(studio.workspace.root / "browser.head")
    np.testing.assert_array_equal(saved.positions, page.state(lambda: studio.head.positions.copy()))
    np.testing.assert_array_equal(saved.skull_positions, studio.head.skull_positions)
    page.js("document.querySelector('[data-undo=construct]').click()")
    page.js("document.querySelector('[data-undo=construct]').click()")
    page.settle()
    assert page.state(lambda: len(studio.modelling.steps)) == 0


def test_an_expression_committed_in_the_page_is_in_the_library_file(page):
    studio = page.server.server.studio
    page.slide("#slider-AU1", 0.7)
    page.slide("#slider-AU2", 0.4)
    page.js("document.querySelector('nav [data-panel=expressions]').click()")
    page.page.fill("#expr-name", "wonder")
    page.page.fill("#expr-description", "made in the page")
    page.page.click("#commit")
    page.page.wait_for_function("studio.lastOk && studio.lastOk.committed === 'wonder'")
    page.page.click("#library-save")
    page.page.wait_for_function("studio.lastOk && studio.lastOk.saved === 'expressions.toml'")
    text = (studio.workspace.root / "expressions.toml").read_text()
    assert "[wonder]" in text and "AU1 = 0.7" in text and "AU2 = 0.4" in text
    page.page.wait_for_selector("#expr-wonder", state="attached")   # a slider for it at once
    assert page.js("document.querySelector('img[alt=wonder]').naturalWidth") in (0, 96)


def test_a_timeline_edit_saves_a_script_that_script_state_reads(page):
    root = page.server.server.studio.workspace.root
    (root / "smile.scr").write_text("FRAME_RATE 25\nAU 12 Lip_Corner_Puller\nSTART_FRAME 0\nEND_FRAME 10\n"
                                    "START_TENSION 0.0\nEND_TENSION 0.8\n")
    page.js("document.querySelector('nav [data-panel=script]').click()")
    page.page.fill("#script-path", "smile.scr")
    page.page.click("#script-open")
    page.settle()
    page.page.click("#timeline", position={"x": 300, "y": 27})      # the first track selects it
    page.page.fill("#edit-end_frame", "20")
    page.page.fill("#edit-end", "0.6")
    page.page.click("#action-apply")
    page.settle()
    page.page.fill("#script-path", "smile_edited.scr")
    page.page.click("#script-save")
    page.page.wait_for_function("studio.lastOk && studio.lastOk.saved === 'smile_edited.scr'")
    done = subprocess.run([sys.executable, "-m", "rig", "script", "state", str(root / "smile_edited.scr"),
                           "--frames", "20:20"], capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": ROOT})
    assert done.returncode == 0, done.stderr
    state = json.loads(done.stdout.splitlines()[-1])
    assert json.dumps(state).count("AU12") == 1 and "0.6" in done.stdout
    (root / "broken.scr").write_text("AU 12\nSTART_FRAME 0\nLAW fast\n")
    page.page.fill("#script-path", "broken.scr")
    page.page.click("#script-open")
    page.page.wait_for_function("studio.errors.length > 0")
    assert "broken.scr:3" in page.js("document.getElementById('message').textContent")
    assert page.state(lambda: page.server.server.studio.scripts.path) == "smile_edited.scr"
    page.js("studio.errors.length = 0")


def test_bad_messages_show_an_error_in_the_page(page):
    page.js("studio.sendRaw('{\"action\": \"set\", \"name\": \"AU12\", \"value\": 5}')")
    page.page.wait_for_function("studio.errors.length > 0")
    assert "expected a number in [0, 1]" in page.js("document.getElementById('message').textContent")
    page.js("studio.errors.length = 0")
    page.slide("#slider-AU12", 0.5)                     # still working
    assert page.state(lambda: page.server.server.studio.expressions.editor.intensities) == {"AU12": 0.5}


def test_a_page_from_elsewhere_cannot_drive_the_studio(browser, studio_server):
    evil = browser.new_page()
    port = studio_server.port
    html = f"""<script>
      window.result = "pending";
      const ws = new WebSocket("ws://127.0.0.1:{port}/ws");
      ws.onopen = () => {{
        ws.send(JSON.stringify({{action: "set", name: "AU12", value: 1}}));
        window.result = "open";
      }};
      ws.onerror = () => {{ window.result = "refused"; }};
    </script>"""
    evil.route("http://evil.test/", lambda route: route.fulfill(status=200, content_type="text/html", body=html))
    evil.goto("http://evil.test/")
    evil.wait_for_function("window.result !== 'pending'", timeout=10_000)
    assert evil.evaluate("window.result") == "refused"
    editor = studio_server.server.studio.expressions.editor
    assert studio_server.call(lambda: editor.intensities.get("AU12")) in (None, 0.5, 0.0)
    evil.close()


def test_two_pages_share_the_state_and_it_survives_a_reload(page, browser):
    other = Page(browser, page.server)
    try:
        page.slide("#slider-AU4", 0.6)
        other.page.wait_for_function("document.getElementById('slider-AU4').value === '0.6'", timeout=10_000)
        page.page.reload()
        page.page.wait_for_function("window.studio && window.studio.readyDone", timeout=30_000)
        assert page.js("document.getElementById('slider-AU4').value") == "0.6"
        # Both pages draw the changed face once its frame reaches them; each refines it when still.
        deadline = time.monotonic() + 10.0
        while True:
            difference = np.abs(page.canvas().astype(float) - other.canvas().astype(float)).mean()
            if difference < 1.0 or time.monotonic() > deadline:
                break
            time.sleep(0.1)
        assert difference < 1.0
    finally:
        other.close()


def test_keyboard_undo_and_redo(page):
    page.slide("#slider-AU2", 0.5)
    studio = page.server.server.studio
    page.page.keyboard.press("Control+z")
    page.page.wait_for_function("document.getElementById('slider-AU2').value === '0'")
    assert page.state(lambda: studio.expressions.editor.intensities) == {}
    page.page.keyboard.press("Control+Shift+z")
    page.page.wait_for_function("document.getElementById('slider-AU2').value === '0.5'")
    assert page.state(lambda: studio.expressions.editor.intensities) == {"AU2": 0.5}


def test_gaze_pad_pupil_and_tint_reach_the_server(page):
    studio = page.server.server.studio
    before = page.canvas()
    page.page.locator("#gazepad").scroll_into_view_if_needed()
    box = page.page.locator("#gazepad").bounding_box()
    page.page.mouse.click(box["x"] + box["width"] * 0.9, box["y"] + box["height"] * 0.5)
    page.settle()
    gaze = page.state(lambda: studio.gaze)
    assert gaze[0] > 0.5 and abs(gaze[1]) < 0.1 and gaze[2] == 2.0
    page.js("document.getElementById('pupil-rest').click()")
    page.slide("#pupil", 0.9)
    page.slide("#pallor", 0.5)
    assert page.state(lambda: (studio.pupil, studio.tint["pallor"])) == (0.9, 0.5)
    head = studio.head
    from faces_core.render.camera import Camera

    x, y = Camera().project(head.anchors["eye_center_l"], (512, 512)).round().astype(int)[0]
    after = page.canvas()
    assert np.abs(after[y - 12:y + 13, x - 12:x + 13].astype(float) - before[y - 12:y + 13, x - 12:x + 13]).mean() > 3


def test_frame_step_keys_move_the_script_frame(page):
    root = page.server.server.studio.workspace.root
    (root / "steps.scr").write_text("AU 26\nSTART_FRAME 0\nEND_FRAME 10\nSTART_TENSION 0\nEND_TENSION 1\n")
    page.js("document.querySelector('nav [data-panel=script]').click()")
    page.page.fill("#script-path", "steps.scr")
    page.page.click("#script-open")
    page.settle()
    page.js("document.activeElement.blur()")
    for _ in range(3):
        page.page.keyboard.press(".")
    page.page.keyboard.press(",")
    page.settle()
    assert page.state(lambda: page.server.server.studio.scripts.frame) == 2.0
    assert page.js("document.getElementById('scrub').value") == "2"


def test_the_rig_panel_records_a_take_that_opens_in_the_timeline(page):
    server = page.server
    root = server.server.studio.workspace.root
    (root / "rig.toml").write_text(
        f'[mapping]\nfps = 30\n[devices]\npage = "studio://127.0.0.1:{server.port}"\n'
        '[[control]]\ninput = "page/AU12"\ntarget = "AU12"\nfilter = "none"\ntakeover = "jump"\n')
    page.js("document.querySelector('nav [data-panel=rig]').click()")
    page.page.fill("#rig-mapping", "rig.toml")
    page.page.fill("#rig-take", "browser_take")
    page.page.click("#rig-start")
    page.page.wait_for_function("document.getElementById('rig-devices').textContent.includes('connected')",
                                timeout=60_000)
    # (no settle: the rig's frames keep the face moving, so it is never refined while it runs)
    page.js("(() => { const i = document.getElementById('slider-AU12'); i.value = 0.7; "
            "i.dispatchEvent(new Event('input')); i.dispatchEvent(new Event('change')); })()")
    page.page.wait_for_function("document.getElementById('rig-meters').textContent.includes('0.70')",
                                timeout=20_000)
    assert "latency p50" in page.js("document.getElementById('rig-status').textContent")
    page.page.click("#rig-stop")
    page.page.wait_for_selector("#takes button", timeout=60_000)
    page.page.click("#takes button")
    page.page.wait_for_function("studio.state.script && studio.state.script.path === 'browser_take/take.scr'",
                                timeout=20_000)
    assert any(a["name"] == "AU12" for a in page.js("studio.state.script.actions"))
    assert page.console_errors == []


def test_a_fresh_workspace_starts_the_rig_from_the_pages_sliders_or_a_shipped_mapping(browser, tmp_path):
    from studio_support import start_studio

    (tmp_path / "fresh").mkdir()
    server = start_studio(tmp_path / "fresh")
    page = Page(browser, server)
    try:
        page.js("document.querySelector('nav [data-panel=rig]').click()")
        groups = page.js("[...document.querySelectorAll('#rig-from optgroup')].map(g => g.label)")
        assert groups == ["this page", "shipped mappings", "simulated devices"] or "devices found" in groups
        options = page.js("[...document.querySelectorAll('#rig-from option')].map(o => o.value)")
        assert {"page", "shipped:demo", "shipped:midi_faders", "shipped:mackie", "shipped:livelink",
                "simulated:midi_faders"} <= set(options)
        assert page.js("document.getElementById('rig-mapping').value") == "page.toml"
        assert page.js("document.getElementById('rig-take').placeholder") == "take1"
        page.page.click("#rig-start")                 # Start, recording, on a workspace with nothing in it
        page.page.wait_for_function("document.getElementById('rig-devices').textContent.includes('connected')",
                                    timeout=60_000)
        assert (tmp_path / "fresh" / "page.toml").is_file()
        page.js("(() => { const i = document.getElementById('slider-AU12'); i.value = 0.6; "
                "i.dispatchEvent(new Event('input')); i.dispatchEvent(new Event('change')); })()")
        page.page.wait_for_function("document.getElementById('rig-meters').textContent.includes('0.60')",
                                    timeout=20_000)
        assert "take take1 (recording)" in page.js("document.getElementById('rig-status').textContent")
        page.page.screenshot(path=str(tmp_path / "rig_page.png"))
        page.page.click("#rig-stop")
        page.page.wait_for_selector("#takes button", timeout=60_000)
        assert page.js("document.getElementById('takes').textContent").startswith("take1")

        page.page.select_option("#rig-from", "shipped:demo")       # a shipped mapping: copied, then run
        assert page.js("document.getElementById('rig-mapping').value") == "demo.toml"
        page.js("document.getElementById('rig-record').checked = false")
        page.page.click("#rig-start")
        page.page.wait_for_function("document.querySelectorAll('#rig-devices td.up').length === 4", timeout=60_000)
        assert (tmp_path / "fresh" / "demo.toml").read_text() == (_ROOT / "configs" / "demo.toml").read_text()
        assert "demo.toml: running" in page.js("document.getElementById('rig-status').textContent")
        page.page.screenshot(path=str(tmp_path / "rig_demo.png"))
        shots = os.environ.get("FACES_STUDIO_SHOTS")           # where to keep the screenshots, if anywhere
        if shots:
            import shutil

            for name in ("rig_page.png", "rig_demo.png"):
                shutil.copy(tmp_path / name, os.path.join(shots, name))
        page.page.click("#rig-stop")
        page.page.wait_for_function("document.getElementById('rig-status').textContent.includes('stopped')",
                                    timeout=60_000)
        assert page.console_errors == []
    finally:
        page.close()
        server.close()


def test_the_play_button_moves_the_chosen_mappings_motor_faders(page):
    import mido
    from faces_core.animate.script import write_script
    from faces_core.animate.sequence import FacialSequence
    from sim.simulator import simulator_of

    studio = page.server.server.studio
    root = studio.workspace.root
    (root / "still.scn").write_text("duration 600\n")
    (root / "motor.toml").write_text('[devices]\nsurface = { url = "sim+midi://?scenario=still.scn&profile=mackie", '
                                     'feedback = true }\n[[control]]\ninput = "surface/fader:1"\ntarget = "AU12"\n')
    seq = FacialSequence(fps=30)
    seq.add_au(12, 0, 29, 0.0, 0.8, "linear")
    write_script(seq, root / "motor_rise.scr")
    page.js("document.querySelector('nav [data-panel=rig]').click()")
    page.page.fill("#rig-mapping", "motor.toml")
    page.page.click("#surfaces-on")
    page.page.wait_for_function("document.getElementById('surfaces-status').textContent.includes('motor.toml')",
                                timeout=20_000)
    page.js("studio.send({action: 'script_open', path: 'motor_rise.scr'})")
    page.page.wait_for_function("studio.state.script && studio.state.script.path === 'motor_rise.scr'",
                                timeout=20_000)
    page.js("document.querySelector('nav [data-panel=script]').click()")
    page.page.click("#play")
    deadline = time.monotonic() + 30
    while page.state(lambda: studio.surfaces.feedback.sent["surface"]) < 6:
        assert time.monotonic() < deadline, "the faders did not follow the played script"
        page.page.wait_for_timeout(20)
    page.page.click("#play")                                   # pause
    (surface,) = studio.surfaces.feedback.surfaces.values()
    sent = [mido.Message.from_bytes(list(b)).pitch + 8192 for b in simulator_of(surface.device).received_bytes()]
    wanted = {round(0.8 * k / 29 * 16383) for k in range(30)}
    # the fader climbs with the frames the page played (a frame the page skipped is a step skipped)
    assert set(sent) <= wanted and all(a < b for a, b in zip(sent[:6], sent[1:6])), sent
    page.js("document.querySelector('nav [data-panel=rig]').click()")
    page.page.click("#surfaces-off")
    page.page.wait_for_function("document.getElementById('surfaces-status').textContent === ''", timeout=20_000)
    assert surface.device.closed and page.console_errors == []
