"""The Summagraphics MM decoder and command builders: pure, no transport."""
from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices import summagraphics as sg
from devices.summagraphics import SummaMMDecoder, button_code, encode_report

from device_support import controls

T = 1.0


def test_a_report_decodes_to_proximity_x_y():
    dec = SummaMMDecoder("summa://t", lpi=500)
    events = dec.feed(encode_report(1755, 2925), T)
    assert controls(events) == [("proximity", 1), ("x", 1755), ("y", 2925)]
    assert events[1].value == pytest.approx(1755 / 5850) and events[2].value == pytest.approx(0.5)
    assert all(e.time == T and e.device == "summa://t" for e in events)
    assert events[0].kind == "status" and events[1].kind == "axis"


def test_bit_layout_matches_the_manual():
    packet = encode_report(0x3FFF, 0x81, code=5, in_proximity=True, tablet_id=1)
    assert packet[0] == 0x80 | 0x20 | 0x10 | 0x08 | 5
    assert list(packet[1:]) == [0x7F, 0x7F, 0x01, 0x01]
    assert sg.parse_report(packet) == sg.Report(0x3FFF, 0x81, 5, True, 1)
    # sign bits clear: negative counts; value clamps to the active area
    neg = bytes([0x80, 5, 0, 7, 0])
    assert sg.parse_report(neg).x == -5 and sg.parse_report(neg).y == -7
    dec = SummaMMDecoder()
    assert [e.value for e in dec.feed(neg) if e.control in "xy"] == [0.0, 0.0]


def test_only_changes_are_reported():
    dec = SummaMMDecoder()
    dec.feed(encode_report(10, 20), T)
    assert dec.feed(encode_report(10, 20), T) == []
    assert controls(dec.feed(encode_report(11, 20), T)) == [("x", 11)]


@pytest.mark.parametrize("held, code", [
    ((), 0), ((1,), 1), ((2,), 2), ((3,), 3), ((4,), 4),
    ((1, 2), 3), ((1, 4), 5), ((2, 4), 6), ((1, 2, 4), 7), ((1, 2, 3), 7), ((1, 2, 3, 4), 7),
])
def test_button_chords_collapse_to_codes(held, code):
    assert button_code(held) == code


def test_button_codes_are_codes_not_masks():
    dec = SummaMMDecoder()
    dec.feed(encode_report(0, 0), T)
    down = [(e.control, e.pressed) for e in dec.feed(encode_report(0, 0, code=3), T)]
    assert down == [("button:3", True)]  # a chord 1+2 reads as code 3, never as buttons 1 and 2
    change = [(e.control, e.pressed) for e in dec.feed(encode_report(0, 0, code=5), T)]
    assert change == [("button:3", False), ("button:5", True)]
    up = [(e.control, e.pressed, e.value) for e in dec.feed(encode_report(0, 0, code=0), T)]
    assert up == [("button:5", False, 0.0)]


def test_leaving_proximity_releases_buttons_and_stops_positions():
    dec = SummaMMDecoder()
    dec.feed(encode_report(100, 100, code=1), T)
    out = dec.feed(encode_report(200, 200, code=0, in_proximity=False), T)
    assert [(e.control, e.value) for e in out] == [("button:1", 0.0), ("proximity", 0.0)]
    assert dec.feed(encode_report(300, 300, in_proximity=False), T) == []  # stale coordinates ignored
    back = dec.feed(encode_report(300, 300), T)
    assert controls(back) == [("proximity", 1), ("x", 300), ("y", 300)]


def test_resynchronises_by_dropping_bytes_until_the_phasing_bit():
    dec = SummaMMDecoder()
    good = encode_report(1234, 4321)
    events = dec.feed(b"\x01\x7f\x33" + good, T)
    assert controls(events)[1:] == [("x", 1234), ("y", 4321)]
    assert dec.dropped_bytes == 3


def test_a_phasing_bit_mid_packet_restarts_the_packet():
    dec = SummaMMDecoder()
    good = encode_report(77, 88)
    events = dec.feed(good[:3] + good, T)  # a packet cut short by a new header
    assert controls(events) == [("proximity", 1), ("x", 77), ("y", 88)]


def test_a_packet_split_across_chunks():
    dec = SummaMMDecoder()
    good = encode_report(500, 600)
    assert dec.feed(good[:2], T) == []
    assert controls(dec.feed(good[2:], T))[1:] == [("x", 500), ("y", 600)]


def test_command_builders():
    assert sg.resolution_command(500) == b"h" and sg.resolution_command(1000) == b"j"
    assert sg.increment_command(0) == b"I " and sg.increment_command(5) == b"I%"
    assert sg.decode_configuration(encode_report(5850, 5850)) == (5850, 5850)
    commands = [c for c, _ in sg.init_sequence(lpi=254, increment=2, mode="stream")]
    assert commands == [b"B", b"z?", b"f", b"a", b"zb", b"z9", b"b", b"I\"", b"F", b"@"]
    assert [c for c, _ in sg.init_sequence(mode="point")][-1] == b"B"
    with pytest.raises(Exception, match="333 lpi not available"):
        sg.resolution_command(333)
    with pytest.raises(Exception, match="increment must be 0..95"):
        sg.increment_command(96)
    assert sg.active_counts(500) == 5850 and sg.active_counts(1000) == 11700


coords = st.integers(min_value=0, max_value=sg.COORD_MAX)


CONTROLS = {"proximity", "x", "y"} | {f"button:{n}" for n in range(1, 8)}


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=300), st.lists(st.integers(1, 40), max_size=8))
def test_random_bytes_in_any_chunks_decode_as_the_whole_stream_does(data, cuts):
    dec = SummaMMDecoder()
    events, pos = [], 0
    for cut in cuts:
        events += dec.feed(data[pos:pos + cut], T)
        pos += cut
    events += dec.feed(data[pos:], T)
    assert events == SummaMMDecoder().feed(data, T)  # chunking changes nothing
    for event in events:
        assert event.control in CONTROLS and 0.0 <= event.value <= 1.0
    # the bytes before the first phasing bit can belong to no packet: they are counted as thrown away
    lead = next((n for n, b in enumerate(data) if b & 0x80), len(data))
    assert lead <= dec.take_dropped().get("malformed bytes", 0) <= len(data)
    assert dec.take_dropped() == {}


def test_mixed_sign_packets_take_each_sign_from_its_own_bit():
    for x, y in [(5, -7), (-5, 7), (300, -2), (-1, 0), (0, -1)]:
        report = sg.parse_report(encode_report(x, y))
        assert (report.x, report.y) == (x, y)
    dec = SummaMMDecoder(lpi=500)
    dec.feed(encode_report(100, 200), T)
    events = dec.feed(encode_report(1170, -30), T)  # y off the top edge: clamped to 0, x unaffected
    assert [(e.control, e.raw, e.value) for e in events] == [("x", 1170, pytest.approx(0.2)), ("y", -30, 0.0)]


@settings(max_examples=60, deadline=None)
@given(st.integers(-sg.COORD_MAX, sg.COORD_MAX), st.integers(-sg.COORD_MAX, sg.COORD_MAX))
def test_any_signs_round_trip(x, y):
    report = sg.parse_report(encode_report(x, y))
    assert (report.x, report.y) == (x, y)


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=120), coords, coords, st.integers(0, 7))
def test_a_good_packet_after_noise_decodes_correctly(noise, x, y, code):
    dec = SummaMMDecoder()
    events = dec.feed(noise, T) + dec.feed(encode_report(x, y, code=code), T)
    last = {}
    for e in events:
        last[e.control] = e
    assert dec.in_proximity is True and (dec.x, dec.y, dec.code) == (x, y, code)
    assert last["x"].raw == x and last["y"].raw == y and last["proximity"].value == 1.0
    if code:
        assert last[f"button:{code}"].pressed is True


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(coords, coords), min_size=1, max_size=10), st.data())
def test_corrupted_streams_resynchronise(points, data):
    """Cut, drop and garble bytes between good packets: every packet after a clean one decodes."""
    dec = SummaMMDecoder()
    for x, y in points:
        junk = data.draw(st.binary(max_size=12))
        packet = encode_report(x, y)
        cut = data.draw(st.integers(0, 4))
        dec.feed(junk + packet[:cut], T)  # a torn packet...
        dec.feed(packet, T)               # ...then the whole one
        assert (dec.x, dec.y) == (x, y)
