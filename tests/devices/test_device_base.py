"""The device interface: URLs, the registry, the reader thread, listeners, reconnects."""
from __future__ import annotations

import queue
import threading
import time

import pytest

from devices import ControlEvent, Device, open_device, parse_url, register_scheme, schemes
from devices.rawlog import replay
from faces_base.errors import UserError

from device_support import collect_until, wait_for

UNPLUG = object()


def data_of(events):
    """The events that carry data (not the connection status)."""
    return [e for e in events if e.kind != "status"]


class ByteDecoder:
    """One event per byte: enough to check what the device does with chunks."""

    def __init__(self, device: str):
        self.device = device
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def feed(self, data: bytes, time: float | None = None) -> list[ControlEvent]:
        return [ControlEvent(self.device, "slider:1", b, b / 255, time or 0.0) for b in data]


class ScriptedDevice(Device):
    """A backend fed from a queue: bytes are chunks on the wire, UNPLUG pulls the cable."""

    def __init__(self, url: str = "test://scripted", **kwargs):
        self.wire: queue.Queue = queue.Queue()
        self.plugged = threading.Event()
        self.plugged.set()
        self.opens = 0
        self.closes = 0
        super().__init__(url, **kwargs)
        self.reconnect_interval = 0.02
        self.decoder = ByteDecoder(self.name)

    def _open(self) -> None:
        if not self.plugged.is_set():
            raise FileNotFoundError("no such port")
        self.opens += 1

    def _read(self, timeout: float) -> list[ControlEvent]:
        try:
            item = self.wire.get(timeout=timeout)
        except queue.Empty:
            return []
        if item is UNPLUG:
            self.plugged.clear()
            raise OSError("cable pulled")
        t = time.monotonic()
        self._log_raw(item, t)
        return self.decoder.feed(item, t)

    def _close(self) -> None:
        self.closes += 1


def test_url_parts_and_typed_options():
    url = parse_url("summa:///dev/ttyUSB0?baud=9600&lpi=500&mode=stream&loop=yes&area=11.7")
    assert (url.scheme, url.target, url.protocol, url.simulated) == ("summa", "/dev/ttyUSB0", "summa", False)
    assert url.get_int("baud") == 9600 and url.get_float("area") == 11.7 and url.get_bool("loop") is True
    assert url.get_choice("mode", ["stream", "point"]) == "stream"
    assert url.get_int("missing", 7) == 7
    sim = parse_url("sim+summa://?scenario=a%20b.scn")
    assert sim.simulated and sim.protocol == "summa" and sim.target == "" and sim.get_str("scenario") == "a b.scn"
    assert parse_url("midi://nanoKONTROL2 MIDI 1").target == "nanoKONTROL2 MIDI 1"
    assert parse_url("summa://loop://").target == "loop://"
    assert parse_url("nrpn://x?id=0x0102").get_int("id") == 0x102


@pytest.mark.parametrize("text, message", [
    ("summa:/dev/ttyUSB0", "expected SCHEME://TARGET"),
    ("summa:///dev/x?lpi=500&lpi=1000", "given twice"),
    ("://x", "bad scheme"),
])
def test_bad_urls_say_what_was_expected(text, message):
    with pytest.raises(UserError, match=message):
        parse_url(text)


def test_bad_option_values_and_unknown_options():
    url = parse_url("summa:///dev/x?baud=fast&lpi=5000&mode=sideways&typo=1")
    with pytest.raises(UserError, match="baud='fast': expected an integer"):
        url.get_int("baud")
    with pytest.raises(UserError, match="expected an integer in 100..1000"):
        url.get_int("lpi", minimum=100, maximum=1000)
    with pytest.raises(UserError, match="one of stream, point"):
        url.get_choice("mode", ["stream", "point"])
    with pytest.raises(UserError, match="unknown option typo"):
        url.check_options(["baud", "lpi", "mode"])
    with pytest.raises(UserError, match="expected a finite number"):
        parse_url("summa:///dev/x?area=inf").get_float("area")


def test_unknown_scheme_lists_the_known_ones():
    with pytest.raises(UserError) as info:
        open_device("tablet9000:///dev/ttyS0")
    text = str(info.value)
    for name in ("summa", "wacom4", "midi", "hid", "can", "sim+summa", "sim+can"):
        assert name in text
    assert {"summa", "wacom4", "midi", "hid", "can", "sim+summa", "sim+wacom4", "sim+midi", "sim+hid",
            "sim+can"} <= set(schemes())


def test_registry_opens_by_scheme_and_merges_keyword_options():
    seen = {}

    def factory(url):
        seen["url"] = url
        return ScriptedDevice(url.text)

    register_scheme("scripted", factory, "test backend")
    with open_device("scripted://here?a=1", b="2") as device:
        assert device.connected
    assert seen["url"].options == {"a": "1", "b": "2"}
    assert device.closed


def test_events_flow_through_queue_and_listeners_and_timeout_ends():
    heard = []
    with ScriptedDevice() as device:
        device.add_listener(heard.append)
        device.wire.put(b"\x01\x02")
        device.wire.put(b"\x03")
        events = collect_until(device, lambda ev: len(data_of(ev)) >= 3, "three data events")
        start = time.monotonic()
        events += device.events(timeout=0.3)
        assert time.monotonic() - start < 10  # the iterator ended by itself
    data = [e.raw for e in events if e.kind != "status"]
    assert data == [1, 2, 3]
    assert events[0].control == "connection" and events[0].value == 1.0
    assert [e.raw for e in heard if e.kind != "status"] == [1, 2, 3]


def test_close_joins_the_reader_thread_and_releases_the_port():
    device = ScriptedDevice().open()
    thread = device._thread
    assert thread.is_alive()
    device.close()
    assert not thread.is_alive()
    assert device.closes == 1
    device.close()  # twice is harmless
    start = time.monotonic()
    left = list(device.events(timeout=30))  # a closed device ends the iterator at once
    assert time.monotonic() - start < 5
    assert [e.control for e in left] == ["connection"]


def test_events_without_timeout_end_when_closed():
    device = ScriptedDevice().open()
    got = []

    def consume():
        got.extend(device.events(timeout=None))

    heard = []
    device.add_listener(heard.append)
    consumer = threading.Thread(target=consume)
    consumer.start()
    device.wire.put(b"\x05")
    wait_for(lambda: data_of(heard), "the byte to be read")
    device.close()
    consumer.join(timeout=10)
    assert not consumer.is_alive()
    assert [e.raw for e in got if e.kind != "status"] == [5]


def test_a_faulty_listener_does_not_stop_the_device():
    def broken(event):
        raise RuntimeError("listener bug")

    with ScriptedDevice() as device:
        device.add_listener(broken)
        device.wire.put(b"\x07")
        events = collect_until(device, data_of, "the byte past the broken listener")
        events = data_of(events + list(device.events(timeout=0.3)))
    assert [e.raw for e in events] == [7]


def test_unplug_emits_disconnected_then_reconnects_when_the_port_returns():
    with ScriptedDevice() as device:
        device.wire.put(b"\x01")
        device.wire.put(UNPLUG)
        wait_for(lambda: not device.connected, "the cable to be seen pulled")
        time.sleep(0.1)  # several failed reopen attempts
        device.plugged.set()
        wait_for(lambda: device.connected, "the device to reconnect")
        device.wire.put(b"\x02")
        events = collect_until(device, lambda ev: any(e.raw == 2 for e in data_of(ev)), "the byte after reconnecting")
    status = [(e.control, e.value) for e in events if e.kind == "status"]
    assert status == [("connection", 1.0), ("connection", 0.0), ("connection", 1.0)]
    assert [e.raw for e in events if e.kind != "status"] == [1, 2]
    assert device.opens == 2


def test_first_open_failure_reaches_the_caller_as_a_user_error():
    device = ScriptedDevice()
    device.plugged.clear()
    with pytest.raises(UserError, match="cannot open: no such port"):
        device.open()
    assert device.closed


def test_an_unwritable_raw_log_releases_the_simulator(tmp_path):
    scenario = tmp_path / "s.scn"
    scenario.write_text("duration 0.1\n")
    with pytest.raises(UserError, match="cannot write raw log"):
        open_device(f"sim+summa://?scenario={scenario}&log={tmp_path}/no/such/dir/x.rawlog")
    leftover = [t for t in threading.enumerate() if t.name.startswith("simulated summa")]
    assert not any(t.is_alive() for t in leftover)


def test_raw_log_replays_to_identical_events(tmp_path):
    path = tmp_path / "session.rawlog"
    with ScriptedDevice(raw_log=path) as device:
        for chunk in (b"\x01\x02", b"\xff", b"\x00\x80"):
            device.wire.put(chunk)
        device.wire.put(UNPLUG)
        wait_for(lambda: not device.connected, "the cable to be seen pulled")
        device.plugged.set()
        wait_for(lambda: device.connected, "the device to reconnect")
        device.wire.put(b"\x09")
        live = collect_until(device, lambda ev: any(e.raw == 9 for e in data_of(ev)), "the byte after reconnecting")
    decoder = ByteDecoder(device.name)
    assert replay(path, decoder, status=True) == live
    assert replay(path, ByteDecoder(device.name)) == [e for e in live if e.kind != "status"]
    assert decoder.resets == 3  # at each connection mark


class FussyDecoder(ByteDecoder):
    """Fails on the byte 0xEE (a decoder bug) and throws away 0xDD as noise, counting it."""

    def __init__(self, device: str):
        super().__init__(device)
        self._noise = 0

    def feed(self, data: bytes, time: float | None = None) -> list[ControlEvent]:
        if 0xEE in data:
            raise IndexError("a decoder bug")
        self._noise += data.count(0xDD)
        return super().feed(bytes(b for b in data if b != 0xDD), time)

    def take_dropped(self) -> dict[str, int]:
        count, self._noise = self._noise, 0
        return {"malformed bytes": count} if count else {}


class DecodingDevice(ScriptedDevice):
    """Decodes through `_decode_raw`, as every real backend does."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.decoder = FussyDecoder(self.name)

    def _read(self, timeout: float) -> list[ControlEvent]:
        try:
            item = self.wire.get(timeout=timeout)
        except queue.Empty:
            return []
        if isinstance(item, Exception):
            raise item
        return self._decode_raw(item, time.monotonic())


def test_a_decoder_bug_is_logged_counted_and_skipped_not_a_reconnect(caplog):
    with DecodingDevice() as device:
        for chunk in (bytes([1]), bytes([0xEE, 2]), bytes([0xEE]), bytes([3, 0xDD, 0xDD]), bytes([4])):
            device.wire.put(chunk)
        events = collect_until(device, lambda ev: any(e.raw == 4 for e in ev), "the byte after the bad chunks")
        assert [e.raw for e in data_of(events)] == [1, 3, 4]
        assert device.dropped == {"decoder errors": 2, "malformed bytes": 2}
        assert device.opens == 1 and device.connected  # the transport stayed up
        assert device.decoder.resets >= 2  # and the decoder started afresh after each failure
    assert "the decoder failed on a chunk" in caplog.text and "a decoder bug" in caplog.text


def test_a_backend_fault_is_a_counted_read_error_and_a_lost_transport_a_reconnect():
    with DecodingDevice() as device:
        device.wire.put(KeyError("a backend bug"))
        device.wire.put(bytes([5]))
        collect_until(device, lambda ev: any(e.raw == 5 for e in ev), "the byte after the fault")
        assert device.dropped == {"read errors": 1} and device.opens == 1
        device.wire.put(ConnectionResetError("cable pulled"))
        wait_for(lambda: device.opens == 2, "the device to reconnect")
        assert device.dropped == {"read errors": 1}


def test_events_nobody_reads_are_counted_as_unread():
    from devices.base import format_dropped

    with ScriptedDevice(queue_size=3) as device:
        device.wire.put(bytes(range(10)))
        wait_for(lambda: device.dropped.get("unread events", 0) >= 8, "the queue to overflow")
        # the connection event and ten bytes into three places: eight thrown away, three kept
        assert device.dropped == {"unread events": 8} and len(device.poll()) == 3
        assert format_dropped(device.dropped) == "8 unread events" and format_dropped({}) == ""


def test_a_fault_while_reopening_is_counted_and_retried_while_a_port_still_gone_is_not():
    class FaultyReopen(DecodingDevice):
        def _open(self) -> None:
            if self.opens == 1 and not self.plugged.is_set():
                self.plugged.set()
                raise AttributeError("a bug in the handshake")
            super()._open()

    with FaultyReopen() as device:
        device.plugged.clear()
        device.wire.put(ConnectionResetError("cable pulled"))
        wait_for(lambda: device.opens == 2, "the device to reconnect after the fault")
        assert device.dropped == {"reopen errors": 1}
