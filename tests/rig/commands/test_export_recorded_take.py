"""`faces export TAKE --out take.glb` on a take as `faces perform` records it: its manifest
says head = "default", the built-in head, which is no file."""
from __future__ import annotations

import pytest

from faces_base.errors import UserError
from faces_core.head.load import is_built_in_head, load_head
from rig.cli import main
from rig.takes.take import TakeRecorder


def recorded_take(folder, head: str = "default"):
    rec = TakeRecorder.create(folder, {"fps": 30, "t0": 0.0, "head": head, "devices": {"faders": "sim+midi://a"}},
                              ["AU12"], ["faders"])
    for i in range(6):
        rec.write_frame(i, i / 30, {"AU12": i / 5}, {"faders": i})
    rec.close()
    return folder


def test_a_recorded_takes_built_in_head_is_found(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    recorded_take(tmp_path / "out" / "faces-take-1")
    assert main(["export", "out/faces-take-1", "--out", "take.glb"]) == 0
    assert "wrote 6 frames (0..5) at 30 fps to take.glb" in capsys.readouterr().out
    assert (tmp_path / "take.glb").read_bytes()[:4] == b"glTF"


def test_a_missing_head_file_is_still_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    recorded_take(tmp_path / "faces-take-1", head="gone.head")
    assert main(["export", "faces-take-1", "--out", "take.glb"]) == 2
    assert capsys.readouterr().err.strip().startswith("faces export: error: gone.head: head file not found")


def test_default_names_the_built_in_head_unless_such_a_file_is_here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert is_built_in_head("default") and not is_built_in_head("default.head")
    assert load_head("default").vertex_count == load_head().vertex_count
    (tmp_path / "default").write_text("not a head")
    assert not is_built_in_head("default")
    with pytest.raises(UserError):
        load_head("default")
