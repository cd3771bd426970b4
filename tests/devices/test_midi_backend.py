"""Real MIDI out of the box: python-rtmidi is a dependency, so mido's port backend loads.
This machine may have no ALSA sequencer: then listing ports fails with the MIDI system's
own error, which the driver turns into one clear line (never 'not installed')."""
from __future__ import annotations

import importlib

import mido
import pytest

from devices.midi import midi_backend_problem, midi_system_errors
from devices.registry import open_device
from faces_base.errors import UserError


def test_the_rtmidi_backend_is_installed_and_loads():
    rtmidi = importlib.import_module("rtmidi")               # python-rtmidi itself
    backend = mido.Backend("mido.backends.rtmidi", load=True)
    assert backend.loaded and backend.module.__name__ == "mido.backends.rtmidi"
    assert mido.backend.name == "mido.backends.rtmidi"         # the one the driver uses
    assert rtmidi.RtMidiError in midi_system_errors()           # its errors are known to the driver


def test_ports_are_listed_or_the_missing_midi_system_is_said_plainly():
    try:
        names = mido.get_output_names()
    except midi_system_errors() as exc:
        problem = midi_backend_problem()
        assert problem is not None and problem.startswith("no MIDI system is available"), problem
        assert " ".join(str(exc).split()) in problem
        with pytest.raises(UserError, match=r"^cannot open midi://nanoKONTROL2: no MIDI system is available"):
            open_device("midi://nanoKONTROL2")
    else:
        assert isinstance(names, list)
        assert midi_backend_problem() is None
