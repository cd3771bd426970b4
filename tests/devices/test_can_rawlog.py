"""CAN devices' faces raw log (log=FILE.raw): replayed, it gives the very events the live device gave."""
from __future__ import annotations

import can

from devices import open_device
from devices.can import decode_raw_frame, encode_raw_frame
from devices.replay import replay_file
from sim.simulator import simulator_of

from device_support import can_faults_pulled_longer


def test_a_frame_round_trips_through_its_raw_chunk():
    for ident, extended in ((0x123, False), (0x18FF50E5, True)):
        frame = can.Message(arbitration_id=ident, is_extended_id=extended, data=b"\x01\x02\x03")
        back = decode_raw_frame(encode_raw_frame(frame))
        assert (back.arbitration_id, back.is_extended_id, bytes(back.data)) == (ident, extended, b"\x01\x02\x03")


def test_live_events_and_replayed_events_are_identical_through_faults(tmp_path):
    log = tmp_path / "box.raw"
    scenario = can_faults_pulled_longer(tmp_path)
    device = open_device(f"sim+can://?scenario={scenario}&log={log}")
    try:
        assert simulator_of(device).finished.wait(30)
    finally:
        device.close()
    live = device.poll()
    replayed = replay_file(log).events
    fields = lambda e: (e.control, e.raw, e.value, e.time, e.kind, e.pressed)  # noqa: E731
    assert [fields(e) for e in live] == [fields(e) for e in replayed]
    assert any(e.control == "connection" and e.value == 0.0 for e in live)   # the unplug is in the log too
    assert sum(e.kind == "axis" for e in live) > 20
