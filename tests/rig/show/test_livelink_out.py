"""Live Link out: the rig's frames sent as Live Link Face packets and read back by the
project's own decoder, field by field and value by value."""
from __future__ import annotations

import math
import os
import socket
import struct
import subprocess
import sys

import numpy as np
import pytest

from devices.arkit import ANGLES, BLENDSHAPES, CHANNELS
from devices.livelink import LiveLinkDecoder, LiveLinkFrame, decode_packet, encode_packet
from faces_base.errors import UserError
from repo import ROOT
from rig.mapping.face_table import load_face_table
from rig.show.arkit_out import channel_values
from rig.show.livelink_out import LiveLinkSender, frame_rate
from rig.show.senders import open_sender
from rig.takes.take import read_take

ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
ENV.pop("DISPLAY", None)
ENV.pop("WAYLAND_DISPLAY", None)


def f32(value: float) -> float:
    return struct.unpack(">f", struct.pack(">f", value))[0]


@pytest.mark.parametrize("subject, frame, fps", [("X", 0, (60, 1)), ("Gesicht-Ü", 123456, (2997, 100)),
                                                 ("", -5, (24, 1))])
def test_encode_then_decode_gives_back_every_field(subject, frame, fps):
    rng = np.random.default_rng(abs(frame))
    values = tuple(float(v) for v in np.concatenate([rng.uniform(0, 1, len(BLENDSHAPES)),
                                                      rng.uniform(-1, 1, len(ANGLES))]))
    sent = LiveLinkFrame("6105EF03-2B3D-508D-BA06-2A3CDC7D5A4D", subject, frame, 0.25, fps, values)
    data = encode_packet(sent)
    assert len(data) == 270 + 36 + len(subject.encode("utf-8"))
    got = decode_packet(data)
    assert (got.device_id, got.subject, got.frame, got.subframe, got.fps) == \
        (sent.device_id, subject, frame, 0.25, fps)
    assert len(got.values) == len(CHANNELS)
    for name, want, have in zip(CHANNELS, values, got.values):
        assert have == f32(want), name                      # each value is the f32 sent, bit for bit
    assert encode_packet(got) == data                       # and encoding it again gives the same bytes


def test_channels_come_from_the_table_read_backwards():
    table = load_face_table()
    values = {"AU12L": 0.8, "AU24": 0.4, "AU1": 0.3, "AU26": 0.5, "AU51": 0.2, "AU52": 0.6, "AU54": 0.5}
    channels = dict(zip(CHANNELS, channel_values(values, table)))
    assert channels["mouthSmileLeft"] == 0.8 and channels["mouthSmileRight"] == 0.0
    assert channels["mouthPressLeft"] == channels["mouthPressRight"] == 0.4
    assert channels["browInnerUp"] == 0.3 and channels["jawOpen"] == 0.5 and channels["tongueOut"] == 0.0
    assert channels["headYaw"] == pytest.approx(0.2 - 0.6)      # positive AU51 (turn left), negative AU52
    assert channels["headPitch"] == 0.5 and channels["headRoll"] == 0.0
    assert all(channels[e] == 0.0 for e in ANGLES[3:])          # no gaze targets: the eyes look ahead
    looking = dict(zip(CHANNELS, channel_values({"gaze.x": 2.0, "gaze.y": 0.0, "gaze.z": 2.0,
                                                 "gaze_r.x": -2.0}, table)))
    assert looking["leftEyeYaw"] == pytest.approx(math.pi / 4)  # towards +x, the subject's left
    assert looking["rightEyeYaw"] == 0.0 and looking["leftEyePitch"] == 0.0
    by_aus = dict(zip(CHANNELS, channel_values({"AU61L": 0.5, "AU64R": 0.25}, table)))   # no gaze: the eye AUs
    assert by_aus["leftEyeYaw"] == 0.5 and by_aus["rightEyePitch"] == -0.25
    up = dict(zip(CHANNELS, channel_values({"gaze.y": 2.0}, table)))
    assert up["leftEyePitch"] == up["rightEyePitch"] == pytest.approx(math.pi / 4)


def test_sender_packets_read_back_by_the_livelink_source_decoder():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
        receiver.bind(("127.0.0.1", 0))
        receiver.settimeout(5)
        sender = open_sender(f"livelink://127.0.0.1:{receiver.getsockname()[1]}?subject=Ada")
        assert isinstance(sender, LiveLinkSender)
        sender.send({"AU26": 0.5, "AU12R": 0.25}, 42, 30.0)
        sender.close()
        decoder = LiveLinkDecoder(subject="Ada")
        events = decoder.feed(receiver.recv(4096))
    moved = {e.control: e.value for e in events if e.value != 0.0}       # the first packet: every channel
    assert moved == {"arkit:jawOpen": 0.5, "arkit:mouthSmileRight": 0.25} and len(events) == len(CHANNELS)
    assert decoder.last.frame == 42 and decoder.last.fps == (30, 1) and decoder.take_dropped() == {}
    assert sender.figures() == {"url": sender.url, "subject": "Ada", "frames": 1, "errors": 0}


def test_a_failed_send_is_counted_not_raised():
    sender = LiveLinkSender("livelink://127.0.0.1:9?subject=X")
    sender.close()                                          # sending on a closed socket fails
    sender.send({"AU26": 0.5}, 0, 60.0)
    assert sender.sent == 0 and sender.errors == 1


def test_frame_rate_as_a_fraction():
    assert frame_rate(60.0) == (60, 1) and frame_rate(29.97) == (2997, 100)
    assert frame_rate(30000 / 1001) == (30000, 1001)


@pytest.mark.parametrize("url, expected", [
    ("livelink://127.0.0.1?subject=X", "expected livelink://HOST:PORT"),
    ("livelink://127.0.0.1:0", "port 0 is not in 1..65535"),
    ("livelink://127.0.0.1:11111?subjekt=X", "subjekt"),
    ("unreal://127.0.0.1:11111", "unknown scheme 'unreal'; expected osc://HOST:PORT"),
    ("127.0.0.1:11111", "expected osc://HOST:PORT?profile=vmc|faces or livelink://HOST:PORT?subject=NAME"),
])
def test_bad_urls_are_one_line_errors(url, expected):
    with pytest.raises(UserError) as caught:
        open_sender(url)
    assert expected in str(caught.value) and "\n" not in str(caught.value)


def test_cli_refuses_a_bad_send_url_in_one_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "rig", "perform", "--headless", "--duration", "1", "--head", "default",
                          "--send", "livelink://127.0.0.1?subject=X"],
                         capture_output=True, text=True, timeout=120, env=ENV, cwd=tmp_path)
    assert out.returncode != 0 and "Traceback" not in out.stderr
    errors = [line for line in out.stderr.splitlines() if "livelink://127.0.0.1?subject=X" in line]
    assert len(errors) == 1 and "expected livelink://HOST:PORT" in errors[0]       # after the banner, one line
    assert list(tmp_path.iterdir()) == []                                           # no take left behind


def test_perform_sends_the_demo_rig_to_a_live_link_receiver(tmp_path):
    """2.5 s of the demo: the smile's fader starts at 1 s, the puck leads the eyes from the start."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
        receiver.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        receiver.bind(("127.0.0.1", 0))
        port = receiver.getsockname()[1]
        out = subprocess.run([sys.executable, "-m", "rig", "perform", "--headless", "--duration", "2.5",
                              "--head", "default", "--record", "take",
                              "--send", f"livelink://127.0.0.1:{port}?subject=X"],
                             capture_output=True, text=True, timeout=300, env=ENV, cwd=tmp_path)
        assert out.returncode == 0, out.stderr
        receiver.setblocking(False)
        packets = []
        try:
            while True:
                packets.append(receiver.recv(4096))
        except BlockingIOError:
            pass
    take = read_take(tmp_path / "take")
    frames = [decode_packet(p) for p in packets]
    assert len(frames) == len(take.frames) > 10                        # every frame sent, none lost on loopback
    assert {f.subject for f in frames} == {"X"} and {f.fps for f in frames} == {(60, 1)}
    row_of = {int(frame): i for i, frame in enumerate(take.frames)}
    # mapped blendshapes and the head against the take's own columns, frame by frame
    expect = {"mouthSmileLeft": "AU12", "mouthSmileRight": "AU12", "jawOpen": "AU26", "browInnerUp": "AU1",
              "browOuterUpLeft": "AU2", "browOuterUpRight": "AU2", "cheekSquintLeft": "AU6"}
    index = {name: i for i, name in enumerate(CHANNELS)}
    moved = set()
    for frame in frames:
        row = take.values[row_of[frame.frame]]
        for shape, target in expect.items():
            want = row[take.targets.index(target)]
            assert frame.values[index[shape]] == f32(want), (frame.frame, shape)
            moved |= {shape} if want > 0.05 else set()
        yaw = row[take.targets.index("AU51")] - row[take.targets.index("AU52")]
        assert frame.values[index["headYaw"]] == f32(yaw), frame.frame
        x, y = row[take.targets.index("gaze.x")], row[take.targets.index("gaze.y")]
        for eye in ("leftEye", "rightEye"):                             # both eyes on the one gaze point
            assert frame.values[index[eye + "Yaw"]] == f32(math.atan2(x, 2.0)), frame.frame
            assert frame.values[index[eye + "Pitch"]] == f32(math.atan2(y, math.hypot(x, 2.0))), frame.frame
        moved |= {"leftEyeYaw"} if abs(x) > 0.05 else set()
        assert frame.values[index["tongueOut"]] == 0.0
    assert {"mouthSmileLeft", "leftEyeYaw"} <= moved                    # the demo's fader and puck moved them
