"""Device profiles: named tables in a TOML file under devices/data/, or a TOML file of one's own.

MIDI surfaces (how a surface pairs its controllers, what each scenario control sends) and
HID devices (the report descriptor when the operating system gives none) come in
profiles. Each kind keeps its named profiles as the tables of one data file
(devices/data/midi_profiles.toml, hid_profiles.toml) and also takes a file of the user's
own, ``NAME.toml`` with one profile's keys at its top level. This module finds the
profile's table; the kind's module checks it and builds its profile from it.
"""
from __future__ import annotations

from pathlib import Path

from faces_base.errors import UserError
from faces_base.shipped import shipped_path
from faces_base.textfile import read_toml_file

DATA = shipped_path("devices/data")


def profile_table(data_file: str) -> dict:
    """Every named profile in devices/data/`data_file`."""
    return read_toml_file(DATA / data_file, "profile file")[1]


def profile_names(data_file: str) -> list[str]:
    return sorted(profile_table(data_file))


def find_profile(kind: str, data_file: str, name: str) -> tuple[str, object, str]:
    """(profile name, its table, where it came from, for error messages) for `name`: a file
    ``NAME.toml`` of one's own, or a profile of devices/data/`data_file`. An unknown name is a
    UserError listing the known ones; `kind` ("MIDI", "HID") says whose profiles they are."""
    if name.endswith(".toml"):
        path = Path(name)
        return path.stem, read_toml_file(path, f"{kind} profile file")[1], str(path)
    table = profile_table(data_file)
    if name not in table:
        raise UserError(f"unknown {kind} profile {name!r}; known profiles: {', '.join(sorted(table))} "
                        "(or a profile file NAME.toml)")
    return name, table[name], f"devices/data/{data_file} [{name}]"
