"""Shared test fixtures."""
from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# Property tests check what the code does with every input, not how fast the inputs are
# made: on a loaded machine drawing them may be slow, which is no fault of the code.
settings.register_profile("faces", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("faces")

ROOT = Path(__file__).resolve().parent.parent
# shared/data/external beside the project (or beside a folder holding several checkouts)
EXTERNAL = next((p / "shared" / "data" / "external" for p in ROOT.parents
                 if (p / "shared" / "data" / "external").is_dir()), ROOT.parent / "shared" / "data" / "external")

def _external(folder: str = "") -> Path:
    path = EXTERNAL / folder
    if not path.is_dir():
        pytest.skip(f"external test data not found at {path}")
    return path


@pytest.fixture
def external_dir() -> Path:
    """Face data from elsewhere, for tests only; skip when it is not beside the project."""
    return _external()


@pytest.fixture(scope="module")
def external_module_dir() -> Path:
    """external_dir for module-scoped fixtures (an expensive head built once per module)."""
    return _external()


@pytest.fixture
def spec7_facial() -> str:
    """The facial animation script of SPEC section 7, as printed there (the one `faces bench
    render` stretches over its frames)."""
    from rig.benchmarks.render import SPEC7_EXAMPLE

    return SPEC7_EXAMPLE


@pytest.fixture(scope="module")
def sphere_head():
    """The synthetic sphere head of tests/render_support.py, once per test module."""
    from render_support import sphere_head as build

    return build()


@pytest.fixture(scope="module")
def gl_context():
    """One headless OpenGL context per test module."""
    from faces_core.render import create_context

    ctx = create_context()
    yield ctx
    ctx.release()


@pytest.fixture(scope="session")
def nod_animation():
    """NodAnimation(head, first, last): a stand-in animation whose every frame differs."""
    from render_support import NodAnimation

    return NodAnimation


@pytest.fixture(scope="module")
def studio_server(tmp_path_factory):
    """One studio server for a test module, its workspace a fresh folder."""
    from studio_support import start_studio

    server = start_studio(tmp_path_factory.mktemp("studio"))
    yield server
    server.close()


def launch_chromium(playwright, user_data: Path):
    """Debian's chromium, headless, a fresh profile; never a download. Set up as
    `faces bench studio` runs it (its CHROMIUM_ARGS), as Chromium chooses for the machine:
    without a GPU, WebGL2 in SwiftShader and the window composited in software (forcing it
    into SwiftShader too, --use-angle=swiftshader, redraws and reads back the whole window
    every frame: the browser tests took a quarter longer)."""
    import shutil

    from rig.benchmarks.studio import CHROMIUM_ARGS

    return playwright.chromium.launch_persistent_context(
        str(user_data), executable_path=shutil.which("chromium"), headless=True, args=CHROMIUM_ARGS,
        viewport={"width": 1280, "height": 900})


@pytest.fixture(scope="session")
def browser(tmp_path_factory):
    """One headless chromium for the session (skipped, saying why, when it is not installed)."""
    import shutil

    if shutil.which("chromium") is None:
        pytest.skip("chromium is not installed (make setup installs Debian's chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed (pip install playwright)")
    manager = sync_api.sync_playwright().start()
    context = launch_chromium(manager, tmp_path_factory.mktemp("chromium"))
    yield context
    context.close()
    manager.stop()


@pytest.fixture(autouse=True, scope="session")
def _head_cache(tmp_path_factory):
    """The realistic head's rig is cached in a folder of the test run, not the user's."""
    import os

    os.environ.setdefault("FACES_CACHE_DIR", str(tmp_path_factory.mktemp("faces-cache")))
    yield
