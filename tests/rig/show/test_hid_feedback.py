"""Motorised faders on a HID device: output reports in the layout the mapping declares, the
exact bytes the simulated device was written, and the declaration's errors with their lines."""
from __future__ import annotations

import threading
import time

import pytest

from devices import open_device
from devices.hid import HidDevice
from devices.hid_profiles import load_hid_profile
from faces_base.errors import FileFormatError
from faces_core.animate.script import write_script
from faces_core.animate.sequence import FacialSequence
from rig.mapping.state import load_mapping
from rig.show.feedback import FaderFeedback
from rig.show.listener import ShowListener
from rig.show.overdub_pass import overdub
from sim.simulator import simulator_of

BOX = """\
[mapping]
name = "a motorised slider box"

[devices.box]
url = "sim+hid://?scenario={dir}/still.scn&profile=sliderbox"
feedback = true

[[devices.box.output]]      # report 0: the box numbers no reports
control = "slider:1"
byte = 0
width = 16
range = [0, 4095]
length = 8

[[devices.box.output]]
control = "slider:2"
byte = 2
width = 16
range = [0, 4095]

[[devices.box.output]]
control = "button:1"        # the button's LED
byte = 4
bit = 0
width = 1
range = [0, 1]

[[control]]
input = "box/slider:1"
target = "AU12"
filter = "none"

[[control]]
input = "box/slider:2"
target = "AU1"
invert = true
filter = "none"

[[button]]
input = "box/button:1"
action = "toggle"
target = "AU45"
"""


def box_mapping(folder, text: str = BOX):
    (folder / "still.scn").write_text("duration 1.5\n")
    path = folder / "rig.toml"
    path.write_text(text.format(dir=folder))
    return load_mapping(path)


def written(mapping, frames, name: str = "box") -> list[bytes]:
    device = open_device(mapping.devices[name])
    try:
        feedback = FaderFeedback(mapping, {name: device})
        for shown in frames:
            feedback.follow(shown)
        assert feedback.sent[name] == len(simulator_of(device).written_reports())
        return simulator_of(device).written_reports()
    finally:
        device.close()


def test_the_declared_layout_is_read_as_hid_fields(tmp_path):
    mapping = box_mapping(tmp_path)
    layout = mapping.outputs["box"]
    assert not layout.numbered and layout.report_lengths == {0: 8}
    assert [(f.control, f.report_id, f.bit_offset, f.bit_size, f.logical_min, f.logical_max)
            for f in layout.fields] == [("slider:1", 0, 0, 16, 0, 4095), ("slider:2", 0, 16, 16, 0, 4095),
                                        ("button:1", 0, 32, 1, 0, 1)]
    assert mapping.feedback == frozenset({"box"}) and all(c.motorised for c in mapping.controls)


def test_slider_positions_and_the_led_are_written_as_one_output_report(tmp_path):
    mapping = box_mapping(tmp_path)
    sent = written(mapping, [{"AU12": 0.25, "AU1": 0.0, "AU45": 0.0},
                             {"AU12": 0.25, "AU1": 0.0, "AU45": 0.0},      # the same: nothing written
                             {"AU12": 0.2501, "AU1": 0.0, "AU45": 0.0},    # less than a step (1/4095): nothing
                             {"AU12": 1.0, "AU1": 1.0, "AU45": 1.0}])
    # the ID byte 0 (hidapi's form for an unnumbered report), slider 1 at 0.25 of 4095 (1024 = 0x0400),
    # slider 2 inverted at the top (4095), the LED off; then slider 1 at the top, slider 2 at 0, the LED on
    assert sent == [bytes.fromhex("00 0004 ff0f 00 000000"), bytes.fromhex("00 ff0f 0000 01 000000")]


NUMBERED = """\
[devices]
puck = {{ url = "sim+hid://?scenario={dir}/still.scn&profile=spacenavigator", feedback = true, output = [
    {{ control = "axis:rz", report = 4, byte = 1, width = 16, range = [-350, 350] }},
    {{ control = "button:1", report = 5, byte = 0, bit = 3, width = 1, range = [0, 1] }},
] }}

[[control]]
input = "puck/axis:rz"
bipolar = ["AU51", "AU52"]
range = [-1.0, 1.0]
filter = "none"

[[button]]
input = "puck/button:1"
action = "hold"
target = "AU45"
"""


def test_numbered_reports_lead_with_their_id_and_signed_fields_are_twos_complement(tmp_path):
    mapping = box_mapping(tmp_path, NUMBERED)
    assert mapping.outputs["puck"].numbered and mapping.outputs["puck"].report_lengths == {4: 3, 5: 1}
    sent = written(mapping, [{"AU51": 0.5, "AU52": 0.0, "AU45": 0.0},
                             {"AU51": 0.0, "AU52": 1.0, "AU45": 0.0},
                             {"AU51": 0.0, "AU52": 1.0, "AU45": 1.0}], "puck")
    # a bipolar split is one centred field: AU51 at 0.5 is -175 (0xff51), AU52 at 1 is 350 (0x015e);
    # report 5 holds the LED in bit 3 (0x08 when lit)
    assert sent == [bytes.fromhex("04 00 51ff"), bytes.fromhex("05 00"), bytes.fromhex("04 00 5e01"),
                    bytes.fromhex("05 08")]


class Devices(ShowListener):
    def started(self, loop) -> None:
        self.devices = dict(loop.devices)


def test_an_overdub_moves_the_hid_sliders_with_the_script(tmp_path):
    mapping = box_mapping(tmp_path)
    seq = FacialSequence(fps=30)
    seq.add_au(12, 0, 29, 0.0, 0.8, "linear")
    seq.add_au(1, 0, 29, 0.0, 0.0, "linear")
    script = tmp_path / "base.scr"
    write_script(seq, script)
    devices = Devices()
    # the box reports its sliders when opened, so they would write from the first frame: the pass
    # records the button's AU45, and the sliders follow the script's AU12 and AU1
    result = overdub(script, mapping.path, ["AU45"], out=tmp_path / "out.scr", render=False, listeners=[devices])
    reports = simulator_of(devices.devices["box"]).written_reports()
    assert reports and all(len(r) == 9 and r[0] == 0 for r in reports)
    slider1 = [int.from_bytes(r[1:3], "little") for r in reports]
    # one report a frame at most, only when slider 1 moved; each its frame's AU12 in 12 bits, in order
    assert 1 < len(reports) <= result.frames_played
    assert all(a < b for a, b in zip(slider1, slider1[1:]))
    assert set(slider1) <= {round(0.8 * k / 29 * 4095) for k in range(30)}
    assert slider1[0] == 0 and slider1[-1] == round(0.8 * 4095)
    assert {r[3:5] for r in reports} == {bytes.fromhex("ff0f")}    # AU1 stays 0: the inverted slider at the top


def test_a_take_replay_writes_the_take_to_the_hid_sliders(tmp_path):
    from rig.show.show import Show
    from rig.takes.replay import replay_to_surfaces
    from rig.takes.take import read_take
    (tmp_path / "rise.scn").write_text("duration 0.8\ncurve slider:1 linear 0:0 0.6:0.9\n")
    box_mapping(tmp_path)
    text = BOX.replace("still.scn", "rise.scn").format(dir=tmp_path)
    mapping = tmp_path / "rise.toml"
    mapping.write_text(text.replace('name = "a motorised slider box"', 'name = "box"\nfps = 30'))
    take_dir = tmp_path / "take"
    with Show.open(mapping, record=take_dir, render=False) as show:
        show.run()
    result, feedback = replay_to_surfaces(take_dir, realtime=False)
    assert result.exact and feedback is not None
    (surface,) = feedback.surfaces.values()
    reports = simulator_of(surface.device).written_reports()
    take = read_take(take_dir)
    frames = [round(v * 4095) for v in take.values[:, take.targets.index("AU12")]]
    changes = [v for i, v in enumerate(frames) if i == 0 or v != frames[i - 1]]
    assert [int.from_bytes(r[1:3], "little") for r in reports] == changes
    assert feedback.sent == {"box": len(reports)}


HEAD = '[[control]]\ninput = "box/slider:1"\ntarget = "AU12"\n'
URL = 'url = "sim+hid://?profile=sliderbox"\nfeedback = true\n'


@pytest.mark.parametrize("text, line, words", [
    (f"[devices.box]\n{URL}\n[[devices.box.output]]\ncontrol = \"slider:1\"\nbyte = 0\nwidht = 16\n",
     8, "did you mean 'width'"),
    (f"[devices.box]\n{URL}\n[[devices.box.output]]\ncontrol = \"slider:1\"\nbyte = 0\n", 5, "missing 'width'"),
    (f"[devices.box]\n{URL}\n[[devices.box.output]]\ncontrol = \"slider:1\"\nbyte = 0\nwidth = 40\n"
     "range = [0, 1]\n", 8, "a number of bits in [1, 32], got 40"),
    (f"[devices.box]\n{URL}\n[[devices.box.output]]\ncontrol = \"slider:1\"\nbyte = 0\nwidth = 8\n"
     "range = [0, 4095]\n", 9, "does not fit in 8 bits"),
    (f"[devices.box]\n{URL}\n[[devices.box.output]]\ncontrol = \"slider:1\"\nbyte = 0\nwidth = 16\n"
     "range = [0.0, 1.0]\n", 9, "whole raw values"),
    (f"[devices.box]\n{URL}\n[[devices.box.output]]\ncontrol = \"slider:1\"\nbyte = 0\nwidth = 16\n"
     "range = [0, 4095]\n\n[[devices.box.output]]\ncontrol = \"slider:2\"\nbyte = 1\nwidth = 16\n"
     "range = [0, 4095]\n", 13, "overlaps the bits of 'slider:1'"),
    (f"[devices.box]\n{URL}\n[[devices.box.output]]\ncontrol = \"slider:1\"\nreport = 1\nbyte = 0\nwidth = 16\n"
     "range = [0, 4095]\nlength = 1\n", 11, "at least 2"),
    (f"[devices.box]\n{URL}", 3, "needs its output report declared"),
    ('[devices.box]\nurl = "sim+hid://?profile=sliderbox"\n\n[[devices.box.output]]\ncontrol = "slider:1"\n'
     'byte = 0\nwidth = 16\nrange = [0, 4095]\n', 4, "only with feedback = true"),
    ('[devices]\nbox = { url = "sim+midi://?profile=generic", feedback = true, output = [] }\n', 2,
     "for HID devices"),
    ('[devices]\nbox = { url = "sim+hid://?profile=sliderbox", feedback = true, output = [\n'
     '  { control = "slider:1", byte = 0, width = 32, range = [0, 70000] }] }\n', 2,
     "output 1 'range': [0, 70000] has 70001 positions"),
])
def test_output_declarations_are_checked_with_their_line(tmp_path, text, line, words):
    path = tmp_path / "rig.toml"
    path.write_text(text + "\n" + HEAD)
    with pytest.raises(FileFormatError) as err:
        load_mapping(path)
    message = str(err.value)
    assert f":{line}:" in message and words in message, message


def test_reports_are_not_written_while_the_device_is_lost_and_are_again_once_it_is_back(tmp_path):
    # the cable is out from 0.3 s to 0.8 s of the device's own clock (from its open)
    (tmp_path / "pulled.scn").write_text("duration 5\nfault unplug 0.3 0.8\n")
    device = open_device(f"sim+hid://?scenario={tmp_path}/pulled.scn&profile=sliderbox")
    first, second = bytes.fromhex("00 0100 0000 00 000000"), bytes.fromhex("00 0200 0000 00 000000")
    try:
        assert device.write_report(first)
        wait_until(lambda: not device.connected)
        assert not device.write_report(bytes(9))          # lost: nothing is written
        wait_until(lambda: device.connected)
        assert device.write_report(second)
        assert simulator_of(device).written_reports() == [first, second]
    finally:
        device.close()
    assert not device.write_report(bytes(9))              # closed: nothing more is written


def wait_until(condition, seconds: float = 30.0) -> None:
    deadline, pause = time.monotonic() + seconds, threading.Event()
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        pause.wait(0.01)


class RefusingHandle:
    """A HID device that gives its descriptor and takes no output report until told to."""

    def __init__(self):
        self.descriptor = load_hid_profile("sliderbox").descriptor
        self.takes = False
        self.written: list[bytes] = []

    def get_report_descriptor(self, max_length: int = 4096) -> list[int]:
        return list(self.descriptor)

    def read(self, max_length: int, timeout_ms: int = 0) -> list[int]:
        time.sleep(timeout_ms / 1000)     # a device with nothing to say
        return []

    def write(self, buffer: list[int]) -> int:
        if not self.takes:
            return -1
        self.written.append(bytes(buffer))
        return len(buffer)

    def close(self) -> None:
        pass


def test_a_report_the_device_refuses_is_said_once_until_one_is_written(caplog):
    handle = RefusingHandle()
    device = HidDevice("hid://1209:0001", lambda: handle).open()
    try:
        with caplog.at_level("WARNING", logger="devices.hid"):
            assert not device.write_report(bytes(9)) and not device.write_report(bytes(9))
            assert [r.message.count("was not written") for r in caplog.records] == [1]
            handle.takes = True
            assert device.write_report(bytes.fromhex("00 ff0f 0000 01 000000"))
            handle.takes = False
            assert not device.write_report(bytes(9))
            assert len(caplog.records) == 2                    # a new refusal after a write is said again
        assert handle.written == [bytes.fromhex("00 ff0f 0000 01 000000")]
    finally:
        device.close()


def motorbox_profile(folder, output: str) -> str:
    """A HID profile of one's own: the slider box's descriptor, and its output report declared."""
    descriptor = load_hid_profile("sliderbox").descriptor.hex(" ")
    path = folder / "motorbox.toml"
    path.write_text(f'description = "a motorised slider box"\nvendor_id = 0x1209\nproduct_id = 0x0001\n'
                    f'descriptor = """\n{descriptor}\n"""\n\n{output}')
    return str(path)


PROFILE_OUTPUT = """\
[[output]]
control = "slider:1"
report = 7
byte = 0
width = 12
range = [0, 4095]

[[output]]
control = "slider:2"
report = 7
byte = 1
bit = 4
width = 12
range = [0, 4095]
"""


def test_a_hid_profile_may_declare_the_output_report_the_mapping_then_uses(tmp_path):
    profile = motorbox_profile(tmp_path, PROFILE_OUTPUT)
    (tmp_path / "still.scn").write_text("duration 1\n")
    path = tmp_path / "rig.toml"
    path.write_text(f'[devices.box]\nurl = "sim+hid://?scenario={tmp_path}/still.scn&profile={profile}"\n'
                    'feedback = true\n\n[[control]]\ninput = "box/slider:1"\ntarget = "AU12"\n\n'
                    '[[control]]\ninput = "box/slider:2"\ntarget = "AU1"\n')
    mapping = load_mapping(path)
    assert mapping.outputs["box"].report_lengths == {7: 3} and mapping.outputs["box"].numbered
    sent = written(mapping, [{"AU12": 1.0, "AU1": 0.25}])
    # two 12-bit fields packed in three bytes: 0xfff, then round(0.25 * 4095) = 1024 = 0x400 from bit 12
    assert sent == [bytes.fromhex("07 ff 0f 40")]


def test_a_profiles_output_mistake_names_the_profile_file_and_line(tmp_path):
    profile = motorbox_profile(tmp_path, PROFILE_OUTPUT.replace("width = 12\nrange = [0, 4095]\n\n",
                                                                "width = 40\nrange = [0, 4095]\n\n"))
    path = tmp_path / "rig.toml"
    path.write_text(f'[devices.box]\nurl = "sim+hid://?profile={profile}"\nfeedback = true\n\n{HEAD}')
    with pytest.raises(FileFormatError) as err:
        load_mapping(path)
    lines = open(profile).read().splitlines()
    line = lines.index("width = 40") + 1
    assert f"motorbox.toml:{line}: output 1 key 'width': expected a number of bits in [1, 32], got 40" \
        in str(err.value), str(err.value)


def test_a_hid_feedback_device_with_no_output_anywhere_is_refused(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(f'[devices.box]\nurl = "sim+hid://?profile=sliderbox"\nfeedback = true\n\n{HEAD}')
    with pytest.raises(FileFormatError, match=r"rig.toml:3: .*or output tables in its HID profile"):
        load_mapping(path)
    path.write_text(f'[devices.box]\nurl = "sim+hid://?profile=nosuchbox"\nfeedback = true\n\n{HEAD}')
    with pytest.raises(FileFormatError, match=r"rig.toml:2: .*unknown HID profile 'nosuchbox'"):
        load_mapping(path)
