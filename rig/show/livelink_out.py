"""The live face sent to Unreal as Live Link Face packets, so a MetaHuman follows the rig.

``--send livelink://HOST:PORT?subject=NAME`` on `faces perform` sends one packet per
frame over UDP, the layout an iPhone running Live Link Face sends and Unreal's Live Link
Face source reads (devices.livelink.encode_packet; the rig's own ``livelink://`` source
decodes it): the 52 ARKit blendshapes, head yaw/pitch/roll and both eyes' angles, worked
out from the frame's targets by rig.show.arkit_out (the ARKit -> FACS table read
backwards). The packet's subject is NAME (``faces`` when not given): Unreal lists it as a
Live Link subject of that name. Its frame time is the show's frame number at the show's
frame rate; the device id is a UUID fixed by the subject name, so Unreal sees the same
device run after run.

Sending never stops the show: a failed send (no route, a receiver gone) is counted in
`errors` and the next frame is sent as usual.
"""
from __future__ import annotations

import uuid
from collections.abc import Mapping
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np

from devices.livelink import DEFAULT_PORT, LiveLinkFrame, encode_packet
from devices.url import parse_url
from faces_base.errors import UserError
from rig.show.arkit_out import ArkitChannels
from rig.show.senders import UdpSender, send_address

if TYPE_CHECKING:
    from rig.show.loop import FrameReport, PerformanceLoop

DEFAULT_SUBJECT = "faces"
#: Live Link Face's names are short; the packet carries at most this many bytes of it
MAX_SUBJECT = 255


def frame_rate(fps: float) -> tuple[int, int]:
    """The show's frame rate as the packet's numerator and denominator (29.97 -> 2997/100)."""
    rate = Fraction(fps).limit_denominator(1001)
    return rate.numerator, rate.denominator


class LiveLinkSender(UdpSender):
    """Sends each frame to one Live Link receiver; see the module docstring."""

    def __init__(self, url: str, *, table_path: str | None = None):
        from rig.mapping.face_table import load_face_table

        parsed = parse_url(url)
        if parsed.scheme != "livelink":
            raise UserError(f"--send {url!r}: expected livelink://HOST:PORT?subject=NAME")
        parsed.check_options(["subject"])
        self.subject = parsed.get_str("subject") or DEFAULT_SUBJECT
        if len(self.subject.encode("utf-8")) > MAX_SUBJECT:
            raise UserError(f"--send {url!r}: the subject name is longer than {MAX_SUBJECT} bytes")
        self.device_id = str(uuid.uuid5(uuid.NAMESPACE_URL, f"faces-rig:livelink:{self.subject}")).upper()
        self.channels = ArkitChannels(load_face_table(table_path))
        super().__init__(url, send_address(url, parsed, f"livelink://127.0.0.1:{DEFAULT_PORT}?subject=MetaHuman"))

    def packet(self, values: Mapping[str, float], frame: int, fps: float) -> bytes:
        """The Live Link Face packet of one frame."""
        return encode_packet(LiveLinkFrame(self.device_id, self.subject, frame, 0.0, frame_rate(fps),
                                           self.channels.of(values)))

    def send(self, values: Mapping[str, float], frame: int, fps: float) -> None:
        self.send_packet(self.packet(values, frame, fps))

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        self.send(report.values, report.frame, loop.fps)

    def figures(self) -> dict[str, object]:
        """What was sent, for the show's summary."""
        return {"url": self.url, "subject": self.subject, "frames": self.sent, "errors": self.errors}
