"""`faces studio`: the web page to puppeteer, sculpt expressions, reshape heads and edit scripts."""
from __future__ import annotations

import argparse
import ipaddress
import json
import secrets
import socket
import sys
from pathlib import Path

from faces_base.errors import UserError

EPILOG = """examples:
  faces studio                                  the default head; files go in this folder
  faces studio --head mine.head --workspace work/ --script work/smile.scr
  faces studio --host 0.0.0.0 --port 8765       a phone or tablet on the network opens the
                                                printed URL (it carries the token)
  faces perform --mapping studio.toml           a mapping may name studio://127.0.0.1:8765
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("studio", help="open the studio: a web page to puppeteer and edit the face",
                            description="Serve the studio page and open it in the default browser.",
                            epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--head", default=None,
                        help="head file (.head, .pts, .obj), or a built-in head: default or realistic; "
                             "default: the show head (faces_core.head.load.SHOW_HEAD)")
    parser.add_argument("--script", default=None, help="a facial script in the workspace to open in the timeline")
    parser.add_argument("--workspace", type=Path, default=Path("."),
                        help="the folder the page reads and writes files in (default: this folder)")
    parser.add_argument("--port", type=int, default=8765, help="TCP port (default 8765; 0 picks a free one)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on (default 127.0.0.1; any other needs the printed token)")
    parser.add_argument("--token", action="store_true", help="require the token even on loopback")
    parser.add_argument("--no-browser", action="store_true", help="do not open the page in a browser")
    parser.set_defaults(func=run)


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _lan_address() -> str:
    """This machine's address on the network (for the URL a phone opens); no packets sent."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))        # a documentation address: nothing is sent
            return s.getsockname()[0]
    except OSError:
        return socket.gethostname()


def run(args: argparse.Namespace) -> int:
    import asyncio

    from aiohttp import web

    from rig.studio.server import StudioServer
    from rig.studio.state import Studio
    from rig.studio.workspace import Workspace

    if not 0 <= args.port <= 65535:
        raise UserError(f"--port must be in 0..65535, got {args.port}")
    workspace = Workspace(args.workspace)
    from faces_core.head.load import BUILT_IN_HEADS, SHOW_HEAD, load_head

    name = args.head or SHOW_HEAD
    head, head_name = None, "default"
    if name in BUILT_IN_HEADS and not Path(name).is_file():
        if name != "default":
            head, head_name = load_head(name), name
    else:
        from faces_core.head.files import read_head

        head, head_name = read_head(name), name
    studio = Studio(workspace, head, head_name)
    if args.script:
        from rig.studio.protocol import parse_message

        name = Path(args.script)
        try:
            rel = name.resolve().relative_to(workspace.root).as_posix()
        except ValueError:
            raise UserError(f"--script {args.script}: the script must be inside the workspace "
                            f"{workspace.root}") from None
        studio.apply(parse_message(json.dumps({"action": "script_open", "path": rel})))
    token = secrets.token_urlsafe(18) if (args.token or not is_loopback(args.host)) else None
    server = StudioServer(studio, token=token)

    async def serve() -> None:
        runner = web.AppRunner(server.app, access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, args.host, args.port)
        try:
            await site.start()
        except OSError as exc:
            raise UserError(f"cannot listen on {args.host}:{args.port}: {exc.strerror or exc}") from None
        port = site._server.sockets[0].getsockname()[1]
        shown = "127.0.0.1" if args.host in ("0.0.0.0", "::", "") else args.host
        query = f"/?token={token}" if token else "/"
        url = f"http://{shown}:{port}{query}"
        print(f"faces studio: serving {workspace.root} at {url}", flush=True)
        if not is_loopback(args.host):
            print(f"faces studio: on the network: http://{_lan_address()}:{port}{query}", flush=True)
        print(f"faces studio: devices: studio://{shown}:{port}" + (f"?token={token}" if token else ""), flush=True)
        if not args.no_browser:
            import webbrowser

            webbrowser.open(url)
        try:
            await asyncio.Event().wait()
        finally:
            await runner.cleanup()

    try:
        asyncio.run(serve())
    except KeyboardInterrupt:
        print("faces studio: stopped", file=sys.stderr)
    return 0

