"""Raw input logs: written as they arrive, read back losslessly, replayed identically."""
from __future__ import annotations

import pytest

from devices.base import ControlEvent
from devices.rawlog import RawLogWriter, read_raw_log, replay
from devices.summagraphics import SummaMMDecoder, encode_report
from faces_base.errors import FileFormatError, UserError


def test_round_trip_is_lossless_and_flushed_as_it_goes(tmp_path):
    path = tmp_path / "take.rawlog"
    writer = RawLogWriter(path, "summa:///dev/ttyUSB0?lpi=500")
    chunks = [(812.402113045, bytes(range(256))), (812.5, b"\x00"), (1e-7, b"\xff\xfe")]
    writer.write(chunks[0][1], chunks[0][0])
    assert read_raw_log(path).chunks == chunks[:1]  # readable before close: flushed
    writer.mark_connection(False, 813.0)
    for t, data in chunks[1:]:
        writer.write(data, t)
    writer.write(b"", 900.0)  # nothing to log
    writer.close()
    log = read_raw_log(path)
    assert log.device == "summa:///dev/ttyUSB0?lpi=500" and log.framing == "stream"
    assert log.chunks == chunks
    assert log.records[1] == (813.0, None, False)


def test_replay_through_a_stream_decoder_matches_live_decoding(tmp_path):
    path = tmp_path / "puck.rawlog"
    stream = b"\x13" + encode_report(100, 200) + encode_report(150, 200, code=2)
    cuts = [(1.0, stream[:4]), (1.1, stream[4:9]), (1.2, stream[9:])]
    live_decoder = SummaMMDecoder("puck")
    writer = RawLogWriter(path, "puck")
    live: list[ControlEvent] = []
    for t, data in cuts:
        writer.write(data, t)
        live += live_decoder.feed(data, t)
    writer.close()
    assert replay(path, SummaMMDecoder("puck")) == live
    assert [e.control for e in live] == ["proximity", "x", "y", "x", "button:2"]


def test_packet_logs_replay_through_a_function(tmp_path):
    path = tmp_path / "hid.rawlog"
    writer = RawLogWriter(path, "hid://046D:C626", framing="packet")
    writer.write(b"\x01\x10\x00", 5.0)
    writer.write(b"\x01\x20\x00", 5.5)
    writer.close()

    def decode(report: bytes, t: float) -> list[ControlEvent]:
        return [ControlEvent("hid", "axis:x", report[1], report[1] / 255, t)]

    assert [(e.raw, e.time) for e in replay(path, decode)] == [(0x10, 5.0), (0x20, 5.5)]
    assert read_raw_log(path).framing == "packet"


@pytest.mark.parametrize("body, line, message", [
    ("not a log\n", 1, "header line"),
    ("# faces raw log 1\nsoon 01 02\n", 2, "expected a time in seconds"),
    ("# faces raw log 1\n1.0 zz\n", 2, "expected bytes in hex"),
    ("# faces raw log 1\n\n1.0 connection 2\n", 3, "connection 0"),
    ("# faces raw log 1\n# framing chunky\n", 2, "framing must be one of"),
    ("# faces raw log 1\n1.0\n", 2, "at least one byte"),
])
def test_malformed_logs_name_file_and_line(tmp_path, body, line, message):
    path = tmp_path / "bad.rawlog"
    path.write_text(body)
    with pytest.raises(FileFormatError, match=message) as info:
        read_raw_log(path)
    assert info.value.line == line and info.value.path == str(path)


def test_missing_log_and_unwritable_log(tmp_path):
    with pytest.raises(UserError, match="not found"):
        read_raw_log(tmp_path / "absent.rawlog")
    with pytest.raises(UserError, match="cannot write raw log"):
        RawLogWriter(tmp_path / "no" / "such" / "dir.rawlog", "x")


def test_notes_carry_what_decoding_needs(tmp_path):
    from devices.registry import decoder_for

    path = tmp_path / "wacom.rawlog"
    writer = RawLogWriter(path, "wacom4:///dev/ttyS0")
    writer.note("max", "20320 15240")
    writer.close()
    log = read_raw_log(path)
    assert log.notes == {"max": "20320 15240"}
    decoder = decoder_for(log.device, log.notes)
    assert (decoder.max_x, decoder.max_y) == (20320, 15240)
    assert decoder_for("sim+summa://?scenario=x.scn&lpi=1000").extent == 11700
    with pytest.raises(ValueError):
        RawLogWriter(tmp_path / "x.rawlog", "x").note("device", "y")


import math  # noqa: E402

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from(["1.5 01 ff", "2.0 connection 1", "x", "# device y", "3.0", "4.0 0g",
                                 "# framing packet", "", "5 connection 3", "nan 00"]), max_size=12))
def test_any_log_reads_or_fails_with_a_file_format_error(tmp_path_factory, lines):
    path = tmp_path_factory.mktemp("fuzz") / "fuzz.rawlog"
    path.write_text("# faces raw log 1\n" + "\n".join(lines) + "\n")
    try:
        log = read_raw_log(path)
    except FileFormatError as exc:
        assert exc.line is not None and exc.line >= 2
        return
    assert all(data for _, data in log.chunks)
    assert all(math.isfinite(t) for t, _, _ in log.records)


def test_a_raw_log_reads_like_every_other_text_file(tmp_path):
    path = tmp_path / "bom.rawlog"
    path.write_bytes(b"\xef\xbb\xbf# faces raw log 1\n# device x\n1.5 c1 02\n")  # a BOM from a Windows editor
    assert read_raw_log(path).chunks == [(1.5, bytes([0xC1, 0x02]))]
    path.write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(FileFormatError, match="bom.rawlog: not a text file"):
        read_raw_log(path)
