"""A shipped mapping named as the docs name it (configs/demo.toml) plays from any folder;
learning and calibrating, which write into the mapping, ask for a copy of one's own."""
from __future__ import annotations

from faces_base.shipped import shipped_path
from rig.cli import main
from rig.takes.take import read_take


def test_a_shipped_mapping_plays_from_another_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["perform", "configs/demo.toml", "--headless", "--duration", "0.5", "--record", "take",
                 "--video", "take.gif", "--size", "64x64"]) == 0
    take = read_take(tmp_path / "take")
    assert take.manifest["mapping_path"] == str(shipped_path("configs/demo.toml"))
    assert set(take.devices) == {"puck", "faders", "box", "spacenav"}


def test_learning_into_a_shipped_mapping_asks_for_a_copy(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for option in (["--learn", "AU12"], ["--calibrate", "3"]):
        assert main(["perform", "configs/midi_faders.toml", *option]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and f"{option[0]} writes into the mapping" in err
        assert f"cp {shipped_path('configs/midi_faders.toml')} configs/midi_faders.toml" in err
        assert main(["perform", *option]) == 2
        assert f"{option[0]} needs the mapping file to write into" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
