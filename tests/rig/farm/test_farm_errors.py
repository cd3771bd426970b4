"""Bad input to the farm gets a one-line error before any work, and leaves no file."""
from __future__ import annotations

import pytest

from rig.cli import main


@pytest.fixture(autouse=True)
def no_ray_address(monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)


def one_line_error(capsys, *words):
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    for word in words:
        assert word in err
    return err


@pytest.mark.parametrize("extra, words", [
    (["--size", "0x64"], ["size"]),
    (["--chunk", "0"], ["--chunk"]),
    (["--workers", "0"], ["--workers"]),
    (["--address", "127.0.0.1:1"], ["cannot reach the Ray cluster at 127.0.0.1:1"]),
    (["--head", "missing.head"], ["missing.head"]),
])
def test_farm_render_bad_input(script_file, tmp_path, capsys, extra, words):
    out = tmp_path / "out"
    assert main(["farm", "render", str(script_file), "--out", str(out), "--frames", "10:11", *extra]) == 2
    one_line_error(capsys, *words)
    assert not out.exists() or not any(out.iterdir())


def test_farm_render_unknown_script(tmp_path, capsys):
    assert main(["farm", "render", str(tmp_path / "nope.txt"), "--out", str(tmp_path / "o")]) == 2
    one_line_error(capsys, "nope.txt")


@pytest.mark.parametrize("extra, words", [
    (["--aus", "1,99"], ["--aus", "'99'"]),
    (["--size", "0"], ["--size"]),
    (["--count", "0"], ["--count"]),
    (["--pose", "yaw=30:-30"], ["--pose"]),
    (["--address", "127.0.0.1:1"], ["cannot reach the Ray cluster at 127.0.0.1:1"]),
    (["--heads", "default,nowhere.head"], ["nowhere.head"]),
])
def test_dataset_bad_input(tmp_path, capsys, extra, words):
    out = tmp_path / "ds"
    assert main(["dataset", "--count", "2", "--seed", "1", "--out", str(out), *extra]) == 2
    one_line_error(capsys, *words)
    assert not out.exists()


def test_dataset_head_that_cannot_be_read(tmp_path, capsys):
    bad = tmp_path / "broken.head"
    bad.write_text("this is not a head\n")
    out = tmp_path / "ds"
    assert main(["dataset", "--count", "2", "--seed", "1", "--out", str(out), "--heads", str(bad)]) == 2
    one_line_error(capsys, "broken.head")
    assert not out.exists()
