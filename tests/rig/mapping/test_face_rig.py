"""The live rig with face trackers: calibration written into the mapping, OSC out each frame, --host."""
from __future__ import annotations

import socket
import subprocess
import sys

import pytest

from devices.osc import OscDecoder
from devices.udp import with_host
from rig.mapping.calibrate import calibrate, is_eye, measure, write_calibration
from rig.mapping.state import MappingState, load_mapping
from rig.show.osc_out import OscSender, blendshape_values


def test_measure_takes_the_median_at_rest_and_the_farthest_value():
    samples = {("p", "arkit:jawOpen"): [(0.1, 0.05), (0.2, 0.07), (0.3, 0.06), (0.5, 0.4), (0.6, 0.7), (0.7, 0.2)],
               ("p", "arkit:headYaw"): [(0.1, 0.1), (0.2, 0.1), (0.5, -0.3), (0.6, 0.2)],
               ("p", "arkit:cheekPuff"): [(0.1, 0.0), (0.5, 0.01)]}
    found = measure(samples, 0.4, centred={("p", "arkit:headYaw")})
    assert found == {("p", "arkit:jawOpen"): (0.06, 0.7), ("p", "arkit:headYaw"): (0.1, 0.5)}


def test_eyes_are_left_out():
    assert is_eye("arkit:eyeBlinkLeft") and is_eye("arkit:leftEyeYaw") and is_eye("openface:gaze_angle_x")
    assert is_eye("openface:AU45_r") and not is_eye("arkit:jawOpen") and not is_eye("openface:AU12_r")


def test_calibration_replaces_its_own_block_only(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text('[devices]\np = "livelink://127.0.0.1:0"\n\n[calibration.p]\n"arkit:jawOpen" = [0, 1]\n\n'
                    '[[tracker]]\ndevice = "p"\n')
    write_calibration(path, {"p": '[calibration.p]\n"arkit:jawOpen" = [0.1, 0.5]\n'})
    text = path.read_text()
    assert text.count("[calibration.p]") == 1 and "[0.1, 0.5]" in text and "[[tracker]]" in text
    assert load_mapping(path).calibration == {"p": {"arkit:jawOpen": (0.1, 0.5)}}


def test_calibrate_a_simulated_phone_then_perform_with_it(tmp_path):
    scn = tmp_path / "face.scn"
    scn.write_text("duration 3\ncurve arkit:jawOpen linear 0:0.1 0.9:0.1 1.4:0.7 2:0.3\n"
                   "curve arkit:mouthSmileLeft linear 0:0.05 1.0:0.05 1.5:0.85\n"
                   "curve arkit:eyeBlinkLeft linear 0:0.2 1:0.2 1.5:1\n")
    path = tmp_path / "phone.toml"
    path.write_text(f'[mapping]\nname = "phone"\n[devices]\nphone = "sim+livelink://?scenario={scn}&rate=60"\n'
                    '[[tracker]]\ndevice = "phone"\nsource = "livelink"\nfilter = "none"\n')
    found = calibrate(path, 2.4, say=lambda _: None)
    assert found[("phone", "arkit:jawOpen")] == pytest.approx((0.1, 0.7), abs=0.02)
    assert found[("phone", "arkit:mouthSmileLeft")] == pytest.approx((0.05, 0.85), abs=0.03)
    assert not any(is_eye(control) for _, control in found)
    mapping = load_mapping(path)
    jaw = next(c for c in mapping.controls if c.control == "arkit:jawOpen")
    assert jaw.range == pytest.approx((0.1, 0.7), abs=0.02)
    from devices.base import ControlEvent
    state = MappingState(mapping)
    state.feed(ControlEvent("phone", "arkit:jawOpen", 0, 0.1, 1.0))
    assert state.values(1.0)["AU26"] == pytest.approx(0.0, abs=0.03)     # the neutral face is now rest


def test_calibration_counts_every_value_of_a_burst(tmp_path, monkeypatch):
    """Values that arrive together (the rig held back a moment on a loaded machine) each
    count: the farthest may be any of them, not only the last."""
    import time

    import rig.show.loop
    from devices.base import ControlEvent

    class Burst:
        """A phone whose pull arrives as one burst: up to 0.7 and back to 0.3."""

        def __init__(self):
            self.start = time.monotonic()
            self.told = []

        def poll(self):
            t = time.monotonic() - self.start
            values = []
            if not self.told:
                values = [0.1]
            elif t > 0.6 and len(self.told) == 1:
                values = [0.4, 0.7, 0.3]
            if values:
                self.told.append(values)
            return [ControlEvent("phone", "arkit:jawOpen", 0, v, time.monotonic()) for v in values]

        def close(self):
            pass

    path = tmp_path / "phone.toml"
    path.write_text('[devices]\nphone = "livelink://127.0.0.1:0"\n[[tracker]]\ndevice = "phone"\n'
                    'source = "livelink"\nfilter = "none"\n')
    phone = Burst()
    monkeypatch.setattr(rig.show.loop, "open_mapping_devices", lambda urls, **_: {"phone": phone})
    found = calibrate(path, 1.0, say=lambda _: None)
    assert len(phone.told) == 2
    assert found[("phone", "arkit:jawOpen")] == (0.1, 0.7)


def test_vmc_values_come_from_the_inverse_of_the_table():
    from rig.mapping.face_table import load_face_table

    inverse = load_face_table().inverse()
    shapes = blendshape_values({"AU12L": 0.8, "AU24": 0.4, "AU1R": 0.3, "AU26": 0.5, "AU45": 1.0}, inverse)
    assert shapes["mouthSmileLeft"] == 0.8 and shapes["mouthSmileRight"] == 0.0
    assert shapes["mouthPressLeft"] == shapes["mouthPressRight"] == 0.4
    assert shapes["browInnerUp"] == 0.3 and shapes["jawOpen"] == 0.5
    assert shapes["eyeBlinkLeft"] == shapes["eyeBlinkRight"] == 1.0           # unsided AU45: both eyes
    assert "tongueOut" not in shapes


@pytest.mark.parametrize("profile, expect", [
    ("vmc", {"arkit:mouthSmileLeft": 0.8, "arkit:jawOpen": 0.5}),
    ("faces", {"au:AU12L": 0.8, "au:AU26": 0.5}),
])
def test_sent_frames_read_back_by_the_osc_device_decoder(profile, expect):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
        receiver.bind(("127.0.0.1", 0))
        receiver.settimeout(5)
        sender = OscSender(f"osc://127.0.0.1:{receiver.getsockname()[1]}?profile={profile}")
        sender.send({"AU12L": 0.8, "AU26": 0.5, "gaze.x": 0.1})
        sender.close()
        events = OscDecoder(profile).feed(receiver.recv(65536))
    got = {e.control: e.value for e in events}
    assert {k: got[k] for k in expect} == pytest.approx(expect)
    if profile == "vmc":
        assert len(got) == 52 - 3                        # every blendshape the table maps, once (then Apply)
    assert sender.sent == 1 and sender.errors == 0


def test_perform_sends_every_frame(tmp_path):
    from rig.show.performance import PerformOptions, perform

    scn = tmp_path / "f.scn"
    scn.write_text("duration 0.6\ncurve au:AU12L linear 0:0 0.5:0.9\n")
    rig = tmp_path / "rig.toml"
    rig.write_text(f'[mapping]\nfps = 30\n[devices]\nosc = "sim+osc://?scenario={scn}&profile=faces"\n'
                   '[[control]]\ninput = "osc/au:AU12L"\ntarget = "AU12L"\nfilter = "none"\ntakeover = "jump"\n')
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
        receiver.bind(("127.0.0.1", 0))
        receiver.setblocking(False)
        result = perform(rig, PerformOptions(headless=True, render=False, status=False, storyboard=False,
                                             script=False, send=f"osc://127.0.0.1:{receiver.getsockname()[1]}?profile=vmc"))
        packets = []
        try:
            while True:
                packets.append(receiver.recv(65536))
        except BlockingIOError:
            pass
    assert result.summary["sent"]["frames"] == result.stats.frames == len(packets)
    decoder = OscDecoder("vmc")
    smiles, smile = [], 0.0
    for packet in packets:              # the decoder gives changes only: keep the value between them
        smile = next((e.value for e in decoder.feed(packet) if e.control == "arkit:mouthSmileLeft"), smile)
        smiles.append(smile)
    assert smiles[-1] == pytest.approx(0.9, abs=0.02) and smiles == sorted(smiles)


def test_host_rebinds_listeners_deliberately():
    assert with_host("livelink://127.0.0.1:11111", "0.0.0.0") == "livelink://0.0.0.0:11111?allow_remote=1"
    assert with_host("osc://127.0.0.1:9000?profile=vmc", "192.0.2.5") == \
        "osc://192.0.2.5:9000?profile=vmc&allow_remote=1"
    assert with_host("midi://nano", "0.0.0.0") == "midi://nano"


def test_cli_refuses_a_remote_listener_and_calibrate_needs_a_mapping(tmp_path):
    path = tmp_path / "phone.toml"
    path.write_text('[devices]\nphone = "livelink://0.0.0.0:0"\n[[tracker]]\ndevice = "phone"\n')
    out = subprocess.run([sys.executable, "-m", "rig", "perform", str(path), "--calibrate", "1"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and "allow_remote=1" in out.stderr and "Traceback" not in out.stderr
    out = subprocess.run([sys.executable, "-m", "rig", "perform", "--calibrate", "2"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and "needs the mapping" in out.stderr
