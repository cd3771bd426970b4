"""The rig as a user installs it: the sdist and the wheel built from this checkout, the
wheel installed into a fresh virtual environment, and `faces` run from an empty folder with
nothing of the checkout on the path. Every data file the product reads must come from the
installed packages (importlib.resources), not from a repository beside them.

The fresh environment takes its dependencies from the one running the tests (a .pth line
naming its site-packages: nothing is downloaded) and the wheel is installed with --no-deps.
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import site
import subprocess
import sys
import sysconfig
import tarfile
import urllib.request
import zipfile
from pathlib import Path

import pytest

from faces_core.head.load import SHOW_HEAD
from repo import ROOT

# one build and one environment for all of this module, on one xdist worker
pytestmark = pytest.mark.xdist_group("installed-wheel")

PACKAGES = ("configs", "faces_base", "faces_core", "devices", "sim", "rig")
#: files in the packages' folders that are documentation for the repository, not package data
NOT_PACKAGE_DATA = {"sim/README.md"}
COPY_IGNORE = shutil.ignore_patterns(".git", ".venv", "out", "build", "dist", "*.egg-info", "__pycache__",
                                     ".ruff_cache", ".hypothesis", ".pytest_cache", "node_modules")
#: seconds any one command of the installed rig may take here (a loaded machine is slow)
LIMIT = 110


def package_data_files() -> set[str]:
    """Every file in the packages' folders that is not Python: what the wheel must carry."""
    found = set()
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*"):
            rel = path.relative_to(ROOT).as_posix()
            if path.is_file() and path.suffix not in (".py", ".pyc") and "__pycache__" not in rel:
                found.add(rel)
    return found - NOT_PACKAGE_DATA


@pytest.fixture(scope="session")
def dists(tmp_path_factory) -> dict[str, Path]:
    """The sdist and the wheel, built like `make dist` (the wheel from the sdist) from a copy
    of the checkout, so the checkout gets no build/ or egg-info of its own."""
    pytest.importorskip("build", reason="the 'build' package is not installed (make setup installs it)")
    work = tmp_path_factory.mktemp("dist")
    source = work / "source"
    shutil.copytree(ROOT, source, ignore=COPY_IGNORE)
    out = work / "dist"
    done = subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(source)],
                          capture_output=True, text=True, timeout=LIMIT)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    (sdist,) = out.glob("*.tar.gz")
    (wheel,) = out.glob("*.whl")
    return {"sdist": sdist, "wheel": wheel}


@pytest.fixture(scope="session")
def installed(dists, tmp_path_factory) -> dict[str, Path]:
    """A fresh virtual environment with the wheel installed; its environment variables."""
    venv = tmp_path_factory.mktemp("venv") / "env"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=LIMIT)
    python = venv / "bin" / "python"
    purelib = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                                  capture_output=True, text=True, check=True).stdout.strip())
    # the dependencies (and pip) from the running environment: its site-packages on the path,
    # after the fresh environment's own (a .pth line only adds the folder, it runs none of its .pth)
    own = {sysconfig.get_path("purelib"), sysconfig.get_path("platlib"), *site.getsitepackages()}
    (purelib / "faces-rig-dependencies.pth").write_text("".join(f"{p}\n" for p in sorted(own) if Path(p).is_dir()))
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "DISPLAY", "WAYLAND_DISPLAY")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["VIRTUAL_ENV"] = str(venv)
    done = subprocess.run([str(python), "-m", "pip", "install", "--no-deps", "--no-index", "--no-cache-dir",
                           "--disable-pip-version-check", str(dists["wheel"])],
                          capture_output=True, text=True, env=env, timeout=LIMIT)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return {"venv": venv, "python": python, "purelib": purelib, "env": env}


@pytest.fixture
def empty_folder(tmp_path) -> Path:
    folder = tmp_path / "user"
    folder.mkdir()
    return folder


def faces(installed, folder: Path, *args: str) -> subprocess.CompletedProcess:
    """`faces ARGS` as the installed command, from `folder`; it must succeed and never show
    the checkout's path (which would mean a file was read from it)."""
    done = subprocess.run([shutil.which("faces", path=installed["env"]["PATH"]), *args], cwd=folder,
                          env=installed["env"], capture_output=True, text=True, timeout=LIMIT)
    said = done.stdout + done.stderr
    assert done.returncode == 0, f"faces {' '.join(args)} failed:\n{said[-3000:]}"
    checkout = [str(ROOT / package) + os.sep for package in PACKAGES]
    assert not any(path in said for path in checkout), f"faces {' '.join(args)} used the checkout:\n{said[-3000:]}"
    assert "Traceback" not in said, said[-3000:]
    return done


# ---------------------------------------------------------------------------- what ships
def test_the_wheel_carries_every_data_file_of_the_packages(dists):
    with zipfile.ZipFile(dists["wheel"]) as wheel:
        names = set(wheel.namelist())
    missing = package_data_files() - names
    assert not missing, f"not in the wheel: {sorted(missing)}"
    for name in ("configs/demo.toml", "configs/arkit_to_facs.toml", "configs/sliderbox.dbc",
                 "configs/studio/page.toml", "sim/scenarios/demo_puck.scn", "faces_core/render/shaders/face.vert",
                 "rig/studio/static/index.html", "faces_core/data/head_default.toml",
                 "rig/benchmarks/muscle_reference.py"):
        assert name in names
    assert not [n for n in names if n.startswith("tests/")], "the tests are not part of the product"


def test_the_sdist_carries_the_data_the_docs_and_the_tests(dists):
    with tarfile.open(dists["sdist"]) as sdist:
        top = sdist.getnames()[0].split("/")[0]
        names = {n.removeprefix(top + "/") for n in sdist.getnames()}
    missing = (package_data_files() | NOT_PACKAGE_DATA) - names
    assert not missing, f"not in the sdist: {sorted(missing)}"
    for name in ("pyproject.toml", "MANIFEST.in", "Makefile", "README.md", "docs/install.md",
                 "tests/test_install.py", "tests/repo.py", "configs/__init__.py"):
        assert name in names


def test_the_installed_packages_are_the_wheels(installed, empty_folder):
    """`faces` is the environment's, and every package is imported from its site-packages."""
    assert Path(shutil.which("faces", path=installed["env"]["PATH"])) == installed["venv"] / "bin" / "faces"
    code = ("import importlib, importlib.resources as r\n"
            f"for name in {PACKAGES!r}:\n"
            "    print(name, r.files(name))\n")
    done = subprocess.run([str(installed["python"]), "-c", code], cwd=empty_folder, env=installed["env"],
                          capture_output=True, text=True, check=True)
    where = dict(line.split(" ", 1) for line in done.stdout.splitlines())
    assert set(where) == set(PACKAGES)
    for name, folder in where.items():
        assert Path(folder) == installed["purelib"] / name, f"{name} came from {folder}"


# ---------------------------------------------------------------------------- what it does
def test_perform_then_export_from_an_empty_folder(installed, empty_folder):
    """The demo performance records a take from the shipped mapping and scenarios, and
    `faces export TAKE --out take.glb` (the take names the built-in head it was played on) writes the glTF."""
    done = faces(installed, empty_folder, "perform", "--headless", "--duration", "3")
    assert str(installed["purelib"] / "configs" / "demo.toml") in done.stderr   # the shipped demo
    said = dict(re.findall(r"^(\w+):\s+(\S+)", done.stdout, re.M))
    take = Path(said["take"])
    assert take.parent == empty_folder and take.name == "faces-take-1"
    for key in ("script", "video", "storyboard"):
        assert Path(said[key]).is_file() and Path(said[key]).stat().st_size > 0, key
    for name in ("take.toml", "frames.tsv", "puck.raw", "faders.raw", "box.raw", "spacenav.raw"):
        assert (take / name).is_file(), name
    assert f'head = "{SHOW_HEAD}"' in (take / "take.toml").read_text()
    modes = {path.name: oct(path.stat().st_mode & 0o777) for path in take.iterdir()}
    assert len(set(modes.values())) == 1, f"the take's files differ in mode: {modes}"

    done = faces(installed, empty_folder, "export", "faces-take-1", "--out", "take.glb")
    assert "to take.glb" in done.stdout
    glb = empty_folder / "take.glb"
    assert glb.read_bytes()[:4] == b"glTF"


def test_studio_serves_its_page_from_an_empty_folder(installed, empty_folder):
    studio = subprocess.Popen([shutil.which("faces", path=installed["env"]["PATH"]), "studio", "--no-browser",
                               "--port", "0"], cwd=empty_folder, env=installed["env"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = studio.stdout.readline()              # blocks until the server listens (or quits)
        found = re.search(r"serving \S+ at (http://127\.0\.0\.1:\d+/)", line)
        assert found, line + (studio.stderr.read() if studio.poll() is not None else "")
        with urllib.request.urlopen(found.group(1), timeout=LIMIT) as page:
            assert page.status == 200
            assert "<html" in page.read().decode("utf-8").lower()
    finally:
        studio.send_signal(signal.SIGINT)
        out, err = studio.communicate(timeout=LIMIT)
    assert studio.returncode == 0, err[-3000:]
    assert "Traceback" not in err


def test_devices_lists_from_an_empty_folder(installed, empty_folder):
    done = faces(installed, empty_folder, "devices")
    for heading in ("serial ports", "MIDI input ports", "HID devices", "CAN channels", "device schemes"):
        assert heading in done.stdout
    # real MIDI is there out of the box: the backend loads (a missing ALSA sequencer is said plainly)
    assert "not installed" not in done.stdout


def test_the_help_examples_shipped_files_are_found_from_an_empty_folder(installed, empty_folder):
    """A scenario named as --help names it (sim/scenarios/brows.scn), and the ARKit table."""
    done = faces(installed, empty_folder, "devices", "--monitor", "sim+summa://?scenario=sim/scenarios/brows.scn",
                 "--seconds", "1")
    events = re.search(r"^(\d+) events?$", done.stderr, re.M)
    assert events and int(events.group(1)) > 0, done.stderr[-2000:]
    done = faces(installed, empty_folder, "perform", "--list-targets")
    assert "AU12" in done.stdout.split() and "# unmapped ARKit channels" in done.stdout
    assert list(empty_folder.iterdir()) == []                     # and nothing was written here
