"""Where the eyes look goes out as ARKit's eyeLook* blendshapes, live (VMC over OSC and Live
Link) as in the exports: the inverse of reading them in (eyeLookOutLeft at w drives AU61L
at w, which turns the left eye by w x 0.5 rad)."""
from __future__ import annotations

import math
import socket

import pytest

from devices.arkit import CHANNELS
from devices.osc import OscDecoder
from rig.mapping.face_table import load_face_table
from rig.show.arkit_out import EyeLooks, channel_values
from rig.show.osc_out import OscSender

GAZE = {"gaze.x": 0.6, "gaze.y": 0.4, "gaze.z": 1.5}     # up and to the subject's left


def _expected(yaw: float, pitch: float) -> dict[str, float]:
    turn = min(yaw / 0.5, 1.0)                               # AU61's turn at full intensity
    up = min(pitch / 0.35, 1.0)                              # AU63's
    return {"eyeLookOutLeft": turn, "eyeLookInRight": turn, "eyeLookUpLeft": up, "eyeLookUpRight": up,
            "eyeLookInLeft": 0.0, "eyeLookOutRight": 0.0, "eyeLookDownLeft": 0.0, "eyeLookDownRight": 0.0}


def _sent(values, url_options="profile=vmc"):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
        receiver.bind(("127.0.0.1", 0))
        receiver.settimeout(5)
        sender = OscSender(f"osc://127.0.0.1:{receiver.getsockname()[1]}?{url_options}")
        sender.send(values)
        sender.close()
        return {e.control: e.value for e in OscDecoder("vmc").feed(receiver.recv(65536))}


def test_vmc_sends_the_gaze_as_eye_look_shapes_read_back_by_the_vmc_decoder():
    yaw = math.atan2(0.6, 1.5)
    pitch = math.atan2(0.4, math.hypot(0.6, 1.5))
    got = _sent(GAZE)
    expected = _expected(yaw, pitch)
    assert {name: got.get(f"arkit:{name}", 0.0) for name in expected} == pytest.approx(expected, abs=1e-4)
    # PerfectSync's PascalCase names (VSeeFace's PerfectSync avatars) carry the same values
    pascal = _sent(GAZE, "profile=vmc&case=pascal")
    assert pascal.get("arkit:eyeLookOutLeft") == pytest.approx(expected["eyeLookOutLeft"], abs=1e-4)


def test_the_eye_aus_turn_on_top_of_the_gaze_and_without_it():
    ahead = {"gaze.x": 0.0, "gaze.y": 0.0, "gaze.z": 2.0}
    assert _sent(ahead).get("arkit:eyeLookOutLeft", 0.0) == pytest.approx(0.0, abs=1e-6)
    turned = _sent({**ahead, "AU61": 0.4})                  # both eyes 0.2 rad to the subject's left
    assert turned["arkit:eyeLookOutLeft"] == pytest.approx(0.4, abs=1e-4)
    assert turned["arkit:eyeLookInRight"] == pytest.approx(0.4, abs=1e-4)
    no_gaze = _sent({"AU64L": 0.25})                        # no gaze target: the table's AU64L
    assert no_gaze["arkit:eyeLookDownLeft"] == pytest.approx(0.25) and no_gaze["arkit:eyeLookDownRight"] == 0.0


def test_live_link_sends_the_same_eye_looks_beside_the_eye_angles():
    channels = dict(zip(CHANNELS, channel_values(GAZE, load_face_table())))
    expected = _expected(channels["leftEyeYaw"], channels["leftEyePitch"])
    assert {name: channels[name] for name in expected} == pytest.approx(expected, abs=1e-4)


def test_eye_looks_stay_within_zero_and_one():
    from faces_core.engine.actions import default_table

    inverse, actions = load_face_table().inverse(), default_table().actions
    far = EyeLooks(inverse, actions).of_angles([(1.5, -0.9), (-1.5, 0.9)])
    assert far["eyeLookOutLeft"] == far["eyeLookDownLeft"] == 1.0 and far["eyeLookInLeft"] == 0.0
    assert far["eyeLookOutRight"] == far["eyeLookUpRight"] == 1.0 and far["eyeLookInRight"] == 0.0


def test_walleye_turns_each_eye_away_from_the_nose_and_both_senders_agree():
    """AU65 turns the left eye to the subject's left and the right eye to their right
    (0.3 rad at full intensity); VMC and Live Link send the same eyeLook* shapes."""
    ahead = {"gaze.x": 0.0, "gaze.y": 0.0, "gaze.z": 2.0, "AU65": 0.5, "AU63L": 0.2}
    sent = _sent(ahead)
    assert sent["arkit:eyeLookOutLeft"] == pytest.approx(0.15 / 0.5, abs=1e-4)
    assert sent["arkit:eyeLookOutRight"] == pytest.approx(0.15 / 0.5, abs=1e-4)
    assert sent["arkit:eyeLookInLeft"] == sent["arkit:eyeLookInRight"] == 0.0
    assert sent["arkit:eyeLookUpLeft"] == pytest.approx(0.2, abs=1e-4)
    assert sent.get("arkit:eyeLookUpRight", 0.0) == pytest.approx(0.0, abs=1e-6)
    channels = dict(zip(CHANNELS, channel_values(ahead, load_face_table())))
    looks = [name for name in channels if name.startswith("eyeLook")]
    assert {name: channels[name] for name in looks} == pytest.approx(
        {name: sent.get(f"arkit:{name}", 0.0) for name in looks}, abs=1e-4)
