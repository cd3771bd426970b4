"""Tablet handshakes against scripted firmware (no transport): what is sent, what is tolerated."""
from __future__ import annotations

import logging

import pytest

from devices import summagraphics as sg
from devices import wacom
from faces_base.errors import UserError


class ScriptedLink:
    """A link whose tablet answers from a table: command bytes -> reply bytes."""

    name = "scripted"

    def __init__(self, replies: dict[bytes, bytes]):
        self.replies = replies
        self.sent: list[bytes] = []
        self.waits: list[float] = []
        self._input = bytearray()

    def write(self, data: bytes) -> None:
        self.sent.append(data)
        self._input += self.replies.get(data, b"")

    def sleep(self, seconds: float) -> None:
        self.waits.append(seconds)

    def discard_input(self) -> None:
        self._input.clear()

    def read_until(self, terminator: bytes, timeout: float) -> bytes:
        end = self._input.find(terminator)
        cut = len(self._input) if end < 0 else end + len(terminator)
        data = bytes(self._input[:cut])
        del self._input[:cut]
        return data

    def read_exact(self, count: int, timeout: float) -> bytes:
        data = bytes(self._input[:count])
        del self._input[:count]
        return data

    def settings_text(self) -> str:
        return "9600 baud, 8O1"


def test_summa_handshake_sends_the_sequence_and_reads_the_replies():
    link = ScriptedLink({b"z?": b"MM1201 V2\r", b"a": sg.encode_report(5850, 5850)})
    info = sg.run_handshake(link, lpi=500, increment=2, mode="stream")
    assert link.sent == [b"\x00", b"B", b"z?", b"h", b"a", b"zb", b"z9", b"b", b"I\"", b"F", b"@"]
    assert link.waits[0] == sg.RESET_WAIT
    assert info == sg.SummaInfo("MM1201 V2", 5850, 5850, 500)


def test_summa_without_a_configuration_packet_still_opens(caplog):
    link = ScriptedLink({b"z?": b"\x01MM1102\r"})
    with caplog.at_level(logging.WARNING):
        info = sg.run_handshake(link)
    assert info.firmware == "MM1102" and (info.max_x, info.max_y) == (0, 0)
    assert "no configuration packet" in caplog.text


def test_summa_silence_is_a_clear_error():
    with pytest.raises(UserError, match=r"no answer .* firmware id request \(z\?\) .* \(9600 baud, 8O1\)"):
        sg.run_handshake(ScriptedLink({}), reply_timeout=0.1)


def test_wacom_handshake_queries_then_configures():
    link = ScriptedLink({wacom.REQUEST_MODEL: b"~#CT-0405-R V1.2\r",
                         wacom.REQUEST_SETTINGS: b"~R0000C910,000,00,1000,1000\r",
                         wacom.REQUEST_MAX_COORDINATES: b"~C5000,3700\r"})
    info = wacom.run_handshake(link)
    assert link.sent == [wacom.STOP, wacom.REQUEST_MODEL, wacom.REQUEST_SETTINGS,
                         wacom.REQUEST_MAX_COORDINATES, *wacom.SETUP_SEQUENCE]
    assert info == wacom.WacomInfo("CT-0405-R", "1.2", 5000, 3700, 1000, 1000)


def test_wacom_tolerates_replies_without_cr_and_unanswered_queries(caplog):
    link = ScriptedLink({wacom.REQUEST_MODEL: b"~#CT-0405 V1.1"})  # no CR, like a PenPartner
    with caplog.at_level(logging.WARNING):
        info = wacom.run_handshake(link)
    assert (info.model, info.version) == ("CT-0405", "1.1")
    assert (info.max_x, info.resolution_x) == (wacom.DEFAULT_MAX, wacom.DEFAULT_RESOLUTION)
    assert "assuming" in caplog.text


def test_wacom_silence_and_nonsense_are_clear_errors():
    with pytest.raises(UserError, match=r"no answer from the tablet to ~# \(model and ROM version\)"):
        wacom.run_handshake(ScriptedLink({}))
    with pytest.raises(UserError, match="unexpected answer to ~#"):
        wacom.run_handshake(ScriptedLink({wacom.REQUEST_MODEL: b"~#??\r"}))
