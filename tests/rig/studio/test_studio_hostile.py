"""The studio under a hostile local user: slow readers, odd files, odd names, odd messages.

Every case here once stalled, froze or crashed the studio (or wrote where it should not);
each now gets one clean line, and the other pages go on being served.
"""
from __future__ import annotations

import http.client
import json
import logging
import os
import socket
import threading
import time

import pytest

from studio_support import start_studio
from test_studio_server import get, page, reply

from rig.benchmarks.studio import stalled_page


def wait_for(condition, timeout=30.0, what="the condition"):
    """Poll `condition` until it is true (the studio runs on its own thread)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture
def studio(tmp_path):
    server = start_studio(tmp_path)
    yield server
    server.close()


def send(ws, **msg):
    ws.send(json.dumps(msg))
    return reply(ws)


def moved(ws, seq, value):
    """A slider move and the milliseconds until its reply."""
    start = time.monotonic()
    ws.send(json.dumps({"action": "set", "name": "AU12", "value": value, "drag": True, "seq": seq}))
    answer = reply(ws)
    assert answer == {"type": "ok", "action": "set", "seq": seq}
    return (time.monotonic() - start) * 1000.0


def stalled_outbox(server, sock, for_seconds=0.3):
    """The outbox of the page on `sock` once one send to it has waited `for_seconds` (its
    socket is full), else None."""
    name = f"page 127.0.0.1:{sock.getsockname()[1]}"

    def find():
        now = time.monotonic()
        for outbox in server.server.pages.values():
            if outbox.name == name and outbox.sending_since is not None and now - outbox.sending_since > for_seconds:
                return outbox
        return None

    return server.call(find)


# ------------------------------------------------------------------ 1. a page that never reads
def test_a_page_that_never_reads_does_not_stall_the_others(studio):
    stalled = stalled_page(studio.port)
    ws, _ = page(studio)
    try:
        # Moves until the stalled page's socket is full and its sender waits (faces replaced
        # unsent): the state in which every page used to stall.
        seq = 0
        while stalled_outbox(studio, stalled) is None:
            seq += 1
            moved(ws, seq, (seq % 2) * 0.9)
            assert seq < 5000, "the stalled page's sender never filled its socket"
        latencies = sorted(moved(ws, seq + k, (k % 2) * 0.8 + 0.1) for k in range(1, 21))
        # answered within 200 ms (18 of 20: a loaded machine may hold one back; it used to be
        # many seconds, every one of them)
        assert latencies[17] < 200 and latencies[-1] < 2000, latencies
        again, _ = page(studio)                          # a new page is served at once
        assert send(again, action="set", name="AU1", value=0.3, seq=1)["type"] == "ok"
        again.close()
        held = stalled_outbox(studio, stalled)
        assert held.queued == 0 and held.dropped > 0     # only the newest face waits for it
        # the rig's faces still reach the reading page
        state = studio.server.studio

        def rig_frame(value):
            state.source, state.rig_values = "rig", {"AU12": value}
            studio.server._rig_news("frame")

        for value in (0.2, 0.6):
            studio.call(rig_frame, value)
            wait_for(lambda: isinstance(ws.recv(timeout=5), bytes), what="a rig frame")
    finally:
        stalled.close()
        ws.close()


def test_a_page_that_stays_stalled_is_closed(studio):
    studio.server.stall_seconds = 0.5
    stalled = stalled_page(studio.port)
    ws, _ = page(studio)
    try:
        seq = 0
        while stalled_outbox(studio, stalled, 0.0) is None and seq < 5000:
            seq += 1
            moved(ws, seq, (seq % 2) * 0.9)
        wait_for(lambda: studio.call(lambda: len(studio.server.pages)) == 1, what="the stalled page closed")
        stalled.settimeout(10)
        with pytest.raises((ConnectionError, OSError)):     # its connection was aborted
            while stalled.recv(1 << 20):
                pass
            raise ConnectionResetError("closed")
        assert moved(ws, seq + 1, 0.5) < 1000
    finally:
        stalled.close()
        ws.close()


def test_a_burst_of_moves_is_one_face_and_every_move_is_answered(studio):
    ws, _ = page(studio)
    before = studio.call(lambda: studio.server.faces_made)
    for seq in range(1, 201):
        ws.send(json.dumps({"action": "set", "name": "AU12", "value": seq / 200, "drag": True, "seq": seq}))
    seqs = [reply(ws)["seq"] for _ in range(200)]
    assert seqs == list(range(1, 201))
    assert studio.call(lambda: studio.server.faces_made) - before < 200
    assert studio.call(lambda: studio.server.studio.expressions.editor.intensities["AU12"]) == pytest.approx(1.0)
    ws.close()


# ------------------------------------------------------------------ 3, 4. files on the loop
def test_a_fifo_is_refused_and_never_waited_on(studio, tmp_path):
    os.mkfifo(tmp_path / "fifo.scr")
    os.mkfifo(tmp_path / "fifo.toml")
    ws, _ = page(studio)
    answer = send(ws, action="script_open", path="fifo.scr")
    assert answer["type"] == "error" and "not a regular file" in answer["message"]
    answer = send(ws, action="rig_start", mapping="fifo.toml")
    assert answer["type"] == "error" and "not a regular file" in answer["message"]
    other, welcome = page(studio)                        # hellos go on
    assert welcome["type"] == "welcome"
    other.close()
    ws.close()


def test_a_file_message_that_never_ends_is_refused_and_the_loop_goes_on(studio, tmp_path, monkeypatch):
    import faces_core.animate.script as script

    (tmp_path / "slow.scr").write_text("FRAME_RATE 25\n")
    release = threading.Event()
    real = script.read_script

    def never_ending(*args, **kwargs):
        release.wait(30)
        return real(*args, **kwargs)

    monkeypatch.setattr(script, "read_script", never_ending)
    studio.server.file_seconds = 0.3
    ws, _ = page(studio)
    try:
        answer = send(ws, action="script_open", path="slow.scr", seq=1)
        assert answer["type"] == "error" and "no answer within 0.3 s" in answer["message"]
        other, welcome = page(studio)                    # the loop serves a new page meanwhile
        assert welcome["type"] == "welcome"
        release.set()                                    # the thread ends; the studio is free again
        assert send(other, action="set", name="AU1", value=0.2, seq=1)["type"] == "ok"
        other.close()
    finally:
        release.set()
        ws.close()


# ------------------------------------------------------------------ 6. a dangling symlink
def test_a_dangling_symlink_in_the_workspace_does_not_break_the_hello(studio, tmp_path):
    (tmp_path / "gone.scr").symlink_to(tmp_path / "nowhere.scr")
    (tmp_path / "gone").symlink_to(tmp_path / "no-folder")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    ws, welcome = page(studio)
    assert welcome["state"]["takes"] == []
    from rig.studio.workspace import Workspace

    assert Workspace(tmp_path).listing((".scr",)) == []
    assert send(ws, action="script_open", path="loop")["type"] == "error"
    ws.close()


# ------------------------------------------------------------------ 7. deep JSON
@pytest.mark.parametrize("depth", [17, 1000, 100_000])
def test_deeply_nested_json_gets_one_line(studio, depth):
    ws, _ = page(studio)
    ws.send('{"action": "construct", "step": ' + "[" * depth + "]" * depth + "}")
    answer = reply(ws)
    assert answer["type"] == "error" and "nested deeper than" in answer["message"]
    assert "\n" not in answer["message"]
    assert send(ws, action="reset")["type"] == "ok"         # the connection stays
    ws.close()


# ------------------------------------------------------------------ the smaller ones
def test_the_host_port_must_be_the_servers(studio):
    for host in (f"127.0.0.1:{studio.port + 1}", "127.0.0.1:notaport", "127.0.0.1", "[::1]:1"):
        conn = http.client.HTTPConnection("127.0.0.1", studio.port, timeout=10)
        conn.request("GET", "/", headers={"Host": host})
        assert conn.getresponse().status == 403, host
        conn.close()
    conn = http.client.HTTPConnection("127.0.0.1", studio.port, timeout=10)
    conn.request("GET", "/", headers={"Host": f"localhost:{studio.port}"})
    assert conn.getresponse().status == 200
    conn.close()


def test_a_long_static_name_is_not_found(studio):
    base = f"http://127.0.0.1:{studio.port}/static/"
    assert get(base + "a" * 300 + ".js")[0] == 404
    assert get(base + "a" * 250 + ".js")[0] == 404


def test_saves_make_their_folders_and_names_are_one_line(studio, tmp_path):
    ws, _ = page(studio)
    assert send(ws, action="head_save", path="heads/mine.head")["type"] == "ok"
    assert (tmp_path / "heads" / "mine.head").is_file()
    assert send(ws, action="library_save", path="libs/mine.toml")["type"] == "ok"
    assert (tmp_path / "libs" / "mine.toml").is_file()
    for msg in ({"action": "head_save", "path": "two\nlines.head"},
                {"action": "commit", "name": "smile\nfrown"},
                {"action": "script_open", "path": "a\rb.scr"}):
        answer = send(ws, **msg)
        assert answer["type"] == "error" and "control character" in answer["message"], msg
    assert not any("\n" in p.name for p in tmp_path.rglob("*"))
    ws.close()


@pytest.mark.parametrize("how", ["half a frame", "moves unanswered"])
def test_a_client_gone_mid_message_is_one_log_line(studio, caplog, how):
    caplog.set_level(logging.INFO)
    ws, _ = page(studio)
    sock = ws.socket
    name = f"page 127.0.0.1:{sock.getsockname()[1]}"
    if how == "half a frame":      # a masked text frame announcing 1000 bytes, 10 of them sent
        sock.sendall(bytes([0x81, 0x80 | 126]) + (1000).to_bytes(2, "big") + b"\x00\x00\x00\x00" + b"x" * 10)
    else:                          # moves whose faces and replies find the connection reset
        for seq in range(1, 31):
            ws.send(json.dumps({"action": "set", "name": "AU12", "value": (seq % 2) * 0.9, "seq": seq}))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00\x00\x00\x00\x00")
    sock.close()                   # linger 0: a reset, not a close
    wait_for(lambda: studio.call(lambda: len(studio.server.pages)) == 0, what="the page forgotten")
    other, _ = page(studio)
    assert send(other, action="reset")["type"] == "ok"
    other.close()
    tracebacks = [r for r in caplog.records if r.exc_info and r.name.startswith(("aiohttp", "rig.studio"))]
    assert not tracebacks, [r.getMessage() for r in tracebacks]
    gone = [r.getMessage() for r in caplog.records if name in r.getMessage()]
    assert len(gone) <= 1 and all("\n" not in line for line in gone), gone


def test_a_state_message_carries_only_what_changed(studio, tmp_path):
    ws, _ = page(studio)
    assert send(ws, action="script_new")["type"] == "ok"
    many = [[f, (f % 10) / 10] for f in range(10_000)]
    answer = send(ws, action="script_edit", op="add", item={"kind": "au", "name": "AU12", "keys": many})
    assert answer["type"] == "error" and "more than the 1000" in answer["message"]
    keys = many[:1000]
    for _ in range(5):
        ws.send(json.dumps({"action": "script_edit", "op": "add",
                            "item": {"kind": "au", "name": "AU12", "keys": keys}}))
        assert reply(ws)["type"] == "ok"
    ws.send(json.dumps({"action": "mode", "mode": "wire"}))
    sizes = []
    while True:
        data = ws.recv(timeout=10)
        if isinstance(data, str):
            msg = json.loads(data)
            if msg["type"] == "state":
                sizes.append(len(data))
                assert "script" not in msg["state"] and msg["state"]["mode"] == "wire"
            if msg["type"] == "ok" and msg["action"] == "mode":
                break
    assert sizes and max(sizes) < 2000
    ws.close()


def test_a_device_socket_that_sends_gets_an_error_and_binary_is_refused(studio):
    from websockets.sync.client import connect

    device = connect(f"ws://127.0.0.1:{studio.port}/ws?role=device").__enter__()
    device.send(json.dumps({"action": "reset"}))
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        msg = json.loads(device.recv(timeout=10))
        if msg["type"] == "error":
            break
    assert "only listens" in msg["message"]
    device.close()
    ws, _ = page(studio)
    ws.send(b"\x00\x01")
    assert "binary" in reply(ws)["message"]
    ws.close()


def test_closing_an_unreading_page_does_not_wait_on_it():
    """Outbox.close aborts the transport: nothing is awaited on a page that stopped reading."""
    import asyncio

    from rig.studio.outbox import Outbox

    class Transport:
        aborted = False

        def abort(self):
            self.aborted = True

    async def scenario():
        transport = Transport()
        box = Outbox(ws=None, transport=transport, name="page", max_queued=3)
        for kind in ("frame", "frame", "state", "frame"):
            box.latest(kind, kind)
        assert len(box._items) == 2 and box.dropped == 2      # one place per kind, newest value
        for text in ("a", "b", "c"):
            box.put(text)
        assert not box.closed
        box.put("d")                                          # the fourth: the queue is full
        assert box.closed and transport.aborted and "not reading" in box.why_closed

    # on a thread of its own: the browser tests' Playwright may hold this thread's loop
    failed = []
    thread = threading.Thread(target=lambda: failed.extend(_errors(lambda: asyncio.run(scenario()))))
    thread.start()
    thread.join(30)
    assert not failed, failed


def _errors(fn):
    try:
        fn()
    except BaseException as exc:  # noqa: BLE001 - reported to the test's thread
        return [exc]
    return []
