"""An expression classifier from outside the project, trained on photographs of faces:
face-api's `face_expression_model` (7 classes) behind its SSD MobileNet v1 face detector,
run by TensorFlow.js in headless chromium (the npm package @vladmandic/face-api, MIT,
which carries its model weights in its `model/` folder: nothing is downloaded).

The package folder and a small page (expression_classifier.html) are served from
loopback; any request off loopback is refused and counted, so a run proves it is offline.
Each image is scored on the detector's box when the detector finds a face, else on a box
given with the image (the face box from the head's landmarks).
"""
from __future__ import annotations

import base64
import functools
import http.server
import io
import json
import os
import sys
import tempfile
import threading
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from faces_base.errors import UserError

PACKAGE = "@vladmandic/face-api"
#: the release the Makefile installs (NPM_PACKAGES)
VERSION = "1.7.15"
#: the classifier's seven classes, in its own order
CLASSES = ("neutral", "happy", "sad", "angry", "fearful", "disgusted", "surprised")
#: the weights the page loads, which must be in the package
MODEL_FILES = ("ssd_mobilenetv1_model-weights_manifest.json", "ssd_mobilenetv1_model.bin",
               "face_expression_model-weights_manifest.json", "face_expression_model.bin")
BACKENDS = ("cpu", "webgl")
MIN_CONFIDENCE = 0.3        # the detector's threshold; face-api's default is 0.5


def install_command() -> str:
    """The one line that installs the package where `make setup` does."""
    return f"npm install --prefix {Path(sys.prefix) / 'node'} {PACKAGE}@{VERSION}"


def package_folder() -> Path:
    """The installed package: $FACES_FACE_API, else the environment's node folder (where
    `make setup` installs it); a one-line UserError saying how to install it otherwise."""
    candidates = [os.environ.get("FACES_FACE_API"), Path(sys.prefix) / "node" / "node_modules" / PACKAGE]
    for candidate in filter(None, candidates):
        folder = Path(candidate)
        if (folder / "dist" / "face-api.esm.js").is_file():
            missing = [name for name in MODEL_FILES if not (folder / "model" / name).is_file()]
            if missing:
                raise UserError(f"{folder} lacks the model files {', '.join(missing)}; "
                                f"reinstall it: {install_command()}")
            return folder
    raise UserError(f"the expression classifier needs the npm package {PACKAGE}; install it with: {install_command()}")


def installed_version(folder: Path) -> str:
    return str(json.loads((folder / "package.json").read_text(encoding="utf-8")).get("version", "?"))


@dataclass
class Score:
    """The classifier's reading of one image."""

    probabilities: dict[str, float]     # class -> probability, the seven summing to 1
    box: tuple[float, float, float, float]   # x, y, width, height of the crop scored (pixels)
    detected: bool                      # the box is the detector's (else the one given)
    detector_score: float | None
    ms: float                           # the page's time for detection and classification

    @property
    def top(self) -> str:
        return max(self.probabilities, key=self.probabilities.__getitem__)


def png_data_url(image: np.ndarray) -> str:
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image)).save(buffer, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


class _Handler(http.server.SimpleHTTPRequestHandler):
    """The page at /, the package under /face-api/; nothing else."""

    def __init__(self, *args, package: Path, **kwargs):
        self.package = package
        super().__init__(*args, directory=str(package.parent), **kwargs)

    def log_message(self, format: str, *args: object) -> None:   # noqa: A002 - the base class's name
        pass

    def do_GET(self) -> None:  # noqa: N802 - the base class's name
        path = self.path.split("?", 1)[0]
        if path == "/":
            body = resources.files("rig.benchmarks").joinpath("expression_classifier.html").read_bytes()
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)
        elif path.startswith("/face-api/"):
            self.path = "/" + self.package.name + path[len("/face-api"):]
            super().do_GET()
        else:
            self.send_error(404)


class ExpressionClassifier:
    """One page in chromium with the models loaded once; `score(image, box)` per image.

    `context` is a Playwright browser context to open the page in (the caller's); without
    one, Debian's chromium is launched headless and closed with the classifier."""

    def __init__(self, context=None, backend: str = "cpu", timeout_s: float = 180.0):
        if backend not in BACKENDS:
            raise UserError(f"unknown TensorFlow.js backend {backend!r}; expected one of {', '.join(BACKENDS)}")
        self.package = package_folder()
        self.version = installed_version(self.package)
        self.refused: list[str] = []
        self._own: list = []
        handler = functools.partial(_Handler, package=self.package)
        self._server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        threading.Thread(target=self._server.serve_forever, daemon=True, name="expression classifier").start()
        try:
            self.page = (context or self._launch()).new_page()
            origin = f"http://127.0.0.1:{self._server.server_port}/"
            self.page.route("**/*", functools.partial(self._route, origin))
            self.page.goto(f"{origin}?backend={backend}")
            self.page.wait_for_function("window.ready === true", timeout=timeout_s * 1000)
            errors = self.page.evaluate("window.errors")
            if errors:
                raise UserError(f"the expression classifier's page failed in chromium: {errors[0]}")
            self.backend = str(self.page.evaluate("window.backend"))
            self.tfjs_version = str(self.page.evaluate("window.tfjsVersion"))
        except BaseException:
            self.close()
            raise

    def _launch(self):
        from rig.benchmarks.studio import CHROMIUM_ARGS, chromium_and_playwright

        chromium, sync_playwright = chromium_and_playwright("the expression classifier")
        manager = sync_playwright().start()
        self._own.append(manager.stop)
        profile = tempfile.TemporaryDirectory(prefix="faces-expression-classifier-")
        self._own.append(profile.cleanup)
        context = manager.chromium.launch_persistent_context(
            profile.name, executable_path=chromium, headless=True, args=CHROMIUM_ARGS)
        self._own.append(context.close)
        return context

    def _route(self, origin: str, route) -> None:
        url = route.request.url
        if url.startswith(origin) or url.startswith("data:"):
            route.continue_()
        else:
            self.refused.append(url)
            route.abort()

    def score(self, image: np.ndarray, box: tuple[float, float, float, float], detect: bool = True) -> Score:
        """The seven probabilities for an (h, w, 3) uint8 image: on the detector's box if
        `detect` and it finds a face, else on `box` (x, y, width, height in pixels)."""
        result = self.page.evaluate("([url, box, detect, min]) => window.score(url, box, detect, min)",
                                    [png_data_url(image), [float(v) for v in box], bool(detect), MIN_CONFIDENCE])
        return Score({name: float(result["probabilities"][name]) for name in CLASSES},
                     tuple(float(v) for v in result["box"]), bool(result["detected"]),
                     None if result["detector_score"] is None else float(result["detector_score"]),
                     float(result["ms"]))

    def close(self) -> None:
        page = getattr(self, "page", None)
        if page is not None and not self._own:
            page.close()
        for step in reversed(self._own):
            step()
        self._own.clear()
        self._server.shutdown()
        self._server.server_close()

    def __enter__(self) -> ExpressionClassifier:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
