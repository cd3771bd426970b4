"""The studio's web server (aiohttp): the page, its files, and one WebSocket per page.

Routes: `/` the page; `/static/NAME` its CSS and JavaScript modules; `/shaders/NAME` the
renderer's own GLSL shaders turned into WebGL2's GLSL ES 3.00 (the page draws with the
shaders `faces render` uses); `/thumb/NAME.png` an expression rendered by the renderer;
`/photos` the workspace's photographs (GET lists them, POST uploads one: rig/studio/photos.py
checks and stores it) and `/photo?name=` one of them; `/ws` the WebSocket. A page's
WebSocket receives JSON (welcome, state, ok, error) and binary messages (the mesh once, and
again when the head is replaced; then a frame of positions and normals whenever the face
changes). `/ws?role=device` is for `studio://` devices: JSON control events only.

Security (docs/studio-security.md): WebSockets whose Origin is not this server's are
refused (a page from elsewhere in the same browser cannot drive the studio); when a token
is required (any host other than loopback) every request carries it (`?token=`, or the
cookie the page gets with it); without one, the Host must be loopback on this port.

Serving many pages: no send is ever awaited while a message is handled. Each connection
has an `Outbox` (rig/studio/outbox.py) that its own task sends, so a page that reads
slowly gets only the newest face and state, and one that stops reading is closed.
Messages are applied one at a time, in order; what they changed is published once for a
burst of them (one face, one state), then their replies. Messages that read or write
files run on a worker thread with a time limit.
"""
from __future__ import annotations

import asyncio
import hmac
import io
import json
import logging
import time
from concurrent.futures import ThreadPoolExecutor
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from aiohttp import WSMsgType, web

from faces_base.errors import UserError
from faces_core.render.palette import Palette
from rig.studio import photos
from rig.studio.mesh import frame_message, mesh_message
from rig.studio.outbox import STALL_SECONDS, Outbox
from rig.studio.protocol import MAX_MESSAGE, ProtocolError, parse_message
from rig.studio.state import Changes, Studio

log = logging.getLogger(__name__)

STATIC = Path(str(resources.files("rig.studio").joinpath("static")))
STATIC_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css", ".png": "image/png"}
SHADERS = ("face.vert", "gouraud.frag", "flat.frag", "cornea.frag", "wire.vert", "wire.frag",
           "natural.vert", "skin.frag", "eye.frag", "skin_vertex.vert", "skin_vertex.frag", "hair.vert",
           "hair.frag")
COOKIE = "studio_token"
LOOPBACK_NAMES = {"127.0.0.1", "localhost", "[::1]"}
WIRE_LIMIT = 4 * MAX_MESSAGE     # aiohttp closes on larger; below it, the protocol replies an error
#: messages that read or write files: run on a worker thread, refused after this many seconds
FILE_ACTIONS = frozenset({"library_save", "head_save", "recipe_save", "script_open", "script_save",
                          "rig_start", "rig_overdub", "recipe_open", "photo_show", "digitise",
                          "digitise_tablet", "digitise_fit", "surfaces"})
FILE_SECONDS = 20.0
#: file messages that may take longer: fitting a whole head (its rig made anew), and a
#: merge (the merged points rigged: the first in a studio waits for the rig's tables)
SLOW_SECONDS = {"digitise_fit": 300.0, "digitise.merge": 300.0}
MAX_STATIC_NAME = 255


def webgl_shader(name: str) -> str:
    """One of the renderer's shaders as GLSL ES 3.00 (WebGL2): same code, ES header.
    GLSL ES has no `noperspective`: those values are interpolated as the rest, which is
    the same under the orthographic camera and a hair's breadth off in perspective."""
    import re

    from faces_core.render.renderer import shader_source

    text = re.sub(r"\bnoperspective\s+", "", shader_source(name))
    header = "#version 300 es\nprecision highp float;\nprecision highp int;\nprecision highp sampler2D;\n"
    return text.replace("#version 330", header, 1)


class StudioServer:
    """The aiohttp application around one `Studio`."""

    def __init__(self, studio: Studio, token: str | None = None, palette: Palette | None = None):
        self.studio = studio
        self.token = token
        self.palette = palette or Palette.default()
        # Every connected page and studio:// device, with what it is still to be sent. A page
        # is in `pages` once its hello is queued: it is then sent every face and state.
        self.pages: dict[web.WebSocketResponse, Outbox] = {}
        self.devices: dict[web.WebSocketResponse, Outbox] = {}
        self._dirty = asyncio.Event()
        self._studio_lock = asyncio.Lock()     # one message acts on the studio at a time
        self._files = ThreadPoolExecutor(max_workers=1, thread_name_prefix="studio files")
        self.file_seconds = FILE_SECONDS
        self._changed = Changes()                # what messages changed since the last publication
        self._pending: list[tuple[Outbox, str]] = []     # their replies, sent after it
        self._rig_frame = False
        self._tablet_busy = False
        self._head_loads = 0                     # the studio's head_loads the pages' mesh is of
        self.faces_made = 0                      # faces published (a burst of messages is one)
        self.stall_seconds = STALL_SECONDS       # a send waiting this long closes its page
        self._seq: dict[web.WebSocketResponse, int] = {}   # each page's last applied message
        # The face each page was last sent (float32 positions, normals): the next frame
        # carries only what changed from it; and the state's fields (JSON) it was last sent.
        self._sent: dict[web.WebSocketResponse, tuple[Any, Any]] = {}
        self._shown: dict[web.WebSocketResponse, dict[str, str]] = {}
        self._frames_made: dict[tuple, tuple[Any, Any, bytes]] = {}
        self._mesh: tuple[Any, bytes] = (None, b"")      # the mesh message of the current head
        self._folds: tuple[Any, Any] | None = None        # the natural look's fold smoothing of that head
        self._renderer = None
        self._thumbs: dict[tuple, bytes] = {}
        self.errors = 0
        self.app = web.Application(middlewares=[self._guard], client_max_size=MAX_MESSAGE)
        self.app.add_routes([web.get("/", self._index), web.get("/static/{name}", self._static),
                             web.get("/shaders/{name}", self._shader), web.get("/thumb/{name}", self._thumb),
                             web.get("/ws", self._websocket),
                             web.get("/photos", self._photos), web.post("/photos", self._upload),
                             web.get("/photo", self._photo),
                             web.get("/favicon.ico", _no_icon)])
        self.app.on_startup.append(self._start)
        self.app.on_shutdown.append(self._stop)

    # ------------------------------------------------------------------ guards
    def _token_ok(self, request: web.Request) -> bool:
        if self.token is None:
            return True
        given = request.query.get("token") or request.cookies.get(COOKIE) or ""
        return hmac.compare_digest(given.encode(), self.token.encode())

    def host_ok(self, request: web.Request) -> bool:
        """Without a token the studio is for this machine only: a Host other than loopback,
        or naming another port than the one it was reached on, is a page that renamed
        itself to reach us (DNS rebinding) and is refused."""
        if self.token is not None:
            return True
        name, port = split_host(request.host)
        if name not in LOOPBACK_NAMES:
            return False
        sockname = request.transport.get_extra_info("sockname") if request.transport else None
        if not sockname:
            return True
        return (port if port is not None else 80) == sockname[1]

    @web.middleware
    async def _guard(self, request: web.Request, handler):
        if not self.host_ok(request):
            return web.Response(status=403, text="studio: this address serves this machine only")
        if not self._token_ok(request):
            return web.Response(status=403, text="studio: a valid token is required (open the URL printed at start)")
        response = await handler(request)
        if self.token is not None and request.query.get("token") and isinstance(response, web.Response):
            response.set_cookie(COOKIE, self.token, httponly=True, samesite="Strict")
        return response

    def origin_ok(self, request: web.Request) -> bool:
        """A browser always sends Origin with a WebSocket: it must be this server's own."""
        origin = request.headers.get("Origin")
        if origin is None:
            return True        # not a browser (a studio:// device); the token still applies
        return origin in (f"http://{request.host}", f"https://{request.host}")

    # ------------------------------------------------------------------ files
    async def _index(self, request: web.Request) -> web.Response:
        return web.Response(text=(STATIC / "index.html").read_text("utf-8"), content_type="text/html",
                            headers={"Cache-Control": "no-store"})

    async def _static(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if len(name) > MAX_STATIC_NAME or "/" in name or "\x00" in name or name.startswith("."):
            raise web.HTTPNotFound()
        path = STATIC / name
        try:
            if path.suffix not in STATIC_TYPES or not path.is_file():
                raise web.HTTPNotFound()
            body = path.read_bytes()
        except OSError:
            raise web.HTTPNotFound() from None
        return web.Response(body=body, content_type=STATIC_TYPES[path.suffix],
                            headers={"Cache-Control": "no-store"})

    # ------------------------------------------------------------------ photographs
    async def _photos(self, request: web.Request) -> web.Response:
        """The workspace's photographs, as JSON: {"photos": [name, ...]}."""
        names = await asyncio.get_running_loop().run_in_executor(self._files, photos.list_photos,
                                                                 self.studio.workspace)
        return web.json_response({"photos": names}, headers={"Cache-Control": "no-store"})

    async def _photo(self, request: web.Request) -> web.Response:
        """One workspace photograph (`?name=photos/front-1a2b.jpg`), to show behind the page's work."""
        try:
            path = photos.photo_path(self.studio.workspace, request.query.get("name"))
            body = await asyncio.get_running_loop().run_in_executor(self._files, path.read_bytes)
        except (UserError, OSError) as exc:
            return web.Response(status=404, text=str(exc).splitlines()[0] if str(exc) else "no such photograph")
        return web.Response(body=body, content_type=photos.CONTENT_TYPES[path.suffix.lower()],
                            headers={"Cache-Control": "no-store"})

    async def _upload(self, request: web.Request) -> web.Response:
        """A photograph sent by the page (the body, `?name=` its original name): checked and
        stored by rig/studio/photos.py under a name the server chooses; one-line refusals."""
        if request.headers.get("Origin") is None or not self.origin_ok(request):
            return web.json_response({"error": "studio: uploads come from the studio's own page"}, status=403)
        original = request.query.get("name", "upload")
        declared = request.content_length
        if declared is not None and declared > photos.MAX_UPLOAD:
            return web.json_response({"error": f"{original[:60]}: {declared} bytes is more than the "
                                      f"{photos.MAX_UPLOAD} bytes (25 MB) a photograph may have"}, status=413)
        data = await request.content.read(photos.MAX_UPLOAD + 1)    # client_max_size is for messages
        while len(data) <= photos.MAX_UPLOAD and not request.content.at_eof():
            more = await request.content.read(photos.MAX_UPLOAD + 1 - len(data))
            if not more:
                break
            data += more
        try:
            stored = await asyncio.get_running_loop().run_in_executor(
                self._files, photos.store_photo, self.studio.workspace, data, original)
        except UserError as exc:
            return web.json_response({"error": str(exc).splitlines()[0]}, status=400)
        return web.json_response({"name": stored.name, "width": stored.width, "height": stored.height})

    async def _shader(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in SHADERS:
            raise web.HTTPNotFound()
        return web.Response(text=webgl_shader(name), content_type="text/plain")

    async def _thumb(self, request: web.Request) -> web.Response:
        name = request.match_info["name"].removesuffix(".png")
        if name not in self.studio.library:
            raise web.HTTPNotFound()
        return web.Response(body=self.thumbnail(name), content_type="image/png",
                            headers={"Cache-Control": "no-store"})

    def thumbnail(self, name: str, size: int = 96) -> bytes:
        """An expression at full intensity on the current head, as the renderer draws it."""
        from PIL import Image

        from faces_core.render.renderer import Renderer

        studio = self.studio
        key = (name, studio.head_version, studio.library_version)
        if key not in self._thumbs:
            if self._renderer is None or self._renderer.head is not studio.head:
                if self._renderer is not None:
                    self._renderer.release()
                self._renderer = Renderer(studio.head, size=(size, size), colors=self.palette)
            image = self._renderer.render(studio.expression_frame(name))
            out = io.BytesIO()
            Image.fromarray(image).save(out, format="PNG")
            self._thumbs[key] = out.getvalue()
        return self._thumbs[key]

    # -------------------------------------------------------------- websocket
    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        if not self.origin_ok(request):
            return web.Response(status=403, text="studio: WebSocket from another origin refused")
        # No per-message deflate: float32 faces hardly compress, and on loopback compressing
        # every message for every page costs the server more than it saves.
        ws = web.WebSocketResponse(max_msg_size=WIRE_LIMIT, heartbeat=20, compress=False)
        await ws.prepare(request)
        device = request.query.get("role") == "device"
        peer = request.transport.get_extra_info("peername") if request.transport else None
        peer = f"{peer[0]}:{peer[1]}" if peer else "?"
        outbox = Outbox(ws, request.transport, f"{'device' if device else 'page'} {peer}", self._render,
                        stall_seconds=self.stall_seconds)
        outbox.start()
        try:
            if device:
                self._device_hello(outbox)
                self.devices[ws] = outbox
            else:
                self._page_hello(ws, outbox)
            async for message in ws:
                if message.type == WSMsgType.TEXT:
                    await self._on_text(ws, outbox, message.data, device)
                elif message.type == WSMsgType.BINARY:
                    self._error(outbox, "binary messages are not accepted; send JSON text")
                elif message.type == WSMsgType.ERROR:
                    break
            if ws.exception() is not None and outbox.why_closed is None:
                log.info("studio: %s went away: %s", outbox.name, _reason(ws.exception()))
        except ConnectionError as exc:
            log.info("studio: %s went away: %s", outbox.name, _reason(exc))
        finally:
            self.pages.pop(ws, None)
            self.devices.pop(ws, None)
            self._seq.pop(ws, None)
            self._sent.pop(ws, None)
            self._shown.pop(ws, None)
            await outbox.stop()
        return ws

    def layout(self) -> dict[str, Any]:
        return self.studio.layout()

    def _page_hello(self, ws: web.WebSocketResponse, outbox: Outbox) -> None:
        """Welcome, mesh and the current face, queued in that order; from now on the page
        is sent every face and state (all in one step: nothing can come between)."""
        studio = self.studio
        snapshot = studio.snapshot()
        outbox.put(json.dumps({"type": "welcome", "layout": self.layout(), "state": snapshot}))
        if self._mesh[0] != (studio.head_version, id(studio.head)):
            self._mesh = ((studio.head_version, id(studio.head)),
                          mesh_message(studio.head, self.palette, studio.head_version))
        outbox.put(self._mesh[1])
        self._shown[ws] = _fields(snapshot)
        self.pages[ws] = outbox
        outbox.latest("frame", (ws, *self._face(), 0, studio.head_version))

    def _device_hello(self, outbox: Outbox) -> None:
        for control, value in self.studio.controls():
            outbox.put(control_json(control, value))

    def _error(self, outbox: Outbox, text: str, seq: int | None = None) -> None:
        self.errors += 1
        outbox.put(json.dumps({"type": "error", "message": text, "seq": seq}))

    async def _on_text(self, ws: web.WebSocketResponse, outbox: Outbox, data: str, device: bool) -> None:
        seq, msg = None, None
        try:
            if device:
                raise ProtocolError("a studio:// device only listens; it sends nothing")
            msg = parse_message(data)
            seq = msg.get("seq")
            changes = await self._apply(msg)
        except (ProtocolError, UserError) as exc:
            self._error(outbox, str(exc).splitlines()[0] if str(exc) else type(exc).__name__, seq)
            return
        except Exception as exc:  # noqa: BLE001 - one bad message must never stop the studio
            log.exception("studio: message failed")
            action = msg.get("action") if isinstance(msg, dict) else "message"
            self._error(outbox, f"{action}: failed: {type(exc).__name__}: {exc}".splitlines()[0][:300], seq)
            return
        if seq is not None:
            self._seq[ws] = max(self._seq.get(ws, 0), seq)
        # The reply waits for the next publication (`_publish`): the face and the state it
        # changed are put before it, so a page that has its reply has everything it changed.
        self._pending.append((outbox, json.dumps({"type": "ok", "action": msg["action"], "seq": seq,
                                                  **changes.reply})))
        self._changed.frame |= changes.frame
        self._changed.state |= changes.state
        self._changed.values |= changes.values
        self._changed.controls += changes.controls
        self._dirty.set()

    async def _apply(self, msg: dict[str, Any]) -> Changes:
        """Act on a checked message. One at a time (the lock); one that reads or writes files
        runs on a worker thread with a time limit, so the loop goes on serving every page."""
        action = msg["action"]
        if action not in FILE_ACTIONS:
            async with self._studio_lock:
                return self.studio.apply(msg)
        await self._studio_lock.acquire()
        work = asyncio.get_running_loop().run_in_executor(self._files, self.studio.apply, msg)
        slow = max(SLOW_SECONDS.get(action, 0.0), SLOW_SECONDS.get(f"{action}.{msg.get('op')}", 0.0))
        limit = max(self.file_seconds, slow)
        try:
            return await asyncio.wait_for(asyncio.shield(work), limit)
        except TimeoutError:
            # The thread cannot be stopped: the studio stays locked until it ends (what it
            # changes is then complete); the page hears now.
            work.add_done_callback(lambda _: self._studio_lock.release())
            work = None
            raise UserError(f"{action}: gave no answer within {limit:g} s "
                            "(a file that never ends?); refused") from None
        finally:
            if work is not None:
                self._studio_lock.release()

    # ------------------------------------------------------------------ frames
    def _face(self) -> tuple[tuple[Any, Any, Any], dict[str, float]]:
        """The current face as every page is sent it: float32 positions and normals (copies:
        the engine may reuse its arrays; the pages' last faces are kept) and the compression."""
        frame, tint = self.studio.frame()
        compression = getattr(frame, "compression", None)
        if compression is not None and self.studio.mode == "shaded":
            compression = self._fold_field().smooth(compression)   # the natural look folds, as the renderer does
        face = (np.array(frame.positions, dtype=np.float32), np.array(frame.normals, dtype=np.float32),
                compression)
        return face, tint

    def _fold_field(self) -> Any:
        """The head's fold smoothing (faces_core/render/folds.py), made once per head."""
        from faces_core.render.folds import FoldField

        key = (self.studio.head_version, id(self.studio.head))
        if self._folds is None or self._folds[0] != key:
            self._folds = (key, FoldField.of_look(self.studio.head))
        return self._folds[1]

    def _render(self, kind: str, value: Any) -> str | bytes:
        """A latest value as it is sent to its page: a frame carries only the vertices
        changed since the face that page was last sent, a state only the fields changed
        since the state it was last sent (the page merges them); the rest is text."""
        if kind == "frame":
            ws, face, tint, seq, head_version = value
            positions, normals, compression = face
            before = self._sent.get(ws)
            # Pages last sent the same face are sent the same bytes but for their seq: made once.
            key = (id(positions), id(before[0]) if before is not None else None)
            made = self._frames_made.get(key)
            if made is None or made[0] is not positions or (before is not None and made[1] is not before[0]):
                data = frame_message(positions, normals, seq, head_version, tint, compression, before=before)
                self._frames_made[key] = (positions, before[0] if before is not None else None, data)
            else:
                data = made[2][:4] + (seq & 0xFFFFFFFF).to_bytes(4, "little") + made[2][8:]   # the header's seq
            self._sent[ws] = (positions, normals)
            return data
        if kind == "state":
            ws, fields = value
            shown = self._shown.setdefault(ws, {})
            diff = [f"{json.dumps(k)}: {v}" for k, v in fields.items() if shown.get(k) != v]
            shown.update(fields)
            return '{"type": "state", "state": {' + ", ".join(diff) + "}}"
        if kind == "values":
            ws, fields, text = value
            self._shown.setdefault(ws, {}).update(fields)
            return text
        return value

    def _publish(self) -> None:
        """What the messages applied since the last publication changed, to every page: the
        face once (each page with the seq of its own last message), the state or values
        once, the devices' controls, then the replies."""
        changed, self._changed = self._changed, Changes()
        pending, self._pending = self._pending, []
        rig_frame, self._rig_frame = self._rig_frame, False
        if self._head_loads != self.studio.head_loads:
            self._head_loads = self.studio.head_loads      # another head: every page gets its mesh
            studio = self.studio
            self._mesh = ((studio.head_version, id(studio.head)),
                          mesh_message(studio.head, self.palette, studio.head_version))
            self._sent.clear()
            for outbox in self.pages.values():
                outbox.forget("frame")
                outbox.put(self._mesh[1])
            changed.frame = True
        if changed.frame or rig_frame:
            try:
                face, tint = self._face()
            except Exception:  # noqa: BLE001
                log.exception("studio: frame failed")
            else:
                self.faces_made += 1
                self._frames_made = {}           # the frames made of the last face
                version = self.studio.head_version
                for ws, outbox in self.pages.items():
                    outbox.latest("frame", (ws, face, tint, self._seq.get(ws, 0), version))
        if changed.state:
            fields = _fields(self.studio.snapshot())
            for ws, outbox in self.pages.items():
                outbox.forget("values")          # the state holds the newest values
                outbox.latest("state", (ws, fields))
        elif changed.values:
            values = self.studio.values()
            fields, text = _fields(values), json.dumps({"type": "values", "values": values})
            for ws, outbox in self.pages.items():
                outbox.latest("values", (ws, fields, text))
        for control, value in changed.controls:
            text = control_json(control, value)
            for outbox in list(self.devices.values()):
                outbox.put(text)
        for outbox, reply in pending:
            outbox.put(reply)

    async def _frames(self) -> None:
        """Publish whenever messages changed something or the rig moved the face: a burst
        of them is one face, so a busy studio answers late rather than never."""
        while True:
            await self._dirty.wait()
            self._dirty.clear()
            async with self._studio_lock:
                self._publish()
            await asyncio.sleep(0)

    async def _start(self, app: web.Application) -> None:
        loop = asyncio.get_running_loop()
        self._task = loop.create_task(self._frames())
        self._last_rig_status = 0.0

        def notify(kind: str) -> None:    # from the rig's threads
            loop.call_soon_threadsafe(self._rig_news, kind)

        self.studio.notify = notify

    def _rig_news(self, kind: str) -> None:
        """The rig made a frame (the face follows it) or changed state; the pages hear its
        figures at most ten times a second. An overdub pass done opens its script. The
        Digitise tab's tablet pressed or moved: its events are taken as clicks."""
        if kind == "digitise":
            if not self._tablet_busy:
                self._tablet_busy = True
                asyncio.get_running_loop().create_task(self._tablet_events())
            return
        if kind == "overdub-done":
            name = self.studio.overdub_script()
            if name is not None:
                asyncio.get_running_loop().create_task(self._open_overdub(name))
                return
            kind = "status"
        if self.studio.source == "rig":
            self._rig_frame = True
            self._dirty.set()
        now = time.monotonic()
        if kind == "status":
            self._last_rig_status = now
            self._changed.state = True
            self._dirty.set()
        elif now - self._last_rig_status > 0.1:
            self._last_rig_status = now
            text = json.dumps({"type": "rig", "rig": self.studio.rig_status()})
            for outbox in self.pages.values():
                outbox.latest("rig", text)

    async def _tablet_events(self) -> None:
        try:
            await asyncio.sleep(0.02)           # a burst of the puck's events is taken at once
            self._tablet_busy = False
            await self._apply({"action": "digitise_tablet"})
        except UserError as exc:
            self.studio.digitise.error = str(exc)
        finally:
            self._tablet_busy = False
        self._changed.state = True
        self._dirty.set()

    async def _open_overdub(self, name: str) -> None:
        """The overdub pass wrote its script: open it in the timeline (as the page would)."""
        try:
            await self._apply({"action": "script_open", "path": name})
        except UserError as exc:
            self.studio.scripts.error = str(exc)
        self._changed.frame = self._changed.state = True
        self._dirty.set()

    async def _stop(self, app: web.Application) -> None:
        self._task.cancel()
        self.studio.stop_rig()
        for ws, outbox in list(self.pages.items()) + list(self.devices.items()):
            await outbox.stop()
            try:
                await asyncio.wait_for(ws.close(), 2)
            except (TimeoutError, ConnectionError, RuntimeError):
                pass
        self._files.shutdown(wait=False, cancel_futures=True)
        if self._renderer is not None:
            self._renderer.release()


def _reason(exc: BaseException | None) -> str:
    """An exception as the one line the log shows."""
    if exc is None:
        return "the connection closed"
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def split_host(host: str) -> tuple[str, int | None]:
    """A Host header's name and port ("[::1]:8765" -> ("[::1]", 8765)); the port None when
    absent, -1 when it is not a port at all."""
    name, port = host, None
    if host.startswith("["):
        end = host.find("]")
        name, rest = host[:end + 1], host[end + 1:]
        if rest:
            port = rest[1:] if rest.startswith(":") else "x"
    elif ":" in host:
        name, port = host.rsplit(":", 1)
    if port is None:
        return name, None
    return name, int(port) if port.isdigit() and len(port) <= 5 else -1


def _fields(state: dict[str, Any]) -> dict[str, str]:
    """Each field of a state as its JSON text (compared to find what changed, sent as is)."""
    return {key: json.dumps(value) for key, value in state.items()}


async def _no_icon(request: web.Request) -> web.Response:
    return web.Response(status=204)


def control_json(control: str, value: float) -> str:
    """A control event for studio:// devices (devices/studio.py decodes it)."""
    return json.dumps({"type": "control", "control": control, "value": float(value), "time": time.time()})


class ServerThread:
    """A studio server on its own thread and event loop (tests, the benchmark, embedding)."""

    def __init__(self, server: StudioServer, host: str = "127.0.0.1", port: int = 0):
        import threading

        self.server = server
        self._loop = asyncio.new_event_loop()
        self._started = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(host, port), name="studio server", daemon=True)
        self._thread.start()
        self._started.wait(60)
        if self._error is not None:
            raise self._error
        self.host = host

    def _run(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._runner = web.AppRunner(self.server.app, access_log=None)
            self._loop.run_until_complete(self._runner.setup())
            site = web.TCPSite(self._runner, host, port)
            self._loop.run_until_complete(site.start())
            self.port = site._server.sockets[0].getsockname()[1]
        except BaseException as exc:  # noqa: BLE001 - reported to the starting thread
            self._error = exc
            self._started.set()
            return
        self._started.set()
        self._loop.run_forever()

    @property
    def url(self) -> str:
        query = f"/?token={self.server.token}" if self.server.token else "/"
        return f"http://{self.host}:{self.port}{query}"

    def call(self, fn, *args):
        """Run fn(*args) on the server's loop (the studio is not thread-safe) and return its result."""
        import concurrent.futures

        future: concurrent.futures.Future = concurrent.futures.Future()

        def run() -> None:
            try:
                future.set_result(fn(*args))
            except BaseException as exc:  # noqa: BLE001
                future.set_exception(exc)

        self._loop.call_soon_threadsafe(run)
        return future.result(30)

    def close(self) -> None:
        if not self._loop.is_running():
            return
        asyncio.run_coroutine_threadsafe(self._runner.cleanup(), self._loop).result(30)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10)
