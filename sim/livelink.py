"""A simulated iPhone running Live Link Face: a scenario sent as its UDP packets.

Scenario controls are the channel names, ``arkit:jawOpen``, ``arkit:headYaw`` ...
(devices.arkit.CHANNELS); channels without a curve are sent as 0. Packets go at
``rate`` per second (60, the app's default) with the subject name ``subject``.

``sim+livelink://?scenario=FILE.scn[&subject=iPhone][&rate=60][&loop=1]`` opens the real
Live Link Face driver on a loopback port and plays the scenario to it.
"""
from __future__ import annotations

from devices.arkit import CHANNELS, control
from devices.livelink import LiveLinkFrame, encode_packet, open_url as open_livelink
from devices.udp import UdpDevice
from devices.url import DeviceURL
from sim.network import NetworkTracker
from sim.scenario import scenario_for
from sim.simulator import attach_simulator

DEVICE_ID = "5B4E0C2A-7D4F-4F0B-9E8A-1C2D3E4F5A6B"
DEFAULT_RATE = 60.0


def packet_encoder(subject: str, rate: float):
    """The encoder of one frame's packet from the scenario's values."""
    fps = (round(rate), 1)

    def encode(frame: int, t: float, values: dict[str, float]) -> list[bytes]:
        channels = tuple(float(values.get(control(name), 0.0)) for name in CHANNELS)
        return [encode_packet(LiveLinkFrame(DEVICE_ID, subject, frame, 0.0, fps, channels))]

    return encode


def open_url(url: DeviceURL) -> UdpDevice:
    """``sim+livelink://?scenario=FILE.scn&subject=NAME&rate=60&loop=1``."""
    scenario = scenario_for(url)
    rate = url.get_float("rate", DEFAULT_RATE, minimum=1.0, maximum=240.0) or DEFAULT_RATE
    subject = url.get_str("subject") or "iPhone"
    tracker = NetworkTracker(scenario, rate, packet_encoder(subject, rate), {control(n) for n in CHANNELS},
                             loop=bool(url.get_bool("loop", False)), name="simulated Live Link Face")
    device = open_livelink(url if url.target else _any_port(url), after_open=tracker.start)
    attach_simulator(device, tracker)
    return device


def _any_port(url: DeviceURL) -> DeviceURL:
    """The simulated phone sends to whatever loopback port the OS gives the driver."""
    return DeviceURL(url.text, url.scheme, "127.0.0.1:0", url.options)
