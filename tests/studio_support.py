"""A studio server for tests: on a thread, on loopback and a free port."""
from __future__ import annotations

from pathlib import Path


def start_studio(workspace: Path, token: str | None = None):
    """A studio server on a thread, on 127.0.0.1 and a free port (close() it when done)."""
    from rig.studio.server import ServerThread, StudioServer
    from rig.studio.state import Studio
    from rig.studio.workspace import Workspace

    return ServerThread(StudioServer(Studio(Workspace(workspace)), token=token))
