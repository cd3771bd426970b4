"""Phasing-bit framing, shared by the Summagraphics MM and Wacom IV decoders."""
from __future__ import annotations

from hypothesis import given, settings, strategies as st

from devices.framing import PhasedPackets


def test_packets_start_at_a_phasing_bit_and_restart_on_one_mid_packet():
    framer = PhasedPackets(3)
    assert framer.feed(bytes([0x01, 0x02, 0x81, 0x10])) == []
    assert framer.dropped_bytes == 2  # the bytes before the first phasing bit
    assert framer.feed(bytes([0x11, 0x82, 0x20, 0x90, 0x30, 0x31])) == [bytes([0x81, 0x10, 0x11]),
                                                                      bytes([0x90, 0x30, 0x31])]
    assert framer.dropped_bytes == 4  # and the packet 0x82 0x20 cut short by 0x90
    framer.feed(bytes([0x85]))
    framer.reset()
    assert framer.feed(bytes([0x01, 0x02])) == [] and framer.dropped_bytes == 2


@settings(max_examples=200, deadline=None)
@given(noise=st.binary(max_size=64), length=st.integers(2, 8), cut=st.integers(1, 7))
def test_whatever_came_before_a_whole_packet_it_is_framed(noise, length, cut):
    packet = bytes([0x80 | 5]) + bytes(range(1, length))
    framer = PhasedPackets(length)
    stream = noise + packet
    out = framer.feed(stream[:cut]) + framer.feed(stream[cut:])
    assert out and out[-1] == packet
    assert all(len(p) == length and p[0] & 0x80 and not any(b & 0x80 for b in p[1:]) for p in out)
