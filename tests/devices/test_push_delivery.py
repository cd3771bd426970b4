"""Push backends (MIDI, CAN) deliver from their transport's own thread straight into the
device's one queue: no second queue, no hand-off to the reader thread."""
from __future__ import annotations

import itertools
import os
import queue
import threading

import can
import mido

from devices.can import DEFAULT_DBC, CanDevice, load_dbc
from devices.midi import MidiDevice
from devices.midi_profiles import load_midi_profile

from device_support import wait_for


class CallbackPort(mido.ports.BaseInput):
    """A mido input port whose messages the test sends with `arrive`, on the test's own thread."""

    def __init__(self, callback, early: list[mido.Message]):
        super().__init__("test port")
        self.callback = callback
        for message in early:          # what a surface sends the moment its port opens
            callback(message)

    def arrive(self, message: mido.Message) -> None:
        self.callback(message)


def own_queues(device) -> list[str]:
    """The queues the device object itself holds (its one queue lives in its Delivery)."""
    return [name for name, value in vars(device).items() if isinstance(value, queue.Queue)]


def test_a_midi_message_is_in_the_queue_when_the_callback_returns():
    ports: list[CallbackPort] = []

    def open_port(callback):
        ports.append(CallbackPort(callback, [mido.Message("control_change", channel=0, control=1, value=0)]))
        return ports[-1]

    heard: list[tuple[str, str]] = []
    device = MidiDevice("midi://test", open_port, lambda: True, profile=load_midi_profile("generic"))
    device.add_listener(lambda e: heard.append((e.control, threading.current_thread().name)))
    with device:
        first = device.poll()
        ports[-1].arrive(mido.Message("control_change", channel=0, control=1, value=64))
        now = device.poll()                       # no waiting: the callback has delivered it
    assert [(e.control, e.value) for e in first] == [("connection", 1.0), ("cc:1:1", 0.0)]   # early: after connect
    assert [(e.control, e.raw) for e in now] == [("cc:1:1", 64)]
    here = threading.current_thread().name
    assert heard[-1] == ("cc:1:1", here)          # the listener ran on the port's thread, not the reader's
    assert own_queues(device) == []


_channels = itertools.count()


def test_a_can_frame_is_delivered_on_the_notifiers_thread():
    db = load_dbc(DEFAULT_DBC)
    channel = f"faces-test-push-{os.getpid()}-{next(_channels)}"
    heard: list[tuple[str, str]] = []
    device = CanDevice("can://virtual/" + channel,
                       lambda: can.Bus(interface="virtual", channel=channel, can_filters=db.filters()), db)
    device.add_listener(lambda e: heard.append((e.control, threading.current_thread().name)))
    message, _ = next(iter(db.frames.values()))
    data = message.encode({s.name: 1 for s in message.signals}, scaling=False, strict=False)
    sender = can.Bus(interface="virtual", channel=channel)
    try:
        with device:
            sender.send(can.Message(arbitration_id=message.frame_id, is_extended_id=message.is_extended_frame,
                                    data=data))
            wait_for(lambda: any(c != "connection" for c, _ in heard), "the frame's events")
            threads = {name for control, name in heard if control != "connection"}
            reader = device._thread.name
    finally:
        sender.shutdown()
    assert threads and reader not in threads     # decoded where the Notifier received it
    assert own_queues(device) == []
