"""Scenario -> pty tablet simulator -> the real serial driver -> events, for both protocols."""
from __future__ import annotations

import os
import pty

import pytest

from devices import open_device
from devices import summagraphics as sg
from devices import wacom
from devices.rawlog import read_raw_log, replay
from devices.serial_tablet import SerialTablet
from devices.url import parse_url
from faces_base.errors import UserError
from sim.scenario import parse_scenario
from sim.simulator import simulator_of
from sim.tablet import TabletSimulator, max_report_rate

from device_support import played

PERFORMANCE = """
duration 1.0
curve x accelerate-decelerate 0:0.2 0.5:0.8 1.0:0.4
curve y linear 0:0.9 1.0:0.1
curve pressure linear 0:0 1.0:1
press button:1 0.2 0.4
press button:2 0.3 0.4      # a chord: 1+2
press button:4 0.6 0.8
"""


def write(tmp_path, text, name="take.scn"):
    path = tmp_path / name
    path.write_text(text)
    return path


def play(url, *, settle=0.4):
    """Open `url`, let its simulator play the scenario to the end, return (device, simulator, events)."""
    with open_device(url) as device:
        events = played(device, settle)
    return device, simulator_of(device), events


def dedup(values):
    out = []
    for v in values:
        if not out or out[-1] != v:
            out.append(v)
    return out


def expected_axis(scenario, rate, control, extent):
    return dedup([round(min(1, max(0, s.values[control])) * extent) for s in scenario.sample(rate)])


def axis(events, control):
    return [e.raw for e in events if e.control == control]


def test_summa_performance_arrives_exactly(tmp_path):
    path = write(tmp_path, PERFORMANCE)
    device, sim, events = play(f"sim+summa://?scenario={path}&rate=100&lpi=500")
    scenario = parse_scenario(PERFORMANCE)
    extent = sg.active_counts(500)
    assert axis(events, "x") == expected_axis(scenario, 100, "x", extent)
    assert axis(events, "y") == expected_axis(scenario, 100, "y", extent)
    for e in events:
        if e.control == "x":
            assert e.value == pytest.approx(e.raw / extent)
    buttons = [(e.control, e.pressed) for e in events if e.kind == "button"]
    # 1, then the chord 1+2 reads as code 3, both released together, then 4
    assert buttons == [("button:1", True), ("button:1", False), ("button:3", True), ("button:3", False),
                       ("button:4", True), ("button:4", False)]
    assert all(e.device == device.name for e in events)


def test_wacom_stylus_performance_arrives_exactly(tmp_path):
    path = write(tmp_path, PERFORMANCE)
    device, sim, events = play(f"sim+wacom4://?scenario={path}&rate=100&tool=stylus")
    scenario = parse_scenario(PERFORMANCE)
    assert axis(events, "x") == expected_axis(scenario, 100, "x", wacom.DEFAULT_MAX)
    assert axis(events, "y") == expected_axis(scenario, 100, "y", wacom.DEFAULT_MAX)
    assert axis(events, "pressure") == expected_axis(scenario, 100, "pressure", wacom.PRESSURE_MAX)
    buttons = [(e.control, e.pressed) for e in events if e.kind == "button"]
    assert buttons == [("button:1", True), ("button:2", True), ("button:1", False), ("button:2", False),
                       ("button:4", True), ("button:4", False)]


def test_summa_handshake_over_the_pty(tmp_path):
    path = write(tmp_path, "duration 0.2\ncurve x linear 0:0.5 0.2:0.5\n")
    device, sim, events = play(f"sim+summa://?scenario={path}&lpi=1000&increment=3")
    assert sim.commands == ["NUL", "B", "z?", "j", "a", "zb", "z9", "b", "I#", "F", "@"]
    assert sim.line_settings == {"baudrate": 9600, "bytesize": 8, "parity_odd": True, "stopbits": 1}
    assert device.settings == {"baudrate": 9600, "bytesize": 8, "parity": "O", "stopbits": 1}
    assert device.info.firmware == sim.firmware
    assert (device.info.max_x, device.info.max_y) == (11700, 11700)
    assert sim.lpi == 1000 and sim.increment == 3
    assert axis(events, "x") == [5850]


def test_wacom_handshake_over_the_pty(tmp_path):
    path = write(tmp_path, "duration 0.2\ncurve x linear 0:0.25 0.2:0.25\n")
    device, sim, events = play(f"sim+wacom4://?scenario={path}")
    assert sim.commands == ["SP", "~#", "~R", "~C", "MU1", "OC1", "~M0", "IT0", "IN0", "SR", "ZF1", "ST"]
    assert sim.line_settings == {"baudrate": 9600, "bytesize": 8, "parity_odd": False, "stopbits": 1}
    assert (device.info.model, device.info.version) == ("UD-1212-R00", "1.4")
    assert (device.info.max_x, device.info.resolution_x) == (15240, 1270)
    assert axis(events, "x") == [3810]


def test_summa_point_mode_asks_for_each_report(tmp_path):
    path = write(tmp_path, "duration 0.5\ncurve x linear 0:0 0.5:1\n")
    device, sim, events = play(f"sim+summa://?scenario={path}&mode=point&rate=50")
    assert sim.commands[:11] == ["NUL", "B", "z?", "h", "a", "zb", "z9", "b", "I ", "F", "B"]
    assert set(sim.commands[11:]) == {"P"} and len(sim.commands) > 13
    xs = axis(events, "x")
    assert len(xs) >= 2 and xs == sorted(xs)


def test_point_mode_is_summagraphics_only():
    with pytest.raises(UserError, match="unknown option mode"):
        SerialTablet(parse_url("wacom4:///dev/null?mode=point"))


@pytest.mark.parametrize("scheme", ["summa", "wacom4"])
def test_unplug_and_replug(tmp_path, scheme):
    path = write(tmp_path, """
        duration 2.5
        curve x linear 0:0.1 2.5:0.9
        fault unplug 0.4 0.8
    """)
    device, sim, events = play(f"sim+{scheme}://?scenario={path}&rate=100")
    status = [(e.control, e.value) for e in events if e.control == "connection"]
    assert status == [("connection", 1.0), ("connection", 0.0), ("connection", 1.0)]
    lost = next(e.time for e in events if e.control == "connection" and e.value == 0.0)
    back = [e for e in events if e.control == "x" and e.time > lost]
    assert len(back) > 10, "events resume after the replug"
    assert back[-1].raw == round(0.9 * (sg.active_counts(500) if scheme == "summa" else wacom.DEFAULT_MAX))
    assert sim.plug_count == 2
    first = "NUL" if scheme == "summa" else "SP"
    assert sim.commands.count(first) == 2, "the handshake ran again on the new port"


def test_out_of_proximity(tmp_path):
    path = write(tmp_path, """
        duration 0.8
        curve x linear 0:0.1 0.8:0.9
        press button:2 0.1 0.5
        fault proximity 0.3 0.5
    """)
    device, sim, events = play(f"sim+summa://?scenario={path}&rate=100")
    marks = [(e.control, e.value) for e in events if e.control in ("proximity", "button:2")]
    assert marks == [("proximity", 1.0), ("button:2", 1.0), ("button:2", 0.0), ("proximity", 0.0),
                     ("proximity", 1.0)]
    out_at = [e.time for e in events if e.control == "proximity"][1:]
    during = [e for e in events if e.control == "x" and out_at[0] < e.time < out_at[1]]
    assert during == []


@pytest.mark.parametrize("scheme", ["summa", "wacom4"])
def test_noise_and_lost_bytes_are_ridden_through(tmp_path, scheme):
    text = """
        duration 1.0
        curve x linear 0:0.1 1.0:0.9
        curve y linear 0:0.9 1.0:0.1
        fault noise 0.2 40 7
        fault drop 0.4 3
        fault noise 0.6 25 11
        fault drop 0.7 9
    """
    path = write(tmp_path, text)
    device, sim, events = play(f"sim+{scheme}://?scenario={path}&rate=100")
    scenario = parse_scenario(text)
    extent = sg.active_counts(500) if scheme == "summa" else wacom.DEFAULT_MAX
    for control in ("x", "y"):
        got = axis(events, control)
        clean = [round(s.values[control] * extent) for s in scenario.sample(100) if s.t > 0.75]
        assert got[-len(clean):] == clean, f"{control} decodes correctly again after the faults"
        early = [round(s.values[control] * extent) for s in scenario.sample(100) if s.t < 0.2]
        assert got[:len(early)] == early


def test_raw_log_replays_to_identical_events(tmp_path):
    path = write(tmp_path, PERFORMANCE + "fault noise 0.5 20\nfault unplug 0.7 0.9\n")
    log = tmp_path / "tablet.rawlog"
    device, sim, live = play(f"sim+summa://?scenario={path}&rate=100&log={log}")
    header = read_raw_log(log)
    assert header.device == device.name and header.framing == "stream" and header.chunks
    decoder = sg.SummaMMDecoder(header.device, lpi=500)
    assert replay(log, decoder, status=True) == live
    assert replay(log, sg.SummaMMDecoder(header.device)) == [e for e in live if e.control != "connection"]


def test_a_silent_port_gives_a_clear_error():
    master, slave = pty.openpty()
    try:
        name = os.ttyname(slave)
        with pytest.raises(UserError, match=r"no answer from the tablet to the firmware id request \(z\?\)"):
            open_device(f"summa://{name}?timeout=0.2")
        with pytest.raises(UserError, match=r"no answer from the tablet to ~# \(model"):
            open_device(f"wacom4://{name}?timeout=0.2")
    finally:
        os.close(master)
        os.close(slave)


def test_missing_scenario_and_missing_port():
    with pytest.raises(UserError, match="needs \\?scenario=FILE.scn"):
        open_device("sim+summa://")
    with pytest.raises(UserError, match="serial port /dev/faces-no-such-tty does not exist"):
        open_device("summa:///dev/faces-no-such-tty")


def test_report_rate_is_capped_by_the_line():
    assert max_report_rate("summa") == pytest.approx(9600 / 55)
    assert max_report_rate("wacom4") == pytest.approx(9600 / 70)
    sim = TabletSimulator(parse_scenario("duration 1\n"), rate=1000)
    try:
        assert sim.rate == pytest.approx(174.5, abs=0.1)
    finally:
        sim.close()


def test_increment_sends_only_moves_of_at_least_n_counts(tmp_path):
    path = write(tmp_path, "duration 0.5\ncurve x linear 0:0.5 0.5:0.51\n")  # 58 counts in 50 samples
    device, sim, events = play(f"sim+summa://?scenario={path}&rate=100&increment=10")
    xs = axis(events, "x")
    assert 4 <= len(xs) <= 8
    assert all(b - a >= 10 for a, b in zip(xs, xs[1:]))
    assert sim.reports_sent == len(xs)
