"""The viewport while a slider is held: quick frames (skin lit per vertex, one sample),
refined only once the slider is let go, and the quick frame close to the refined one."""
from __future__ import annotations

import base64
import io

import numpy as np
from PIL import Image


def canvas(page) -> np.ndarray:
    url = page.evaluate("document.getElementById('viewport').toDataURL('image/png')")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB")).astype(int)


def test_a_held_slider_is_drawn_quickly_and_refined_on_release(browser, studio_server):
    page = browser.new_page()
    try:
        page.goto(studio_server.url)
        page.wait_for_function("window.studio && window.studio.readyDone", timeout=60_000)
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
        page.evaluate("studio.sliders['AU12'].input.dispatchEvent(new Event('change'))")
        page.wait_for_function("studio.viewport.refined", timeout=60_000)
        refined = canvas(page)
        difference = np.abs(quick - refined)
        assert 0 < difference.mean() < 2.0      # the per-vertex skin differs a little from per pixel
    finally:
        page.close()
