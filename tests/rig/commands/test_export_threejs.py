"""three.js loads and plays `faces export --shapes arkit` (and a long `--baked`) in chromium.

A page served from loopback imports three's module build and its GLTFLoader from the
node_modules folder `make setup` fills (an import map), loads the .glb, sets an
AnimationMixer's time explicitly, renders and hands the canvas back: the test checks the
face is drawn and that the pixels change where the face moves, and nowhere far from it.
"""
from __future__ import annotations

import base64
import functools
import http.server
import io
import os
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rig.cli import main

#: the three.js release the Makefile installs beside gltf-validator
THREE_VERSION = "0.187.0"
SIZE = 320
FPS = 25            # a script's default frame rate (faces_core.animate.sequence.DEFAULT_FPS)
BACKGROUND = (20, 24, 30)

SCRIPT = """\
AU 12 Lip_Corner_Puller
START_FRAME 0
END_FRAME 20
START_TENSION 0.0
END_TENSION 1.0
SIDE left
LAW linear

AU 26 Jaw_Drop
START_FRAME 4
END_FRAME 20
START_TENSION 0.0
END_TENSION 0.9
LAW linear
"""

PAGE = """\
<!doctype html>
<html><head><meta charset="utf-8"><link rel="icon" href="data:,">
<script type="importmap">
{"imports": {"three": "/three/build/three.module.js", "three/addons/": "/three/examples/jsm/"}}
</script></head>
<body style="margin:0">
<canvas id="view" width="%(size)d" height="%(size)d"></canvas>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const canvas = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({ canvas, preserveDrawingBuffer: true, antialias: false });
renderer.setSize(%(size)d, %(size)d, false);
renderer.setClearColor(new THREE.Color().setRGB(%(bg)s, THREE.SRGBColorSpace));
const scene = new THREE.Scene();
scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.0));
const key = new THREE.DirectionalLight(0xffffff, 2.0);
key.position.set(0.5, 0.6, 1.0);
scene.add(key);
const camera = new THREE.PerspectiveCamera(30, 1, 0.01, 10);
window.errors = [];
window.addEventListener('error', e => window.errors.push(String(e.message)));

new GLTFLoader().loadAsync(new URLSearchParams(location.search).get('file')).then(gltf => {
  scene.add(gltf.scene);
  gltf.scene.updateMatrixWorld(true);
  const box = new THREE.Box3().setFromObject(gltf.scene);
  const centre = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3());
  camera.position.set(centre.x, centre.y, centre.z + 2.2 * Math.max(size.x, size.y));
  camera.lookAt(centre);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const clip = gltf.animations[0];
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce);        // the take's last frame stays (a repeat wraps to its first)
  action.clampWhenFinished = true;
  action.play();
  const head = [];
  gltf.scene.traverse(o => { if (o.isMesh && o.geometry.morphAttributes.position) head.push(o); });
  window.player = {
    mixer, head, clip,
    duration: clip.duration,
    targets: head.map(m => m.geometry.morphAttributes.position.length),
    // the frame at `time`: the canvas as PNG and where vertex `vertex` of the head (the meshes
    // of `count` vertices; of a baked export in blocks, the block shown) lands, in pixels
    at(time, vertex, count) {
      mixer.setTime(time);
      scene.updateMatrixWorld(true);
      renderer.render(scene, camera);
      const mesh = head.find(m => m.geometry.attributes.position.count === count
                                  && m.matrixWorld.determinant() !== 0);
      const p = mesh.getVertexPosition(vertex, new THREE.Vector3());
      if (mesh.isSkinnedMesh) mesh.applyBoneTransform(vertex, p);
      p.applyMatrix4(mesh.matrixWorld).project(camera);
      return { png: canvas.toDataURL('image/png'),
               pixel: [(p.x + 1) / 2 * %(size)d, (1 - p.y) / 2 * %(size)d] };
    },
  };
}).catch(e => window.errors.push(String(e)));
</script></body></html>
"""


def three_folder() -> Path:
    """three's npm package: $FACES_THREE, else the one `make setup` installs beside the venv
    (this checkout's .venv, or the one running the tests); skipped, saying why, without it."""
    from repo import ROOT

    candidates = [os.environ.get("FACES_THREE"), ROOT / ".venv" / "node" / "node_modules" / "three",
                  Path(sys.prefix) / "node" / "node_modules" / "three"]
    for where in candidates:
        if where and (Path(where) / "build" / "three.module.js").is_file():
            return Path(where)
    pytest.skip("three.js is not installed in .venv/node/node_modules/three (make setup installs it with npm)")


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """A loopback HTTP server of a folder holding the page and three (linked in)."""
    three = three_folder()
    root = tmp_path_factory.mktemp("site")
    (root / "index.html").write_text(PAGE % {"size": SIZE, "bg": ", ".join(f"{c / 255:.4f}" for c in BACKGROUND)})
    (root / "three").symlink_to(three, target_is_directory=True)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(root)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield root, f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def _load(browser, url: str, name: str):
    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(f"{url}/index.html?file=/{name}")
    try:
        page.wait_for_function("window.player || window.errors.length", timeout=60_000)
    except Exception:
        raise AssertionError(f"three.js did not load {name}: {errors}") from None
    assert page.evaluate("window.errors") == [], errors
    return page, errors


def _frame(page, time: float, vertex: int, count: int) -> tuple[np.ndarray, np.ndarray]:
    shot = page.evaluate("([t, v, n]) => window.player.at(t, v, n)", [time, vertex, count])
    image = np.asarray(Image.open(io.BytesIO(base64.b64decode(shot["png"].split(",", 1)[1]))).convert("RGB"))
    return image.astype(np.int16), np.asarray(shot["pixel"])


def _drawn(image: np.ndarray) -> np.ndarray:
    return np.abs(image - np.array(BACKGROUND)).sum(axis=2) > 30


def _check_playback(page, times: tuple[float, float], head, shots: Path | None = None) -> None:
    """Two chosen times: the face drawn both times, changed round the moving mouth corner."""
    corner, n = int(head.landmarks["mouth_corner_l"]), head.vertex_count
    early, corner_early = _frame(page, times[0], corner, n)
    late, corner_late = _frame(page, times[1], corner, n)
    if shots is not None:
        Image.fromarray(early.astype(np.uint8)).save(shots / "early.png")
        Image.fromarray(late.astype(np.uint8)).save(shots / "late.png")
    for image in (early, late):
        share = _drawn(image).mean()
        assert 0.15 < share < 0.95, f"the face covers {share:.0%} of the canvas"
    changed = np.abs(late - early).sum(axis=2) > 40
    assert changed.sum() > 150, "the face did not move between the two times"
    # the smile pulls the left mouth corner (towards +x, the subject's left: image right) and up
    assert corner_late[0] > corner_early[0] + 1 and corner_late[1] < corner_early[1]
    ys, xs = np.nonzero(changed)
    near = np.hypot(xs - corner_early[0], ys - corner_early[1]) < 0.25 * SIZE
    assert near.mean() > 0.5, "most changed pixels lie round the mouth"
    top = changed[: int(corner_early[1] - 0.25 * SIZE)]
    assert top.sum() < 0.02 * changed.sum(), "the forehead should not change"


@pytest.fixture(scope="module")
def script(tmp_path_factory):
    path = tmp_path_factory.mktemp("three-script") / "smile.scr"
    path.write_text(SCRIPT)
    return path


def test_threejs_plays_the_arkit_export(browser, site, script, capsys):
    from faces_core.head.load import load_head

    root, url = site
    out = root / "smile.glb"
    assert main(["export", str(script), "--out", str(out), "--shapes", "arkit"]) == 0
    assert "52 morph targets (arkit)" in capsys.readouterr().out
    page, errors = _load(browser, url, "smile.glb")
    try:
        targets = page.evaluate("window.player.targets")    # a mesh per material, and the brows and lashes
        assert len(targets) > 2 and set(targets) == {52}
        duration = page.evaluate("window.player.duration")
        assert duration == pytest.approx(20 / FPS, abs=1e-4)
        _check_playback(page, (0.0, duration), load_head(None), Path(os.environ["FACES_THREE_SHOTS"])
                        if os.environ.get("FACES_THREE_SHOTS") else None)
        assert errors == []
    finally:
        page.close()


LONG = 250          # frames: more morph targets than three.js plays on one mesh on every WebGL2 device


def _long_script(folder: Path) -> Path:
    path = folder / "long.scr"
    path.write_text(SCRIPT.replace("END_FRAME 20", f"END_FRAME {LONG - 1}"))
    return path


def test_a_long_baked_export_goes_out_in_blocks_three_plays(browser, site, tmp_path, capsys):
    """--baked past MAX_MORPH_TARGETS frames: meshes of at most that many targets, each shown
    (scaled to metres) only during its own frames, valid glTF, and three.js plays across them."""
    import pygltflib as gl

    from faces_core.export.baked import METRES_PER_UNIT
    from faces_core.export.gltf import MAX_MORPH_TARGETS
    from faces_core.head.load import load_head
    from test_export import _accessor_array
    from test_export_shapes import validate

    root, url = site
    out = root / "long.glb"
    assert main(["export", str(_long_script(tmp_path)), "--out", str(out), "--baked"]) == 0
    text = capsys.readouterr().out
    assert f"{LONG} frames are more morph targets than three.js plays" in text and "2 meshes of at most 200" in text
    gltf = gl.GLTF2.load(str(out))
    blob = gltf.binary_blob()
    heads = [m for m in gltf.meshes if m.name.startswith("default frames")]
    assert [len(m.extras["targetNames"]) for m in heads] == [MAX_MORPH_TARGETS, LONG - MAX_MORPH_TARGETS]
    assert sum((m.extras["targetNames"] for m in heads), []) == [f"frame_{t}" for t in range(LONG)]
    assert all(len(p.targets) <= MAX_MORPH_TARGETS for m in gltf.meshes for p in m.primitives)
    animation = gltf.animations[0]
    scales = {gltf.nodes[c.target.node].name: _accessor_array(gltf, blob, animation.samplers[c.sampler].output)
              for c in animation.channels if c.target.path == gl.SCALE}
    first, second = (scales[m.name].reshape(LONG, 3)[:, 0] for m in heads)
    assert np.all(first[:MAX_MORPH_TARGETS] == METRES_PER_UNIT) and np.all(first[MAX_MORPH_TARGETS:] == 0)
    assert np.all(second == METRES_PER_UNIT - first)
    validate(out, tmp_path)

    page, errors = _load(browser, url, "long.glb")
    try:
        assert max(page.evaluate("window.player.targets")) == MAX_MORPH_TARGETS
        _check_playback(page, (20 / FPS, 240 / FPS), load_head(None))      # frame 20, first block; 240, second
        assert errors == []
    finally:
        page.close()
