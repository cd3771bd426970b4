"""The Wacom Protocol IV decoder, replies and command set: pure, no transport."""
from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices import wacom
from devices.wacom import WacomIVDecoder, encode_report

from device_support import controls

T = 2.0


def test_puck_report():
    dec = WacomIVDecoder("wacom4://t", max_x=15240, max_y=15240)
    events = dec.feed(encode_report(7620, 15240), T)
    assert controls(events) == [("proximity", 1), ("x", 7620), ("y", 15240)]
    assert events[1].value == pytest.approx(0.5) and events[2].value == 1.0


def test_bit_layout_follows_protocol_iv():
    packet = encode_report(0xC081, 0x4003, buttons=0b0101, pressure=None, stylus=False)
    assert packet[0] == 0x80 | 0x40 | 0x08 | 0x03          # sync, proximity, button flag, X15-14
    assert packet[1] == 0x01 and packet[2] == 0x01          # X13-7, X6-0
    assert packet[3] >> 3 == 0b0101 and packet[3] & 3 == 1  # buttons, Y15-14
    r = wacom.parse_report(packet)
    assert (r.x, r.y, r.buttons, r.in_proximity, r.stylus) == (0xC081, 0x4003, 5, True, False)


@pytest.mark.parametrize("z", [0, 1, 127, 128, 200, 255])
def test_stylus_pressure_round_trips(z):
    r = wacom.parse_report(encode_report(10, 10, pressure=z, stylus=True))
    assert r.pressure == z


def test_stylus_events_and_button_mask():
    dec = WacomIVDecoder()
    dec.feed(encode_report(10, 10, pressure=0, stylus=True), T)
    events = dec.feed(encode_report(10, 10, pressure=255, buttons=0b011, stylus=True), T)
    assert [(e.control, e.value) for e in events] == [("pressure", 1.0), ("button:1", 1.0), ("button:2", 1.0)]
    events = dec.feed(encode_report(10, 10, pressure=255, buttons=0b010, stylus=True), T)
    assert [(e.control, e.pressed) for e in events] == [("button:1", False)]
    out = dec.feed(encode_report(10, 10, in_proximity=False, stylus=True), T)
    assert [(e.control, e.value) for e in out] == [("button:2", 0.0), ("proximity", 0.0)]


def test_ascii_replies_in_the_stream_are_dropped():
    dec = WacomIVDecoder()
    events = dec.feed(b"~#UD-1212 V1.4\r" + encode_report(5, 6), T)
    assert controls(events) == [("proximity", 1), ("x", 5), ("y", 6)]


def test_reply_parsers():
    assert wacom.parse_model("~#UD-1212-R00 V1.4\r") == ("UD-1212-R00", "1.4")
    assert wacom.parse_settings("~RE202C900,000,00,1270,1270") == (1270, 1270)
    assert wacom.parse_max_coordinates("~C15240,15240\r") == (15240, 15240)
    with pytest.raises(ValueError):
        wacom.parse_max_coordinates("~R1,2")
    assert all(c.endswith(b"\r") for c in wacom.SETUP_SEQUENCE) and wacom.SETUP_SEQUENCE[-1] == wacom.START


coord = st.integers(0, 0xFFFF)


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_never_raise(data):
    dec = WacomIVDecoder()
    for i in range(0, len(data), 13):
        for e in dec.feed(data[i:i + 13], T):
            assert 0.0 <= e.value <= 1.0


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=100), coord, coord, st.integers(0, 15), st.integers(0, 255), st.booleans())
def test_a_good_packet_after_noise_decodes_correctly(noise, x, y, buttons, z, stylus):
    dec = WacomIVDecoder()
    dec.feed(noise, T)
    dec.feed(encode_report(x, y, buttons=buttons, pressure=z, stylus=stylus), T)
    assert (dec.x, dec.y, dec.buttons, dec.in_proximity) == (x, y, buttons, True)
    if stylus:
        assert dec.pressure == z


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(coord, coord), min_size=1, max_size=8), st.data())
def test_torn_packets_resynchronise(points, data):
    dec = WacomIVDecoder()
    for x, y in points:
        packet = encode_report(x, y)
        dec.feed(data.draw(st.binary(max_size=10)) + packet[:data.draw(st.integers(0, 6))], T)
        dec.feed(packet, T)
        assert (dec.x, dec.y) == (x, y)
