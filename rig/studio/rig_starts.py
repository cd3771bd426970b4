"""What the Rig panel can start the rig from, so a fresh workspace can start at once.

The offers: the mappings already in the workspace, the page's own sliders, the shipped
mappings (configs/*.toml), the devices this machine has (MIDI ports, serial ports) and
simulated devices (always; rig/studio/rig_starts.toml). Starting from an offer puts its
mapping into the workspace as a file of its own (`prepare`), which the rig then runs and
the user may edit; a mapping file already in the workspace is used as it is, but the
page's mapping always names this studio's address.
"""
from __future__ import annotations

import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import tomlkit

from faces_base.errors import UserError
from rig.studio.workspace import Workspace

MAX_OFFERS = 200


def _table() -> dict[str, Any]:
    return tomllib.loads(resources.files("rig.studio").joinpath("rig_starts.toml").read_text("utf-8"))


def configs_folder() -> Path:
    """The shipped mappings' folder (the `configs` package)."""
    return Path(str(resources.files("configs")))


def _mapping_data(path: Path) -> dict[str, Any] | None:
    """The file's TOML when it is a mapping (a [devices] table and something mapped), else None."""
    try:
        data = tomllib.loads(path.read_text("utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None
    mapped = any(key in data for key in ("control", "button", "tracker"))
    return data if isinstance(data.get("devices"), dict) and mapped else None


def shipped() -> dict[str, dict[str, Any]]:
    """The shipped mappings by name (configs/NAME.toml): their TOML."""
    out = {}
    for path in sorted(configs_folder().glob("*.toml")):
        data = _mapping_data(path)
        if data is not None:
            out[path.stem] = data
    return out


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")[:40] or "device"


def found_devices() -> list[tuple[str, str]]:
    """(kind, name) of the MIDI input ports and serial ports this machine has."""
    out: list[tuple[str, str]] = []
    try:
        from devices.midi import input_port_names, midi_backend_problem

        if midi_backend_problem() is None:
            out += [("midi", name) for name in input_port_names()]
    except Exception:  # noqa: BLE001 - no MIDI system here: nothing found
        pass
    try:
        from serial.tools import list_ports

        out += [("serial", port.device) for port in sorted(list_ports.comports(), key=lambda p: p.device)]
    except Exception:  # noqa: BLE001 - no serial ports here: nothing found
        pass
    return out


def offers(workspace: Workspace) -> list[dict[str, str]]:
    """Everything the panel offers, in order: id, label, group and the workspace file it becomes."""
    table = _table()
    out = []
    for path in sorted(workspace.root.glob("*.toml"))[:MAX_OFFERS]:   # the workspace's own, at its top
        name = path.name
        try:
            inside = workspace.path(name)          # (a symbolic link out is not offered)
        except UserError:
            continue
        if name.startswith(".") or not inside.is_file():
            continue
        data = _mapping_data(inside)
        if data is not None:
            label = str(data.get("mapping", {}).get("name", "")) or name
            out.append({"id": f"workspace:{name}", "label": f"{name}: {label}", "group": "in the workspace",
                        "file": name})
    page = table["page"]
    out.append({"id": "page", "label": page["label"], "group": "this page", "file": page["file"]})
    ships = shipped()
    for name, data in ships.items():
        label = str(data.get("mapping", {}).get("name", name))
        out.append({"id": f"shipped:{name}", "label": f"{name}: {label}", "group": "shipped mappings",
                    "file": f"{name}.toml"})
    for kind, name in found_devices():
        found = table["found"].get(kind)
        if found is not None and found["mapping"] in ships:
            out.append({"id": f"found:{kind}:{name}", "label": f"{name} ({kind}, with {found['mapping']})",
                        "group": "devices found", "file": f"{kind}_{_slug(name)}.toml"})
    for name, sim in table["simulated"].items():
        if name in ships:
            out.append({"id": f"simulated:{name}", "label": f"{sim['label']} (with {name})",
                        "group": "simulated devices", "file": f"{name}_simulated.toml"})
    return out[:MAX_OFFERS]


def _with_device(text: str, device: str, url: str, where: str) -> str:
    """The mapping text with its device `device` at `url` (comments and order kept)."""
    doc = tomlkit.parse(text)
    devices = doc.get("devices")
    if devices is None or device not in devices:
        raise UserError(f"{where}: has no device {device!r} in [devices]")
    if isinstance(devices[device], dict):      # a device table (`feedback = true` ...) keeps its options
        devices[device]["url"] = url
    else:
        devices[device] = url
    return tomlkit.dumps(doc)


def prepare(workspace: Workspace, offer: str, page_url: str | None, file: str | None = None) -> str:
    """Put the offer's mapping into the workspace as `file` (default: the offer's own file
    name) unless that file is there already; the workspace file name to run."""
    table = _table()
    kind, _, rest = offer.partition(":")
    if kind == "workspace":
        workspace.path(rest)
        return rest
    if kind == "page":
        page = table["page"]
        name = file or page["file"]
        if page_url is None:
            raise UserError("the page's mapping needs the page's port (send port with start_from 'page')")
        path = workspace.path(name)
        source = path if path.is_file() else configs_folder() / page["mapping"]
        text = source.read_text("utf-8")
        current = tomllib.loads(text).get("devices", {}).get(page["device"], "")
        if not path.is_file() or (str(current).startswith("studio://") and current != page_url):
            workspace.write_text(name, _with_device(text, page["device"], page_url, name), "mapping")
        return name
    ships = shipped()
    if kind == "shipped" and rest in ships:
        name, device = file or f"{rest}.toml", None
        base = rest
    elif kind == "simulated" and rest in table["simulated"] and rest in ships:
        name, base = file or f"{rest}_simulated.toml", rest
        device = (table["simulated"][rest]["device"], table["simulated"][rest]["url"])
    elif kind == "found" and rest.partition(":")[0] in table["found"]:
        found_kind, _, port = rest.partition(":")
        found = table["found"][found_kind]
        if (found_kind, port) not in found_devices():
            raise UserError(f"{port}: no such {found_kind} device on this machine now")
        name, base = file or f"{found_kind}_{_slug(port)}.toml", found["mapping"]
        device = (found["device"], found["url"].format(name=port))
    else:
        choices = ", ".join(o["id"] for o in offers(workspace))
        raise UserError(f"nothing to start from called {offer[:60]!r}; the choices: {choices}"[:400])
    path = workspace.path(name)
    if path.is_file():
        return name                     # the workspace's own copy, as the user left it
    text = (configs_folder() / f"{base}.toml").read_text("utf-8")
    if device is not None:
        text = _with_device(text, device[0], device[1], f"{base}.toml")
    workspace.write_text(name, text, "mapping")
    return name
