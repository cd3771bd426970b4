"""A UDP listener for network sources (Live Link Face, OSC): loopback unless asked, size-limited.

A face tracker on the network is an open door: by default the rig listens on 127.0.0.1
only, and binding any other address needs the user to say so (``allow_remote=1`` in the
device URL, or ``--host`` on a command, which sets it). Datagrams larger than the
protocol's limit are read whole, counted and thrown away, never decoded.
"""
from __future__ import annotations

import ipaddress
import select
import socket
import time as _time
from collections.abc import Callable

from devices.base import ChunkDecoder, ControlEvent, Device, TransportLost, close_quietly
from devices.url import DeviceURL
from faces_base.errors import UserError

#: what a device counts when a datagram exceeds its size limit
OVERSIZED = "oversized packets"


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and 'localhost'."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def listen_address(url: DeviceURL, default_port: int) -> tuple[str, int]:
    """(host, port) a listener binds: the URL's ``HOST:PORT`` target (default 127.0.0.1 and
    `default_port`); a host that is not loopback is refused unless ``allow_remote=1``."""
    target = url.target.strip().strip("/")
    host, port = "127.0.0.1", default_port
    if target:
        if target.startswith("["):                  # [::1]:9000
            inner, _, rest = target[1:].partition("]")
            host = inner
            port_text = rest.lstrip(":")
        else:
            host, sep, port_text = target.rpartition(":")
            if not sep:
                host, port_text = target, ""
        host = host or "127.0.0.1"
        if port_text:
            try:
                port = int(port_text)
            except ValueError:
                raise UserError(f"device URL {url.text!r}: expected HOST:PORT, port {port_text!r} "
                                "is not a number") from None
            if not 0 <= port <= 65535:
                raise UserError(f"device URL {url.text!r}: port {port} is not in 0..65535")
    if not is_loopback(host) and not url.get_bool("allow_remote", False):
        raise UserError(f"device URL {url.text!r}: refusing to listen on {host} (not loopback): anyone on "
                        "that network could drive the face; add allow_remote=1 to the URL (or give "
                        "faces perform --host) if you mean it")
    return host, port


class UdpListener:
    """A bound UDP socket read one datagram at a time, with a size limit."""

    def __init__(self, host: str, port: int, max_size: int):
        self.max_size = max_size
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except OSError:
            self.sock.close()
            raise
        self.sock.setblocking(False)

    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port): the port the OS chose when 0 was asked."""
        host, port = self.sock.getsockname()[:2]
        return host, port

    def receive(self, timeout: float) -> tuple[bytes, float, bool] | None:
        """One datagram within `timeout` s as (data, arrival time, oversized), or None."""
        ready, _, _ = select.select([self.sock], [], [], timeout)
        if not ready:
            return None
        try:
            data = self.sock.recv(self.max_size + 1)
        except BlockingIOError:
            return None
        return data, _time.monotonic(), len(data) > self.max_size

    def close(self) -> None:
        self.sock.close()


class UdpDevice(Device):
    """A device whose chunks are datagrams on a loopback-by-default UDP port, one packet each.

    `after_open` runs once the socket is bound (a simulator then starts sending to
    `address`). The socket stays bound across the device's life: UDP has no connection
    to lose, so a tracker that stops sending is simply silent.
    """

    framing = "packet"

    def __init__(self, url: str, host: str, port: int, decoder: ChunkDecoder, *, max_size: int,
                 raw_log: str | None = None, name: str | None = None,
                 after_open: Callable[[tuple[str, int]], None] | None = None):
        super().__init__(url, raw_log=raw_log, name=name)
        self.host, self.port, self.max_size = host, port, max_size
        self.decoder = decoder
        self._listener: UdpListener | None = None
        self._after_open = after_open

    @property
    def address(self) -> tuple[str, int]:
        """Where the device listens (host, port)."""
        if self._listener is None:
            raise RuntimeError(f"{self.name}: not open")
        return self._listener.address

    def describe(self) -> str:
        if self._listener is None:
            return ""
        host, port = self._listener.address
        return f"listening on UDP {host}:{port}"

    def _open(self) -> None:
        if self._listener is None:
            try:
                self._listener = UdpListener(self.host, self.port, self.max_size)
            except OSError as exc:
                raise UserError(f"{self.name}: cannot listen on UDP {self.host}:{self.port} "
                                f"({exc.strerror or exc}): another program may be listening there; "
                                "name another port in the URL") from None
            if self._after_open is not None:
                self._after_open(self._listener.address)

    def _read(self, timeout: float) -> list[ControlEvent]:
        if self._listener is None:
            raise TransportLost("socket closed")
        got = self._listener.receive(timeout)
        if got is None:
            return []
        data, t, oversized = got
        if oversized:
            self.count_dropped(OVERSIZED)
            return []
        return self._decode_raw(data, t)

    def _close(self) -> None:
        close_quietly(self._listener)
        self._listener = None


#: the schemes whose devices listen on the network (and take a HOST:PORT target)
LISTENING = ("livelink", "osc")


def with_host(url: str, host: str) -> str:
    """A listening device's URL bound to `host` (the user's deliberate ``--host``): the
    target's host replaced, its port kept, and ``allow_remote=1``; other URLs unchanged."""
    from devices.url import format_url, parse_url

    parsed = parse_url(url)
    if parsed.protocol not in LISTENING:
        return url
    target = parsed.target.strip().strip("/")
    port = target.rpartition(":")[2] if ":" in target and not target.endswith("]") else ""
    name = f"[{host}]" if ":" in host else host
    options = dict(parsed.options)
    options["allow_remote"] = "1"
    return format_url(parsed.scheme, f"{name}:{port}" if port else name, options)
