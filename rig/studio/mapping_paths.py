"""A mapping started from the studio names files inside the workspace, and nowhere else.

Every path a mapping names is a workspace name, relative to the mapping's folder, checked
by the workspace's guard as the studio's saves are: a device's raw log (``?log=``), a
simulator's scenario (``?scenario=``), a CAN database (``?dbc=``), an OpenFace CSV
(``openface://FILE``), a ``[[tracker]]`` table. A serial port or hidraw path must be under
/dev/. Anything else refuses the start with one line naming the file, the line and the
key. Files shipped with faces (``sim/scenarios/...``, ``configs/...``, as the shipped
mappings name them) stay allowed when the workspace has no file of that name.

The rig then runs a copy of the mapping with those paths made absolute (written in the
workspace's hidden `.studio/` folder): nothing resolves against the server's own folder.
"""
from __future__ import annotations

import os
from pathlib import Path, PurePosixPath
from typing import Any

import tomlkit
from tomlkit.exceptions import TOMLKitError

from faces_base.errors import FileFormatError, UserError
from faces_base.shipped import is_shipped_name, shipped_path
from faces_base.textfile import toml_line
from rig.studio.workspace import Workspace

MAX_MAPPING = 1024 * 1024          # bytes: shipped mappings are a few kilobytes
RUN_FOLDER = ".studio"
#: folders of files shipped with faces that a studio mapping may name
SHIPPED = ("sim/scenarios", "configs")
READ_OPTIONS = ("scenario", "dbc")
WRITE_OPTIONS = ("log",)
SERIAL_SCHEMES = ("summa", "wacom4", "hid")
FILE_TARGETS = ("openface",)


def studio_mapping(workspace: Workspace, name: str) -> Path:
    """The mapping file `name` of the workspace checked and copied for the rig to run; a
    FileFormatError naming the key when it names a path outside the workspace."""
    source = workspace.file(name, "mapping", MAX_MAPPING)
    text = workspace.read_text(name, "mapping", MAX_MAPPING)
    try:
        doc = tomlkit.parse(text)
    except TOMLKitError as exc:
        raise FileFormatError(source, getattr(exc, "line", None), f"not valid TOML: {exc}") from None
    guard = _Guard(workspace, source, PurePosixPath(name).parent, text)
    devices = doc.get("devices")
    if isinstance(devices, dict):
        for device, url in list(devices.items()):
            if isinstance(url, str):
                devices[device] = guard.device_url(device, str(url))
            elif isinstance(url, dict) and isinstance(url.get("url"), str):   # { url = ..., feedback = true }
                url["url"] = guard.device_url(device, str(url["url"]))
    trackers = doc.get("tracker")
    if isinstance(trackers, list):
        for i, row in enumerate(trackers):
            if isinstance(row, dict) and isinstance(row.get("table"), str):
                row["table"] = guard.read(str(row["table"]), "tracker", i, "table", shipped=True)
    return workspace.write_text(f"{RUN_FOLDER}/{PurePosixPath(name).name}", tomlkit.dumps(doc), "mapping")


def studio_device_url(workspace: Workspace, url: str) -> str:
    """One device URL given in the studio (not in a mapping file), its paths checked as a
    mapping's are and made absolute; a UserError saying why not."""
    guard = _Guard(workspace, workspace.root, PurePosixPath("."), "")
    try:
        return guard.device_url("device", url)
    except FileFormatError as exc:
        raise UserError(f"{url[:80]}: {exc.message}") from None


class _Guard:
    """One mapping's paths checked against the workspace; errors name the mapping's key."""

    def __init__(self, workspace: Workspace, source: Path, folder: PurePosixPath, text: str):
        self.workspace, self.source, self.folder, self.text = workspace, source, folder, text

    def fail(self, table: str, index: int, key: str, message: str, option: str | None = None) -> FileFormatError:
        line = toml_line(self.text, table=table, key=key, nth=index) or toml_line(self.text, table=table, nth=index)
        where = f"key {key!r}" + (f", option {option}=" if option else "")
        return FileFormatError(self.source, line, f"{where}: {message}")

    def _name(self, value: str, table: str, index: int, key: str, option: str | None) -> str:
        """The workspace name of a path the mapping gives (relative to the mapping's folder)."""
        if not value:
            raise self.fail(table, index, key, "an empty path", option)
        if PurePosixPath(value).is_absolute() or value.startswith("~"):
            raise self.fail(table, index, key, f"{value[:80]!r} is an absolute path; from the studio a "
                            "mapping names files inside the workspace, relative to the mapping", option)
        return (self.folder / value).as_posix()

    def read(self, value: str, table: str, index: int, key: str, option: str | None = None,
             shipped: bool = False) -> str:
        """A file the rig reads: a regular file of the workspace (or, failing that, shipped)."""
        name = self._name(value, table, index, key, option)
        try:
            return str(self.workspace.file(name, "file"))
        except UserError as exc:
            found = _shipped(value) if shipped else None
            if found is not None:
                return str(found)
            raise self.fail(table, index, key, str(exc), option) from None

    def write(self, value: str, table: str, index: int, key: str, option: str | None = None) -> str:
        """A file the rig writes: inside the workspace (its folders made there)."""
        name = self._name(value, table, index, key, option)
        try:
            path = self.workspace.target(name)
        except UserError as exc:
            raise self.fail(table, index, key, str(exc), option) from None
        if os.path.lexists(path) and not path.is_file():
            raise self.fail(table, index, key, f"{name} is not a regular file", option)
        return str(path)

    def device_url(self, device: str, url: str) -> str:
        """The device URL with its file paths checked and made absolute."""
        from devices.url import format_url, parse_url

        try:
            parsed = parse_url(url)
        except UserError as exc:
            raise self.fail("devices", 0, device, str(exc)) from None
        options: dict[str, Any] = dict(parsed.options)
        for option in READ_OPTIONS:
            if option in options:
                options[option] = self.read(str(options[option]), "devices", 0, device, option, shipped=True)
        for option in WRITE_OPTIONS:
            if option in options:
                options[option] = self.write(str(options[option]), "devices", 0, device, option)
        target = parsed.target
        if parsed.scheme in FILE_TARGETS:
            target = self.read(target, "devices", 0, device)
        elif parsed.scheme in SERIAL_SCHEMES and "://" not in target and ("/" in target or parsed.scheme != "hid"):
            if not target.startswith("/dev/") or ".." in PurePosixPath(target).parts:
                raise self.fail("devices", 0, device, f"{target[:80]!r}: from the studio a serial port or "
                                "HID path is a device under /dev/")
        if options == dict(parsed.options) and target == parsed.target:
            return url
        return format_url(parsed.scheme, target, options)


def _shipped(value: str) -> Path | None:
    """A file shipped with faces named as the shipped mappings name it (sim/scenarios/X)."""
    if ".." in PurePosixPath(value).parts or not is_shipped_name(value):
        return None
    candidate = shipped_path(value).resolve()
    for folder in SHIPPED:
        if shipped_path(folder + "/x").parent.resolve() in candidate.parents and candidate.is_file():
            return candidate
    return None
