"""A device of a mapping that cannot be opened: the error names the mapping file and the line
of the device's entry, then the device's own error, whose hint fits what went wrong."""
from __future__ import annotations

import pytest

from faces_base.errors import UserError
from rig.mapping.state import load_mapping, resolved_devices
from rig.show.loop import open_mapping_devices

from repo import ROOT

BROWS = ROOT / "sim" / "scenarios" / "brows.scn"

MAPPING = """\
[mapping]
name = "errors"

[devices]
puck = "sim+summa://?scenario={brows}"
faders = "{faders}"

[[control]]
input = "faders/cc:1:1"
target = "AU12"

[[control]]
input = "puck/x"
target = "AU26"
"""


def open_with(tmp_path, faders: str) -> str:
    path = tmp_path / "rig.toml"
    path.write_text(MAPPING.format(brows=BROWS, faders=faders))
    mapping = load_mapping(path)
    with pytest.raises(UserError) as info:
        open_mapping_devices(resolved_devices(mapping), mapping=mapping)
    return str(info.value)


def test_the_mapping_carries_the_line_of_each_device_entry(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(MAPPING.format(brows=BROWS, faders="sim+midi://?scenario=x.scn"))
    assert load_mapping(path).device_lines == {"puck": 5, "faders": 6}


@pytest.mark.parametrize("faders,expected", [
    ("sim+midl://?scenario=x.scn", "unknown scheme 'sim+midl' (did you mean 'sim+midi'?)"),
    ("sim+midi://?scenario=nowhere.scn", "scenario file nowhere.scn not found"),
])
def test_a_typo_or_a_missing_file_names_the_mapping_line_and_no_cable(tmp_path, faders, expected):
    text = open_with(tmp_path, faders)
    assert text.startswith(f"{tmp_path / 'rig.toml'}:6: device 'faders' cannot be opened: ")
    assert expected in text
    assert "plugged in" not in text


def test_a_real_device_missing_names_the_mapping_line_and_the_cable(tmp_path):
    text = open_with(tmp_path, "summa:///dev/faces-no-such-port")
    assert text.startswith(f"{tmp_path / 'rig.toml'}:6: device 'faders' cannot be opened: ")
    assert "serial port /dev/faces-no-such-port does not exist" in text and "plugged in" in text


def test_without_the_mapping_the_device_is_named_by_its_url():
    with pytest.raises(UserError, match=r"device 'faders' \(sim\+midl://x\) cannot be opened: .*unknown scheme"):
        open_mapping_devices({"faders": "sim+midl://x"})
