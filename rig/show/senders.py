"""`--send URL`: the show's outgoing stream, chosen by the URL's scheme.

Each scheme names a sender class, a show listener (a `UdpSender`) that sends every frame
to one UDP receiver (as python-can picks its bus class by interface name):

    osc://HOST:PORT?profile=vmc|faces     rig.show.osc_out.OscSender (VSeeFace, VMC tools)
    livelink://HOST:PORT?subject=NAME     rig.show.livelink_out.LiveLinkSender (Unreal, MetaHumans)
"""
from __future__ import annotations

import socket
from typing import TYPE_CHECKING

from devices.url import DeviceURL, parse_url
from faces_base.errors import UserError
from rig.show.listener import ShowListener

if TYPE_CHECKING:
    from rig.show.loop import PerformanceLoop

#: what --send takes, for errors and help
EXPECTED = "osc://HOST:PORT?profile=vmc|faces or livelink://HOST:PORT?subject=NAME"


def sender_classes() -> dict[str, type[ShowListener]]:
    """Scheme -> sender class (imported here: each module needs this one's helpers)."""
    from rig.show.livelink_out import LiveLinkSender
    from rig.show.osc_out import OscSender

    return {"osc": OscSender, "livelink": LiveLinkSender}


def open_sender(url: str) -> ShowListener:
    """The sender for `url`; a UserError names what --send expects."""
    try:
        scheme = parse_url(url).scheme
    except UserError:
        raise UserError(f"--send {url!r}: expected {EXPECTED}") from None
    classes = sender_classes()
    if scheme not in classes:
        raise UserError(f"--send {url!r}: unknown scheme {scheme!r}; expected {EXPECTED}")
    return classes[scheme](url)


def send_address(url: str, parsed: DeviceURL, example: str) -> tuple[str, int]:
    """(host, port) of a sender's URL ``SCHEME://HOST:PORT``; both must be given."""
    host, _, port_text = parsed.target.strip("/").rpartition(":")
    try:
        port = int(port_text)
    except ValueError:
        raise UserError(f"--send {url!r}: expected {parsed.scheme}://HOST:PORT, e.g. {example}") from None
    if not 0 < port < 65536:
        raise UserError(f"--send {url!r}: port {port} is not in 1..65535")
    return host.strip("[]") or "127.0.0.1", port


class UdpSender(ShowListener):
    """What every sender does with its socket: a packet a frame to one receiver, a failed
    send (no route, a receiver gone) counted in `errors` and never stopping the show, and
    the socket closed when the show stops."""

    def __init__(self, url: str, address: tuple[str, int]):
        self.url = url
        self.address = address
        self.sent = 0
        self.errors = 0
        self._sock = socket.socket(socket.AF_INET6 if ":" in address[0] else socket.AF_INET, socket.SOCK_DGRAM)

    def send_packet(self, packet: bytes) -> None:
        try:
            self._sock.sendto(packet, self.address)
            self.sent += 1
        except OSError:
            self.errors += 1

    def close(self) -> None:
        self._sock.close()

    def stopped(self, loop: PerformanceLoop) -> None:
        self.close()
