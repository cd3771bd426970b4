"""faces_base.textfile: the one reader, line finder and atomic writer of text files."""
from __future__ import annotations

import os

from faces_base import textfile
from faces_base.textfile import toml_line, write_text_atomic

TEXT = """\
# a comment
[gaze]
max_yaw = 0.6
name = "not a muscle"

[ "AU12" ]
name = "Lip-Corner-Puller"

[[step]]
scale = 1

[[step]]   # the second step
name = "risorius"

[domain.jaw]
k = 2
"""


def test_table_headers_plain_quoted_and_arrays():
    assert toml_line(TEXT, table="gaze") == 2
    assert toml_line(TEXT, table="AU12") == 6
    assert toml_line(TEXT, table="step") == 9
    assert toml_line(TEXT, table="step", nth=1) == 12
    assert toml_line(TEXT, table="step", nth=2) is None
    assert toml_line(TEXT, table="domain.jaw") == 15
    assert toml_line(TEXT, table="domain") is None
    assert toml_line(TEXT, table="missing") is None


def test_keys_anywhere_within_a_table_or_with_a_value():
    assert toml_line(TEXT, key="max_yaw") == 3
    assert toml_line(TEXT, key="name") == 4
    assert toml_line(TEXT, key="name", value="risorius") == 13
    assert toml_line(TEXT, table="gaze", key="max_yaw") == 3
    assert toml_line(TEXT, table="AU12", key="name") == 7
    assert toml_line(TEXT, table="gaze", key="k") is None          # not beyond its table
    assert toml_line(TEXT, table="domain.jaw", key="k") == 16


def test_the_umask_is_read_once_not_set_while_writing(tmp_path, monkeypatch):
    def no_umask(*_):
        raise AssertionError("os.umask called while writing")

    monkeypatch.setattr(os, "umask", no_umask)
    target = tmp_path / "new.txt"
    write_text_atomic(target, "hello\n", "test file")
    assert target.read_text() == "hello\n"
    assert target.stat().st_mode & 0o777 == 0o666 & ~textfile._UMASK


def test_a_writer_that_takes_a_file_name_sees_the_suffix_and_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "face.glb"
    seen = []

    def write(tmp):
        seen.append(tmp)
        tmp.write_bytes(b"glTF")

    textfile.write_file_atomic(target, write, "glTF file")
    assert seen[0].suffix == ".glb" and seen[0].parent == tmp_path
    assert target.read_bytes() == b"glTF"
    assert target.stat().st_mode & 0o777 == 0o666 & ~textfile._UMASK

    def fail(tmp):
        tmp.write_bytes(b"half")
        raise OSError(28, "No space left on device")

    try:
        textfile.write_file_atomic(target, fail, "glTF file")
    except OSError:
        pass
    else:
        raise AssertionError("the failed write was not reported")
    assert target.read_bytes() == b"glTF"
    assert [p.name for p in tmp_path.iterdir()] == ["face.glb"]
