"""The studio's web server (aiohttp): the page, its files, and one WebSocket per page.

Routes: `/` the page; `/static/NAME` its CSS and JavaScript modules; `/shaders/NAME` the
renderer's own GLSL shaders turned into WebGL2's GLSL ES 3.00 (the page draws with the
shaders `faces render` uses); `/thumb/NAME.png` an expression rendered by the renderer;
`/ws` the WebSocket. A page's WebSocket receives JSON (welcome, state, ok, error) and
binary messages (the mesh once, then a frame of positions and normals whenever the face
changes). `/ws?role=device` is for `studio://` devices: JSON control events only.

Security: WebSockets whose Origin is not this server's are refused (a page from elsewhere
in the same browser cannot drive the studio); when a token is required (any host other
than loopback) every request carries it (`?token=`, or the cookie the page gets with it).
"""
from __future__ import annotations

import asyncio
import hmac
import io
import json
import logging
import time
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from aiohttp import WSMsgType, web

from faces_base.errors import UserError
from faces_core.render.palette import Palette
from rig.studio.mesh import frame_message, mesh_message
from rig.studio.protocol import MAX_MESSAGE, MODES, ProtocolError, parse_message
from rig.studio.state import Studio, slider_groups

log = logging.getLogger(__name__)

STATIC = Path(str(resources.files("rig.studio").joinpath("static")))
STATIC_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css", ".png": "image/png"}
SHADERS = ("face.vert", "gouraud.frag", "flat.frag", "cornea.frag", "wire.vert", "wire.frag",
           "natural.vert", "skin.frag", "eye.frag")
COOKIE = "studio_token"
LOOPBACK_NAMES = {"127.0.0.1", "localhost", "[::1]"}
WIRE_LIMIT = 4 * MAX_MESSAGE     # aiohttp closes on larger; below it, the protocol replies an error


def webgl_shader(name: str) -> str:
    """One of the renderer's shaders as GLSL ES 3.00 (WebGL2): same code, ES header."""
    from faces_core.render.renderer import shader_source

    text = shader_source(name)
    header = "#version 300 es\nprecision highp float;\nprecision highp int;\n"
    return text.replace("#version 330", header, 1)


class StudioServer:
    """The aiohttp application around one `Studio`."""

    def __init__(self, studio: Studio, token: str | None = None, palette: Palette | None = None):
        self.studio = studio
        self.token = token
        self.palette = palette or Palette.default()
        self.pages: set[web.WebSocketResponse] = set()
        self.devices: set[web.WebSocketResponse] = set()
        self._dirty = asyncio.Event()
        self._frame_lock = asyncio.Lock()
        self._seq: dict[web.WebSocketResponse, int] = {}   # each page's last applied message
        # The face each page was last sent (float32 positions, normals): the next frame
        # carries only what changed from it. A page is in here once its hello is sent.
        self._sent: dict[web.WebSocketResponse, tuple[Any, Any]] = {}
        self._renderer = None
        self._thumbs: dict[tuple, bytes] = {}
        self.errors = 0
        self.app = web.Application(middlewares=[self._guard], client_max_size=MAX_MESSAGE)
        self.app.add_routes([web.get("/", self._index), web.get("/static/{name}", self._static),
                             web.get("/shaders/{name}", self._shader), web.get("/thumb/{name}", self._thumb),
                             web.get("/ws", self._websocket),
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
        """Without a token the studio is for this machine only: a Host other than loopback
        is a page that renamed itself to reach us (DNS rebinding) and is refused."""
        if self.token is not None:
            return True
        host = request.host.rsplit(":", 1)[0] if not request.host.endswith("]") else request.host
        return host in LOOPBACK_NAMES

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
        path = STATIC / name
        if "/" in name or name.startswith(".") or path.suffix not in STATIC_TYPES or not path.is_file():
            raise web.HTTPNotFound()
        return web.Response(body=path.read_bytes(), content_type=STATIC_TYPES[path.suffix],
                            headers={"Cache-Control": "no-store"})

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
            if self._renderer is None or self._renderer.head is not studio.conformer.head:
                if self._renderer is not None:
                    self._renderer.release()
                self._renderer = Renderer(studio.conformer.head, size=(size, size), colors=self.palette)
            image = self._renderer.render(studio.engine.evaluate({name: 1.0}))
            out = io.BytesIO()
            Image.fromarray(image).save(out, format="PNG")
            self._thumbs[key] = out.getvalue()
        return self._thumbs[key]

    # -------------------------------------------------------------- websocket
    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        if not self.origin_ok(request):
            return web.Response(status=403, text="studio: WebSocket from another origin refused")
        ws = web.WebSocketResponse(max_msg_size=WIRE_LIMIT, heartbeat=20)
        await ws.prepare(request)
        device = request.query.get("role") == "device"
        (self.devices if device else self.pages).add(ws)
        try:
            if device:
                await self._device_hello(ws)
            else:
                await self._page_hello(ws)
            async for message in ws:
                if message.type == WSMsgType.TEXT:
                    await self._on_text(ws, message.data, device)
                elif message.type == WSMsgType.BINARY:
                    await self._error(ws, "binary messages are not accepted; send JSON text")
                elif message.type == WSMsgType.ERROR:
                    break
        finally:
            self.pages.discard(ws)
            self.devices.discard(ws)
            self._seq.pop(ws, None)
            self._sent.pop(ws, None)
        return ws

    def layout(self) -> dict[str, Any]:
        return {"groups": slider_groups(self.studio.table), "modes": list(MODES),
                "bars": construct_bars()}

    async def _page_hello(self, ws: web.WebSocketResponse) -> None:
        studio = self.studio
        await ws.send_str(json.dumps({"type": "welcome", "layout": self.layout(), "state": studio.snapshot()}))
        await ws.send_bytes(mesh_message(studio.conformer.head, self.palette, studio.head_version))
        face, tint = self._face()
        await ws.send_bytes(self._page_frame(ws, face, tint, 0))

    async def _device_hello(self, ws: web.WebSocketResponse) -> None:
        controls = [(k, v) for k, v in self.studio.editor.intensities.items()]
        controls += list(self.studio.expression_levels.items()) + list(self.studio.tint.items())
        for control, value in controls:
            await ws.send_str(control_json(control, value))

    async def _error(self, ws: web.WebSocketResponse, text: str, seq: int | None = None) -> None:
        self.errors += 1
        await ws.send_str(json.dumps({"type": "error", "message": text, "seq": seq}))

    async def _on_text(self, ws: web.WebSocketResponse, data: str, device: bool) -> None:
        seq = None
        try:
            if device:
                raise ProtocolError("a studio:// device only listens; it sends nothing")
            msg = parse_message(data)
            seq = msg.get("seq")
            changes = self.studio.apply(msg)
        except (ProtocolError, UserError) as exc:
            await self._error(ws, str(exc).splitlines()[0] if str(exc) else type(exc).__name__, seq)
            return
        except Exception as exc:  # noqa: BLE001 - one bad message must never stop the studio
            log.exception("studio: message failed")
            await self._error(ws, f"{msg.get('action')}: failed: {exc}", seq)
            return
        if seq is not None:
            self._seq[ws] = max(self._seq.get(ws, 0), seq)
        # The face first (what the user is waiting for), the reply last: a page that has its
        # reply has everything its message changed.
        if changes.frame:
            await self._send_frame()
        if changes.state:
            text = json.dumps({"type": "state", "state": self.studio.snapshot()})
            await self._broadcast(self.pages, text)
        elif changes.values:
            await self._broadcast(self.pages, json.dumps({"type": "values", "values": self.studio.values()}))
        if changes.controls:
            for control, value in changes.controls:
                await self._broadcast(self.devices, control_json(control, value))
        await ws.send_str(json.dumps({"type": "ok", "action": msg["action"], "seq": seq, **changes.reply}))

    async def _broadcast(self, targets: set[web.WebSocketResponse], data: str | bytes) -> None:
        for ws in list(targets):
            try:
                if isinstance(data, bytes):
                    await ws.send_bytes(data)
                else:
                    await ws.send_str(data)
            except (ConnectionError, RuntimeError):
                targets.discard(ws)

    # ------------------------------------------------------------------ frames
    def _face(self) -> tuple[tuple[Any, Any, Any], dict[str, float]]:
        """The current face as every page is sent it: float32 positions and normals (copies:
        the engine may reuse its arrays; the pages' last faces are kept) and the compression."""
        frame, tint = self.studio.frame()
        face = (np.array(frame.positions, dtype=np.float32), np.array(frame.normals, dtype=np.float32),
                getattr(frame, "compression", None))
        return face, tint

    def _page_frame(self, ws: web.WebSocketResponse, face: tuple[Any, Any, Any], tint: dict[str, float],
                    seq: int) -> bytes:
        """The face for one page: with the seq of that page's own last applied message (how
        it knows its change is drawn), and only the vertices changed since its last frame."""
        positions, normals, compression = face
        data = frame_message(positions, normals, seq, self.studio.head_version, tint, compression,
                             before=self._sent.get(ws))
        self._sent[ws] = (positions, normals)
        return data

    async def _send_frame(self) -> None:
        """The current face to every page. One at a time (the lock): a face built later is
        never overtaken by an earlier one on its way to a page."""
        async with self._frame_lock:
            try:
                face, tint = self._face()
            except Exception:  # noqa: BLE001
                log.exception("studio: frame failed")
                return
            drawn = dict(self._seq)     # what this face shows, taken before any await
            for ws in [ws for ws in self.pages if ws in self._sent]:   # (a page in its hello gets this face there)
                try:
                    await ws.send_bytes(self._page_frame(ws, face, tint, drawn.get(ws, 0)))
                except (ConnectionError, RuntimeError):
                    self.pages.discard(ws)

    async def _frames(self) -> None:
        """Send the face to every page whenever the rig moved it; a burst of rig frames is one
        frame. (A page's own change is sent at once, before its reply: `_on_text`.)"""
        while True:
            await self._dirty.wait()
            self._dirty.clear()
            await self._send_frame()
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
        figures at most ten times a second. An overdub pass done opens its script."""
        if kind.startswith("overdub-done:"):
            try:
                self.studio.apply({"action": "script_open", "path": kind.split(":", 1)[1]})
            except UserError as exc:
                self.studio.script_error = str(exc)
            kind = "status"
        if self.studio.source == "rig":
            self._dirty.set()
        now = time.monotonic()
        if kind == "status" or now - self._last_rig_status > 0.1:
            self._last_rig_status = now
            text = json.dumps({"type": "state", "state": self.studio.snapshot()} if kind == "status"
                              else {"type": "rig", "rig": self.studio.rig.status() if self.studio.rig else None})
            asyncio.get_running_loop().create_task(self._broadcast(self.pages, text))

    async def _stop(self, app: web.Application) -> None:
        self._task.cancel()
        rig = self.studio.rig
        if rig is not None and rig.running and rig.loop is not None:
            rig.loop.stop()
        for ws in list(self.pages | self.devices):
            await ws.close()
        if self._renderer is not None:
            self._renderer.release()


async def _no_icon(request: web.Request) -> web.Response:
    return web.Response(status=204)


def control_json(control: str, value: float) -> str:
    """A control event for studio:// devices (devices/studio.py decodes it)."""
    return json.dumps({"type": "control", "control": control, "value": float(value), "time": time.time()})


def construct_bars() -> dict[str, Any]:
    """The Construct and Modify panel's choices, from the Conformer's own tables."""
    from faces_core.construct import conformation as c

    return {"regions": list(c.REGIONS), "axes": list(c.AXES), "sides": list(c.SIDES),
            "bones": {name: paired for name, (_, paired) in c.BONES.items()},
            "features": {name: paired for name, (_, paired) in c.FEATURES.items()}}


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
