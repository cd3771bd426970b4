"""What the studio shows and edits, held on the server so every page sees the same.

`Studio` is what the server talks to: `apply(message)` acts on one checked message
(rig/studio/protocol.py) and says what changed (`Changes`); `frame()` is the face for
the current state; `snapshot()` and `values()` what the pages show; `layout()` how they
build their panels; `head`, `head_version`, `library`, `library_version`,
`expression_frame()` the mesh and the thumbnails; `controls()` what studio:// devices
hear first; `overdub_script()`, `rig_status()` and `stop_rig()` the live rig's side.

It holds what the face shows (`source`: the sliders, the open script's frame or the
running rig), the eyes, pupils and tint, the render mode, and one part per concept:
`expressions` (rig/studio/expressions.py: library, editor, expression sliders),
`modelling` (rig/studio/modelling.py: Construct and Modify), `scripts`
(rig/studio/scripts.py: the timeline's script, with a conformation script beside it)
and `live` (rig/studio/live.py: the rig and overdub passes; rig/studio/rig_starts.py:
what a workspace can start the rig from). `surfaces` (rig/studio/surfaces.py) sends the
script's face to motorised faders while the studio shows it: the running rig's, or a
chosen mapping's.
"""
from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path, PurePosixPath
from collections.abc import Callable
from typing import Any
from urllib.parse import quote

from faces_base.errors import UserError
from faces_core.engine.actions import ActionTable
from faces_core.engine.engine import Frame
from faces_core.engine.expressions import ExpressionLibrary
from faces_core.head.head import Head
from rig.studio import backdrop, rig_starts
from rig.studio.changes import Changes
from rig.studio.digitise import Digitising
from rig.studio.expressions import Expressions
from rig.studio.live import LiveRig
from rig.studio.mapping_paths import studio_mapping
from rig.studio.modelling import HeadModelling, construct_bars
from rig.studio.protocol import MODES
from rig.studio.scripts import ScriptEditor
from rig.studio.surfaces import ScriptSurfaces
from rig.studio.workspace import Workspace

__all__ = ["Changes", "Studio", "slider_groups"]

DEFAULT_GAZE_Z = 2.0
NEUTRAL_TINT = {"blush": 0.0, "pallor": 0.0}


def slider_groups(table: ActionTable | None = None) -> list[dict[str, Any]]:
    """The AU sliders by region (rig/studio/regions.toml): name, units with code, name, sides."""
    table = table or ActionTable.default()
    data = tomllib.loads(resources.files("rig.studio").joinpath("regions.toml").read_text("utf-8"))
    by_number = {a.number: a for a in table.actions.values()}
    groups = []
    for group in data["group"]:
        units = [{"code": by_number[n].code, "name": by_number[n].name, "bilateral": by_number[n].bilateral}
                 for n in group["units"] if n in by_number]
        groups.append({"name": group["name"], "units": units})
    listed = {n for group in data["group"] for n in group["units"]}
    others = [{"code": a.code, "name": a.name, "bilateral": a.bilateral} for a in table.actions.values()
              if a.number not in listed and a.number != 0]
    if others:   # an action added to the table before regions.toml places it
        groups.append({"name": "Other", "units": others})
    return groups


class Studio:
    """The studio's state; see the module docstring."""

    def __init__(self, workspace: Workspace, head: Head | None = None, head_name: str = "default",
                 library: ExpressionLibrary | None = None):
        from faces_core.head.default import build_default_head

        self.workspace = workspace
        self.expressions = Expressions(library) if library is not None else Expressions.of_workspace(workspace)
        self.modelling = HeadModelling(head if head is not None else build_default_head(), head_name,
                                       self.expressions.library, self.expressions.table)
        self.scripts = ScriptEditor(workspace, self.expressions)
        self.backdrop = backdrop.Backdrop(workspace)
        self.live = LiveRig(workspace, lambda kind: self.notify(kind))
        self.digitise = Digitising(workspace, lambda kind: self.notify(kind))
        #: one more whenever the head is replaced by another (its mesh is sent to every page again)
        self.head_loads = 0
        self.surfaces = ScriptSurfaces()
        #: the head a merge made the studio's, and the head it was warped from
        self._merged: tuple[Head, Head] | None = None
        self.gaze: tuple[float, float, float] | None = None
        self.pupil: float | None = None
        self.tint = dict(NEUTRAL_TINT)
        self.mode = "shaded"
        self.source = "sliders"          # what the face shows: "sliders", "script" or "rig"
        #: called from any thread when the rig has news ("frame", "status"); the server sets it
        self.notify = lambda kind: None
        self._routes = self._part_routes()

    # ------------------------------------------------------------ what the server reads
    @property
    def head(self) -> Head:
        return self.modelling.head

    @property
    def head_version(self) -> int:
        return self.modelling.version

    @property
    def library(self) -> ExpressionLibrary:
        return self.expressions.library

    @property
    def library_version(self) -> int:
        return self.expressions.version

    @property
    def table(self) -> ActionTable:
        return self.expressions.table

    def frame(self) -> tuple[Frame, dict[str, float]]:
        """The face for the current state and its tint."""
        values = self.live.values
        if self.source == "rig" and values is not None:
            from rig.mapping.targets import frame_state

            state = frame_state(values, 0)
            return self.modelling.engine.evaluate(state.intensities, gaze=state.gaze, pupil=state.pupil), \
                dict(state.tint)
        if self.source == "script" and self.scripts.sequence is not None:
            state = self.scripts.frame_state()
            animation = self.scripts.animation(self.head, self.head_version)
            engine = self.modelling.engine if animation is None else animation.engine_at(self.scripts.frame)
            return engine.evaluate(state.intensities, gaze=state.gaze, pupil=state.pupil), dict(state.tint)
        return self.modelling.engine.evaluate(self.intensities(), gaze=self.gaze, pupil=self.pupil), dict(self.tint)

    def intensities(self) -> dict[str, float]:
        if self.source == "script" and self.scripts.sequence is not None:
            return dict(self.scripts.frame_state().intensities)
        return self.expressions.intensities()

    def expression_frame(self, name: str) -> Frame:
        """An expression of the library at full strength on the current head (its thumbnail)."""
        return self.modelling.engine.evaluate({name: 1.0})

    def controls(self) -> list[tuple[str, float]]:
        """Every slider's (control, value), for a studio:// device that just connected."""
        return self.expressions.controls() + list(self.tint.items())

    def layout(self) -> dict[str, Any]:
        """How a page builds its panels: slider groups, modes, Construct bars, rig starts."""
        return {"groups": slider_groups(self.table), "modes": list(MODES), "bars": construct_bars(),
                "rig_starts": rig_starts.offers(self.workspace), "backdrop": backdrop.layout(),
                "digitise": self._digitise_guide()}

    def _digitise_guide(self) -> dict[str, Any] | None:
        """The Digitise tab's guide: the mesh's points on this head (None when it lacks them)."""
        from rig.studio.digitise import reference_mesh

        try:
            return reference_mesh(self.head)
        except (UserError, KeyError, ValueError):
            return None

    def _undo_depths(self) -> dict[str, int]:
        return {"expression": self.expressions.editor.undo_depth, "construct": self.modelling.undo_depth,
                "script": self.scripts.undo_depth}

    def snapshot(self) -> dict[str, Any]:
        """Everything a page shows, as JSON."""
        return {"mode": self.mode, "head": self.modelling.head_name, "head_version": self.head_version,
                "vertices": self.head.vertex_count, "undo": self._undo_depths(),
                **self.expressions.json(), "gaze": self.gaze, "pupil": self.pupil, "tint": self.tint,
                **self.modelling.json(), "script": self.scripts.json(), "source": self.source,
                "backdrop": self.backdrop.json(), "rig": self.live.status(), "takes": self.live.takes(),
                "next_take": self.live.next_take(), "digitise": self.digitise.json(),
                "surfaces": self.surfaces.json()}

    def values(self) -> dict[str, Any]:
        """The control values alone (what a slider move changes), as JSON."""
        return {"editor": self.expressions.editor.intensities, "expressions": self.expressions.levels,
                "gaze": self.gaze, "pupil": self.pupil, "tint": self.tint, "source": self.source,
                "undo": self._undo_depths()}

    # ------------------------------------------------------------------ the live rig
    def rig_status(self) -> dict[str, Any] | None:
        return self.live.status()

    def overdub_script(self) -> str | None:
        """The workspace name of the script the last overdub pass wrote, when it wrote one
        (the server opens it in the timeline, off its event loop)."""
        done = self.live.finished_pass
        if done is None or not done.written:
            return None
        try:
            return Path(done.out).resolve().relative_to(self.workspace.root.resolve()).as_posix()
        except ValueError:
            return None

    def stop_rig(self) -> None:
        """Ask the rig, if it runs, to stop (the studio is closing); it ends on its own thread.
        A tablet the Digitise tab opened, and the surfaces chosen for the script, are closed."""
        self.live.halt()
        self.digitise.close()
        self.surfaces.close()

    # ----------------------------------------------------------------------- messages
    def apply(self, msg: dict[str, Any]) -> Changes:
        """Act on one checked message; UserError / ProtocolError say why it was refused.
        The face's own controls, undo and the rig are handled here, the rest by its part."""
        own = getattr(self, "_on_" + msg["action"], None)
        if own is not None:
            changes = own(msg)
        else:
            act, shows = self._routes[msg["action"]]
            changes = act(msg)
            if shows is not None:
                self.source = shows
        self._follow_script(changes)
        return changes

    def _follow_script(self, changes: Changes) -> None:
        """While the face is the script's, the motorised surfaces follow it; once it is not,
        a running rig's own frames lead them again."""
        if self.source != "script" or self.scripts.sequence is None:
            self.surfaces.release()
        elif changes.frame:
            self.surfaces.follow(self.scripts.frame_state, self.live.feedback(), self.live.running)

    def _part_routes(self) -> dict[str, tuple[Callable[[dict[str, Any]], Changes], str | None]]:
        """action -> (the part's method acting on it, what the face shows afterwards: None
        leaves it as it was)."""
        e, m, s, ws, b = self.expressions, self.modelling, self.scripts, self.workspace, self.backdrop
        return {
            "expression_load": (lambda msg: e.load(msg["name"]), "sliders"),
            "commit": (lambda msg: e.commit(msg["name"], msg.get("description", ""), bool(msg.get("replace"))),
                       None),
            "library_save": (lambda msg: e.save(ws, msg.get("path")), None),
            "construct": (lambda msg: m.construct(msg["step"], bool(msg.get("drag"))), None),
            "construct_keep": (lambda msg: m.keep(), None),
            "construct_ignore": (lambda msg: m.ignore(), None),
            "head_save": (lambda msg: m.save_head(ws, msg["path"]), None),
            "recipe_save": (lambda msg: m.save_recipe(ws, msg["path"], b.recipe_photos()), None),
            "photo_show": (lambda msg: b.show(msg), None),
            "photo_hide": (lambda msg: b.hide(msg["hidden"]), None),
            "photo_align": (lambda msg: b.align(msg["name"], msg["points"], m.head, m.engine), None),
            "script_new": (lambda msg: s.new(), None),
            "script_open": (lambda msg: s.open(msg["path"], bool(msg.get("add")), self.head), "script"),
            "script_frame": (lambda msg: s.set_frame(msg["frame"]), "script"),
            "script_edit": (lambda msg: s.edit(msg["op"], msg.get("index"), msg.get("item")), "script"),
            "script_save": (lambda msg: s.save(msg.get("path")), None),
            "rig_stop": (lambda msg: self.live.stop(), None),
            "digitise": (self._digitise, None),
            "digitise_tablet": (lambda msg: self.digitise.take_tablet_events(), None),   # the server's own
        }

    def _live(self) -> str:
        """What a slider move shows: the rig's face while it runs (the page's sliders reach it
        through its studio:// device, if the mapping has one), else the sliders' own."""
        return "rig" if self.live.running else "sliders"

    def _on_set(self, msg: dict[str, Any]) -> Changes:
        self.source = self._live()
        return self.expressions.set(msg["name"], msg["value"], msg.get("side", "both"), bool(msg.get("drag")))

    def _on_gaze(self, msg: dict[str, Any]) -> Changes:
        self.source = self._live()
        if msg.get("off"):
            self.gaze = None
            return Changes(frame=True, values=True)
        old = self.gaze or (0.0, 0.0, DEFAULT_GAZE_Z)
        self.gaze = (msg.get("x", old[0]), msg.get("y", old[1]), msg.get("z", old[2]))
        return Changes(frame=True, values=True, controls=[("gaze_x", self.gaze[0]), ("gaze_y", self.gaze[1]),
                                                         ("gaze_z", self.gaze[2])])

    def _on_pupil(self, msg: dict[str, Any]) -> Changes:
        self.source = self._live()
        self.pupil = msg["value"]
        return Changes(frame=True, values=True, controls=[] if self.pupil is None else [("pupil", self.pupil)])

    def _on_tint(self, msg: dict[str, Any]) -> Changes:
        self.source = self._live()
        self.tint[msg["name"]] = msg["value"]
        return Changes(frame=True, values=True, controls=[(msg["name"], msg["value"])])

    def _on_mode(self, msg: dict[str, Any]) -> Changes:
        self.mode = msg["mode"]
        return Changes(frame=True, state=True)

    def _on_reset(self, msg: dict[str, Any]) -> Changes:
        """Back to the neutral face (the sculpted expression's reset is undoable)."""
        controls = self.expressions.reset()
        self.gaze, self.pupil = None, None
        self.tint = dict(NEUTRAL_TINT)
        self.source = "sliders"
        return Changes(frame=True, state=True, controls=controls + list(NEUTRAL_TINT.items()))

    def _on_recipe_open(self, msg: dict[str, Any]) -> Changes:
        """A recipe's steps made on the head as it is, and its photographs laid as they
        were (rig/studio/backdrop.py); a bad recipe changes nothing."""
        from faces_base.errors import FileFormatError
        from faces_core.construct.conformation import read_recipe_file

        name = msg["path"]
        try:
            steps, photos = read_recipe_file(self.workspace.file(name, "recipe"))
        except FileFormatError as exc:
            raise FileFormatError(name, exc.line, exc.message) from None
        laid = backdrop.Backdrop(self.workspace)
        laid.restore(photos)
        changes = self.modelling.open_recipe(steps, name) if steps else Changes(state=True, reply={"opened": name})
        self.backdrop.photos, self.backdrop.selected, self.backdrop.hidden = laid.photos, laid.selected, False
        return changes

    def _on_undo(self, msg: dict[str, Any]) -> Changes:
        return self._history(msg["target"], undo=True)

    def _on_redo(self, msg: dict[str, Any]) -> Changes:
        return self._history(msg["target"], undo=False)

    def _history(self, target: str, undo: bool) -> Changes:
        if target == "expression":
            changes = self.expressions.undo(undo)
            self.source = "sliders"
            return changes
        if target == "construct":
            if not undo:
                raise UserError("Construct and Modify steps are undone one at a time; there is no redo")
            return self.modelling.undo()
        return self.scripts.undo(undo)

    # the live rig
    def _mapping(self, msg: dict[str, Any]) -> str:
        """The workspace mapping a rig message names, put there from its `start_from` offer
        when it is not there yet (rig/studio/rig_starts.py)."""
        offer, name = msg.get("start_from"), msg.get("mapping")
        if offer is None:
            if not name:
                raise UserError("name the mapping to start, or choose what to start from")
            return name
        if name and offer != "page" and self.workspace.path(name).is_file():
            return name                    # the workspace's own mapping, as the user left it
        page_url = None
        if "port" in msg:
            token = f"?token={quote(msg['token'], safe='')}" if msg.get("token") else ""
            page_url = f"studio://127.0.0.1:{msg['port']}{token}"
        return rig_starts.prepare(self.workspace, offer, page_url, name or None)

    def _on_surfaces(self, msg: dict[str, Any]) -> Changes:
        """The feedback devices of a workspace mapping follow the script (`off`: no longer)."""
        if msg.get("off"):
            self.surfaces.close()
            return Changes(state=True)
        name = msg.get("mapping")
        if not name:
            raise UserError("name the mapping whose surfaces follow the script")
        if self.live.running:
            raise UserError("the rig is running: its own surfaces follow the script; stop it first")
        if not self.workspace.path(name).is_file():
            raise UserError(f"{name}: no such mapping file in the workspace")
        self.surfaces.choose(studio_mapping(self.workspace, name), name)
        return Changes(frame=True, state=True, reply={"surfaces": self.surfaces.json()})

    def _on_rig_start(self, msg: dict[str, Any]) -> Changes:
        if self.live.running:
            raise UserError("the rig is running; stop it first")
        self.surfaces.suspend()      # the show opens the same devices itself
        take = msg.get("take") or (self.live.next_take() if msg.get("record") else None)
        head = None if self.modelling.head_name == "default" else self.modelling.head_name
        changes = self.live.start(self._mapping(msg), take, head)
        self.source = "rig"
        return changes

    def _on_rig_overdub(self, msg: dict[str, Any]) -> Changes:
        """Overdub the open script: it plays while the mapping's controls record the targets
        named; the merged script is written to `out` and opened in the timeline."""
        if self.live.running:
            raise UserError("the rig is running; stop it first")
        self.surfaces.suspend()      # the pass opens the same devices itself
        seq = self.scripts.sequence
        if seq is None or not len(seq):
            raise UserError("open the script to overdub first")
        punch = None
        if "first" in msg or "last" in msg:
            punch = (msg.get("first", 0), msg.get("last", seq.last_frame))
        changes = self.live.overdub(seq, self.library, self._mapping(msg), msg["targets"],
                                    msg.get("mode", "write"), punch, msg["out"])
        self.source = "rig"
        return changes

    def _digitise(self, msg: dict[str, Any]) -> Changes:
        """The Digitise tab's messages; a merge of the reference mesh's points is rigged and
        shown in the viewport at once (the rig, while it runs, keeps its own head)."""
        changes = self.digitise.act(msg)
        if msg["op"] != "merge":
            return changes
        if self.live.running:
            self.digitise.merged["unrigged"] = "the rig is running: stop it, then merge again to see the head"
            return changes
        merged_again = self._merged is not None and self._merged[0] is self.head
        base = self._merged[1] if merged_again else self.head     # not a warp of a warp
        head = self.digitise.rig_merged(base)
        if head is None:
            return changes
        self._show_head(head, head.name)
        self._merged = (self.head, base)
        return Changes(frame=True, head=True, state=True, reply=changes.reply)

    def _on_digitise_fit(self, msg: dict[str, Any]) -> Changes:
        """Fit a whole head onto the Digitise tab's merged points and show it (it animates)."""
        if self.live.running:
            raise UserError("the rig is running; stop it first")
        out = msg.get("path") or "subject.head"
        head, changes = self.digitise.fit(msg.get("to") or "realistic", out)
        self._show_head(head, PurePosixPath(out).stem)
        return changes

    def _show_head(self, head: Head, name: str) -> None:
        """`head` becomes the studio's: every page is sent its mesh, the sliders move it."""
        version = self.modelling.version + 1
        self.modelling = HeadModelling(head, name, self.expressions.library, self.expressions.table)
        self.modelling.version = version
        self._routes = self._part_routes()          # the parts' routes act on the new head
        self.head_loads += 1
        self.source = "sliders"

    def _on_rig_stop(self, msg: dict[str, Any]) -> Changes:
        return self.live.stop()
