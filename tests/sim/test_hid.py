"""HID: report descriptor parsing, report decoding, the simulated device, raw-log replay."""
from __future__ import annotations


import pytest
from hypothesis import given, settings, strategies as st

from devices import open_device
from devices.hid import HidDevice
from devices.hid_descriptor import DescriptorError, parse_report_descriptor
from devices.hid_profiles import load_hid_profile
from devices.hid_reports import HidDecoder, decode_report, encode_report, raw_for
from devices.rawlog import replay
from rig.cli import main
from faces_base.errors import UserError
from sim.scenario import load_scenario, parse_scenario

from device_support import collect_until, essence, played, replayed_on_its_own, until_quiet

from repo import ROOT
SCENARIOS = ROOT / "sim" / "scenarios"
SPACENAV = load_hid_profile("spacenavigator")
SLIDERBOX = load_hid_profile("sliderbox")


def test_spacenavigator_descriptor():
    layout = parse_report_descriptor(SPACENAV.descriptor)
    assert (SPACENAV.vendor_id, SPACENAV.product_id) == (0x046D, 0xC626)
    assert layout.numbered
    assert layout.report_lengths == {1: 6, 2: 6, 3: 2}  # the LED output report 4 is not an input
    by_name = {f.control: f for f in layout.fields}
    assert list(by_name) == ["axis:x", "axis:y", "axis:z", "axis:rx", "axis:ry", "axis:rz", "button:1", "button:2"]
    assert [(f.report_id, f.bit_offset, f.bit_size) for f in layout.fields[:6]] == [
        (1, 0, 16), (1, 16, 16), (1, 32, 16), (2, 0, 16), (2, 16, 16), (2, 32, 16)]
    assert all((f.logical_min, f.logical_max) == (-350, 350) for f in layout.fields[:6])
    assert (by_name["button:2"].report_id, by_name["button:2"].bit_offset) == (3, 1)


def test_sliderbox_descriptor():
    layout = parse_report_descriptor(SLIDERBOX.descriptor)
    assert not layout.numbered and layout.report_lengths == {0: 17}
    assert layout.controls == [f"slider:{n}" for n in range(1, 9)] + [f"button:{n}" for n in range(1, 9)]
    assert all((f.logical_min, f.logical_max, f.bit_size) == (0, 4095, 16) for f in layout.fields[:8])
    assert layout.fields[8].bit_offset == 128


def test_descriptor_items_push_pop_extended_usage_and_unsigned_maximum():
    descriptor = bytes.fromhex(
        "05 01 09 04 a1 01"          # Generic Desktop, Joystick, Application
        " a4"                        # Push
        " 09 37 09 38"               # Dial, Wheel
        " 15 81 25 7f 75 08 95 02 81 02"   # -127..127, 8 bits x 2
        " b4"                        # Pop
        " 0b 36 00 01 00"            # Usage (Generic Desktop: Slider) as a 32-bit extended usage
        " 15 00 26 ff ff 75 10 95 01 81 02"  # 0..65535 written as a negative 2-byte number
        " 75 04 95 01 81 01"         # 4 bits of constant padding
        " 05 09 19 01 29 04 15 00 25 01 75 01 95 04 81 02"
        " fe 02 00 aa bb"            # a long item, skipped
        " c0")
    layout = parse_report_descriptor(descriptor)
    assert layout.controls == ["dial:1", "wheel:1", "slider:1", "button:1", "button:2", "button:3", "button:4"]
    slider = layout.fields[2]
    assert (slider.logical_min, slider.logical_max, slider.bit_offset) == (0, 65535, 16)
    assert layout.fields[3].bit_offset == 36 and layout.report_lengths == {0: 5}
    events = decode_report(bytes([0x81, 0x7F, 0xFF, 0xFF, 0x50]), layout, time=0.0)
    assert essence(events) == [
        ("dial:1", -127, -1.0, "axis", None), ("wheel:1", 127, 1.0, "axis", None),
        ("slider:1", 65535, 1.0, "axis", None),
        ("button:1", 1, 1.0, "button", True), ("button:2", 0, 0.0, "button", False),
        ("button:3", 1, 1.0, "button", True), ("button:4", 0, 0.0, "button", False)]


@pytest.mark.parametrize("bad", ["05", "c0", "b4", "85 00", "75 40 95 01 81 02"])
def test_bad_descriptors_are_refused_with_the_byte(bad):
    with pytest.raises(DescriptorError, match="byte"):
        parse_report_descriptor(bytes.fromhex(bad))


def test_footswitch_keys_arrive_through_an_array_input():
    layout = parse_report_descriptor(load_hid_profile("footswitch").descriptor)
    assert layout.report_lengths == {0: 8} and len(layout.arrays) == 1
    keys = layout.arrays[0]
    assert (keys.count, keys.bit_size, keys.bit_offset, len(keys.usages)) == (6, 8, 16, 102)
    assert layout.controls[:8] == [f"key:{n}" for n in range(224, 232)]  # modifier bits are buttons
    assert "key:0" not in layout.controls and "key:4" in layout.controls
    dec = HidDecoder(layout)
    dec.feed(bytes(8), 0.0)
    assert [(e.control, e.pressed) for e in dec.feed(bytes([0, 0, 4, 0, 0, 0, 0, 0]), 0.0)] == [("key:4", True)]
    both = dec.feed(bytes([0x02, 0, 5, 4, 0, 0, 0, 0]), 0.0)  # left shift, and b joins a
    assert [(e.control, e.pressed) for e in both] == [("key:225", True), ("key:5", True)]
    assert [(e.control, e.pressed) for e in dec.feed(bytes([0, 0, 5, 0, 0, 0, 0, 0]), 0.0)] == [
        ("key:225", False), ("key:4", False)]
    assert dec.feed(bytes([0, 0, 1, 1, 1, 1, 1, 1]), 0.0) == []  # rollover error: the keys stay as they were
    assert [(e.control, e.pressed) for e in dec.feed(bytes(8), 0.0)] == [("key:5", False)]
    stateless = decode_report(bytes([0, 0, 6, 0, 0, 0, 0, 0]), layout, time=0.0)
    assert [(e.control, e.pressed) for e in stateless if e.pressed] == [("key:6", True)]
    assert decode_report(encode_report(layout, 0, {}, ["key:6", "key:4"]), layout, time=0.0)[-2:] == [
        e for e in decode_report(bytes([0, 0, 6, 4, 0, 0, 0, 0]), layout, time=0.0)[-2:]]


HAT = bytes.fromhex("05 01 09 05 a1 01 09 39 15 00 25 07 75 04 95 01 81 42 75 04 95 01 81 01 c0")
# a composite device: a mouse (report 1: three buttons, relative x and y), a gamepad (report 2:
# absolute x and y) and a pen (report 3: absolute x), each with its own axis:x
COMPOSITE = bytes.fromhex(
    "05 01 09 02 a1 01 85 01 09 01 a1 00 05 09 19 01 29 03 15 00 25 01 95 03 75 01 81 02"
    " 95 01 75 05 81 01 05 01 09 30 09 31 15 81 25 7f 75 08 95 02 81 06 c0 c0"
    " 05 01 09 05 a1 01 85 02 09 30 09 31 15 00 26 ff 00 75 08 95 02 81 02 c0"
    " 05 0d 09 02 a1 01 85 03 05 01 09 30 15 00 26 ff 00 75 08 95 01 81 02 c0")


def test_null_state_values_are_the_controls_release():
    layout = parse_report_descriptor(HAT)
    assert [(e.control, e.raw) for e in decode_report(bytes([3]), layout, time=0.0)] == [
        ("usage:0x0001:0x0039", 3)]
    # 15 is outside 0..7: the hat is centred, which is reported as a release
    assert [(e.raw, e.value, e.pressed) for e in decode_report(bytes([0x0F]), layout, time=0.0)] == [
        (15, 0.0, False)]


def test_a_hat_pushed_centred_and_pushed_the_same_way_again_gives_every_push_and_release():
    dec = HidDecoder(parse_report_descriptor(HAT))
    seen = [(e.raw, e.pressed) for report in (2, 2, 15, 15, 2, 15) for e in dec.feed(bytes([report]), 0.0)]
    assert seen == [(2, None), (15, False), (2, None), (15, False)]


def test_relative_axes_report_every_movement_even_two_equal_ones_and_the_stop():
    layout = parse_report_descriptor(COMPOSITE)
    assert {f.control: f.relative for f in layout.report_fields(1)}["axis:x"] is True
    dec = HidDecoder(layout)
    moves = [(5, 0), (5, 0), (0, 0), (-3, 2)]
    seen = [(e.control, e.raw) for dx, dy in moves
            for e in dec.feed(bytes([1, 0, dx & 0xFF, dy & 0xFF]), 0.0) if e.kind == "axis"]
    assert seen == [("axis:x", 5), ("axis:x", 5), ("axis:x", 0), ("axis:x", -3), ("axis:y", 2)]  # 0: it stopped


def test_controls_of_one_name_in_different_reports_are_told_apart():
    dec = HidDecoder(parse_report_descriptor(COMPOSITE))
    assert [(e.control, e.raw) for e in dec.feed(bytes([2, 10, 20]), 0.0)] == [("axis:x", 10), ("axis:y", 20)]
    assert [(e.control, e.raw) for e in dec.feed(bytes([3, 10]), 0.0)] == [("axis:x", 10)]  # the pen's own x
    assert dec.feed(bytes([2, 10, 20]), 0.0) == [] and dec.feed(bytes([3, 10]), 0.0) == []
    assert [(e.control, e.raw) for e in dec.feed(bytes([3, 11]), 0.0)] == [("axis:x", 11)]


def test_reports_of_unknown_id_or_cut_short_are_counted():
    dec = HidDecoder(parse_report_descriptor(COMPOSITE))
    assert dec.feed(bytes([9, 1, 2]), 0.0) == [] and dec.feed(bytes([2, 10]), 0.0) == [] and dec.feed(b"", 0.0) == []
    assert dec.take_dropped() == {"malformed reports": 3} and dec.take_dropped() == {}


def test_spacenavigator_reports_decode_int16_little_endian():
    layout = parse_report_descriptor(SPACENAV.descriptor)
    events = decode_report(bytes([1, 0x5E, 0x01, 0xA2, 0xFE, 0x00, 0x00]), layout, "puck", 2.0)
    assert essence(events) == [("axis:x", 350, 1.0, "axis", None), ("axis:y", -350, -1.0, "axis", None),
                               ("axis:z", 0, 0.0, "axis", None)]
    assert events[0].device == "puck" and events[0].time == 2.0
    twist = decode_report(bytes([2, 0x1E, 0x00, 0xE2, 0xFF, 0x00, 0x00]), layout, time=0.0)
    assert [(e.control, e.raw) for e in twist] == [("axis:rx", 30), ("axis:ry", -30), ("axis:rz", 0)]
    assert [(e.control, e.pressed) for e in decode_report(bytes([3, 2, 0]), layout, time=0.0)] == [
        ("button:1", False), ("button:2", True)]
    assert decode_report(bytes([9, 0, 0]), layout, time=0.0) == []      # unknown report ID
    assert decode_report(bytes([1, 0, 0, 0]), layout, time=0.0) == []   # cut short
    over = decode_report(bytes([1, 0xE8, 0x03, 0, 0, 0, 0]), layout, time=0.0)  # 1000 > 350: clamped
    assert over[0].raw == 1000 and over[0].value == 1.0


def test_encode_is_the_inverse_of_decode():
    layout = parse_report_descriptor(SLIDERBOX.descriptor)
    raw = {f.control: raw_for(f, 0.1 * n if f.kind == "axis" else n % 2) for n, f in enumerate(layout.fields)}
    events = decode_report(encode_report(layout, 0, raw), layout, time=0.0)
    assert {e.control: e.raw for e in events} == raw


def test_hid_decoder_reports_changes_only():
    layout = parse_report_descriptor(SLIDERBOX.descriptor)
    dec = HidDecoder(layout)
    first = dec.feed(encode_report(layout, 0, {"slider:1": 100}), 0.0)
    assert len(first) == 16
    moved = dec.feed(encode_report(layout, 0, {"slider:1": 100, "slider:3": 7, "button:2": 1}), 0.0)
    assert [(e.control, e.raw) for e in moved] == [("slider:3", 7), ("button:2", 1)]
    assert dec.feed(encode_report(layout, 0, {"slider:1": 100, "slider:3": 7, "button:2": 1}), 0.0) == []


@settings(max_examples=150, deadline=None)
@given(report=st.binary(max_size=40))
def test_random_reports_never_raise(report):
    for profile in (SPACENAV, SLIDERBOX):
        layout = parse_report_descriptor(profile.descriptor)
        for event in decode_report(report, layout, time=0.0):
            assert -1.0 <= event.value <= 1.0


@settings(max_examples=300, deadline=None)
@given(descriptor=st.binary(max_size=80), fill=st.integers(0, 255))
def test_random_descriptors_parse_into_layouts_that_hold_together_or_are_refused(descriptor, fill):
    try:
        layout = parse_report_descriptor(descriptor)
    except DescriptorError:
        return
    controls = set(layout.controls)
    for f in layout.fields:  # every field lies inside its report
        assert f.report_id in layout.report_lengths
        assert f.bit_offset + f.bit_size <= 8 * layout.report_lengths[f.report_id]
    for report_id, length in layout.report_lengths.items():
        blank = encode_report(layout, report_id, {})
        assert len(blank) == length + (1 if layout.numbered else 0)
        assert blank[:1] == (bytes([report_id]) if layout.numbered else blank[:1])
        filled = blank[:1] + bytes([fill]) * length if layout.numbered else bytes([fill]) * length
        for report in (blank, filled):
            events = decode_report(report, layout, time=0.0)
            assert len(events) >= len(layout.report_fields(report_id))  # one per field, then array presses
            for event in events:
                assert event.control in controls and -1.0 <= event.value <= 1.0
            assert decode_report(report[:-1], layout, time=0.0) == [] or length == 0  # cut short: nothing


@settings(max_examples=80, deadline=None)
@given(noise=st.lists(st.binary(max_size=12), max_size=6), x=st.integers(0, 254), pen=st.integers(0, 254))
def test_good_reports_after_garbage_decode_correctly(noise, x, pen):
    layout = parse_report_descriptor(COMPOSITE)
    dec = HidDecoder(layout)
    for junk in noise:
        dec.feed(junk, 0.0)
    dec.feed(encode_report(layout, 2, {"axis:x": x}), 0.0)
    dec.feed(encode_report(layout, 3, {"axis:x": pen}), 0.0)
    # whatever the garbage was, the decoder now knows both x: only the next change is news
    assert dec.feed(encode_report(layout, 2, {"axis:x": x}), 0.0) == []
    moved = dec.feed(encode_report(layout, 2, {"axis:x": x + 1}), 0.0)
    drawn = dec.feed(encode_report(layout, 3, {"axis:x": pen + 1}), 0.0)
    assert [(e.control, e.raw) for e in moved + drawn] == [("axis:x", x + 1), ("axis:x", pen + 1)]


# -- the simulated device, end to end ------------------------------------------------------

def expected_values(scenario, layout, rate):
    """The values each scenario axis takes, in order (a relative axis says nothing until it moves)."""
    out = {}
    for f in layout.fields:
        if f.kind != "axis" or f.control not in scenario.curves:
            continue
        seq = []
        for sample in scenario.sample(rate):
            q = f.normalise(raw_for(f, sample.values[f.control]))
            if (not seq and not (f.relative and q == 0)) or (seq and seq[-1] != q):
                seq.append(q)
        out[f.control] = seq
    return out


def taken_values(events, field):
    """The values a control's events give, in order; a relative axis repeats its value in every
    report that carries it (a displacement held), so there runs of one value count once."""
    values = [e.value for e in events if e.control == field.control]
    return [v for n, v in enumerate(values) if n == 0 or values[n - 1] != v or not field.relative]


@pytest.mark.parametrize("profile_name,scenario_name", [("spacenavigator", "hid_spacenav"),
                                                         ("sliderbox", "hid_sliders"),
                                                         ("footswitch", "hid_footswitch")])
def test_sim_device_events_follow_the_scenario(profile_name, scenario_name):
    path = SCENARIOS / f"{scenario_name}.scn"
    scenario = load_scenario(path)
    layout = parse_report_descriptor(load_hid_profile(profile_name).descriptor)
    with open_device(f"sim+hid://?scenario={path}&profile={profile_name}&rate=125") as device:
        events = played(device)
    assert [e.value for e in events if e.kind == "status"] == [1.0]
    for control, values in expected_values(scenario, layout, 125).items():
        field = next(f for f in layout.fields if f.control == control)
        assert taken_values(events, field) == pytest.approx(values, abs=1e-12), control
    initial = [(f.control, False) for f in layout.fields if f.kind == "button"]
    expected = initial + [(b.control, b.pressed) for b in scenario.buttons]
    assert [(e.control, e.pressed) for e in events if e.kind == "button"] == expected


def test_sim_device_rides_through_faults_and_replays_from_its_raw_log(tmp_path, capsys):
    log = tmp_path / "puck.log"
    path = SCENARIOS / "hid_faults.scn"
    scenario = load_scenario(path)
    url = f"sim+hid://?scenario={path}&profile=spacenavigator&log={log}"
    with open_device(url) as device:
        events = played(device)
        layout = device.layout
    assert [e.value for e in events if e.kind == "status"] == [1.0, 0.0, 1.0]
    end = scenario.values(scenario.duration)
    for control in ("axis:x", "axis:rz"):
        assert [e for e in events if e.control == control][-1].value == pytest.approx(end[control], abs=1 / 350)
    assert replay(log, HidDecoder(layout, url), status=True) == events  # times included: kept bit for bit
    # the log names its device and notes what decoding needs, so it replays on its own
    assert replayed_on_its_own(log) == events
    assert main(["devices", "--replay", str(log)]) == 0
    assert f"{len(events)} events" in capsys.readouterr().err


class _NoDescriptor:
    def read(self, max_length, timeout_ms=0):
        return []

    def get_report_descriptor(self, max_length=4096):
        raise OSError("not supported on this platform")

    def close(self):
        pass


def test_profile_supplies_the_descriptor_when_the_os_gives_none():
    with HidDevice("hid://046d:c626", _NoDescriptor, profile=SPACENAV) as device:
        assert device.layout.controls[:3] == ["axis:x", "axis:y", "axis:z"]
        assert "descriptor from profile spacenavigator" in device.describe()
    with pytest.raises(UserError, match="profile"):
        HidDevice("hid://1234:5678", _NoDescriptor).open()


def test_missing_device_and_unknown_profile_are_user_errors():
    with pytest.raises(UserError, match="no HID device"):
        open_device("hid://1234:5678")
    with pytest.raises(UserError, match="known profiles: footswitch, sliderbox, spacenavigator"):
        open_device(f"sim+hid://?scenario={SCENARIOS / 'hid_sliders.scn'}&profile=nope")


def test_a_profile_file_of_your_own(tmp_path):
    mine = tmp_path / "pedal.toml"
    mine.write_text('vendor_id = 0x1234\nproduct_id = 0x0001\n'
                    'descriptor = """\n05 01 09 04 a1 01  # joystick\n09 36 15 00 26 ff 03 75 10 95 01 81 02 c0\n"""\n')
    profile = load_hid_profile(str(mine))
    layout = parse_report_descriptor(profile.descriptor)
    assert (profile.name, profile.vendor_id, layout.controls) == ("pedal", 0x1234, ["slider:1"])


@pytest.mark.parametrize("text,message", [
    ("vendor_id = 1", "expected descriptor"),
    ('descriptor = "zz"', "hex bytes"),
    ('descriptor = "c0"', "End Collection"),
    ('descriptor = "c0 c0"\nvendor_id = -1', "End Collection"),
    ('descriptor = "05 01"\nvendor_id = 70000', "16-bit"),
])
def test_bad_profile_files_name_the_file(tmp_path, text, message):
    bad = tmp_path / "bad.toml"
    bad.write_text(text + "\n")
    with pytest.raises(UserError, match=message) as err:
        load_hid_profile(str(bad))
    assert "bad.toml" in str(err.value)


def test_live_driver_path_with_hidapi_standing_in(monkeypatch):
    """hid://VID:PID through the live open path, hidapi's device replaced by the simulator."""
    import hid

    from sim.hid import SimulatedHidDevice

    scenario = load_scenario(SCENARIOS / "hid_spacenav.scn")
    opened = []

    made = []

    def device():
        sim = SimulatedHidDevice(scenario, SPACENAV.descriptor)
        made.append(sim)
        real_open = sim.open

        def open_checked(vendor_id, product_id, serial_number=None):
            opened.append((vendor_id, product_id, serial_number))
            real_open(vendor_id, product_id, serial_number)

        sim.open = open_checked
        return sim

    monkeypatch.setattr(hid, "device", device)
    with open_device("hid://046D:C626?serial=A1") as puck:
        events = collect_until(puck, lambda _: made[-1].finished.is_set(), "the simulated puck to finish")
        events += until_quiet(puck)
        assert "descriptor from the device" in puck.describe()
    assert opened == [(0x046D, 0xC626, "A1")]
    x = [e.value for e in events if e.control == "axis:x"]
    assert x[-1] == 0.0 and max(x) == pytest.approx(0.5, abs=1 / 350)


@settings(max_examples=60, deadline=None)
@given(profile_name=st.sampled_from(["spacenavigator", "sliderbox", "footswitch"]), data=st.data())
def test_what_the_simulator_encodes_the_decoder_reads_back(profile_name, data):
    layout = parse_report_descriptor(load_hid_profile(profile_name).descriptor)
    for report_id in layout.report_lengths:
        fields = layout.report_fields(report_id)
        raw = {f.control: data.draw(st.integers(f.logical_min, f.logical_max)) for f in fields}
        keys = [c for a in layout.report_arrays(report_id) for c in a.controls if c in layout.controls]
        held = data.draw(st.lists(st.sampled_from(keys), max_size=6, unique=True)) if keys else []
        events = decode_report(encode_report(layout, report_id, raw, held), layout, time=0.0)
        assert {e.control: e.raw for e in events if e.control in raw} == raw
        assert {e.control for e in events if e.control not in raw} == set(held)


def test_a_simulated_device_read_after_a_whole_pull_has_passed_still_fails_once():
    """A reader held back past the whole unplug (a loaded machine) still sees the cable go."""
    import time

    from sim.hid import SimulatedHidDevice

    sim = SimulatedHidDevice(parse_scenario("duration 1\ncurve axis:x linear 0:0 1:1\nfault unplug 0.05 0.1\n"),
                             load_hid_profile("spacenavigator").descriptor)
    sim.open()
    sim.read(64)
    time.sleep(0.15)               # no read while the cable was out
    with pytest.raises(OSError):
        sim.read(64)
    sim.open()                     # plugged back in: it reads again
    assert sim.read(64, timeout_ms=1000)
