"""HID profiles: a device's report descriptor when the operating system gives none, and
where its output reports hold its motor faders and LEDs.

Profiles live in devices/data/hid_profiles.toml (``?profile=spacenavigator``, or matched
by vendor and product ID), or in a file of one's own (devices.profiles). A profile's
``output`` tables declare its output report fields (devices.hid_outputs), for a mapping
that sends the face back to the device (`feedback = true`) without declaring them itself.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from devices.hid_descriptor import DescriptorError, HidLayout, parse_report_descriptor
from devices.hid_outputs import OutputError, output_layout
from devices.profiles import DATA, find_profile, profile_names
from faces_base.errors import FileFormatError
from faces_base.textfile import toml_line


@dataclass(frozen=True)
class HidProfile:
    name: str
    description: str
    vendor_id: int
    product_id: int
    descriptor: bytes
    #: its output report fields (``output`` tables), or None when the profile declares none
    output: HidLayout | None = None


PROFILES_FILE = "hid_profiles.toml"


def _hex_lines(text: str) -> bytes:
    return bytes.fromhex(" ".join(line.split("#", 1)[0] for line in text.splitlines()))


def load_hid_profile(name: str) -> HidProfile:
    """A profile by name from devices/data/hid_profiles.toml, or from a file of your own
    (``NAME.toml`` with description, vendor_id, product_id and descriptor at its top level).
    Unknown names list the known ones; a bad profile names the file and what is wrong."""
    return _profile(*find_profile("HID", PROFILES_FILE, name))


def _profile(name: str, entry: object, where: str) -> HidProfile:
    if not isinstance(entry, dict) or not isinstance(entry.get("descriptor"), str):
        raise FileFormatError(where, None, 'expected descriptor = """hex bytes""" (and vendor_id, product_id)')
    try:
        descriptor = _hex_lines(entry["descriptor"])
    except ValueError as exc:
        raise FileFormatError(where, None, f"descriptor must be hex bytes, '#' comments allowed ({exc})") from None
    try:
        parse_report_descriptor(descriptor)
    except DescriptorError as exc:
        raise FileFormatError(where, None, f"descriptor: {exc}") from None
    ids = (entry.get("vendor_id", 0), entry.get("product_id", 0))
    if any(not isinstance(i, int) or not 0 <= i <= 0xFFFF for i in ids):
        raise FileFormatError(where, None, "vendor_id and product_id must be 16-bit numbers, e.g. 0x046D")
    output = _output(name, entry["output"], where) if "output" in entry else None
    return HidProfile(name, str(entry.get("description", "")), ids[0], ids[1], descriptor, output)


def _output(name: str, rows: object, where: str) -> HidLayout:
    """A profile's ``output`` tables as a layout; a mistake names the profile file and line."""
    try:
        return output_layout(rows, "output")
    except OutputError as exc:
        own = where.endswith(".toml")      # a file of one's own: its tables at the top level
        path = Path(where) if own else DATA / PROFILES_FILE
        try:
            text = path.read_text(encoding="utf-8")
        except OSError:
            text = ""
        table = "output" if own else f"{name}.output"
        line = (toml_line(text, table=table, key=exc.key, nth=exc.index) if exc.key else None) or \
            toml_line(text, table=table, nth=exc.index) or toml_line(text, key="output")
        named = f" key {exc.key!r}" if exc.key else ""
        raise FileFormatError(path if own else where, line, f"output {exc.index + 1}{named}: {exc.message}") from None


def hid_profile_names() -> list[str]:
    return profile_names(PROFILES_FILE)


def profile_for_ids(vendor_id: int, product_id: int) -> HidProfile | None:
    for name in hid_profile_names():
        profile = load_hid_profile(name)
        if (profile.vendor_id, profile.product_id) == (vendor_id, product_id):
            return profile
    return None
