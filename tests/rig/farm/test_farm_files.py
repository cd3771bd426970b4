"""The farm's output files (frames, shards, cards, manifests) get the mode of any file the
user makes, 0666 less the umask, like the takes and exports, and a rewritten file keeps
its own mode."""
from __future__ import annotations

import stat

from faces_base import textfile
from rig.farm.files import write_atomic


def test_new_farm_files_have_an_ordinary_mode_and_their_folder_is_made(tmp_path):
    target = tmp_path / "ds" / "train" / "metadata.jsonl"
    assert write_atomic(target, b"{}\n") == target
    assert target.read_bytes() == b"{}\n"
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~textfile._UMASK
    assert [p.name for p in target.parent.iterdir()] == ["metadata.jsonl"]


def test_a_rewritten_farm_file_keeps_its_mode(tmp_path):
    target = tmp_path / "frame_000001.png"
    write_atomic(target, b"one")
    target.chmod(0o640)
    write_atomic(target, b"two")
    assert target.read_bytes() == b"two"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
