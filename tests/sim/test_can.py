"""CAN: the slider-box DBC, frame decoding, the simulated box on the virtual bus, logs and replay."""
from __future__ import annotations

import time

import can
import pytest
from hypothesis import given, settings, strategies as st

from devices import open_device
from devices.can import (DEFAULT_DBC, CanDecoder, MalformedFrame, control_name, decode_frame, load_dbc,
                         replay_log)
from faces_base.errors import UserError
from sim.can import box_frames, cycle_rate, raw_for
from sim.scenario import load_scenario, parse_scenario

from device_support import can_faults_pulled_longer, essence, played

from repo import ROOT
SCENARIOS = ROOT / "sim" / "scenarios"
DB = load_dbc(DEFAULT_DBC)
NODE_TIMEOUT = 0.8


def frame(arbitration_id, data, **kw):
    return can.Message(arbitration_id=arbitration_id, is_extended_id=False, data=bytes(data), timestamp=5.0, **kw)


def test_sliderbox_dbc_describes_eight_sliders_and_eight_buttons_at_100_hz():
    assert DB.controls == [f"slider:{n}" for n in range(1, 9)] + [f"button:{n}" for n in range(1, 9)]
    assert cycle_rate(DB) == 100.0
    assert [f["can_id"] for f in DB.filters()] == [0x100, 0x101, 0x102]
    assert all(f["can_mask"] == 0x7FF and not f["extended"] for f in DB.filters())


def test_signal_names_become_controls():
    assert [control_name(n) for n in ("Slider3", "Fader_10", "Button2", "Pedal")] == [
        "slider:3", "fader:10", "button:2", "pedal"]


def test_decode_frame_normalises_12_bit_sliders_and_reads_buttons():
    # Slider1 = 4095, Slider2 = 1, Slider3 = 2048, Slider4 = 0, packed little-endian 12 bits apart
    data = (4095 | 1 << 12 | 2048 << 24).to_bytes(6, "little")
    events = decode_frame(frame(0x100, data), DB, "box")
    assert essence(events) == [("slider:1", 4095, 1.0, "axis", None), ("slider:2", 1, 1 / 4095, "axis", None),
                               ("slider:3", 2048, 2048 / 4095, "axis", None), ("slider:4", 0, 0.0, "axis", None)]
    assert events[0].time == 5.0 and events[0].device == "box"
    buttons = decode_frame(frame(0x102, [0b1000_0101]), DB, time=1.0)
    assert [(e.control, e.pressed) for e in buttons if e.pressed] == [("button:1", True), ("button:3", True),
                                                                      ("button:8", True)]
    assert decode_frame(frame(0x123, bytes(8)), DB) == []                 # not the box's frame
    with pytest.raises(MalformedFrame, match="3 data bytes, the DBC says 6"):  # cut short
        decode_frame(frame(0x100, bytes(3)), DB)
    assert decode_frame(frame(0x100, bytes(6), is_remote_frame=True), DB) == []
    assert decode_frame(frame(0x100, bytes(6), is_error_frame=True), DB) == []


def test_decoder_reports_changes_only():
    dec = CanDecoder(DB)
    assert len(dec.feed(frame(0x102, [0]))) == 8
    assert [(e.control, e.pressed) for e in dec.feed(frame(0x102, [0b10]))] == [("button:2", True)]
    assert dec.feed(frame(0x102, [0b10])) == []
    assert [(e.control, e.pressed) for e in dec.feed(frame(0x102, [0]))] == [("button:2", False)]


def test_the_decoder_counts_the_malformed_frames_it_skips():
    dec = CanDecoder(DB)
    assert dec.take_dropped() == {}
    assert dec.feed(frame(0x100, bytes(3))) == [] and dec.feed(frame(0x100, bytes(5))) == []
    assert dec.feed(frame(0x123, bytes(8))) == []  # another device's frame: not the box's, not a loss
    assert dec.take_dropped() == {"malformed frames": 2}
    assert dec.take_dropped() == {}  # counted once


frames = st.builds(
    lambda ident, data, ext, remote, error: can.Message(arbitration_id=ident, data=data, is_extended_id=ext,
                                                        is_remote_frame=remote and not error, is_error_frame=error,
                                                        timestamp=0.0),
    st.one_of(st.sampled_from([0x100, 0x101, 0x102]), st.integers(0, 0x7FF)), st.binary(max_size=8),
    st.booleans(), st.booleans(), st.booleans())


@settings(max_examples=150, deadline=None)
@given(noise=st.lists(frames, max_size=12), values=st.lists(st.integers(0, 4095), min_size=4, max_size=4))
def test_random_frames_never_raise_and_good_frames_after_them_decode(noise, values):
    dec = CanDecoder(DB)
    for junk in noise:
        for event in dec.feed(junk):
            assert 0.0 <= event.value <= 1.0
    data = DB.frames[(0x100, False)][0].encode(dict(zip(["Slider1", "Slider2", "Slider3", "Slider4"], values)))
    dec.feed(frame(0x100, data))
    assert [dec._last[f"slider:{n}"] for n in range(1, 5)] == values


def expected_values(scenario):
    out = {}
    for _, signals in DB.frames.values():
        for s in signals:
            if s.button or s.control not in scenario.curves:
                continue
            seq = []
            for sample in scenario.sample(cycle_rate(DB)):
                q = s.normalise(raw_for(s, sample.values[s.control]))
                if not seq or seq[-1] != q:
                    seq.append(q)
            out[s.control] = seq
    return out


def test_sim_box_on_the_virtual_bus_follows_the_scenario():
    path = SCENARIOS / "can_sliders.scn"
    scenario = load_scenario(path)
    # no silence in this scenario: a node timeout of seconds keeps a stalled test process from
    # taking its own pause for the box falling silent (the faults test below covers silences)
    with open_device(f"sim+can://?scenario={path}&dbc={DEFAULT_DBC}&timeout=5") as device:
        events = played(device)
        assert "0x100 SliderBankA every 10 ms" in device.describe()
    assert [e.value for e in events if e.kind == "status"] == [1.0]
    for control, values in expected_values(scenario).items():
        assert [e.value for e in events if e.control == control] == pytest.approx(values, abs=1e-12), control
    initial = [(f"button:{n}", False) for n in range(1, 9)]
    assert [(e.control, e.pressed) for e in events if e.kind == "button"] == initial + [
        (b.control, b.pressed) for b in scenario.buttons]


def test_faults_logs_in_every_format_and_replay_give_identical_events(tmp_path):
    # the box pulled for 1.6 s and found silent after 0.8: one silence exactly, even when the
    # test process stalls for a few tenths of a second (see can_faults_pulled_longer)
    path = can_faults_pulled_longer(tmp_path)
    scenario = load_scenario(path)
    asc = tmp_path / "box.asc"
    with open_device(f"sim+can://?scenario={path}&log={asc}&timeout={NODE_TIMEOUT}") as device:
        events = played(device)
    assert [e.value for e in events if e.kind == "status"] == [1.0, 0.0, 1.0]  # open, box silent, box back
    end = scenario.values(scenario.duration)
    for control in ("slider:1", "slider:2"):
        assert [e for e in events if e.control == control][-1].value == pytest.approx(end[control], abs=1 / 4095)
    live = essence(events[1:])  # after the bus-open status event
    assert essence(replay_log(asc, DB, node_timeout=NODE_TIMEOUT, status=True)) == live
    recorded = list(can.LogReader(str(asc)))
    for suffix in (".blf", ".csv", ".log", ".trc"):
        other = tmp_path / f"box{suffix}"
        with can.Logger(str(other)) as writer:
            for message in recorded:
                writer.on_message_received(message)
        assert essence(replay_log(other, DB, node_timeout=NODE_TIMEOUT, status=True)) == live, suffix


def test_real_time_replay_keeps_the_recorded_pacing(tmp_path):
    scenario = parse_scenario("curve slider:1 linear 0:0 0.3:1\n")
    log = tmp_path / "short.blf"
    with can.Logger(str(log)) as writer:
        for t, messages in box_frames(scenario, DB):
            for m in messages:
                m.timestamp = 1000.0 + t
                writer.on_message_received(m)
    fast = replay_log(log, DB)
    start = time.monotonic()
    paced = replay_log(log, DB, realtime=True)
    assert time.monotonic() - start >= 0.25
    assert essence(paced) == essence(fast)
    assert [e.value for e in fast if e.control == "slider:1"][-1] == 1.0


@pytest.mark.parametrize("url,message", [
    ("can://virtual", "INTERFACE/CHANNEL"),
    ("can://nosuchbus/x", "unknown python-can interface"),
    ("can://virtual/x?dbc=/nonexistent.dbc", "not found"),
    ("can://virtual/x?log=take.txt", "suffix"),
    ("can://virtual/x?speed=3", "unknown option"),
])
def test_bad_can_urls_are_user_errors(url, message):
    with pytest.raises(UserError, match=message):
        open_device(url)


def test_bad_dbc_file_is_a_user_error(tmp_path):
    bad = tmp_path / "bad.dbc"
    bad.write_text("BO_ this is not a dbc\n")
    with pytest.raises(UserError, match="bad.dbc"):
        load_dbc(bad)


def test_extended_ids_signed_signals_and_plain_names(tmp_path):
    dbc = tmp_path / "pedals.dbc"
    dbc.write_text('VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: Pedals\n\n'
                   'BO_ 2566844416 Pedals: 4 Pedals\n'
                   ' SG_ Swell : 0|16@1- (0.01,0) [-100|100] "%" Vector__XXX\n'
                   ' SG_ Sustain : 16|1@1+ (1,0) [0|1] "" Vector__XXX\n')
    db = load_dbc(dbc)
    assert db.controls == ["swell", "sustain"]
    assert db.filters() == [{"can_id": 2566844416 & 0x1FFFFFFF, "can_mask": 0x1FFFFFFF, "extended": True}]
    definition = db.db.messages[0]
    down = can.Message(arbitration_id=definition.frame_id, is_extended_id=True,
                       data=definition.encode({"Swell": -50.0, "Sustain": 1}), timestamp=1.0)
    events = decode_frame(down, db)
    assert [(e.control, e.raw, e.value, e.pressed) for e in events] == [("swell", -5000, -0.5, None),
                                                                        ("sustain", 1, 1.0, True)]
    standard = can.Message(arbitration_id=definition.frame_id & 0x7FF, is_extended_id=False, data=down.data)
    assert decode_frame(standard, db) == []  # the same number as a standard id is another frame


def test_a_box_whose_frames_are_all_lost_still_plays_its_scenario_to_the_end(tmp_path):
    path = tmp_path / "lost.scn"
    path.write_text("duration 0.2\ncurve slider:1 linear 0:0 0.2:1\nfault drop 0 100000\n")
    with open_device(f"sim+can://?scenario={path}") as device:
        events = played(device, settle=0.4)  # the simulator finishes by the clock
    assert [e for e in events if e.kind != "status"] == []
    assert [e.value for e in events if e.kind == "status"][0] == 1.0


def test_a_reader_held_back_looks_once_more_before_calling_the_box_silent(monkeypatch):
    """A rig stalled as a whole (a loaded machine) wakes with the box's frames of the stall still
    to be handed over by the Notifier: the reader's first look after the stall is no verdict on
    the box's silence; the next one, a read later, is."""
    import types

    import devices.can as can_module
    from devices.can import CanDevice

    clock = [100.0]
    monkeypatch.setattr(can_module, "_time", types.SimpleNamespace(monotonic=lambda: clock[0]))
    device = CanDevice("can://virtual/held", lambda: None, DB, node_timeout=0.25)
    device._set_connected(True)
    device.poll()

    def look(at):   # the reader's turn at `at`: the status events delivered since the last look
        clock[0] = at
        assert device._read(0) == []       # a push device delivers into its queue, never through _read
        return [e.value for e in device.poll() if e.kind == "status"]

    def slider(raw, at):
        device._frame_arrived(frame(0x100, (raw | raw << 12).to_bytes(6, "little")), at)

    slider(1, 100.0)
    assert look(100.0) == [] and look(100.1) == []
    assert look(100.6) == []            # held back 0.5 s: the frames of the stall may still be coming
    slider(2, 100.55)                   # ... and here one is, handed over late
    assert look(100.65) == [] and look(100.7) == [] and look(100.75) == []
    assert look(100.85) == [0.0]        # 0.3 s after that frame, looking at the usual pace: silent
    slider(3, 100.9)
    assert look(100.9) == [1.0]         # back
    assert look(101.9) == []            # held back a second: one look put off ...
    assert look(103.0) == [0.0]         # ... not two: a silence is never put off for good
