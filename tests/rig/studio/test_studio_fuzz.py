"""Fuzzing the studio's messages (hypothesis over the message schema of rig/studio/protocol.py).

Whatever a page sends, the protocol returns a checked message or refuses it with one line;
the studio acts on a checked message or refuses it with one line (ProtocolError or
UserError), never another exception; over a WebSocket every message gets one reply.
"""
from __future__ import annotations

import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from studio_support import start_studio
from test_studio_server import page, reply

from faces_base.errors import UserError
from faces_base.fields import Choice, Flag, Number, Text, Whole
from rig.studio.protocol import COMMON, MESSAGES, Obj, PointPair, ProtocolError, parse_message

# Messages the fuzzing leaves out of the studio's own state: they start the live rig's threads.
THREADED = {"rig_start", "rig_overdub", "rig_stop"}

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-2**60, 2**60) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=30),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12)


def valid(spec):
    """Values the spec accepts (names drawn so that some are files, some not)."""
    if isinstance(spec, Number):
        values = st.floats(spec.lo, spec.hi, allow_nan=False)
        return values | st.none() if spec.nullable else values
    if isinstance(spec, Whole):
        return st.integers(spec.lo, spec.hi)
    if isinstance(spec, Choice):
        return st.sampled_from(spec.choices)
    if isinstance(spec, Text):
        return st.sampled_from(["AU12", "AU1", "happiness", "x.scr", "a/b.head", "lib.toml", "sub/r.toml",
                                "../up.head", "/etc/passwd", "take1", "AU12,AU6"]) | \
            st.text(st.characters(min_codepoint=32, max_codepoint=0x2FF), max_size=min(spec.max_len, 40))
    if isinstance(spec, Flag):
        return st.booleans()
    if isinstance(spec, PointPair):
        point = st.lists(st.floats(spec.lo, spec.hi, allow_nan=False), min_size=2, max_size=2)
        return st.lists(point, min_size=2, max_size=2)
    assert isinstance(spec, Obj)
    return st.dictionaries(st.sampled_from(["kind", "name", "keys", "start_frame", "end_frame", "start", "end",
                                            "law", "side", "jaw", "scale", "axis", "at", "to", "region"]),
                           json_values, max_size=6)


@st.composite
def messages(draw, actions=tuple(MESSAGES)):
    """A message as a page might send it: a known action, its fields valid or not, some
    missing, some unknown."""
    action = draw(st.sampled_from(actions))
    fields = {**MESSAGES[action], **COMMON}
    out = {"action": action}
    for name, (spec, required) in fields.items():
        if draw(st.booleans()) or (required and draw(st.integers(0, 9)) > 0):
            out[name] = draw(valid(spec) if draw(st.integers(0, 4)) else json_values)
    if draw(st.integers(0, 9)) == 0:
        out[draw(st.text(min_size=1, max_size=8))] = draw(json_values)
    return out


def one_line(text: str) -> bool:
    return bool(text) and "\n" not in text and len(text) < 1000


@settings(max_examples=200, deadline=None)
@given(messages())
def test_the_protocol_checks_or_refuses_in_one_line(msg):
    try:
        checked = parse_message(json.dumps(msg))
    except ProtocolError as exc:
        assert one_line(str(exc)), str(exc)
        return
    fields = {**MESSAGES[checked["action"]], **COMMON}
    for name, value in checked.items():
        if name == "action":
            continue
        spec = fields[name][0]
        if isinstance(spec, Number) and value is not None:
            assert math.isfinite(value) and spec.lo <= value <= spec.hi
        if isinstance(spec, Choice):
            assert value in spec.choices
        if isinstance(spec, Text):
            assert len(value) <= spec.max_len and all(ord(c) >= 32 for c in value)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200) | st.binary(max_size=200).map(lambda b: b.decode("latin-1")) | json_values.map(json.dumps))
def test_any_text_is_checked_or_refused_in_one_line(text):
    try:
        parse_message(text)
    except ProtocolError as exc:
        assert one_line(str(exc))


@pytest.fixture(scope="module")
def fuzzed_studio(tmp_path_factory):
    from rig.studio.state import Studio
    from rig.studio.workspace import Workspace

    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "x.scr").write_text("FRAME_RATE 25\nAU 12\nSTART_FRAME 0\nEND_FRAME 10\n")
    return Studio(Workspace(folder)), folder


def test_the_studio_acts_or_refuses_in_one_line(fuzzed_studio):
    studio, folder = fuzzed_studio
    actions = tuple(a for a in MESSAGES if a not in THREADED)
    acted = [0]

    # enough examples that, whatever the seed, more than 15 reach the studio: at 150, 11 to
    # 45 did over ten seeds, at 400, 61 to 84
    @settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(messages(actions))
    def act(msg):
        try:
            checked = parse_message(json.dumps(msg))
        except ProtocolError:
            return
        try:
            studio.apply(checked)
            acted[0] += 1
        except (ProtocolError, UserError) as exc:
            assert one_line(str(exc).splitlines()[0])
        studio.frame()                          # the face is still there to draw
        json.dumps(studio.snapshot())           # and the state to send

    act()
    assert acted[0] > 15                        # the fuzzing reaches the studio, not only the checks
    outside = {p.name for p in folder.parent.iterdir()} - {folder.name}
    assert not any(name in outside for name in ("up.head", "passwd"))


def test_every_fuzzed_message_over_the_wire_gets_one_reply(tmp_path):
    server = start_studio(tmp_path)
    ws, _ = page(server)
    actions = tuple(a for a in MESSAGES if a not in THREADED)
    count = [0]
    try:
        @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
        @given(messages(actions))
        def over_the_wire(msg):
            count[0] += 1
            msg = {**msg, "seq": count[0]}
            ws.send(json.dumps(msg))
            answer = reply(ws, timeout=30)
            assert answer["type"] in ("ok", "error")
            if answer["type"] == "error":
                assert one_line(answer["message"])
                assert ": failed: " not in answer["message"], answer["message"]     # no unforeseen exception
            assert answer.get("seq") in (count[0], None)

        over_the_wire()
        ws.send(json.dumps({"action": "reset", "seq": 10**6}))
        assert reply(ws)["type"] == "ok"
    finally:
        ws.close()
        server.close()
