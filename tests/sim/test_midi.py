"""MIDI: decoding (running status, 14-bit CC, NRPN, pitch bend, Mackie), the simulator, the device."""
from __future__ import annotations

import time

import mido
import pytest
from hypothesis import given, settings, strategies as st

from devices import open_device
from devices.midi import midi_backend_problem
from devices.midi_messages import MidiDecoder, RunningStatusFramer, pitch_value, with_running_status
from devices.midi_profiles import load_midi_profile
from devices.rawlog import replay
from rig.cli import main
from faces_base.errors import UserError
from sim.midi import midi_wire
from sim.scenario import load_scenario, parse_scenario

from device_support import collect_until, essence, played, replayed_on_its_own, until_quiet, wait_for

from repo import ROOT
SCENARIOS = ROOT / "sim" / "scenarios"


def assert_follows(events, control, values, fourteen):
    """`control`'s decoded values are `values` in order; for a 14-bit control, anything more
    is an MSB sent ahead of its LSB (MIDI 1.0: an MSB alone sets the LSB to 0)."""
    j = 0
    for e in (e for e in events if e.control == control):
        if j < len(values) and abs(e.value - values[j]) < 1e-12:
            j += 1
        else:
            assert fourteen and e.raw & 0x7F == 0, (control, e.raw, j)
    assert j == len(values), (control, j, len(values))


def expected_values(scenario, profile, rate=100.0):
    """Per event control: (the scenario's values quantised to the wire's resolution, repeats
    removed; whether the control is 14-bit)."""
    out: dict[str, tuple[list[float], bool]] = {}
    for name, control in profile.controls.items():
        if name not in scenario.curves or control.type in ("note", "touch"):
            continue
        fourteen = control.type in ("nrpn", "fader") or control.number in profile.cc14.get(control.channel, ())
        steps = 16383 if fourteen else 127
        seq: list[float] = []
        for sample in scenario.sample(rate):
            q = round(min(max(sample.values[name], 0.0), 1.0) * steps) / steps
            if not seq or seq[-1] != q:
                seq.append(q)
        out[control.event_control()] = (seq, fourteen)
    return out


# -- the decoder ----------------------------------------------------------------------

def test_running_status_is_expanded():
    dec = MidiDecoder()
    events = dec.feed(bytes([0xB0, 7, 100, 8, 50, 0x90, 60, 100, 60, 0]), time=1.0)
    assert essence(events) == [
        ("cc:1:7", 100, 100 / 127, "axis", None),
        ("cc:1:8", 50, 50 / 127, "axis", None),
        ("note:1:60", 100, 1.0, "button", True),
        ("note:1:60", 0, 0.0, "button", False),
    ]


def test_running_status_of_two_byte_messages_program_change_and_channel_pressure():
    framer = RunningStatusFramer()
    assert framer.feed(bytes([0xC0, 5, 6, 7])) == [bytes([0xC0, 5]), bytes([0xC0, 6]), bytes([0xC0, 7])]
    assert framer.feed(bytes([0xD2, 10, 20])) == [bytes([0xD2, 10]), bytes([0xD2, 20])]
    dec = MidiDecoder()
    # a program change run, a pressure run split across chunks, then a three-byte run again
    events = dec.feed(bytes([0xC0, 1, 2, 3, 0xD1, 40]), time=1.0) + dec.feed(bytes([41, 42, 0xB0, 7, 9, 8, 10]), 1.0)
    assert [(e.control, e.raw) for e in events] == [
        ("program:1", 1), ("program:1", 2), ("program:1", 3),
        ("aftertouch:2", 40), ("aftertouch:2", 41), ("aftertouch:2", 42), ("cc:1:7", 9), ("cc:1:8", 10)]
    assert dec.take_dropped() == {}


def test_the_framer_counts_the_bytes_it_throws_away():
    framer = RunningStatusFramer()
    assert framer.feed(bytes([5, 6, 0xF4, 0xB0, 7, 0x90, 60, 100])) == [bytes([0x90, 60, 100])]
    # two data bytes with no status, an undefined status, and a control change cut short
    assert framer.take_dropped() == 5 and framer.take_dropped() == 0


def test_realtime_bytes_inside_a_message_do_not_break_it():
    dec = MidiDecoder()
    events = dec.feed(bytes([0xB0, 7, 0xF8, 100, 0xFE, 9, 0xF8, 10]), time=1.0)
    assert [(e.control, e.raw) for e in events] == [("cc:1:7", 100), ("cc:1:9", 10)]


def test_system_common_cancels_running_status():
    framer = RunningStatusFramer()
    assert framer.feed(bytes([0x90, 60, 1, 0xF3, 5, 61, 2])) == [bytes([0x90, 60, 1]), bytes([0xF3, 5])]


def test_14_bit_cc_pairs_combine_per_profile():
    dec = MidiDecoder(profile="cc14")
    ev = dec.feed(bytes([0xB0, 1, 0x40, 0xB0, 33, 0x05]), time=0.0)
    assert [(e.control, e.raw) for e in ev] == [("cc:1:1", 0x40 << 7), ("cc:1:1", (0x40 << 7) | 5)]
    assert ev[-1].value == pytest.approx(((0x40 << 7) | 5) / 16383)
    # a fine change alone: the LSB refines the last MSB
    ev = dec.feed(bytes([0xB0, 33, 0x7F]), time=0.0)
    assert ev[0].raw == (0x40 << 7) | 0x7F
    # CC 9 is not paired in this profile: plain 7-bit
    assert essence(dec.feed(bytes([0xB0, 9, 64]), time=0.0)) == [("cc:1:9", 64, 64 / 127, "axis", None)]
    # the generic profile pairs nothing: CC 33 is a control of its own
    assert [e.control for e in MidiDecoder().feed(bytes([0xB0, 1, 1, 33, 2]))] == ["cc:1:1", "cc:1:33"]


def test_nrpn_assembles_parameter_and_14_bit_data():
    dec = MidiDecoder()
    ev = dec.feed(bytes([0xB2, 99, 0x01, 98, 0x02, 6, 0x7F, 38, 0x7F]), time=0.0)
    assert [(e.control, e.raw) for e in ev] == [("nrpn:3:0x0102", 0x7F << 7), ("nrpn:3:0x0102", 16383)]
    assert ev[-1].value == 1.0
    # RPN 0x0000 (pitch bend range), then the null RPN deselects: CC 6 is a plain CC again
    ev = dec.feed(bytes([0xB2, 101, 0, 100, 0, 6, 2, 101, 127, 100, 127, 6, 5]), time=0.0)
    assert [(e.control, e.raw) for e in ev] == [("rpn:3:0x0000", 2 << 7), ("cc:3:6", 5)]


def test_pitch_bend_centre_is_zero_and_ends_are_one():
    assert pitch_value(8192) == 0.0
    assert pitch_value(0) == -1.0
    assert pitch_value(16383) == 1.0
    dec = MidiDecoder()
    ev = dec.feed(bytes([0xE4, 0x00, 0x40]), time=0.0)
    assert essence(ev) == [("pitchbend:5", 8192, 0.0, "axis", None)]


def test_mackie_faders_and_touch_notes():
    dec = MidiDecoder(profile="mackie")
    ev = dec.feed(bytes([0x90, 104, 127, 0xE0, 0x7F, 0x7F, 0xE7, 0, 0x40, 0x90, 104, 0, 0x90, 111, 127]), time=0.0)
    assert essence(ev) == [
        ("fader:1:touch", 127, 1.0, "button", True),
        ("fader:1", 16383, 1.0, "axis", None),
        ("fader:8", 8192, 8192 / 16383, "axis", None),
        ("fader:1:touch", 0, 0.0, "button", False),
        ("fader:8:touch", 127, 1.0, "button", True),
    ]


def test_note_off_message_releases():
    ev = MidiDecoder().feed(bytes([0x99, 36, 90, 0x89, 36, 64]), time=0.0)
    assert [(e.control, e.pressed) for e in ev] == [("note:10:36", True), ("note:10:36", False)]


def test_unknown_profile_lists_known_ones():
    with pytest.raises(UserError, match="known profiles: cc14, generic, mackie, nrpn"):
        load_midi_profile("nope")


good_messages = st.sampled_from([
    bytes([0x90, 60, 100]), bytes([0x80, 61, 0]), bytes([0xE3, 0x11, 0x22]), bytes([0xB5, 20, 99]),
    bytes([0xC1, 5]), bytes([0xD2, 7]),
])


@settings(max_examples=150, deadline=None)
@given(noise=st.binary(max_size=64), good=st.lists(good_messages, min_size=1, max_size=5))
def test_noise_never_raises_and_good_messages_after_it_decode(noise, good):
    dec = MidiDecoder()
    dec.feed(noise, time=0.0)  # whatever the noise decodes to, nothing escapes
    after = dec.feed(b"".join(good), time=0.0)
    assert essence(after) == essence(MidiDecoder().feed(b"".join(good), time=0.0))


@settings(max_examples=60, deadline=None)
@given(data=st.binary(max_size=200), cuts=st.lists(st.integers(0, 200), max_size=10))
def test_any_chunking_decodes_the_same(data, cuts):
    whole = MidiDecoder(profile="cc14").feed(data, time=0.0)
    dec = MidiDecoder(profile="cc14")
    pieces, last = [], 0
    for cut in sorted(set(c for c in cuts if c <= len(data))):
        pieces.append(data[last:cut])
        last = cut
    pieces.append(data[last:])
    chunked = [e for piece in pieces for e in dec.feed(piece, time=0.0)]
    assert essence(chunked) == essence(whole)


# -- the simulator, offline -------------------------------------------------------------

@pytest.mark.parametrize("profile_name", ["generic", "cc14", "nrpn", "mackie"])
def test_simulated_bytes_decode_to_the_scenario(profile_name):
    scenario = load_scenario(SCENARIOS / f"midi_{'mackie' if profile_name == 'mackie' else 'sliders'}.scn")
    profile = load_midi_profile(profile_name)
    dec = MidiDecoder(profile=profile)
    stream = list(midi_wire(scenario, profile))
    events = [e for _, data in stream for e in dec.feed(data, time=0.0)]
    for control, (values, fourteen) in expected_values(scenario, profile).items():
        assert_follows(events, control, values, fourteen)


def test_simulator_uses_running_status():
    scenario = parse_scenario("curve slider:1 linear 0:0 1:1\ncurve slider:2 linear 0:1 1:0\n")
    stream = list(midi_wire(scenario, load_midi_profile("generic"), rate=10))
    assert stream[1][1] == bytes([0xB0, 1, 13, 2, 114])  # one status byte for two controllers
    assert with_running_status([bytes([0x90, 1, 2]), bytes([0xF8]), bytes([0x90, 3, 4])]) == bytes(
        [0x90, 1, 2, 0xF8, 3, 4])


# -- the simulated device, end to end ----------------------------------------------------

@pytest.mark.parametrize("profile_name", ["generic", "cc14", "mackie"])
def test_sim_device_events_follow_the_scenario(profile_name):
    name = "midi_mackie.scn" if profile_name == "mackie" else "midi_sliders.scn"
    scenario = load_scenario(SCENARIOS / name)
    profile = load_midi_profile(profile_name)
    with open_device(f"sim+midi://?scenario={SCENARIOS / name}&profile={profile_name}") as device:
        events = played(device)
    assert events[0].control == "connection" and events[0].value == 1.0
    for control, (values, fourteen) in expected_values(scenario, profile).items():
        assert_follows(events, control, values, fourteen)
    buttons = [(e.control, e.pressed) for e in events if e.kind == "button"]
    expected_buttons = [(profile.controls[b.control].event_control(), b.pressed) for b in scenario.buttons
                        if b.control in profile.controls]
    assert buttons == expected_buttons
    times = [e.time for e in events if e.kind != "status"]
    assert times == sorted(times)


def test_sim_device_rides_through_faults_and_replays_from_its_raw_log(tmp_path, capsys):
    log = tmp_path / "surface.log"
    path = SCENARIOS / "midi_faults.scn"
    scenario = load_scenario(path)
    url = f"sim+midi://?scenario={path}&profile=cc14&log={log}"
    with open_device(url) as device:
        events = played(device)
        assert "profile cc14" in device.describe()
    status = [e.value for e in events if e.kind == "status"]
    assert status == [1.0, 0.0, 1.0]  # connected, unplugged, plugged back
    back = max(i for i, e in enumerate(events) if e.kind == "status")
    assert {e.control for e in events[back + 1:back + 5]} == {"cc:1:1", "cc:1:2"}  # the state, at once
    end = scenario.values(scenario.duration)
    for n in (1, 2):
        last = [e for e in events if e.control == f"cc:1:{n}"][-1]
        assert last.value == pytest.approx(end[f"slider:{n}"], abs=1 / 16383)
    assert replay(log, MidiDecoder(url, "cc14"), status=True) == events  # times included: kept bit for bit
    # the log names its device and notes what decoding needs, so it replays on its own
    assert replayed_on_its_own(log) == events
    assert main(["devices", "--replay", str(log)]) == 0
    assert f"{len(events)} events" in capsys.readouterr().err


def test_midi_url_without_a_midi_system_says_so():
    problem = midi_backend_problem()
    if problem is None:
        pytest.skip("a MIDI system exists here; the refusal is not reachable")
    with pytest.raises(UserError, match="no MIDI system|not installed"):
        open_device("midi://nanoKONTROL2")


def test_real_virtual_port_round_trip():
    problem = midi_backend_problem()
    if problem is not None:
        pytest.skip(f"no virtual MIDI ports: {problem}")
    with mido.open_output("faces-rig test", virtual=True) as out:
        wait_for(lambda: any("faces-rig test" in name for name in mido.get_input_names()),
                 "the virtual port to be listed")
        with open_device("midi://faces-rig test?profile=cc14") as device:
            time.sleep(0.2)
            out.send(mido.Message("control_change", control=1, value=64))
            out.send(mido.Message("control_change", control=33, value=1))
            out.send(mido.Message("pitchwheel", channel=2, pitch=0))
            events = collect_until(device, lambda ev: len([e for e in ev if e.kind != "status"]) >= 3,
                                   "three messages through the virtual port")
            events = [e for e in events if e.kind != "status"]
    assert [(e.control, e.raw) for e in events] == [("cc:1:1", 64 << 7), ("cc:1:1", (64 << 7) | 1),
                                                    ("pitchbend:3", 8192)]


def test_a_profile_file_of_your_own(tmp_path):
    mine = tmp_path / "my_surface.toml"
    mine.write_text('description = "two knobs"\ncc14 = { "2" = [10] }\nnrpn = false\n'
                    '[controls]\n"slider:1" = { type = "cc", channel = 2, number = 10 }\n')
    profile = load_midi_profile(str(mine))
    assert (profile.name, profile.cc14, profile.nrpn) == ("my_surface", {2: frozenset({10})}, False)
    ev = MidiDecoder(profile=profile).feed(bytes([0xB1, 10, 1, 42, 2, 0xB1, 99, 5]), time=0.0)
    assert [(e.control, e.raw) for e in ev] == [("cc:2:10", 128), ("cc:2:10", 130), ("cc:2:99", 5)]


@pytest.mark.parametrize("text,message", [
    ("cc14 = [1]", "cc14 must map"),
    ('cc14 = { "17" = [1] }', "channel 1-16"),
    ('[controls]\n"slider:1" = { type = "knob", channel = 1 }', "control 'slider:1'"),
    ('[controls]\n"slider:1" = 5', "control 'slider:1'"),
    ("description = ", "not valid TOML"),
])
def test_bad_profile_files_name_the_file(tmp_path, text, message):
    bad = tmp_path / "bad.toml"
    bad.write_text(text + "\n")
    with pytest.raises(UserError, match=message) as err:
        load_midi_profile(str(bad))
    assert "bad.toml" in str(err.value)


def test_live_driver_path_with_the_port_standing_in(monkeypatch):
    """midi://NAME through the live open path (port lookup by part of its name), mido's
    system ports replaced by a simulated surface."""
    from sim.midi import SimulatedMidiInput, SimulatedSurface

    scenario = load_scenario(SCENARIOS / "midi_sliders.scn")
    surface = SimulatedSurface(scenario, load_midi_profile("generic"))
    names = ["Midi Through:Midi Through Port-0 14:0", "nanoKONTROL2:nanoKONTROL2 MIDI 1 20:0"]
    opened = []

    def open_input(name, callback=None):
        opened.append(name)
        return SimulatedMidiInput(surface, callback=callback)

    monkeypatch.setattr(mido, "get_input_names", lambda: list(names))
    monkeypatch.setattr(mido, "open_input", open_input)
    try:
        with open_device("midi://nanokontrol2") as device:
            events = collect_until(device, lambda _: surface.finished.is_set(), "the surface to finish")
            events += until_quiet(device)
    finally:
        surface.close()
    assert opened == ["nanoKONTROL2:nanoKONTROL2 MIDI 1 20:0"]
    assert [e.value for e in events if e.control == "cc:1:1"][-1] == 1.0
    with pytest.raises(UserError, match="no MIDI input port matches 'Launchpad'"):
        open_device("midi://Launchpad")


def test_live_port_that_vanishes_is_reopened_when_it_returns(monkeypatch):
    from devices.midi import MidiDevice
    from sim.midi import SimulatedMidiInput, SimulatedSurface

    scenario = parse_scenario("duration 3\ncurve slider:1 linear 0:0 3:1\n")
    surface = SimulatedSurface(scenario, load_midi_profile("generic"))
    names = ["nanoKONTROL2:nanoKONTROL2 MIDI 1 20:0"]
    monkeypatch.setattr(MidiDevice, "presence_interval", 0.05)
    monkeypatch.setattr(mido, "get_input_names", lambda: list(names))
    monkeypatch.setattr(mido, "open_input", lambda name, callback=None: SimulatedMidiInput(surface, callback))
    try:
        with open_device("midi://nanoKONTROL2") as device:
            events = collect_until(device, lambda ev: any(e.control == "cc:1:1" for e in ev), "the first fader move")
            names.clear()                      # unplugged: the port leaves the system's list
            events += collect_until(device, lambda ev: any(e.kind == "status" for e in ev), "the port to go")
            names.append("nanoKONTROL2:nanoKONTROL2 MIDI 1 24:0")  # back, under a new port number
            events += collect_until(device, lambda ev: any(e.kind == "status" for e in ev)
                                    and ev[-1].kind != "status", "the port to return and speak")
    finally:
        surface.close()
    assert [e.value for e in events if e.kind == "status"] == [1.0, 0.0, 1.0]
    back = max(i for i, e in enumerate(events) if e.kind == "status")
    assert events[back + 1].control == "cc:1:1"  # the surface's state, first thing after reopening


def test_the_port_check_tells_a_vanished_midi_system_from_a_fault(monkeypatch):
    from devices.midi import MidiDevice
    from sim.midi import SimulatedMidiInput, SimulatedSurface

    scenario = parse_scenario("duration 3\ncurve slider:1 linear 0:0 3:1\n")
    surface = SimulatedSurface(scenario, load_midi_profile("generic"))
    listing = {"fault": None}

    def names():
        if listing["fault"] is not None:
            raise listing["fault"]
        return ["nanoKONTROL2:nanoKONTROL2 MIDI 1 20:0"]

    monkeypatch.setattr(MidiDevice, "presence_interval", 0.02)
    monkeypatch.setattr(mido, "get_input_names", names)
    monkeypatch.setattr(mido, "open_input", lambda name, callback=None: SimulatedMidiInput(surface, callback))
    try:
        with open_device("midi://nanoKONTROL2") as device:
            collect_until(device, lambda ev: any(e.control == "cc:1:1" for e in ev), "the first fader move")
            listing["fault"] = KeyError("a bug in listing the ports")  # not the port going: counted
            wait_for(lambda: device.dropped.get("read errors", 0) >= 1, "the fault to be counted")
            assert device.connected
            listing["fault"] = OSError("the MIDI system has gone")  # the system gone: the port with it
            events = collect_until(device, lambda ev: any(e.kind == "status" for e in ev), "the port to go")
    finally:
        surface.close()
    assert [e.value for e in events if e.kind == "status"] == [0.0]


@settings(max_examples=60, deadline=None)
@given(profile_name=st.sampled_from(["generic", "cc14", "nrpn", "mackie"]),
       moves=st.lists(st.tuples(st.integers(0, 7), st.floats(0.0, 1.0)), min_size=1, max_size=20))
def test_what_the_simulator_encodes_the_decoder_reads_back(profile_name, moves):
    from devices.midi_messages import encode

    profile = load_midi_profile(profile_name)
    axes = [c for c in profile.controls.values() if c.type not in ("note", "touch")]
    decoder = MidiDecoder(profile=profile)
    stream = bytearray()
    for index, value in moves:
        control = axes[index % len(axes)]
        messages = encode(profile, control, value)
        stream += b"".join(messages)
        fourteen = control.type in ("nrpn", "fader") or control.number in profile.cc14.get(control.channel, ())
        steps = 16383 if fourteen else 127
        events = decoder.feed(with_running_status(messages), time=0.0)
        assert events[-1].control == control.event_control()
        assert events[-1].value == pytest.approx(round(value * steps) / steps, abs=1e-12)
    assert essence(MidiDecoder(profile=profile).feed(bytes(stream), time=0.0)) == essence(
        MidiDecoder(profile=profile).feed(with_running_status(
            [m for i, v in moves for m in encode(profile, axes[i % len(axes)], v)]), time=0.0))


def test_a_simulated_surface_held_back_past_a_whole_pull_still_pulls_the_cable():
    """The surface's thread looking at its cable only after the pull is over (a loaded
    machine) still takes the connected ports' cable out."""
    import queue

    from sim.midi import SimulatedSurface

    surface = SimulatedSurface(parse_scenario("duration 1\nfault unplug 0.3 0.4\n"), load_midi_profile("generic"))
    wire: queue.Queue = queue.Queue()
    surface._wires.append(wire)
    surface._watch_cable(0.2)
    assert wire.empty()
    surface._watch_cable(0.5)      # the pull went by between two looks
    assert wire.get_nowait() is None and wire.empty()
    surface._watch_cable(0.6)
    assert wire.empty()
