"""OSC face sources: VMC blendshapes applied on Apply, FaceOSC gestures, /faces/AU; bad input counted."""
from __future__ import annotations

import socket
import struct

import pytest

from device_support import played, replayed_on_its_own, wait_for
from devices import open_device
from devices.osc import MALFORMED_MESSAGES, MALFORMED_PACKETS, UNKNOWN_ADDRESSES, OscDecoder
from devices.udp import OVERSIZED


def osc_string(text: str) -> bytes:
    data = text.encode() + b"\0"
    return data + b"\0" * (-len(data) % 4)


def hand_message(address: str, *args) -> bytes:
    """An OSC message written from the OSC 1.0 layout: address, type tags, big-endian args."""
    tags, payload = ",", b""
    for arg in args:
        if isinstance(arg, str):
            tags, payload = tags + "s", payload + osc_string(arg)
        elif isinstance(arg, int):
            tags, payload = tags + "i", payload + struct.pack(">i", arg)
        else:
            tags, payload = tags + "f", payload + struct.pack(">f", arg)
    return osc_string(address) + osc_string(tags) + payload


def hand_bundle(*messages: bytes) -> bytes:
    out = osc_string("#bundle") + struct.pack(">Q", 1)
    for m in messages:
        out += struct.pack(">i", len(m)) + m
    return out


def test_vmc_values_wait_for_apply_and_arkit_names_are_recognised():
    decoder = OscDecoder("vmc", "vsee")
    assert decoder.feed(hand_message("/VMC/Ext/Blend/Val", "MouthSmileLeft", 0.5), 1.0) == []
    assert decoder.feed(hand_message("/VMC/Ext/Blend/Val", "Blink_L", 1.0), 1.0) == []
    events = decoder.feed(hand_message("/VMC/Ext/Blend/Apply"), 1.1)
    assert [(e.control, e.value) for e in events] == [("arkit:mouthSmileLeft", 0.5), ("vmc:Blink_L", 1.0)]
    assert decoder.feed(hand_message("/VMC/Ext/Blend/Apply"), 1.2) == []          # nothing pending
    bundle = hand_bundle(hand_message("/VMC/Ext/Blend/Val", "jawOpen", 0.25), hand_message("/VMC/Ext/Blend/Apply"))
    assert [(e.control, e.value) for e in decoder.feed(bundle, 1.3)] == [("arkit:jawOpen", 0.25)]
    assert decoder.feed(hand_message("/VMC/Ext/Bone/Pos", "Head", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)) == []
    assert decoder.feed(hand_message("/VMC/Ext/Blend/Val", 3, 0.5)) == []           # name not a string
    assert decoder.feed(hand_message("/VMC/Ext/Blend/Val", "jawOpen")) == []       # no value
    assert decoder.take_dropped() == {MALFORMED_MESSAGES: 2}


def test_faceosc_addresses():
    decoder = OscDecoder("faceosc", "faceosc")
    frame = hand_bundle(hand_message("/found", 1), hand_message("/gesture/mouth/width", 14.5),
                        hand_message("/gesture/eyebrow/left", 7.75), hand_message("/pose/orientation", 0.1, -0.2, 0.3),
                        hand_message("/pose/position", 320.0, 240.0), hand_message("/gesture/jaw", 21.0))
    events = decoder.feed(frame, 2.0)
    assert [(e.control, round(e.value, 4)) for e in events] == [
        ("faceosc:found", 1.0), ("faceosc:mouth/width", 14.5), ("faceosc:eyebrow/left", 7.75),
        ("faceosc:pose/orientation:x", 0.1), ("faceosc:pose/orientation:y", -0.2),
        ("faceosc:pose/orientation:z", 0.3), ("faceosc:pose/position:x", 320.0),
        ("faceosc:pose/position:y", 240.0), ("faceosc:jaw", 21.0)]
    assert events[0].kind == "button" and events[0].pressed
    assert decoder.feed(hand_message("/pose/orientation", 0.1, 0.2)) == []
    assert decoder.feed(hand_message("/gesture/smile", 1.0)) == []
    assert decoder.take_dropped() == {MALFORMED_MESSAGES: 1, UNKNOWN_ADDRESSES: 1}


def test_faces_profile_and_malformed_datagrams():
    decoder = OscDecoder("faces", "osc")
    assert [(e.control, e.value) for e in decoder.feed(hand_message("/faces/AU12L", 0.75))] == [("au:AU12L", 0.75)]
    assert [(e.control, e.value) for e in decoder.feed(hand_message("/faces/AU26", 1.5))] == [("au:AU26", 1.0)]
    good = hand_message("/faces/AU12L", 0.75)
    assert decoder.feed(good[:-2]) == []                       # truncated
    assert decoder.feed(b"\xff\xfe garbage") == []
    assert decoder.feed(hand_message("/faces/smile", 1.0)) == []
    assert decoder.feed(hand_message("/faces/AU12L", "x")) == []
    dropped = decoder.take_dropped()
    assert dropped[MALFORMED_PACKETS] == 2 and dropped[UNKNOWN_ADDRESSES] == 1 and dropped[MALFORMED_MESSAGES] == 1


def test_device_on_udp_counts_what_it_drops():
    with open_device("osc://127.0.0.1:0?profile=faces") as osc:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.sendto(b"not osc at all!!", osc.address)
            sock.sendto(hand_message("/faces/AU4R", 0.4), osc.address)
            wait_for(lambda: any(e.control == "au:AU4R" for e in osc.poll()), "the AU4R message")
            wait_for(lambda: osc.dropped == {MALFORMED_PACKETS: 1}, "the count")


def test_oversized_datagram_is_counted(monkeypatch):
    import devices.osc as osc_module
    monkeypatch.setattr(osc_module, "MAX_PACKET", 64)
    with open_device("osc://127.0.0.1:0?profile=faces") as osc:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.sendto(hand_message("/faces/AU4R", 0.4) + b"\0" * 100, osc.address)
            wait_for(lambda: osc.dropped == {OVERSIZED: 1}, "the oversized count")


@pytest.mark.parametrize("profile, scenario, expect", [
    ("vmc", "curve arkit:browInnerUp linear 0:0 0.4:0.9\ncurve vmc:Joy linear 0:0 0.4:0.5\n",
     {"arkit:browInnerUp": 0.9, "vmc:Joy": 0.5}),
    ("faceosc", "curve faceosc:mouth/width linear 0:0.1 0.4:0.6\ncurve faceosc:pose/orientation:y linear 0:0 0.4:0.2\n",
     {"faceosc:mouth/width": 0.6, "faceosc:pose/orientation:y": 0.2, "faceosc:found": 1.0,
      "faceosc:pose/orientation:x": 0.0, "faceosc:pose/orientation:z": 0.0}),
    ("faces", "curve au:AU12L linear 0:0 0.4:0.7\n", {"au:AU12L": 0.7}),
])
def test_simulated_sender_through_udp(tmp_path, profile, scenario, expect):
    scn = tmp_path / "osc.scn"
    scn.write_text("duration 0.5\n" + scenario + "fault noise 0.2 2 5\n")
    log = tmp_path / "osc.log"
    with open_device(f"sim+osc://?scenario={scn}&profile={profile}&rate=40&log={log}") as osc:
        events = played(osc)
        assert osc.dropped == {MALFORMED_PACKETS: 2}
    last = {e.control: e.value for e in events if e.kind != "status"}
    assert last == pytest.approx(expect, abs=1e-6)
    assert [(e.control, e.raw) for e in replayed_on_its_own(log) if e.kind != "status"] == \
           [(e.control, e.raw) for e in events if e.kind != "status"]


def test_vmc_values_sent_again_unchanged_give_no_event():
    decoder = OscDecoder("vmc")
    frame = hand_bundle(hand_message("/VMC/Ext/Blend/Val", "jawOpen", 0.25),
                        hand_message("/VMC/Ext/Blend/Val", "cheekPuff", 0.5), hand_message("/VMC/Ext/Blend/Apply"))
    assert len(decoder.feed(frame)) == 2
    assert decoder.feed(frame) == []
