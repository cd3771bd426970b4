"""Device profiles: a named table of devices/data/*.toml, or a TOML file of one's own."""
from __future__ import annotations

import pytest

from devices.profiles import find_profile, profile_names
from faces_base.errors import FileFormatError, UserError


def test_named_profiles_come_from_the_data_file():
    assert profile_names("midi_profiles.toml") == ["cc14", "generic", "mackie", "nrpn"]
    name, table, where = find_profile("MIDI", "midi_profiles.toml", "mackie")
    assert (name, where) == ("mackie", "devices/data/midi_profiles.toml [mackie]")
    assert table["mackie"] is True and "controls" in table


def test_a_file_of_ones_own_is_named_by_its_stem(tmp_path):
    mine = tmp_path / "pedals.toml"
    mine.write_text('description = "three pedals"\n')
    assert find_profile("HID", "hid_profiles.toml", str(mine)) == ("pedals", {"description": "three pedals"},
                                                                  str(mine))


def test_unknown_names_missing_files_and_bad_toml(tmp_path):
    with pytest.raises(UserError, match="unknown HID profile 'joystick'; known profiles: footswitch, sliderbox"):
        find_profile("HID", "hid_profiles.toml", "joystick")
    with pytest.raises(UserError, match="MIDI profile file .*none.toml: No such file"):
        find_profile("MIDI", "midi_profiles.toml", str(tmp_path / "none.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text("description = \n")
    with pytest.raises(FileFormatError, match="bad.toml:1: not valid TOML"):
        find_profile("MIDI", "midi_profiles.toml", str(bad))


def test_a_profile_file_reads_like_every_other_text_file(tmp_path):
    mine = tmp_path / "pedals.toml"
    mine.write_bytes(b'\xef\xbb\xbfdescription = "three pedals"\n')  # a BOM from a Windows editor
    assert find_profile("HID", "hid_profiles.toml", str(mine))[1] == {"description": "three pedals"}
    mine.write_bytes(b"\xff\xfe\x00d")
    with pytest.raises(FileFormatError, match="pedals.toml: not a text file"):
        find_profile("HID", "hid_profiles.toml", str(mine))
