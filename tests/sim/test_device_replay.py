"""`faces devices --replay` on every kind of log: python-can logs through a DBC, faces raw logs
whatever their name, and damaged or foreign files as one-line errors."""
from __future__ import annotations

import random

import can
import pytest

from devices.can import DEFAULT_DBC, LOG_SUFFIXES, load_dbc, replay_log
from devices.rawlog import RawLogWriter
from devices.replay import is_can_log, replay_file
from rig.cli import main
from rig.commands.devices import format_event
from faces_base.errors import FileFormatError
from sim.can import box_frames
from sim.scenario import parse_scenario

from device_support import essence

DB = load_dbc(DEFAULT_DBC)
TAKE = parse_scenario("duration 0.9\ncurve slider:1 linear 0:0 0.9:1\ncurve slider:6 step 0:0.25 0.3:0.75\n"
                      "press button:2 0.1 0.2\nfault unplug 0.4 0.75\n")


def write_can_log(path, scenario=TAKE, start=500.0):
    """The slider box's frames for `scenario`, timestamped from `start`, through python-can's logger."""
    with can.Logger(str(path)) as writer:
        for t, frames in box_frames(scenario, DB):
            for frame in frames:
                frame.timestamp = start + t
                frame.channel = "box"
                writer.on_message_received(frame)


def printed_events(out: str) -> list[str]:
    return [line for line in out.splitlines()[1:]]


@pytest.mark.parametrize("suffix", LOG_SUFFIXES)
def test_can_logs_of_every_format_replay_through_the_dbc(tmp_path, capsys, suffix):
    log = tmp_path / f"take{suffix}"
    write_can_log(log)
    expected = replay_log(log, DB, str(log), status=True)
    controls = {e.control for e in expected}
    assert {"slider:1", "slider:6", "button:2", "connection"} <= controls
    assert [e.value for e in expected if e.kind == "status"] == [0.0, 1.0]  # the unplugged box fell silent
    assert main(["devices", "--replay", str(log)]) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[0] == f"replaying {log}: CAN log decoded with {DB.source}"
    start = min(e.time for e in expected)
    assert printed_events(captured.out) == [format_event(e, start) for e in expected]
    assert f"{len(expected)} events" in captured.err


def test_can_log_with_another_dbc(tmp_path, capsys):
    dbc = tmp_path / "pedal.dbc"
    dbc.write_text('VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: Pedal\n\n'
                   'BO_ 512 Pedal: 2 Pedal\n SG_ Expression : 0|12@1+ (1,0) [0|4095] "" Vector__XXX\n')
    pedal = load_dbc(dbc)
    log = tmp_path / "pedal.asc"
    definition = pedal.db.messages[0]
    with can.Logger(str(log)) as writer:
        for k, raw in enumerate((0, 0, 2048, 4095)):
            writer.on_message_received(can.Message(timestamp=10 + k / 100, arbitration_id=512, is_extended_id=False,
                                                   data=definition.encode({"Expression": raw}), channel="0"))
    assert main(["devices", "--replay", str(log), "--dbc", str(dbc)]) == 0
    lines = printed_events(capsys.readouterr().out)
    assert [line.split()[1:3] for line in lines] == [["expression", "0.0000"], ["expression", "0.5001"],
                                                     ["expression", "1.0000"]]
    # the slider box's DBC knows none of these frames: the replay says so rather than printing nothing
    assert main(["devices", "--replay", str(log)]) == 0
    captured = capsys.readouterr()
    assert printed_events(captured.out) == []
    assert "no frame in" in captured.err and "--dbc FILE" in captured.err


def test_a_faces_raw_log_named_like_a_can_log_is_read_by_its_content(tmp_path, capsys):
    log = tmp_path / "session.log"
    writer = RawLogWriter(log, "summa:///dev/ttyS0?lpi=500")
    writer.write(bytes([0x98, 0x10, 0x05, 0x20, 0x06]), 3.0)
    writer.close()
    replayed = replay_file(log)
    assert replayed.source == "summa:///dev/ttyS0?lpi=500"
    assert [e.control for e in replayed.events] == ["proximity", "x", "y"]
    assert main(["devices", "--replay", str(log), "--dbc", str(DEFAULT_DBC)]) == 2
    assert "is a faces raw log" in capsys.readouterr().err


def test_can_log_names_are_told_by_suffix():
    assert is_can_log("take.asc") and is_can_log("TAKE.BLF") and is_can_log("take.trc.gz")
    assert not is_can_log("take.rawlog") and not is_can_log("take") and not is_can_log("take.gz")


def damaged(data: bytes, seed: int) -> bytes:
    rng = random.Random(seed)
    out = bytearray(data)
    for _ in range(40):
        out[rng.randrange(len(out))] = rng.randrange(256)
    return bytes(out)


@pytest.mark.parametrize("suffix", LOG_SUFFIXES)
def test_damaged_and_foreign_can_logs_are_one_line_errors_or_decode(tmp_path, capsys, suffix):
    good = tmp_path / f"good{suffix}"
    write_can_log(good)
    data = good.read_bytes()
    for name, content in [("junk", b"hello world\nthis is no log\n"), ("cut", data[:len(data) // 3]),
                          ("noisy", damaged(data, 1)), ("noisier", damaged(data, 2))]:
        path = tmp_path / f"{name}{suffix}"
        path.write_bytes(content)
        try:
            events = replay_file(path).events
        except FileFormatError as exc:
            assert str(exc).startswith(str(path)) and "CAN log" in str(exc)
            assert main(["devices", "--replay", str(path)]) == 2
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and str(path) in err
        else:  # a reader that skips what it cannot read: whatever decodes is the box's own controls
            assert {e.control for e in events} <= set(DB.controls) | {"connection"}


def test_files_that_are_no_log_and_misplaced_options(tmp_path, capsys):
    text = tmp_path / "notes.txt"
    text.write_text("not a log\n")
    assert main(["devices", "--replay", str(text)]) == 2
    err = capsys.readouterr().err
    assert f"{text}:1: expected the header line '# faces raw log 1'" in err and "*.asc" in err
    assert main(["devices", "--replay", str(tmp_path / "missing.asc")]) == 2
    assert "missing.asc not found" in capsys.readouterr().err
    log = tmp_path / "take.asc"
    write_can_log(log)
    assert main(["devices", "--replay", str(log), "--dbc", str(tmp_path / "none.dbc")]) == 2
    assert "none.dbc not found" in capsys.readouterr().err
    assert main(["devices", "--dbc", str(DEFAULT_DBC)]) == 2
    assert "--dbc goes with --replay" in capsys.readouterr().err
    assert main(["devices", "--replay", str(log), "--seconds", "2"]) == 2
    assert "--seconds goes with --monitor" in capsys.readouterr().err


def test_lines_a_can_log_reader_passes_over_are_counted_not_printed(tmp_path, capsys):
    good, bad = tmp_path / "good.trc", tmp_path / "bad.trc"
    write_can_log(good)
    bad.write_text(good.read_text() + "hello\n")
    replayed = replay_file(bad)
    assert essence(replayed.events) == essence(replay_file(good).events)
    assert len(replayed.skipped) == 1 and "hello" in replayed.skipped[0]
    assert main(["devices", "--replay", str(bad)]) == 0
    err = capsys.readouterr().err
    assert f"{bad}: passed over 1 line that could not be read" in err and "TRCReader" in err
    assert err.count("\n") == 2  # that note and the count of events
