"""The studio server over real sockets: files, WebSocket checks, tokens, studio:// devices."""
from __future__ import annotations

import json
import time
import urllib.error
import urllib.request

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from studio_support import start_studio
from rig.studio.protocol import MAX_MESSAGE


def ws_url(server, extra=""):
    return f"ws://127.0.0.1:{server.port}/ws{extra}"


def origin(server):
    return {"Origin": f"http://127.0.0.1:{server.port}"}


def page(server, extra=""):
    """A page's WebSocket, past its welcome, mesh and first frame."""
    ws = connect(ws_url(server, extra), additional_headers=origin(server), max_size=None).__enter__()
    welcome = json.loads(ws.recv(timeout=10))
    assert welcome["type"] == "welcome"
    assert ws.recv(timeout=10)[:4] == b"MSH1"
    assert isinstance(ws.recv(timeout=10), bytes)
    return ws, welcome


def reply(ws, timeout=10):
    """The next JSON reply (skipping frames and state broadcasts)."""
    deadline = time.monotonic() + timeout
    while True:
        data = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        if isinstance(data, str):
            msg = json.loads(data)
            if msg["type"] in ("ok", "error"):
                return msg


def get(url):
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status, r.read(), r.headers
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read(), exc.headers


def test_page_files_and_shaders(studio_server):
    base = f"http://127.0.0.1:{studio_server.port}"
    status, body, _ = get(base + "/")
    assert status == 200 and b"FACES studio" in body
    assert get(base + "/static/studio.js")[0] == 200
    status, body, _ = get(base + "/shaders/face.vert")
    assert status == 200 and body.startswith(b"#version 300 es")
    for bad in ["/static/..%2Fserver.py", "/static/../server.py", "/static/regions.toml", "/shaders/x.vert"]:
        assert get(base + bad)[0] == 404, bad
    status, body, _ = get(base + "/thumb/happiness.png")
    assert status == 200 and body[:4] == b"\x89PNG"


def test_a_page_under_another_host_name_is_refused(studio_server):
    request = urllib.request.Request(f"http://127.0.0.1:{studio_server.port}/",
                                     headers={"Host": f"evil.example:{studio_server.port}"})
    with pytest.raises(urllib.error.HTTPError) as info:
        urllib.request.urlopen(request, timeout=10)
    assert info.value.code == 403
    import http.client

    conn = http.client.HTTPConnection("127.0.0.1", studio_server.port, timeout=10)
    evil = f"evil.example:{studio_server.port}"
    conn.request("GET", "/ws", headers={"Host": evil, "Origin": f"http://{evil}", "Upgrade": "websocket",
                                        "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
                                        "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ=="})
    assert conn.getresponse().status == 403           # its own Origin matches its Host: still refused
    conn.close()


def test_websocket_from_another_origin_is_refused(studio_server):
    with pytest.raises(InvalidStatus) as info:
        connect(ws_url(studio_server), additional_headers={"Origin": "http://evil.example"})
    assert info.value.response.status_code == 403


def test_every_bad_message_gets_an_error_and_the_server_goes_on(studio_server):
    ws, welcome = page(studio_server)
    assert {g["name"] for g in welcome["layout"]["groups"]} >= {"Brows", "Mouth", "Head"}
    cases = ["{oops", json.dumps({"action": "explode"}),
             json.dumps({"action": "set", "name": "AU12", "value": 7}),
             json.dumps({"action": "set", "name": "AU12", "value": 0.5, "extra": 1}),
             json.dumps({"action": "reset", "pad": "x" * (MAX_MESSAGE + 10)}),
             json.dumps({"action": "head_save", "path": "../../escape.head"}),
             json.dumps({"action": "head_save", "path": "/tmp/escape.head"})]
    for text in cases:
        ws.send(text)
        answer = reply(ws)
        assert answer["type"] == "error" and answer["message"], text[:40]
    ws.send(b"\x00\x01")
    assert reply(ws)["type"] == "error"
    ws.send(json.dumps({"action": "set", "name": "AU12", "value": 0.5, "seq": 9}))
    ok = reply(ws)
    assert ok == {"type": "ok", "action": "set", "seq": 9}
    ws.send(json.dumps({"action": "reset"}))
    assert reply(ws)["type"] == "ok"
    ws.close()


def frame_seq(ws, timeout=10):
    """The seq of the next frame this page is sent."""
    deadline = time.monotonic() + timeout
    while True:
        data = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        if isinstance(data, bytes) and data[:4] != b"MSH1":
            return int.from_bytes(data[4:8], "little")


def frame_then_reply(ws, timeout=10):
    """(frame seq, reply seq) of a change: its face is sent first, what the user waits for."""
    seq = frame_seq(ws, timeout)
    return seq, reply(ws, timeout)["seq"]


def test_each_page_hears_the_seq_of_its_own_last_change(studio_server):
    """A page waits for the frame carrying its own message's seq: another page's numbering
    (which starts again at 1 on every page) must never make it think its change is drawn."""
    first, _ = page(studio_server)
    second, _ = page(studio_server)
    try:
        first.send(json.dumps({"action": "set", "name": "AU12", "value": 0.5, "seq": 40}))
        assert frame_then_reply(first) == (40, 40)
        assert frame_seq(second) == 0
        second.send(json.dumps({"action": "set", "name": "AU12", "value": 0.7, "seq": 1}))
        assert frame_then_reply(second) == (1, 1)
        assert frame_seq(first) == 40
    finally:
        first.send(json.dumps({"action": "reset"}))
        reply(first)
        first.close()
        second.close()


def test_a_token_guards_every_request(tmp_path):
    server = start_studio(tmp_path, token="s3cret")
    try:
        base = f"http://127.0.0.1:{server.port}"
        assert get(base + "/")[0] == 403
        assert get(base + "/static/studio.js")[0] == 403
        assert get(base + "/?token=wrong")[0] == 403
        status, _, headers = get(base + "/?token=s3cret")
        assert status == 200 and "studio_token=s3cret" in headers.get("Set-Cookie", "")
        with pytest.raises(InvalidStatus):
            connect(ws_url(server), additional_headers=origin(server))
        ws, _ = page(server, "?token=s3cret")
        ws.close()
        from devices import open_device
        from faces_base.errors import UserError

        with pytest.raises(UserError, match="token"):
            open_device(f"studio://127.0.0.1:{server.port}")
    finally:
        server.close()


def test_studio_device_gets_the_pages_controls_and_its_raw_log_replays(studio_server, tmp_path):
    from devices import decoder_for, open_device
    from devices.rawlog import read_raw_log, replay

    log = tmp_path / "studio.rawlog"
    url = f"studio://127.0.0.1:{studio_server.port}"
    ws, _ = page(studio_server)
    with open_device(url, log=str(log)) as device:
        for value in (0.25, 0.5, 0.75):
            ws.send(json.dumps({"action": "set", "name": "AU12", "side": "l", "value": value}))
            assert reply(ws)["type"] == "ok"
        ws.send(json.dumps({"action": "gaze", "x": 0.5, "y": -0.2, "z": 2.6}))
        reply(ws)
        events = []
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and len([e for e in events if e.control != "connection"]) < 8:
            events += device.poll()
            time.sleep(0.02)
    ws.send(json.dumps({"action": "reset"}))
    reply(ws)
    ws.close()
    controls = [(e.control, round(e.value, 3)) for e in events if e.control not in ("connection", "blush", "pallor")]
    assert controls[:3] == [("AU12L", 0.25), ("AU12L", 0.5), ("AU12L", 0.75)]
    assert ("gaze_x", 0.5) in controls and ("gaze_z", 0.5) in controls
    assert events[0].control == "connection" and events[0].value == 1.0
    raw = read_raw_log(log)
    replayed = replay(log, decoder_for(raw.device, raw.notes))
    live = [e for e in events if e.kind != "status"]
    again = [e for e in replayed if e.kind != "status"]
    assert [(e.control, e.raw, e.value) for e in again] == [(e.control, e.raw, e.value) for e in live]


def test_studio_device_urls_are_checked():
    from devices import open_device
    from faces_base.errors import UserError

    for bad in ["studio://nohost", "studio://127.0.0.1:99999", "studio://127.0.0.1:8765?speed=2"]:
        with pytest.raises(UserError):
            open_device(bad)


def test_studio_decoder_skips_noise():
    from devices.studio import StudioDecoder

    decoder = StudioDecoder("studio://x")
    assert decoder.feed(b"\xff\xfe garbage", 1.0) == []
    assert decoder.feed(b'{"type": "control", "control": "AU1", "value": "NaN"}', 1.0) == []
    [event] = decoder.feed(b'{"type": "control", "control": "AU1", "value": 1.7}', 2.0)
    assert (event.control, event.value, event.raw, event.time) == ("AU1", 1.0, 10000, 2.0)


def test_studio_device_reports_the_studio_going_away(tmp_path):
    from devices import open_device

    server = start_studio(tmp_path)
    device = open_device(f"studio://127.0.0.1:{server.port}")
    try:
        server.close()
        deadline = time.monotonic() + 10
        seen = []
        while time.monotonic() < deadline and not any(e.control == "connection" and e.value == 0.0 for e in seen):
            seen += device.poll()
            time.sleep(0.05)
        assert any(e.control == "connection" and e.value == 0.0 for e in seen)
    finally:
        device.close()


def test_the_rig_runs_from_the_page_records_the_pages_sliders_and_its_take_opens(tmp_path):
    server = start_studio(tmp_path)
    studio = server.server.studio
    try:
        (tmp_path / "page.toml").write_text(
            f'[mapping]\nfps = 30\n[devices]\npage = "studio://127.0.0.1:{server.port}"\n'
            '[[control]]\ninput = "page/AU12"\ntarget = "AU12"\nfilter = "none"\ntakeover = "jump"\n')
        ws, _ = page(server)
        ws.send(json.dumps({"action": "rig_start", "mapping": "nowhere.toml"}))
        assert "no such mapping" in reply(ws)["message"]
        ws.send(json.dumps({"action": "rig_start", "mapping": "page.toml", "take": "take1"}))
        assert reply(ws)["type"] == "ok"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            status = server.call(lambda: studio.rig_status())
            if status.get("devices") and status["devices"][0]["connected"] and status.get("frames", 0) > 3:
                break
            time.sleep(0.1)
        assert status["devices"][0]["kind"] and status["running"], status
        for value in (0.2, 0.5, 0.8):
            ws.send(json.dumps({"action": "set", "name": "AU12", "value": value}))
            reply(ws)
            time.sleep(0.3)
        deadline = time.monotonic() + 30        # the rig's frames take the last value in their own time
        while time.monotonic() < deadline:
            status = server.call(lambda: studio.rig_status())
            if status["values"].get("AU12") == pytest.approx(0.8):
                break
            time.sleep(0.05)
        assert status["values"]["AU12"] == pytest.approx(0.8)          # the meters
        assert status["latency_ms"]["p50_ms"] is not None
        frame, _ = server.call(studio.frame)                            # the viewport shows the rig's face
        assert server.call(lambda: studio.source) == "rig"
        ws.send(json.dumps({"action": "rig_stop"}))
        assert reply(ws)["type"] == "ok"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and server.call(lambda: studio.live.running):
            time.sleep(0.1)
        takes = server.call(studio.live.takes)
        assert takes[0] == {"name": "take1", "script": "take1/take.scr"}
        ws.send(json.dumps({"action": "script_open", "path": "take1/take.scr"}))
        assert reply(ws)["type"] == "ok"
        seq = server.call(lambda: studio.scripts.sequence)
        assert max(seq.state(t).intensities.get("AU12", 0.0) for t in range(seq.first_frame, seq.last_frame + 1)) \
            == pytest.approx(0.8, abs=0.02)
        ws.close()
    finally:
        server.close()


def test_overdub_from_the_page_records_onto_the_open_script(tmp_path):
    server = start_studio(tmp_path)
    studio = server.server.studio
    try:
        (tmp_path / "page.toml").write_text(
            f'[mapping]\nfps = 25\n[devices]\npage = "studio://127.0.0.1:{server.port}"\n'
            '[[control]]\ninput = "page/AU6"\ntarget = "AU6"\nfilter = "none"\ntakeover = "jump"\n')
        (tmp_path / "base.scr").write_text("FRAME_RATE 25\nAU 12\nSTART_FRAME 0\nEND_FRAME 40\n"
                                          "START_TENSION 0\nEND_TENSION 1\n")
        ws, _ = page(server)
        ws.send(json.dumps({"action": "script_open", "path": "base.scr"}))
        reply(ws)
        ws.send(json.dumps({"action": "rig_overdub", "mapping": "page.toml", "targets": "AU6",
                            "mode": "write", "out": "dubbed.scr"}))
        assert reply(ws)["type"] == "ok"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and "devices" not in (server.call(studio.rig_status) or {}):
            time.sleep(0.05)
        # at once: the pass lasts the script's 1.64 s, and a loaded machine may hold this thread back
        ws.send(json.dumps({"action": "set", "name": "AU6", "value": 0.9}))
        reply(ws)
        while time.monotonic() < deadline and server.call(lambda: studio.scripts.path) != "dubbed.scr":
            time.sleep(0.1)
        seq = server.call(lambda: studio.scripts.sequence)
        assert server.call(lambda: studio.scripts.path) == "dubbed.scr", server.call(lambda: studio.rig_status())
        assert {a.name for a in seq.actions} >= {"AU12", "AU6"}
        assert seq.state(40).intensities["AU6"] == pytest.approx(0.9, abs=0.02)
        assert seq.state(40).intensities["AU12"] == pytest.approx(1.0)
        ws.close()
    finally:
        server.close()


def test_a_message_beyond_the_wire_limit_closes_only_its_connection(studio_server):
    from websockets.exceptions import ConnectionClosed

    from rig.studio.server import WIRE_LIMIT

    ws, _ = page(studio_server)
    ws.send("x" * (WIRE_LIMIT + 1))
    with pytest.raises(ConnectionClosed):
        for _ in range(20):
            ws.recv(timeout=10)
    again, _ = page(studio_server)                 # the studio goes on
    again.send(json.dumps({"action": "reset"}))
    assert reply(again)["type"] == "ok"
    again.close()


def apply_frame(data, positions, normals):
    """The page's reading of a frame (viewport.js setFrame): the face and compression after it."""
    import numpy as np

    from rig.studio.mesh import FRAME_HEADER

    _, _, _, n, _, _, creased, sent, compressed = FRAME_HEADER.unpack_from(data)
    at = FRAME_HEADER.size

    def take(dtype, count):
        nonlocal at
        out = np.frombuffer(data, dtype=dtype, count=count, offset=at)
        at += 4 * count
        return out

    positions, normals = positions.copy(), normals.copy()
    if sent == n:
        positions[:], normals[:] = take("<f4", n * 3).reshape(n, 3), take("<f4", n * 3).reshape(n, 3)
    else:
        index = take("<u4", sent)
        positions[index], normals[index] = take("<f4", sent * 3).reshape(-1, 3), take("<f4", sent * 3).reshape(-1, 3)
    compression = None
    if creased:
        compression = np.zeros((n, 3), dtype=np.float32)
        index = take("<u4", compressed)
        compression[index] = take("<f4", compressed * 3).reshape(-1, 3)
    assert at == len(data)
    return positions, normals, compression, sent


def test_a_frame_carries_only_what_changed_and_the_page_gets_the_exact_face():
    import numpy as np

    from rig.studio.mesh import frame_message

    rng = np.random.default_rng(3)
    before = (rng.normal(size=(500, 3)).astype(np.float32), rng.normal(size=(500, 3)).astype(np.float32))
    positions, normals = before[0].copy(), before[1].copy()
    positions[[3, 40]] += 0.01
    normals[[40, 499]] *= -1
    compression = np.zeros((500, 3), dtype=np.float32)
    compression[[7, 8]] = [[1e-3, 0, 0], [0, 2e-6, 0]]
    data = frame_message(positions, normals, 5, 1, {"blush": 0.2}, compression, before=before)
    got_p, got_n, got_c, sent = apply_frame(data, *before)
    assert sent == 3 and len(data) < 200
    np.testing.assert_array_equal(got_p, positions)
    np.testing.assert_array_equal(got_n, normals)
    np.testing.assert_array_equal(got_c, compression)
    # most of the face moved (or the page has nothing yet): every vertex, no index list
    moved = positions + 1
    for known in (before, None):
        data = frame_message(moved, normals, 6, 1, {}, None, before=known)
        got_p, got_n, got_c, sent = apply_frame(data, *before)
        assert sent == 500 and got_c is None
        np.testing.assert_array_equal(got_p, moved)
        np.testing.assert_array_equal(got_n, normals)


def test_a_shader_is_served_as_glsl_es_without_qualifiers_es_lacks(monkeypatch):
    import faces_core.render.renderer as renderer
    from rig.studio.server import webgl_shader

    source = "#version 330\nnoperspective out float v_across;\nout vec4 v_color;\nvoid main() {}\n"
    monkeypatch.setattr(renderer, "shader_source", lambda name: source)
    text = webgl_shader("hair.vert")
    assert text.startswith("#version 300 es\nprecision highp float;")
    assert "noperspective" not in text and "out float v_across;" in text and "out vec4 v_color;" in text
