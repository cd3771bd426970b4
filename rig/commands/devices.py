"""`faces devices`: what controllers this machine can see, and a live monitor for them."""
from __future__ import annotations

import argparse
import contextlib
import heapq
import logging
import os
import sys
import time
from typing import TYPE_CHECKING

from faces_base.errors import UserError
from faces_base.wording import count

if TYPE_CHECKING:
    from devices.base import ControlEvent

EPILOG = """\
examples:
  faces devices                                   list serial, MIDI, HID and CAN devices and simulators
  faces devices --monitor summa:///dev/ttyUSB0?lpi=500
  faces devices --monitor "sim+summa://?scenario=sim/scenarios/brows.scn"   (until the scenario ends)
  faces devices --monitor "sim+summa://?scenario=sim/scenarios/brows.scn&loop=1" --seconds 5
  faces devices --monitor "wacom4:///dev/ttyS0?log=session.rawlog"   (also keep a raw input log)
  faces devices --monitor summa:///dev/ttyUSB0 --monitor midi://nanoKONTROL2   (a whole rig at once)
  faces devices --replay session.rawlog           decode a raw input log again and print its events
  faces devices --replay take.asc                 decode a python-can log (.asc .blf .csv .log .trc)
  faces devices --replay take.blf --dbc configs/sliderbox.dbc   ... with the DBC of the box that sent it
  faces devices --can-all                         probe every python-can interface (slow)

Device URLs are SCHEME://TARGET?OPTION=VALUE&...; the schemes are listed at the end
of 'faces devices'.
"""

#: python-can interfaces probed by default (the full probe takes seconds)
CAN_INTERFACES = ["socketcan", "virtual"]
#: seconds of quiet after the simulators have finished, for their last events to arrive
SETTLE = 0.5
#: seconds between the monitor's notes of what the devices dropped (when it has grown)
DROPS_INTERVAL = 5.0


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "devices",
        help="list the controllers this machine can see, or monitor one live",
        description="List serial ports, MIDI ports, HID devices, CAN channels and the simulated "
                    "devices; with --monitor, open devices by URL and print their events as they come.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--monitor", metavar="URL", action="append",
                        help="open the device at URL and print its events live (repeat for several devices)")
    parser.add_argument("--seconds", type=float, metavar="S",
                        help="with --monitor: stop after S seconds (default: until Ctrl-C, or for "
                             "simulators until their scenarios end)")
    parser.add_argument("--replay", metavar="LOG",
                        help="decode a log written with ?log=PATH (a faces raw log, or a python-can log "
                             "of a CAN bus) and print its events")
    parser.add_argument("--dbc", metavar="FILE",
                        help="with --replay of a CAN log: the DBC file that decodes its frames "
                             "(default configs/sliderbox.dbc)")
    parser.add_argument("--can-all", action="store_true",
                        help="probe every python-can interface, not only socketcan and virtual")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.monitor and args.replay:
        raise UserError("give either --monitor URL or --replay LOG, not both")
    if args.seconds is not None and not args.monitor:
        raise UserError("--seconds goes with --monitor URL")
    if args.dbc is not None and not args.replay:
        raise UserError("--dbc goes with --replay LOG (a CAN log); a device URL takes ?dbc=FILE")
    if args.can_all and (args.monitor or args.replay):
        raise UserError("--can-all goes with the listing: faces devices --can-all")
    if args.monitor:
        return monitor(args.monitor, args.seconds)
    if args.replay:
        return replay_log(args.replay, args.dbc)
    for title, lines in sections(can_all=args.can_all):
        print(title)
        for line in lines:
            print(f"  {line}")
    return 0


def sections(*, can_all: bool = False) -> list[tuple[str, list[str]]]:
    """Each kind of device with one line per device found (or why none can be listed)."""
    from devices.registry import schemes

    return [
        ("serial ports (summa://PORT, wacom4://PORT):", serial_ports()),
        ("MIDI input ports (midi://NAME):", midi_ports()),
        ("HID devices (hid://VID:PID):", hid_devices()),
        ("CAN channels (can://INTERFACE/CHANNEL):", can_channels(None if can_all else CAN_INTERFACES)),
        ("device schemes:", [f"{name:<11} {text}" for name, text in schemes().items()]),
    ]


def serial_ports() -> list[str]:
    from serial.tools import list_ports

    ports = sorted(list_ports.comports(), key=lambda p: p.device)
    return [f"{p.device:<16} {p.description}" for p in ports] or ["(none)"]


def midi_ports() -> list[str]:
    from devices.midi import input_port_names, midi_backend_problem

    problem = midi_backend_problem()
    if problem is not None:
        return [f"MIDI backend unavailable: {problem}"]
    return input_port_names() or ["(none)"]


def hid_devices() -> list[str]:
    try:
        import hid

        found = hid.enumerate()
    except ImportError as exc:
        return [f"HID backend unavailable: {exc} (the PyPI package is 'hidapi')"]
    except Exception as exc:  # noqa: BLE001
        return [f"HID backend unavailable: {exc}"]
    lines = []
    for d in found:
        name = " ".join(str(d.get(k) or "") for k in ("manufacturer_string", "product_string")).strip()
        path = d.get("path") or b""
        path = path.decode("utf-8", "replace") if isinstance(path, bytes) else str(path)
        lines.append(f"{d.get('vendor_id', 0):04X}:{d.get('product_id', 0):04X}  {name or '(unnamed)'}"
                     + (f"  (hid://{path})" if path else ""))
    return lines or ["(none)"]


def can_channels(interfaces: list[str] | None) -> list[str]:
    try:
        import can
    except ImportError as exc:
        return [f"CAN backend unavailable: {exc}"]
    logger = logging.getLogger("can")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        configs = can.detect_available_configs(interfaces=interfaces)
    except Exception as exc:  # noqa: BLE001
        return [f"CAN probe failed: {exc}"]
    finally:
        logger.setLevel(level)
    # python-can's virtual bus "detects" a made-up channel: any name will do, so say that instead
    lines = [f"{c.get('interface')}/{c.get('channel')}" for c in configs if c.get("interface") != "virtual"]
    configured = configured_can_channel()
    if configured is not None:
        lines.insert(0, f"{configured}  (python-can's configuration: can.ini, ~/.canrc or CAN_INTERFACE/CAN_CHANNEL)")
    if interfaces is None or "virtual" in interfaces:
        lines.append("virtual/ANY-NAME  (python-can's in-process virtual bus)")
    return lines or ["(none)"]


def configured_can_channel() -> str | None:
    """The INTERFACE/CHANNEL python-can's own configuration names, if any."""
    import can

    try:
        config = can.util.load_config()
    except can.CanInterfaceNotImplementedError:  # nothing configured
        return None
    except Exception as exc:  # noqa: BLE001 - a broken configuration file
        return f"(python-can's configuration cannot be read: {exc})"
    if not config.get("interface") or config.get("channel") is None:
        return None
    return f"{config['interface']}/{config['channel']}"


def format_event(event: ControlEvent, start: float) -> str:
    """One line per event: time since start, control, value, raw and kind."""
    extra = ""
    if event.kind == "button":
        extra = "down" if event.pressed else "up"
    elif event.kind == "status":
        extra = "status"
    return f"{event.time - start:9.3f}  {event.control:<14} {event.value:8.4f}  raw={event.raw:<7} {extra}".rstrip()


def replay_log(path: str, dbc: str | None = None) -> int:
    """Print the events a log decodes to (a faces raw log, or a python-can log through `dbc`),
    as the monitor printed them live."""
    from devices.replay import replay_file

    replayed = replay_file(path, dbc=dbc)
    print(f"replaying {path}: {replayed.source}")
    for event in replayed.events:
        print(format_event(event, replayed.start))
    if replayed.skipped:
        lines = count(len(replayed.skipped), "line")
        print(f"{path}: passed over {lines} that could not be read (the first: {replayed.skipped[0]})",
              file=sys.stderr)
    if not replayed.events and replayed.source.startswith("CAN log"):
        print(f"0 events: no frame in {path} is one the DBC describes; name the box's DBC with --dbc FILE",
              file=sys.stderr)
    else:
        print(count(len(replayed.events), "event"), file=sys.stderr)
    return 0


def monitor(urls: list[str], seconds: float | None) -> int:
    """Print the events of one or more devices until `seconds` pass (or Ctrl-C).

    With several devices each line also names its device, so a puppeteer can check a whole
    rig (tablet, faders, slider box) at once. When every device is a simulator and no time
    is given, the monitor ends once every scenario has been played and its last events
    have arrived (a looping scenario plays until Ctrl-C).
    """
    from devices import open_device
    from sim.simulator import simulator_of

    if seconds is not None and seconds <= 0:
        raise UserError("--seconds must be positive")
    start = time.monotonic()
    deadline = None if seconds is None else start + seconds
    printed = 0
    with contextlib.ExitStack() as stack:
        devices = [stack.enter_context(open_device(url)) for url in urls]
        simulators = [simulator_of(d) for d in devices]
        until_played = seconds is None and all(s is not None for s in simulators)
        prefix = len(devices) > 1
        try:
            what = ", ".join(d.name for d in devices)
            until = (f" for {seconds:g} s" if seconds else
                     " until the scenario ends (Ctrl-C stops)" if until_played else " (Ctrl-C stops)")
            print(f"monitoring {what}{until}", flush=True)
            for device in devices:
                if device.describe():
                    print(f"# {device.describe()}", flush=True)
                simulator = simulator_of(device)
                if simulator is not None:
                    unplayed = simulator.scenario.unplayed(simulator.playable)
                    if unplayed:
                        print(f"# {device.name}: the scenario's {', '.join(unplayed)} are not on this "
                              "device, so they are not played (another profile?)", flush=True)
            last_event = time.monotonic()
            shown: dict[str, dict[str, int]] = {}
            next_drops = time.monotonic() + DROPS_INTERVAL
            while deadline is None or time.monotonic() < deadline:
                if time.monotonic() >= next_drops:
                    next_drops = time.monotonic() + DROPS_INTERVAL
                    show_dropped(devices, shown)
                # in time order across devices, in arrival order within each
                batch = list(heapq.merge(*(d.poll() for d in devices), key=lambda e: e.time))
                if batch:
                    last_event = time.monotonic()
                else:
                    if (until_played and all(s.finished.is_set() for s in simulators)
                            and time.monotonic() - last_event > SETTLE):
                        break
                    time.sleep(0.005)
                for event in batch:
                    line = format_event(event, start)
                    print(f"{line}  [{event.device}]" if prefix else line, flush=True)
                    printed += 1
        except KeyboardInterrupt:  # Ctrl-C is how a live monitor is stopped: not an error
            print("", file=sys.stderr)
        except BrokenPipeError:  # the output was piped into `head` or similar: stop quietly
            with contextlib.suppress(OSError):
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
    print(count(printed, "event"), file=sys.stderr)
    show_dropped(devices, {}, final=True)
    return 0


def show_dropped(devices: list, shown: dict[str, dict[str, int]], *, final: bool = False) -> None:
    """On stderr, what each device lost (`Device.dropped`): when it has grown since it was last
    shown, and at the end for every device that lost anything."""
    from devices.base import format_dropped

    for device in devices:
        dropped = device.dropped
        if dropped and (final or dropped != shown.get(device.name)):
            shown[device.name] = dropped
            print(f"# {device.name}: dropped {format_dropped(dropped)}", file=sys.stderr, flush=True)
