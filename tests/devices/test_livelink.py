"""Live Link Face: packets decoded per the big-endian layout, bad ones counted, the device on UDP."""
from __future__ import annotations

import socket
import struct

import pytest

from device_support import played, replayed_on_its_own, wait_for
from devices import open_device
from devices.arkit import BLENDSHAPES, CHANNELS
from devices.livelink import (MAX_PACKET, TRUNCATED, WRONG_COUNT, WRONG_VERSION, LiveLinkDecoder,
                              MalformedPacket, decode_packet, encode_packet)
from devices.udp import OVERSIZED
from faces_base.errors import UserError

UUID = "0123456789ABCDEF0123456789ABCDEF0123"


def hand_built(values, *, version=6, ident=UUID, subject="iPhone", count=None) -> bytes:
    """A packet written field by field from the layout, not with the encoder under test."""
    out = bytes([version])
    out += len(ident).to_bytes(4, "big") + ident.encode()
    out += len(subject).to_bytes(4, "big") + subject.encode()
    out += (1234).to_bytes(4, "big", signed=True) + struct.pack(">f", 0.5)
    out += (60).to_bytes(4, "big", signed=True) + (1).to_bytes(4, "big", signed=True)
    out += bytes([len(values) if count is None else count])
    for v in values:
        out += struct.pack(">f", v)
    return out


def values61():
    return [i / 100 for i in range(61)]


def test_good_packet_decodes_every_field_and_has_the_documented_size():
    data = hand_built(values61())
    assert len(data) == 270 + len(UUID) + len("iPhone")
    frame = decode_packet(data)
    assert (frame.device_id, frame.subject, frame.frame, frame.subframe, frame.fps) == (UUID, "iPhone", 1234, 0.5,
                                                                                      (60, 1))
    assert frame.values == pytest.approx(values61())
    assert frame.channels()["jawOpen"] == pytest.approx(0.17)        # index 17 in Apple's order
    assert frame.channels()["rightEyeRoll"] == pytest.approx(0.60)
    assert encode_packet(frame) == data


@pytest.mark.parametrize("cut", [0, 1, 3, 10, 40, 50, 60, 100, 200])
def test_truncated_packets_are_refused(cut):
    data = hand_built(values61())
    with pytest.raises(MalformedPacket) as info:
        decode_packet(data[:cut])
    assert info.value.kind in (TRUNCATED, WRONG_COUNT)


def test_wrong_version_count_and_endianness():
    with pytest.raises(MalformedPacket) as info:
        decode_packet(hand_built(values61(), version=5))
    assert info.value.kind == WRONG_VERSION
    with pytest.raises(MalformedPacket) as info:
        decode_packet(hand_built(values61(), count=52))
    assert info.value.kind == WRONG_COUNT
    with pytest.raises(MalformedPacket) as info:
        decode_packet(hand_built(values61(), count=61)[:-4])          # one value short
    assert info.value.kind == WRONG_COUNT
    # little-endian lengths: 36 reads as 0x24000000 bytes, past the end
    little = bytes([6]) + len(UUID).to_bytes(4, "little") + UUID.encode() + hand_built(values61())[41:]
    with pytest.raises(MalformedPacket) as info:
        decode_packet(little)
    assert info.value.kind == TRUNCATED
    nan = hand_built(values61())
    nan = nan[:-4] + struct.pack(">f", float("nan"))
    with pytest.raises(MalformedPacket):
        decode_packet(nan)


def test_decoder_counts_and_drops_bad_packets_and_emits_changes_only():
    decoder = LiveLinkDecoder("phone", subject="iPhone")
    first = decoder.feed(hand_built(values61()), 1.0)
    assert [e.control for e in first] == ["arkit:" + name for name in CHANNELS]
    smile = next(e for e in first if e.control == "arkit:mouthSmileLeft")
    assert smile.value == pytest.approx(0.23) and smile.raw == struct.unpack(">I", struct.pack(">f", 0.23))[0]
    changed = values61()
    changed[BLENDSHAPES.index("jawOpen")] = 0.9
    changed[52] = -1.5                                  # head yaw, clipped to the bipolar range
    again = decoder.feed(hand_built(changed), 1.1)
    assert [(e.control, e.value) for e in again] == [("arkit:jawOpen", pytest.approx(0.9)), ("arkit:headYaw", -1.0)]
    assert decoder.feed(hand_built(values61(), version=7), 1.2) == []
    assert decoder.feed(hand_built(values61(), count=60), 1.3) == []
    assert decoder.feed(b"\x06\x00", 1.4) == []
    assert decoder.feed(hand_built(values61(), subject="other"), 1.5) == []
    assert decoder.take_dropped() == {WRONG_VERSION: 1, WRONG_COUNT: 1, TRUNCATED: 1, "other subject packets": 1}
    assert decoder.take_dropped() == {}


def test_device_on_udp_counts_bad_and_oversized_datagrams():
    with open_device("livelink://127.0.0.1:0") as phone:
        address = phone.address
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.sendto(hand_built(values61(), version=5), address)
            sock.sendto(b"\x06" * (MAX_PACKET + 10), address)
            sock.sendto(hand_built(values61()), address)
            wait_for(lambda: any(e.control == "arkit:tongueOut" for e in phone.poll()), "the good packet")
            wait_for(lambda: phone.dropped == {WRONG_VERSION: 1, OVERSIZED: 1}, "the counts")


def test_simulated_phone_plays_its_scenario_through_udp(tmp_path):
    scn = tmp_path / "smile.scn"
    scn.write_text("duration 0.5\ncurve arkit:mouthSmileLeft linear 0:0 0.4:0.8\n"
                   "curve arkit:headPitch linear 0:0 0.5:-0.3\nfault noise 0.2 3 7\n")
    log = tmp_path / "phone.log"
    with open_device(f"sim+livelink://?scenario={scn}&rate=50&log={log}") as phone:
        events = played(phone)
        dropped = phone.dropped
    smile = [e.value for e in events if e.control == "arkit:mouthSmileLeft"]
    assert smile == sorted(smile) and smile[-1] == pytest.approx(0.8)
    assert [e.value for e in events if e.control == "arkit:headPitch"][-1] == pytest.approx(-0.3)
    assert sum(dropped.values()) == 3                         # every noise datagram counted
    data = [e for e in events if e.kind != "status"]
    assert [(e.control, e.raw) for e in replayed_on_its_own(log) if e.kind != "status"] == \
           [(e.control, e.raw) for e in data]


@pytest.mark.parametrize("url", ["livelink://192.0.2.1:11111", "livelink://0.0.0.0:11111",
                                 "osc://0.0.0.0:9000?profile=faces"])
def test_listeners_refuse_non_loopback_unless_asked(url):
    with pytest.raises(UserError, match="allow_remote=1"):
        open_device(url)


def test_listener_binds_elsewhere_when_asked():
    with open_device("livelink://0.0.0.0:0?allow_remote=1") as phone:
        assert phone.address[0] == "0.0.0.0"
