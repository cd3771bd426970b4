"""Bad input to the device commands: one line naming the URL, option, file or line and what was
expected, exit code 2, never a traceback."""
from __future__ import annotations


import pytest

from devices.serial_tablet import SerialTablet
from devices.url import parse_url
from rig.cli import main

from repo import ROOT
SCENARIOS = ROOT / "sim" / "scenarios"
BROWS = SCENARIOS / "brows.scn"


def one_line_error(capsys, argv) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err, captured.err
    return captured.err


@pytest.mark.parametrize("url,expected", [
    ("summa", "expected SCHEME://TARGET?OPTIONS"),
    ("summa://", "name the serial port"),
    ("summa:///dev/faces-no-such-port", "serial port /dev/faces-no-such-port does not exist"),
    ("summa:///dev/null", "/dev/null is not a serial port"),
    ("summa:///dev/null?lpi=123", "option lpi=123: expected one of 100, 200, 254, 400, 500, 508, 1000"),
    ("summa:///dev/null?baud=fast", "option baud='fast': expected an integer"),
    ("wacom4:///dev/null?lpi=500", "unknown option lpi; wacom4 takes"),
    ("nosuch://x", "unknown scheme 'nosuch'; known schemes: can, hid"),
    ("sim+summa://", "needs ?scenario=FILE.scn"),
    ("sim+summa://?scenario=/faces/no/such.scn", "scenario file /faces/no/such.scn not found"),
    (f"sim+summa://?scenario={SCENARIOS}", f"cannot read scenario file {SCENARIOS}"),
    (f"sim+summa://?scenario={BROWS}&tool=pen", "option tool='pen': expected one of puck, stylus"),
    (f"sim+summa://?scenario={BROWS}&rate=nan", "option rate='nan': expected a finite number"),
    (f"sim+summa://?scenario={BROWS}&log=/faces/no/dir/take.rawlog", "cannot write raw log /faces/no/dir"),
    (f"sim+midi://?scenario={BROWS}&profile=nosuch", "unknown MIDI profile 'nosuch'; known profiles: cc14"),
    (f"sim+hid://?scenario={BROWS}&profile=nosuch", "unknown HID profile 'nosuch'; known profiles: footswitch"),
    ("hid://", "expected hid://VID:PID (hex, e.g. 046d:c626)"),
    ("hid://zz:yy", "expected hid://VID:PID (hex, e.g. 046d:c626)"),
    ("can://virtual", "expected can://INTERFACE/CHANNEL"),
    ("can://nosuch/x", "unknown python-can interface 'nosuch'"),
    ("can://virtual/x?dbc=/faces/no/such.dbc", "DBC file /faces/no/such.dbc not found"),
    (f"sim+can://?scenario={BROWS}&log=take.txt", "the format comes from the suffix"),
])
def test_bad_device_urls(capsys, url, expected):
    err = one_line_error(capsys, ["devices", "--monitor", url, "--seconds", "0.1"])
    assert expected in err


def test_a_malformed_scenario_names_file_and_line(capsys, tmp_path):
    scenario = tmp_path / "take.scn"
    scenario.write_text("duration 1\ncurve x linear\n  0 0.5\n  1 loud\n")
    err = one_line_error(capsys, ["devices", "--monitor", f"sim+midi://?scenario={scenario}"])
    assert f"{scenario}:4: expected a value (a number), found 'loud'" in err
    scenario.write_bytes(b"\xff\xfe\x00")
    err = one_line_error(capsys, ["devices", "--monitor", f"sim+hid://?scenario={scenario}"])
    assert f"{scenario}: not a text file" in err


@pytest.mark.parametrize("device,notes,expected", [
    ("nosuch://x", "", "no decoder known for 'nosuch'"),
    ("can://virtual/box", "# dbc /faces/no/such.dbc\n", "DBC file /faces/no/such.dbc not found"),
    ("summa:///dev/ttyS0?lpi=3", "", "option lpi=3: expected one of"),
    ("wacom4:///dev/ttyS0", "# max 1 x\n", "raw log note 'max 1 x': expected two whole numbers"),
    ("midi://x", "# profile nosuch\n", "unknown MIDI profile 'nosuch'"),
    ("hid://1234:5678", "", "it notes no descriptor; name a profile with ?profile="),
    ("hid://1234:5678", "# descriptor zz\n", "raw log note 'descriptor': not a usable report descriptor"),
])
def test_raw_logs_whose_device_cannot_be_decoded_name_the_log(capsys, tmp_path, device, notes, expected):
    log = tmp_path / "take.rawlog"
    log.write_text(f"# faces raw log 1\n# device {device}\n{notes}1.0 c1 10 20 30 40\n")
    err = one_line_error(capsys, ["devices", "--replay", str(log)])
    assert err.startswith(f"faces devices: error: {log}: ") and expected in err


@pytest.mark.parametrize("argv,expected", [
    (["--packets", "0", "--no-delay"], "--packets must be at least 10"),
    (["--min-time", "0", "--no-delay"], "--min-time must be a positive number"),
    (["--seconds", "-1"], "--seconds must be at least 0.2"),
])
def test_bad_benchmark_arguments(capsys, argv, expected):
    assert expected in one_line_error(capsys, ["bench", "devices", *argv])


def test_point_mode_reads_never_outlast_the_next_poll():
    fast = SerialTablet(parse_url("summa:///dev/null?mode=point&rate=100"))
    assert fast.port_timeout <= fast.poll_interval / 2
    stream = SerialTablet(parse_url("summa:///dev/null"))
    assert stream.port_timeout == 0.05


@pytest.mark.parametrize("argv,expected", [
    (["--monitor", "nosuch://x", "--replay", "take.rawlog"], "either --monitor URL or --replay LOG"),
    (["--seconds", "2"], "--seconds goes with --monitor"),
    (["--monitor", "nosuch://x", "--dbc", "box.dbc"], "--dbc goes with --replay"),
    (["--monitor", "nosuch://x", "--can-all"], "--can-all goes with the listing"),
    (["--monitor", "nosuch://x", "--seconds", "0"], "--seconds must be positive"),
])
def test_options_that_do_not_go_together(capsys, argv, expected):
    assert expected in one_line_error(capsys, ["devices", *argv])


PLUGGED_IN = "plugged in"


@pytest.mark.parametrize("url,expected", [
    (f"sim+midl://?scenario={BROWS}", "unknown scheme 'sim+midl' (did you mean 'sim+midi'?); known schemes: can,"),
    ("sumna:///dev/ttyS0", "unknown scheme 'sumna' (did you mean 'summa'?)"),
    ("sim+summa://?scenario=/faces/no/such.scn", "scenario file /faces/no/such.scn not found"),
    (f"sim+can://?scenario={BROWS}&dbc=/faces/no/such.dbc", "DBC file /faces/no/such.dbc not found"),
    ("openface:///faces/no/take.csv", "OpenFace CSV /faces/no/take.csv not found"),
    ("summa:///dev/null", "/dev/null is not a serial port"),
    (f"sim+summa://?scenario={BROWS}&lpi=123", "option lpi=123: expected one of"),
])
def test_a_mistake_in_the_url_or_a_missing_file_never_says_to_check_the_cable(capsys, url, expected):
    err = one_line_error(capsys, ["devices", "--monitor", url, "--seconds", "0.1"])
    assert expected in err
    assert PLUGGED_IN not in err and "cable" not in err


@pytest.mark.parametrize("url,expected,hint", [
    ("summa:///dev/faces-no-such-port", "serial port /dev/faces-no-such-port does not exist",
     "check that the tablet (or its USB serial adapter) is plugged in"),
    ("hid://1234:5678", "no HID device 1234:5678 would open", "udev rule"),
])
def test_a_real_device_that_would_not_open_says_what_to_check(capsys, url, expected, hint):
    err = one_line_error(capsys, ["devices", "--monitor", url, "--seconds", "0.1"])
    assert expected in err and hint in err
    assert PLUGGED_IN in err


def test_a_serial_port_refusing_us_gives_the_dialout_hint():
    import serial

    from devices.errors import DeviceOpenError
    from devices.serial_tablet import port_problem

    refused = serial.SerialException("[Errno 13] could not open port /dev/null: [Errno 13] Permission denied")
    error = port_problem("summa:///dev/ttyS0", "/dev/null", refused)
    assert isinstance(error, DeviceOpenError)
    assert "no permission to open serial port /dev/null" in str(error) and "'dialout' group" in str(error)


def test_a_simulated_device_that_would_not_open_has_nothing_to_plug_in():
    from devices.errors import DeviceOpenError

    real = str(DeviceOpenError("summa:///dev/ttyS0", "cannot open: gone"))
    simulated = str(DeviceOpenError("sim+summa://?scenario=x.scn", "cannot open: gone"))
    assert PLUGGED_IN in real
    assert PLUGGED_IN not in simulated and "nothing to plug in" in simulated


def test_an_unknown_simulated_scheme_before_sim_is_imported_says_how_to_register_them():
    from devices.errors import UnknownScheme

    text = str(UnknownScheme("sim+midi://?scenario=x.scn", "sim+midi", ["midi", "summa"]))
    assert "registered by importing the sim package" in text
