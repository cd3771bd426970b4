"""OpenFace CSV: columns stripped, AU intensities scaled, low-confidence frames held, a file followed."""
from __future__ import annotations

import threading
import time

import pytest

from device_support import collect_until, played, wait_for
from devices import open_device
from devices.openface import LOW_CONFIDENCE, MALFORMED_ROWS, OpenFaceDecoder

HEADER = ("frame, face_id, timestamp, confidence, success, gaze_angle_x, gaze_angle_y, pose_Rx, pose_Ry, pose_Rz, "
          "AU01_r, AU12_r, AU45_r, AU12_c, AU28_c\n")


def row(frame, t, confidence=0.98, success=1, au12=2.5, au28=1, gaze=0.1):
    return f"{frame}, 0, {t}, {confidence}, {success}, {gaze}, -0.05, 0.01, -2.0, 0.03, 0.00, {au12}, 5.00, 1, {au28}\n"


def test_rows_become_scaled_events_with_stripped_names():
    decoder = OpenFaceDecoder("cam")
    assert decoder.feed(HEADER.encode(), 0.0) == []
    assert decoder.columns[:3] == ["frame", "face_id", "timestamp"]
    events = decoder.feed(row(1, 0.033).encode(), 1.0)
    values = {e.control: e.value for e in events}
    assert values == pytest.approx({"openface:gaze_angle_x": 0.1, "openface:gaze_angle_y": -0.05,
                                    "openface:pose_Rx": 0.01, "openface:pose_Ry": -1.0, "openface:pose_Rz": 0.03,
                                    "openface:AU01_r": 0.0, "openface:AU12_r": 0.5, "openface:AU45_r": 1.0,
                                    "openface:AU12_c": 1.0, "openface:AU28_c": 1.0})
    assert decoder.last_timestamp == pytest.approx(0.033)
    # only what changed
    assert [(e.control, e.value) for e in decoder.feed(row(2, 0.066, au12=5.0).encode(), 1.1)] == \
           [("openface:AU12_r", 1.0)]


def test_low_confidence_and_failed_frames_are_held_and_counted():
    decoder = OpenFaceDecoder("cam", confidence=0.7)
    decoder.feed((HEADER + row(1, 0.0)).encode())
    assert decoder.feed(row(2, 0.033, confidence=0.4, au12=0.0).encode()) == []
    assert decoder.feed(row(3, 0.066, success=0, au12=0.0).encode()) == []
    assert decoder.take_dropped() == {LOW_CONFIDENCE: 2}


def test_malformed_rows_are_counted_and_skipped():
    decoder = OpenFaceDecoder("cam")
    decoder.feed(HEADER.encode())
    assert decoder.feed(b"1, 0, 0.0, 0.9\n") == []                             # too few fields
    assert decoder.feed(row(1, 0.0).replace("2.5", "abc").encode()) == []     # not a number
    assert decoder.feed(b"\xff\xfe\n") == []
    assert decoder.feed(row(1, 0.0).replace("2.5", "nan").encode()) == []
    assert decoder.take_dropped() == {MALFORMED_ROWS: 4}
    assert decoder.feed(row(2, 0.033).encode())                               # and the next good row is read


def test_a_row_split_across_reads_is_read_once_complete():
    decoder = OpenFaceDecoder("cam")
    text = (HEADER + row(1, 0.0)).encode()
    assert decoder.feed(text[:-20]) == []
    assert len(decoder.feed(text[-20:])) == 10


def test_a_file_that_is_not_openface_is_refused(tmp_path):
    decoder = OpenFaceDecoder("cam", source="x.csv")
    from faces_base.errors import UserError
    with pytest.raises(UserError, match="x.csv: line 1: not an OpenFace CSV header"):
        decoder.feed(b"a,b,c\n1,2,3\n")


def test_recorded_file_is_read_to_its_end(tmp_path):
    take = tmp_path / "take.csv"
    take.write_text(HEADER + row(1, 0.0) + row(2, 0.033, au12=0.5) + row(3, 0.066, au12=4.0))
    with open_device(f"openface://{take}") as cam:
        wait_for(cam.finished.is_set, "the end of the file")
        au12 = [e.value for e in cam.events(timeout=0.3) if e.control == "openface:AU12_r"]
    assert au12 == pytest.approx([0.5, 0.1, 0.8])


def test_follow_reads_a_file_still_being_written_and_realtime_keeps_its_pace(tmp_path):
    take = tmp_path / "live.csv"
    take.write_text(HEADER)
    with open_device(f"openface://{take}?follow=1&realtime=1") as cam:
        def write():
            with open(take, "a") as f:
                for k in range(4):
                    line = row(k + 1, k * 0.1, au12=k)
                    f.write(line[:15])
                    f.flush()
                    time.sleep(0.02)
                    f.write(line[15:])
                    f.flush()
        writer = threading.Thread(target=write)
        writer.start()
        events = collect_until(cam, lambda ev: sum(e.control == "openface:AU12_r" for e in ev) == 4, "4 rows")
        writer.join()
    au12 = [e for e in events if e.control == "openface:AU12_r"]
    assert [e.value for e in au12] == pytest.approx([0.0, 0.2, 0.4, 0.6])
    assert au12[-1].time - au12[0].time >= 0.28                     # 0.3 s of timestamps, played at pace


def test_simulated_openface_run(tmp_path):
    scn = tmp_path / "of.scn"
    scn.write_text("duration 0.6\ncurve openface:AU12_r linear 0:0 0.5:0.8\nfault unplug 0.2 0.3\n"
                   "fault noise 0.4 30 3\n")
    with open_device(f"sim+openface://?scenario={scn}&rate=30&spaces=1") as cam:
        events = played(cam)
        dropped = cam.dropped
    au12 = [e.value for e in events if e.control == "openface:AU12_r"]
    assert au12 == sorted(au12) and au12[-1] == pytest.approx(0.8, abs=0.01)
    assert dropped[LOW_CONFIDENCE] >= 2 and dropped[MALFORMED_ROWS] == 1


def test_opening_a_file_that_is_not_openface_says_so(tmp_path):
    from faces_base.errors import UserError

    bad = tmp_path / "other.csv"
    bad.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(UserError, match="other.csv: line 1: not an OpenFace CSV header: no column timestamp"):
        open_device(f"openface://{bad}")


def test_a_raw_log_of_a_followed_file_replays_to_the_same_events(tmp_path):
    from device_support import replayed_on_its_own

    scn = tmp_path / "of.scn"
    scn.write_text("duration 0.4\ncurve openface:AU12_r linear 0:0 0.4:0.6\nfault noise 0.2 20 4\n")
    log = tmp_path / "cam.log"
    with open_device(f"sim+openface://?scenario={scn}&rate=30&log={log}") as cam:
        events = [e for e in played(cam) if e.kind != "status"]
    assert events
    assert [(e.control, e.raw) for e in replayed_on_its_own(log) if e.kind != "status"] == \
           [(e.control, e.raw) for e in events]
