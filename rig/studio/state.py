"""What the studio shows and edits, held on the server so every page sees the same.

`Studio` owns the head (reshaped by a Conformer, each step undoable and kept as a recipe
step), the expression library and its editor (the AU sliders sculpt into the editor, so
undo, redo and commit work on what the sliders show), the expression, gaze, pupil and
tint controls, the render mode and an open facial script. `apply(message)` acts on one
checked message (rig/studio/protocol.py) and says what changed; `frame()` is the face
for the current state.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

from faces_base.errors import UserError
from faces_core.animate.sequence import Action, Curve, FacialSequence, au_name
from faces_core.construct.conformation import RECIPE_KEYS, Conformer, apply_recipe
from faces_core.engine.actions import ActionTable
from faces_core.engine.engine import Engine, Frame
from faces_core.engine.expressions import ExpressionEditor, ExpressionLibrary
from faces_core.head.head import Head
from rig.studio.mapping_paths import studio_mapping
from rig.studio.protocol import ProtocolError, finite_numbers
from rig.studio.workspace import Workspace

LIBRARY_FILE = "expressions.toml"
DEFAULT_GAZE_Z = 2.0
SIDE_SUFFIX = {"both": "", "l": "L", "r": "R"}
SCRIPT_KINDS = ("au", "expression", "pupil", "tint")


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


@dataclass
class Changes:
    """What one message changed: the face (a new frame), the head's shape, the state the
    pages show (`values`: only the control values, cheap to send on every slider move),
    the library; `controls` are (control, value) pairs for studio:// devices."""

    frame: bool = False
    head: bool = False
    state: bool = False
    values: bool = False
    library: bool = False
    reply: dict[str, Any] = field(default_factory=dict)
    controls: list[tuple[str, float]] = field(default_factory=list)


class Studio:
    """The studio's state; see the module docstring."""

    def __init__(self, workspace: Workspace, head: Head | None = None, head_name: str = "default",
                 library: ExpressionLibrary | None = None):
        from faces_core.head.default import build_default_head
        from faces_core.head.rigging import rig_head

        self.workspace = workspace
        source = head if head is not None else build_default_head()
        self.head_name = head_name
        self.conformer = Conformer(source if source.muscles else rig_head(source))
        self.steps: list[dict[str, Any]] = []
        self.pending_step: dict[str, Any] | None = None     # a global change on trial
        self._last_bar: tuple | None = None
        self.engine = Engine(self.conformer.head)
        if library is None:
            lib_path = workspace.path(LIBRARY_FILE)
            library = ExpressionLibrary.load(lib_path) if lib_path.exists() else ExpressionLibrary.default()
        self.engine.expressions = library
        self.library = library
        self.editor = ExpressionEditor(library)
        self.table = library.table
        self.expression_levels: dict[str, float] = {}
        self.gaze: tuple[float, float, float] | None = None
        self.pupil: float | None = None
        self.tint = {"blush": 0.0, "pallor": 0.0}
        self.mode = "shaded"
        self.head_version = 0
        self.library_version = 0
        self.script: FacialSequence | None = None
        self.script_path: str | None = None
        self.script_error: str | None = None
        self._script_undo: list[tuple[Action, ...]] = []
        self._script_redo: list[tuple[Action, ...]] = []
        self.script_frame: float = 0.0
        self.source = "sliders"          # what the face shows: the sliders or the script's frame
        self.morph = None                # an open conformation script: (sequence, heads, file name)
        self.rig = None                  # the live rig running (rig/studio/rig_session.py)
        self.rig_values: dict[str, float] | None = None
        #: called from any thread when the rig has news ("frame", "status"); the server sets it
        self.notify = lambda kind: None
        self._animation = None

    # ------------------------------------------------------------------ the face
    def intensities(self) -> dict[str, float]:
        if self.source == "script" and self.script is not None:
            return dict(self.script.state(self.script_frame).intensities)
        values = self.editor.intensities
        for name, level in self.expression_levels.items():
            if level > 0:
                values[name] = values.get(name, 0.0) + level
        return values

    def frame(self) -> tuple[Frame, dict[str, float]]:
        """The face for the current state and its tint."""
        values = self.rig_values
        if self.source == "rig" and values is not None:
            from rig.mapping.targets import frame_state

            state = frame_state(values, 0)
            return self.engine.evaluate(state.intensities, gaze=state.gaze, pupil=state.pupil), dict(state.tint)
        if self.source == "script" and self.script is not None:
            state = self.script.state(self.script_frame)
            animation = self.animation()
            engine = self.engine if animation is None else animation.engine_at(self.script_frame)
            return engine.evaluate(state.intensities, gaze=state.gaze, pupil=state.pupil), dict(state.tint)
        gaze = self.gaze
        return self.engine.evaluate(self.intensities(), gaze=gaze, pupil=self.pupil), dict(self.tint)

    def snapshot(self) -> dict[str, Any]:
        """Everything a page shows, as JSON."""
        return {
            "mode": self.mode, "head": self.head_name, "head_version": self.head_version,
            "vertices": self.conformer.head.vertex_count,
            "editor": self.editor.intensities, "undo": {"expression": len(self.editor._undo),
                                                       "construct": self.conformer.undo_depth,
                                                       "script": len(self._script_undo)},
            "expressions": self.expression_levels,
            "gaze": self.gaze, "pupil": self.pupil, "tint": self.tint,
            "library": [{"name": e.name, "index": e.index, "description": e.description,
                         "actions": dict(e.actions)} for e in self.library],
            "library_version": self.library_version,
            "steps": [{k: v for k, v in s.items()} for s in self.steps],
            "pending_step": self.pending_step,
            "script": self.script_json(), "source": self.source,
            "rig": self.rig.status() if self.rig is not None else None,
            "takes": self.takes(),
        }

    def values(self) -> dict[str, Any]:
        """The control values alone (what a slider move changes), as JSON."""
        return {"editor": self.editor.intensities, "expressions": self.expression_levels,
                "gaze": self.gaze, "pupil": self.pupil, "tint": self.tint, "source": self.source,
                "undo": {"expression": len(self.editor._undo), "construct": self.conformer.undo_depth,
                         "script": len(self._script_undo)}}

    def script_json(self) -> dict[str, Any] | None:
        if self.script is None:
            return {"error": self.script_error} if self.script_error else None
        items = []
        for action in self.script.actions:
            c = action.curve
            items.append({"kind": action.kind, "name": action.name, "label": action.label,
                          "start_frame": c.start_frame, "end_frame": c.end_frame,
                          "start": list(c.start), "end": list(c.end), "law": c.law,
                          "keys": [[f, list(v)] for f, v in c.keys],
                          "side": action.side if action.kind == "au" else None})
        morphs, first, last = [], self.script.first_frame, self.script.last_frame
        if self.morph is not None:
            for m in self.morph[0].metamorphoses:
                morphs.append({"from": m.from_head, "to": m.to_head, "start_frame": m.start_frame,
                               "end_frame": m.end_frame, "law": m.law})
            if len(self.script) == 0:
                first = self.morph[0].first_frame
            else:
                first = min(first, self.morph[0].first_frame)
            last = max(last, self.morph[0].last_frame)
        return {"path": self.script_path, "fps": self.script.fps, "first": first,
                "last": last, "frame": self.script_frame, "actions": items,
                "error": self.script_error, "conformation": self.morph[2] if self.morph else None,
                "morphs": morphs}

    # ----------------------------------------------------------------- messages
    def apply(self, msg: dict[str, Any]) -> Changes:
        """Act on one checked message; UserError / ProtocolError say why it was refused."""
        handler = getattr(self, "_on_" + msg["action"])
        return handler(msg)

    def _on_set(self, msg: dict[str, Any]) -> Changes:
        name, value, side = msg["name"], msg["value"], msg.get("side", "both")
        self.source = self._live()
        if name in self.library:
            if side != "both":
                raise ProtocolError(f"set: expression {name} has no sides; use side 'both'")
            self.expression_levels[name] = value
            return Changes(frame=True, values=True, controls=[(name, value)])
        try:
            action = self.table.get(name)
        except (UserError, KeyError):
            raise ProtocolError(f"set: unknown action {name[:40]!r}; expected an AU code like AU12 "
                                f"or an expression of the library") from None
        if side != "both" and not action.bilateral:
            raise ProtocolError(f"set: {action.code} ({action.name}) has no left and right; use side 'both'")
        key = action.code + SIDE_SUFFIX[side]
        self.editor.set(key, value, continues=bool(msg.get("drag")))
        return Changes(frame=True, values=True, controls=[(key, value)])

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
        return Changes(frame=True, values=True,
                       controls=[] if self.pupil is None else [("pupil", self.pupil)])

    def _on_tint(self, msg: dict[str, Any]) -> Changes:
        self.source = self._live()
        self.tint[msg["name"]] = msg["value"]
        return Changes(frame=True, values=True, controls=[(msg["name"], msg["value"])])

    def _live(self) -> str:
        """What a slider move shows: the rig's face while it runs (the page's sliders reach it
        through its studio:// device, if the mapping has one), else the sliders' own."""
        return "rig" if self.rig is not None and self.rig.running else "sliders"

    def _on_mode(self, msg: dict[str, Any]) -> Changes:
        self.mode = msg["mode"]
        return Changes(frame=True, state=True)

    def _on_reset(self, msg: dict[str, Any]) -> Changes:
        """Back to the neutral face (the sculpted expression's reset is undoable)."""
        controls = [(k, 0.0) for k in self.editor.intensities] + [(k, 0.0) for k in self.expression_levels]
        self.editor.clear()
        self.expression_levels = {}
        self.gaze, self.pupil = None, None
        self.tint = {"blush": 0.0, "pallor": 0.0}
        self.source = "sliders"
        return Changes(frame=True, state=True, controls=controls + [("blush", 0.0), ("pallor", 0.0)])

    def _on_undo(self, msg: dict[str, Any]) -> Changes:
        return self._history(msg["target"], undo=True)

    def _on_redo(self, msg: dict[str, Any]) -> Changes:
        return self._history(msg["target"], undo=False)

    def _history(self, target: str, undo: bool) -> Changes:
        word = "undo" if undo else "redo"
        if target == "expression":
            done = self.editor.undo() if undo else self.editor.redo()
            if not done:
                raise UserError(f"nothing to {word} in the expression")
            self.source = "sliders"
            return Changes(frame=True, state=True)
        if target == "construct":
            if not undo:
                raise UserError("Construct and Modify steps are undone one at a time; there is no redo")
            if not self.conformer.undo():
                raise UserError("nothing to undo in Construct and Modify")
            if self.pending_step is not None:
                self.pending_step = None
            else:
                self.steps.pop()
            self._last_bar = None
            self._new_engine()
            return Changes(frame=True, head=True, state=True)
        stack, other = (self._script_undo, self._script_redo) if undo else (self._script_redo, self._script_undo)
        if self.script is None or not stack:
            raise UserError(f"nothing to {word} in the script")
        other.append(self.script.actions)
        self._set_script_actions(stack.pop())
        return Changes(frame=True, state=True)

    # -------------------------------------------------------------- expressions
    def _on_expression_load(self, msg: dict[str, Any]) -> Changes:
        expression = self._expression(msg["name"])
        self.editor.load(dict(expression.actions))
        self.source = "sliders"
        return Changes(frame=True, state=True)

    def _expression(self, name: str):
        try:
            return self.library.get(name)
        except (UserError, KeyError):
            raise UserError(f"no expression {name!r} in the library; it has: "
                            f"{', '.join(self.library.names)}") from None

    def _on_commit(self, msg: dict[str, Any]) -> Changes:
        expression = self.editor.commit(msg["name"].strip(), msg.get("description", ""),
                                        replace=bool(msg.get("replace")))
        self.library_version += 1
        return Changes(state=True, library=True,
                       reply={"committed": expression.name, "index": expression.index})

    def _on_library_save(self, msg: dict[str, Any]) -> Changes:
        name = msg.get("path") or LIBRARY_FILE
        if not name.endswith(".toml"):
            raise UserError(f"{name}: an expression library is a .toml file")
        path = self.workspace.target(name)
        self.library.save(path)
        return Changes(reply={"saved": name})

    # --------------------------------------------------------- construct / modify
    def _on_construct(self, msg: dict[str, Any]) -> Changes:
        """One Construct or Modify step (a recipe step). Skull- and Face-Proportions go on
        trial until kept or ignored; a bar still being dragged (`drag`) replaces its step."""
        step = dict(msg["step"])
        finite_numbers(step, "construct step")
        ops = [key for key in step if key in RECIPE_KEYS]
        if len(ops) != 1:
            raise ProtocolError(f"construct: a step has exactly one of {', '.join(RECIPE_KEYS)}")
        # keep is the page's Keep / Ignore buttons, not a field of the step
        extra = (set(step) - {ops[0]} - RECIPE_KEYS[ops[0]]) | ({"keep"} & set(step))
        if extra:
            raise ProtocolError(f"construct: {ops[0]} does not take {', '.join(sorted(extra))}")
        op = ops[0]
        bar = (op, str(step[op]) if isinstance(step[op], str) else "", step.get("axis"),
               step.get("side"), tuple(sorted(k for k in step if k not in ("at", "to"))))
        again = bool(msg.get("drag")) and self._last_bar == bar
        if again and self.pending_step is not None:
            self.conformer.undo()
            self.pending_step = None
        elif again and self.steps:
            self.conformer.undo()       # the bar is still being dragged: replace its step
            self.steps.pop()
        if self.pending_step is not None:           # another change keeps the one on trial
            self.steps.append(self.pending_step)
            self.pending_step = None
        before = self.conformer.undo_depth
        try:
            if op in ("skull_proportions", "face_proportions"):
                getattr(self.conformer, op)(step[op], keep=False)
            else:
                apply_recipe(self.conformer, [step], "construct")
        except (UserError, TypeError, ValueError) as exc:
            if self.conformer.undo_depth > before:
                self.conformer.undo()
            self._last_bar = None
            raise UserError(str(exc).removeprefix("construct: ")) from None
        if op in ("skull_proportions", "face_proportions"):
            self.pending_step = step
        else:
            self.steps.append(step)
        self._last_bar = bar
        self._new_engine()
        return Changes(frame=True, head=True, state=True)

    def _on_construct_keep(self, msg: dict[str, Any]) -> Changes:
        if self.pending_step is None:
            raise UserError("there is no global change to keep")
        self.conformer.keep()
        self.steps.append(self.pending_step)
        self.pending_step, self._last_bar = None, None
        return Changes(state=True)

    def _on_construct_ignore(self, msg: dict[str, Any]) -> Changes:
        if self.pending_step is None:
            raise UserError("there is no global change to ignore")
        self.conformer.ignore()
        self.pending_step, self._last_bar = None, None
        self._new_engine()
        return Changes(frame=True, head=True, state=True)

    def _new_engine(self) -> None:
        engine = Engine(self.conformer.head, table=self.table)
        engine.expressions = self.library
        self.engine = engine
        self.head_version += 1

    def _on_head_save(self, msg: dict[str, Any]) -> Changes:
        from faces_core.head.files import write_head

        name = msg["path"]
        if not name.endswith(".head"):
            raise UserError(f"{name}: save the head as a .head file (it keeps muscles and groups)")
        write_head(self.conformer.head, self.workspace.target(name))
        return Changes(reply={"saved": name})

    def _on_recipe_save(self, msg: dict[str, Any]) -> Changes:
        name = msg["path"]
        if not name.endswith(".toml"):
            raise UserError(f"{name}: a recipe is a .toml file")
        if self.pending_step is not None:
            raise UserError("keep or ignore the global change on trial before saving the recipe")
        if not self.steps:
            raise UserError("no Construct or Modify steps to save yet")
        self.workspace.write_text(name, recipe_text(self.steps, self.head_name), "recipe")
        return Changes(reply={"saved": name})

    # ------------------------------------------------------------------ scripts
    def _on_script_new(self, msg: dict[str, Any]) -> Changes:
        self._push_script_undo()
        self.script = FacialSequence()
        self.morph, self._animation = None, None
        self.script_path, self.script_error = None, None
        return Changes(frame=True, state=True)

    def _on_script_open(self, msg: dict[str, Any]) -> Changes:
        """Open a facial script (replacing the open one, or merged into it with `add`), or a
        conformation script whose metamorphoses the facial actions then play on."""
        from faces_core.animate.script import read_script

        name = msg["path"]
        path = self.workspace.file(name, "script")
        try:
            seq = read_script(path, library=self.library)
            if not isinstance(seq, FacialSequence):
                self._open_conformation(name, path)
        except UserError as exc:
            self.script_error = str(exc)       # the open script, if any, stays as it was
            raise
        if not isinstance(seq, FacialSequence):
            if self.script is None:
                self.script = FacialSequence(fps=self.morph[0].fps)
        elif msg.get("add") and self.script is not None:
            self._push_script_undo()
            merged = FacialSequence(self.script.actions, fps=self.script.fps, auto_blink=self.script.auto_blink)
            merged.merge(seq)
            self.script = merged
        else:
            self.script, self.script_path = seq, name
            self._script_undo, self._script_redo = [], []
            self.script_frame = float(seq.first_frame)
        self.script_error = None
        self.source = "script"
        return Changes(frame=True, state=True)

    def _open_conformation(self, name: str, path: Path) -> None:
        """Keep a conformation script's metamorphoses and the heads they name (files in the
        workspace; 'current' is the studio's head, 'default' the built-in one)."""
        from faces_core.animate.animation import HEAD_SUFFIXES, load_animation
        from faces_core.animate.script import read_script

        for step in read_script(path).metamorphoses:      # the heads it names: workspace files only
            for head in (step.from_head, step.to_head):
                if head not in ("current", "default"):
                    for suffix in HEAD_SUFFIXES:
                        for folder in (Path(name).parent, Path(".")):
                            self.workspace.existing(folder.joinpath(head + suffix).as_posix(), "head")
        animation = load_animation([path], head=self.conformer.head, heads_dir=self.workspace.root)
        heads = {k: v for k, v in animation.heads.items() if k != "current"}
        self.morph = (animation.conformation, heads, name)
        self._animation = None

    def animation(self):
        """The open conformation script over the studio's current head (rebuilt when it changes)."""
        from faces_core.animate.animation import Animation

        if self.morph is None:
            return None
        if self._animation is None or self._animation[0] != self.head_version:
            seq, heads, _ = self.morph
            self._animation = (self.head_version, Animation(None, seq, head=self.conformer.head, heads=heads))
        return self._animation[1]

    def _on_script_frame(self, msg: dict[str, Any]) -> Changes:
        if self.script is None:
            raise UserError("no script is open")
        self.script_frame = msg["frame"]
        self.source = "script"
        return Changes(frame=True, state=False, reply={"frame": self.script_frame})

    def _on_script_edit(self, msg: dict[str, Any]) -> Changes:
        if self.script is None:
            raise UserError("no script is open")
        actions = list(self.script.actions)
        op = msg["op"]
        if op in ("delete", "update"):
            index = msg.get("index")
            if index is None or index >= len(actions):
                raise ProtocolError(f"script_edit: {op} needs the index of one of the {len(actions)} actions")
            if op == "delete":
                del actions[index]
            else:
                actions[index] = self._script_action(msg.get("item"), actions[index])
        else:
            actions.append(self._script_action(msg.get("item"), None))
        self._push_script_undo()
        self._set_script_actions(tuple(actions))
        self.source = "script"
        return Changes(frame=True, state=True)

    def _script_action(self, item: Any, old: Action | None) -> Action:
        if not isinstance(item, dict):
            raise ProtocolError("script_edit: 'item' must describe the action")
        finite_numbers({k: v for k, v in item.items() if k not in ("kind", "name", "law", "side")},
                       "script action", limit=1_000_000)
        base = self.script_json_item(old) if old is not None else {}
        allowed = {"kind", "name", "start_frame", "end_frame", "start", "end", "law", "side", "keys"}
        extra = set(item) - allowed
        if extra:
            raise ProtocolError(f"script_edit: unknown field {', '.join(sorted(extra))}; expected: "
                                f"{', '.join(sorted(allowed))}")
        spec = {**base, **item}
        kind = spec.get("kind")
        if kind not in SCRIPT_KINDS:
            raise ProtocolError(f"script_edit: kind must be one of {', '.join(SCRIPT_KINDS)}")
        name = str(spec.get("name", ""))
        law = str(spec.get("law", "linear"))
        index = None
        if kind == "au":
            number = int(name[2:].rstrip("LR")) if name.upper().startswith("AU") else int(name)
            self.table.get(f"AU{number}")
            side = {"both": "both", "l": "left", "r": "right", "left": "left", "right": "right"}.get(
                str(spec.get("side") or "both"))
            if side is None:
                raise ProtocolError("script_edit: side must be both, left or right")
            name = au_name(number, side)
        elif kind == "expression":
            index = self._expression(name).index
        elif kind == "pupil":
            name = "pupil"
        keys = item.get("keys") if "keys" in item else None
        if keys:
            try:
                pairs = [(k[0], k[1][0] if isinstance(k[1], list) else k[1]) for k in keys]
            except (TypeError, IndexError, KeyError):
                raise ProtocolError("script_edit: keys are [[frame, value], ...]") from None
            shape = ((old.curve.tension, old.curve.continuity, old.curve.bias)
                     if old is not None and law == "spline" and old.curve.law == "spline" else (0.0, 0.0, 0.0))
            curve = Curve.through(pairs, law, *shape)
        elif old is not None and old.curve.keys and not ({"start", "end"} & set(item)):
            # a keyed action moved or stretched: its keys keep their places relative to its span
            s0, e0 = old.curve.start_frame, old.curve.end_frame
            s1, e1 = int(spec["start_frame"]), int(spec["end_frame"])
            span0 = max(e0 - s0, 1)
            moved = [(s1 + round((f - s0) * (e1 - s1) / span0), v) for f, v in old.curve.keys]
            frames = [f for f, _ in moved]
            if len(set(frames)) != len(frames):
                raise UserError("the action is too short for its keys; stretch it further")
            curve = Curve.through(moved, old.curve.law, old.curve.tension, old.curve.continuity, old.curve.bias)
        else:
            start = spec.get("start", [0.0])
            end = spec.get("end", [1.0])
            curve = Curve.between(int(spec.get("start_frame", 0)), int(spec.get("end_frame", 10)),
                                  start[0] if isinstance(start, list) else start,
                                  end[0] if isinstance(end, list) else end, law)
        label = old.label if old is not None and old.name == name else ""
        return Action(kind, name, curve, label=label, index=index)

    @staticmethod
    def script_json_item(action: Action) -> dict[str, Any]:
        c = action.curve
        return {"kind": action.kind, "name": action.name, "start_frame": c.start_frame,
                "end_frame": c.end_frame, "start": list(c.start), "end": list(c.end), "law": c.law,
                "side": {"both": "both", "left": "l", "right": "r"}[action.side] if action.kind == "au" else None}

    def _push_script_undo(self) -> None:
        if self.script is not None:
            self._script_undo.append(self.script.actions)
            self._script_redo.clear()

    def _set_script_actions(self, actions: tuple[Action, ...]) -> None:
        seq = self.script
        self.script = FacialSequence(actions, fps=seq.fps, auto_blink=seq.auto_blink)

    # --------------------------------------------------------------------- rig
    def takes(self) -> list[dict[str, Any]]:
        """Take folders in the workspace (a take.toml manifest inside), newest first."""
        from rig.takes.take import MANIFEST

        return [{"name": name, "script": f"{name}/take.scr" if script else None}
                for name, script in self.workspace.take_folders(MANIFEST)[:50]]

    def _on_rig_start(self, msg: dict[str, Any]) -> Changes:
        from rig.studio.rig_session import RigSession

        if self.rig is not None and self.rig.running:
            raise UserError("the rig is running; stop it first")
        mapping = studio_mapping(self.workspace, msg["mapping"])
        take = None
        if msg.get("take"):
            take = self.workspace.path(msg["take"])
            if take.exists():
                raise UserError(f"{msg['take']}: already exists; name a new take")

        def on_report(report: Any) -> None:
            self.rig_values = dict(report.values)
            self.notify("frame")

        head = None if self.head_name == "default" else self.head_name
        self.rig = RigSession(mapping, take, on_report, head=head)
        self.rig_values = None
        self.source = "rig"
        import threading

        def start() -> None:
            try:
                self.rig.start()
            except UserError:
                pass
            self.notify("status")

        threading.Thread(target=start, name="studio rig start", daemon=True).start()
        return Changes(state=True)

    def _on_rig_overdub(self, msg: dict[str, Any]) -> Changes:
        """Overdub the open script: it plays while the mapping's controls record the targets
        named; the merged script is written to `out` and opened in the timeline."""
        import threading

        from faces_core.animate.script import write_script
        from rig.studio.rig_session import OverdubSession

        if self.rig is not None and self.rig.running:
            raise UserError("the rig is running; stop it first")
        if self.script is None or not len(self.script):
            raise UserError("open the script to overdub first")
        mapping = studio_mapping(self.workspace, msg["mapping"])
        out_name = msg["out"]
        out = self.workspace.target(out_name)
        punch = None
        if "first" in msg or "last" in msg:
            punch = (msg.get("first", 0), msg.get("last", self.script.last_frame))
            if punch[1] < punch[0]:
                raise UserError(f"overdub: the punch range {punch[0]}:{punch[1]} ends before it starts")
        base = self.workspace.path(".studio_overdub_base.scr")
        write_script(self.script, base, library=self.library)
        targets = [t.strip() for t in msg["targets"].split(",") if t.strip()]

        def on_values(values: dict) -> None:
            self.rig_values = dict(values)
            self.notify("frame")

        session = OverdubSession(base, mapping, targets, msg.get("mode", "write"), punch, out, on_values)
        self.rig, self.rig_values, self.source = session, None, "rig"

        def run() -> None:
            session.start()
            session._thread.join()
            self.notify("overdub-done:" + out_name if session.done else "status")

        threading.Thread(target=run, name="studio overdub wait", daemon=True).start()
        return Changes(state=True)

    def _on_rig_stop(self, msg: dict[str, Any]) -> Changes:
        import threading

        if self.rig is None or not self.rig.running:
            raise UserError("the rig is not running")
        rig = self.rig

        def stop() -> None:
            rig.stop()
            self.notify("status")

        threading.Thread(target=stop, name="studio rig stop", daemon=True).start()
        return Changes(state=True)

    def _on_script_save(self, msg: dict[str, Any]) -> Changes:
        from faces_core.animate.script import write_script

        if self.script is None:
            raise UserError("no script is open")
        name = msg.get("path") or self.script_path
        if not name:
            raise UserError("name the file to save the script in")
        path = self.workspace.target(name)
        write_script(self.script, path, library=self.library)
        self.script_path = name
        return Changes(state=True, reply={"saved": name})


def recipe_text(steps: list[dict[str, Any]], source: str = "default") -> str:
    """The steps as a conformation recipe (TOML [[step]] tables), in order."""
    lines = [f"# Construct and Modify steps made in the studio on the head '{source}'.",
             f"# faces head conform {source} OUT.head --recipe THIS.toml reproduces the head.", ""]
    for step in steps:
        lines.append("[[step]]")
        for key, value in step.items():
            lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (int, float)):
        return repr(float(value)) if isinstance(value, float) else str(value)
    return "[" + ", ".join(_toml_value(v) for v in value) + "]"
