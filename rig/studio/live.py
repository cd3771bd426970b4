"""The live rig run from the studio: a show (optionally recording a take) or an overdub pass
of the open script, each on its own thread (rig/studio/rig_session.py).

`LiveRig` starts and stops them through their public methods (start, stop, wait,
running, status), keeps the target values of their last frame for the viewport, and
tells the server (`news`) when a frame or the status changed: "frame", "status", or
"overdub-done" when a pass is over (`finished_pass` then holds its rig_session.OverdubDone).
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from faces_base.errors import UserError
from rig.studio.changes import Changes
from rig.studio.mapping_paths import studio_mapping
from rig.studio.workspace import Workspace

OVERDUB_BASE = ".studio_overdub_base.scr"
TAKE_STEM = "take"
START_SECONDS = 60.0          # how long a show may take to start before a stop gives up waiting


class LiveRig:
    """See the module docstring."""

    def __init__(self, workspace: Workspace, news: Callable[[str], None]):
        self.workspace = workspace
        self.news = news
        self.session = None                          # the show or pass started last
        self.values: dict[str, float] | None = None  # its last frame's target values
        self._started = threading.Event()            # set once the session's start() returned
        self.finished_pass = None                    # the last overdub pass's OverdubDone

    @property
    def running(self) -> bool:
        """True from the start asked for until the show or pass has ended."""
        return self.session is not None and (not self._started.is_set() or self.session.running)

    def status(self) -> dict[str, Any] | None:
        return self.session.status() if self.session is not None else None

    def feedback(self) -> Any:
        """The running show's motorised surfaces (rig.show.feedback.FaderFeedback), or None
        (no show, or an overdub pass: the pass plays its own script to them)."""
        return getattr(self.session, "feedback", None) if self.running else None

    def takes(self) -> list[dict[str, Any]]:
        """Take folders in the workspace (a take.toml manifest inside), newest first."""
        from rig.takes.take import MANIFEST

        return [{"name": name, "script": f"{name}/take.scr" if script else None}
                for name, script in self.workspace.take_folders(MANIFEST)[:50]]

    def next_take(self) -> str:
        """The first take name (take1, take2, ...) not yet in the workspace."""
        n = 1
        while self.workspace.path(f"{TAKE_STEM}{n}").exists():
            n += 1
        return f"{TAKE_STEM}{n}"

    def _mapping(self, name: str) -> Path:
        if self.running:
            raise UserError("the rig is running; stop it first")
        if not self.workspace.path(name).exists():
            raise UserError(f"{name}: no such mapping file in the workspace; choose one to start from")
        # every path the mapping names must be inside the workspace (rig/studio/mapping_paths.py)
        return studio_mapping(self.workspace, name)

    def start(self, mapping_name: str, take_name: str | None, head: str | None) -> Changes:
        """Start the show of a workspace mapping, recording `take_name` (a new folder) if given."""
        from rig.studio.rig_session import RigSession

        mapping = self._mapping(mapping_name)
        take = None
        if take_name:
            take = self.workspace.path(take_name)
            if take.exists():
                raise UserError(f"{take_name}: already exists; name a new take")

        def on_report(report: Any) -> None:
            self.values = dict(report.values)
            self.news("frame")

        session = RigSession(mapping, take, on_report, head=head)
        started = self._begin(session)

        def start() -> None:
            try:
                session.start()
            except UserError:
                pass                  # the session's status says why
            finally:
                started.set()
            self.news("status")

        threading.Thread(target=start, name="studio rig start", daemon=True).start()
        return Changes(state=True, reply={"mapping": mapping_name, "take": take_name})

    def overdub(self, script: Any, library: Any, mapping_name: str, targets: str, mode: str,
                punch: tuple[int, int] | None, out_name: str) -> Changes:
        """Overdub `script`: it plays while the mapping's controls record the targets named;
        the merged script is written to `out_name` (news "overdub-done" when it is over)."""
        from faces_core.animate.script import write_script
        from rig.studio.rig_session import OverdubSession

        mapping = self._mapping(mapping_name)
        out = self.workspace.target(out_name)
        if punch is not None and punch[1] < punch[0]:
            raise UserError(f"overdub: the punch range {punch[0]}:{punch[1]} ends before it starts")
        base = self.workspace.path(OVERDUB_BASE)
        write_script(script, base, library=library)
        named = [t.strip() for t in targets.split(",") if t.strip()]

        def on_values(values: dict) -> None:
            self.values = dict(values)
            self.news("frame")

        def on_done(done: Any) -> None:
            self.finished_pass = done
            self.news("overdub-done")

        session = OverdubSession(base, mapping, named, mode, punch, out, on_values, on_done=on_done)
        started = self._begin(session)

        def run() -> None:
            try:
                session.start()
            finally:
                started.set()

        threading.Thread(target=run, name="studio overdub start", daemon=True).start()
        return Changes(state=True)

    def _begin(self, session: Any) -> threading.Event:
        self.session, self.values = session, None
        self._started = threading.Event()
        return self._started

    def stop(self) -> Changes:
        """Stop the show or pass (on a thread: it waits for the take to be written)."""
        if not self.running:
            raise UserError("the rig is not running")
        session, started = self.session, self._started

        def stop() -> None:
            # a show still starting has no loop to stop yet: wait until it runs (or has failed)
            started.wait(START_SECONDS)
            deadline = time.monotonic() + START_SECONDS
            while session.running and "devices" not in session.status() and time.monotonic() < deadline:
                time.sleep(0.02)
            session.stop()
            self.news("status")

        threading.Thread(target=stop, name="studio rig stop", daemon=True).start()
        return Changes(state=True)

    def halt(self) -> None:
        """Ask what runs to stop (the studio is closing) without waiting for it: a studio://
        device of the show needs the server's loop to close its connection."""
        if self.running:
            self.stop()
