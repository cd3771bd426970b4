"""Live MIDI input ports read as control events (mido ports; python-rtmidi underneath).

``midi://PORT-NAME?profile=generic&log=FILE`` opens the input port whose name is, or
uniquely contains, PORT-NAME. The bytes of each message go through `MidiDecoder`
(devices.midi_messages), the very path a raw log is replayed through.
Live MIDI carries no timestamps: events are stamped with time.monotonic() on arrival.
"""
from __future__ import annotations

import contextlib
import logging
import os
import time as _time
from collections.abc import Callable, Iterator

import mido

from devices.base import ControlEvent, TransportLost, close_quietly
from devices.errors import DeviceOpenError
from devices.midi_messages import MidiDecoder
from devices.midi_profiles import MidiProfile, load_midi_profile
from devices.push import PushDevice
from devices.url import DeviceURL
from faces_base.errors import UserError

log = logging.getLogger(__name__)

MessageCallback = Callable[[mido.Message], None]
#: opens a mido input port that calls the callback with each message
PortOpener = Callable[[MessageCallback], mido.ports.BaseInput]
#: True while the port is still there (a MIDI port gives no notice when unplugged)
PortPresence = Callable[[], bool]
#: opens the mido output port of the same surface (motorised faders, LEDs)
OutputOpener = Callable[[], mido.ports.BaseOutput]


class MidiDevice(PushDevice):
    """A MIDI input port read as control events.

    The port's messages arrive on the backend's callback (python-rtmidi's thread, or the
    simulated port's), are stamped with time.monotonic() there and their bytes decoded
    with `MidiDecoder.feed` (the very path a raw log is replayed through) straight into
    the device's queue (devices.push). The reader thread checks that the port is still
    there (a MIDI port gives no notice when it is unplugged).
    """

    presence_interval = 1.0  # seconds between checks that the port still exists

    def __init__(self, url: str, open_port: PortOpener, is_present: PortPresence, *,
                 profile: MidiProfile | None = None, raw_log: str | None = None,
                 open_output: OutputOpener | None = None):
        super().__init__(url, raw_log=raw_log)
        self.decoder = MidiDecoder(self.name, profile)
        self._open_port = open_port
        self._is_present = is_present
        self._port: mido.ports.BaseInput | None = None
        self._open_output = open_output
        self._output: mido.ports.BaseOutput | None = None
        self._output_failed = False
        self._next_check = 0.0

    def describe(self) -> str:
        port = self._port.name if self._port is not None else "(not open)"
        profile = self.decoder.profile
        return f"MIDI input {port!r}; profile {profile.name}: {profile.description}"

    def _message_arrived(self, message: mido.Message) -> None:
        self._arrived(bytes(message.bytes()), _time.monotonic())

    def _open(self) -> None:
        self.decoder.reset()
        self._port = self._open_port(self._message_arrived)
        self._note_raw("profile", self.decoder.profile.name)
        self._next_check = _time.monotonic() + self.presence_interval

    def _read(self, timeout: float) -> list[ControlEvent]:
        # not under the arrival lock: listing the ports may take a while, the messages go on
        now = _time.monotonic()
        if now >= self._next_check:
            self._next_check = now + self.presence_interval
            if not self._is_present():
                raise TransportLost(f"{self.name}: MIDI port has gone")
        self._stop.wait(timeout)
        return []

    def send(self, messages: list[bytes]) -> bool:
        """Send whole MIDI messages to the surface (fader positions, LEDs); False when it cannot
        take them (no output port, the device closed, the port gone: said once in the log)."""
        if self.closed or self._open_output is None or self._output_failed:
            return False
        try:
            if self._output is None:
                self._output = self._open_output()
            for message in messages:
                self._output.send(mido.Message.from_bytes(list(message)))
        except (UserError, *midi_system_errors()) as exc:
            self._output_failed = True
            log.warning("%s: cannot send to the surface (%s): its faders and LEDs no longer follow", self.name, exc)
            return False
        return True

    def _close(self) -> None:
        port, self._port = self._port, None
        close_quietly(port)
        output, self._output = self._output, None
        close_quietly(output)


@contextlib.contextmanager
def _quiet_native_stderr() -> Iterator[None]:
    """Hold back what the native MIDI library prints on stderr (ALSA's "cannot open
    /dev/snd/seq") while probing: the probe's result is reported as one clear line instead."""
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def midi_system_errors() -> tuple[type[Exception], ...]:
    """What the MIDI system raises when it is missing or a port has gone: OS errors, and
    python-rtmidi's own (RtMidiError; its SystemError is a RuntimeError in some versions)."""
    errors: tuple[type[Exception], ...] = (OSError, RuntimeError, SystemError)
    try:
        import rtmidi  # the backend mido uses by default
    except ImportError:
        return errors
    own = getattr(rtmidi, "RtMidiError", None)
    return errors + (own,) if isinstance(own, type) and issubclass(own, Exception) else errors


def midi_backend_problem() -> str | None:
    """Why live MIDI cannot work here (no python-rtmidi, no MIDI system), or None."""
    try:
        with _quiet_native_stderr():
            mido.get_input_names()
    except ImportError as exc:
        return f"the MIDI backend is not installed (pip install python-rtmidi): {exc}"
    except midi_system_errors() as exc:
        hint = ""
        if "ALSA" in str(exc) and not os.path.exists("/dev/snd/seq"):
            hint = "; /dev/snd/seq is missing: load the snd-seq kernel module or give the container /dev/snd"
        return f"no MIDI system is available ({' '.join(str(exc).split())}){hint}"
    return None


def input_port_names() -> list[str]:
    """The MIDI input ports of this machine (the MIDI system must be there: `midi_backend_problem`)."""
    with _quiet_native_stderr():
        return list(mido.get_input_names())


def find_port(name: str, names: list[str]) -> str | None:
    """The input port called `name`, or the one port whose name contains it.

    System port names carry client:port numbers that change between sessions
    (``nanoKONTROL2:nanoKONTROL2 MIDI 1 20:0``), so a unique part is enough.
    """
    if name in names:
        return name
    matches = [n for n in names if name.lower() in n.lower()]
    return matches[0] if len(matches) == 1 else None


def decoder_for(url: DeviceURL, notes: dict[str, str] | None = None) -> MidiDecoder:
    """The decoder a raw log of this MIDI device replays through (profile from the URL or the log)."""
    notes = notes or {}
    return MidiDecoder(url.text, load_midi_profile(url.get_str("profile") or notes.get("profile") or "generic"))


def open_url(url: DeviceURL) -> MidiDevice:
    """``midi://PORT-NAME?profile=generic&log=FILE``: a live MIDI input port."""
    url.check_options(["profile", "log"])
    profile = load_midi_profile(url.get_str("profile", "generic"))
    problem = midi_backend_problem()
    if problem is not None:
        raise UserError(f"cannot open {url.text}: {problem}")
    wanted = url.target.strip()
    if not wanted:
        raise UserError(f"device URL {url.text!r}: name the MIDI input port, e.g. midi://nanoKONTROL2; "
                        f"ports here: {', '.join(input_port_names()) or 'none'}")

    def resolve() -> str:
        names = input_port_names()
        port = find_port(wanted, names)
        if port is None:
            raise DeviceOpenError(url.text, f"no MIDI input port matches {wanted!r} (ports here: "
                                  f"{', '.join(names) or 'none'})",
                                  "check that the surface is plugged in and switched on")
        return port

    def open_port(callback: MessageCallback) -> mido.ports.BaseInput:
        return mido.open_input(resolve(), callback=callback)

    def is_present() -> bool:
        try:
            return find_port(wanted, input_port_names()) is not None
        except midi_system_errors() as exc:  # the MIDI system itself has gone: so has the port
            log.warning("%s: cannot list the MIDI ports (%s): taking the port as gone", url.text, exc)
            return False

    def open_output() -> mido.ports.BaseOutput:
        with _quiet_native_stderr():
            names = list(mido.get_output_names())
        port = find_port(wanted, names)
        if port is None:
            raise UserError(f"{url.text}: no MIDI output port matches {wanted!r} (ports here: "
                            f"{', '.join(names) or 'none'})")
        return mido.open_output(port)

    return MidiDevice(url.text, open_port, is_present, profile=profile, raw_log=url.get_str("log"),
                      open_output=open_output)
