"""The facial script open in the studio's timeline: opened, edited, retimed, undone, saved.

A facial script (faces_core.animate.sequence.FacialSequence) is replaced by the script
opened, or merged with it (`add`); a conformation script opened beside it adds its head
changes (rig/studio/conformation.py). Every edit of the actions is undoable. A script
that cannot be read leaves the open one as it was and says why (`error`).
"""
from __future__ import annotations

from typing import Any

from faces_base.errors import UserError
from faces_core.animate.sequence import Action, Curve, FacialSequence, au_name
from faces_core.head.head import Head
from rig.studio.changes import Changes
from rig.studio.conformation import ConformationScript
from rig.studio.expressions import Expressions
from rig.studio.protocol import ProtocolError, finite_numbers
from rig.studio.workspace import Workspace

SCRIPT_KINDS = ("au", "expression", "pupil", "tint")
ITEM_FIELDS = {"kind", "name", "start_frame", "end_frame", "start", "end", "law", "side", "keys"}
SIDE_NAMES = {"both": "both", "l": "left", "r": "right", "left": "left", "right": "right"}


class ScriptEditor:
    """The open script, its frame and its undo; see the module docstring."""

    def __init__(self, workspace: Workspace, expressions: Expressions):
        self.workspace = workspace
        self.expressions = expressions
        self.sequence: FacialSequence | None = None
        self.path: str | None = None
        self.error: str | None = None
        self.frame: float = 0.0
        self.conformation: ConformationScript | None = None
        self._undo: list[tuple[Action, ...]] = []
        self._redo: list[tuple[Action, ...]] = []

    @property
    def undo_depth(self) -> int:
        return len(self._undo)

    def require(self) -> FacialSequence:
        if self.sequence is None:
            raise UserError("no script is open")
        return self.sequence

    # ------------------------------------------------------------------ files
    def new(self) -> Changes:
        self._push_undo()
        self.sequence = FacialSequence()
        self.conformation = None
        self.path, self.error = None, None
        return Changes(frame=True, state=True)

    def open(self, name: str, add: bool, head: Head) -> Changes:
        """Open a facial script (replacing the open one, or merged into it with `add`), or a
        conformation script whose metamorphoses the facial actions then play on."""
        from faces_core.animate.script import read_script

        path = self.workspace.file(name, "script")
        try:
            seq = read_script(path, library=self.expressions.library)
            if not isinstance(seq, FacialSequence):
                self.conformation = ConformationScript.open(self.workspace, name, head)
        except UserError as exc:
            self.error = str(exc)       # the open script, if any, stays as it was
            raise
        if not isinstance(seq, FacialSequence):
            if self.sequence is None:
                self.sequence = FacialSequence(fps=self.conformation.fps)
        elif add and self.sequence is not None:
            self._push_undo()
            merged = FacialSequence(self.sequence.actions, fps=self.sequence.fps,
                                    auto_blink=self.sequence.auto_blink)
            merged.merge(seq)
            self.sequence = merged
        else:
            self.sequence, self.path = seq, name
            self._undo, self._redo = [], []
            self.frame = float(seq.first_frame)
        self.error = None
        return Changes(frame=True, state=True)

    def save(self, name: str | None) -> Changes:
        from faces_core.animate.script import write_script

        seq = self.require()
        name = name or self.path
        if not name:
            raise UserError("name the file to save the script in")
        write_script(seq, self.workspace.target(name), library=self.expressions.library)
        self.path = name
        return Changes(state=True, reply={"saved": name})

    # ------------------------------------------------------------------ editing
    def set_frame(self, frame: float) -> Changes:
        self.require()
        self.frame = frame
        return Changes(frame=True, state=False, reply={"frame": self.frame})

    def edit(self, op: str, index: int | None, item: Any) -> Changes:
        """Add an action, or delete or update the one at `index`; undoable."""
        actions = list(self.require().actions)
        if op in ("delete", "update"):
            if index is None or index >= len(actions):
                raise ProtocolError(f"script_edit: {op} needs the index of one of the {len(actions)} actions")
            if op == "delete":
                del actions[index]
            else:
                actions[index] = self._action(item, actions[index])
        else:
            actions.append(self._action(item, None))
        self._push_undo()
        self._set_actions(tuple(actions))
        return Changes(frame=True, state=True)

    def undo(self, undo: bool) -> Changes:
        stack, other = (self._undo, self._redo) if undo else (self._redo, self._undo)
        if self.sequence is None or not stack:
            raise UserError(f"nothing to {'undo' if undo else 'redo'} in the script")
        other.append(self.sequence.actions)
        self._set_actions(stack.pop())
        return Changes(frame=True, state=True)

    def _push_undo(self) -> None:
        if self.sequence is not None:
            self._undo.append(self.sequence.actions)
            self._redo.clear()

    def _set_actions(self, actions: tuple[Action, ...]) -> None:
        seq = self.sequence
        self.sequence = FacialSequence(actions, fps=seq.fps, auto_blink=seq.auto_blink)

    def _action(self, item: Any, old: Action | None) -> Action:
        """The action an edit describes (`item`, over the action it updates, `old`)."""
        if not isinstance(item, dict):
            raise ProtocolError("script_edit: 'item' must describe the action")
        finite_numbers({k: v for k, v in item.items() if k not in ("kind", "name", "law", "side")},
                       "script action", limit=1_000_000)
        extra = set(item) - ITEM_FIELDS
        if extra:
            raise ProtocolError(f"script_edit: unknown field {', '.join(sorted(extra))}; expected: "
                                f"{', '.join(sorted(ITEM_FIELDS))}")
        spec = {**(action_item(old) if old is not None else {}), **item}
        kind = spec.get("kind")
        if kind not in SCRIPT_KINDS:
            raise ProtocolError(f"script_edit: kind must be one of {', '.join(SCRIPT_KINDS)}")
        name = str(spec.get("name", ""))
        law = str(spec.get("law", "linear"))
        index = None
        if kind == "au":
            number = int(name[2:].rstrip("LR")) if name.upper().startswith("AU") else int(name)
            self.expressions.table.get(f"AU{number}")
            side = SIDE_NAMES.get(str(spec.get("side") or "both"))
            if side is None:
                raise ProtocolError("script_edit: side must be both, left or right")
            name = au_name(number, side)
        elif kind == "expression":
            index = self.expressions.get(name).index
        elif kind == "pupil":
            name = "pupil"
        label = old.label if old is not None and old.name == name else ""
        return Action(kind, name, _curve(item, spec, law, old), label=label, index=index)

    # ------------------------------------------------------------------ showing
    def frame_state(self):
        """The open script's state (intensities, gaze, pupil, tint) at the current frame."""
        return self.require().state(self.frame)

    def animation(self, head: Head, head_version: int):
        """The open conformation script over the studio's head, or None."""
        if self.conformation is None:
            return None
        return self.conformation.animation(head, head_version)

    def json(self) -> dict[str, Any] | None:
        if self.sequence is None:
            return {"error": self.error} if self.error else None
        items = []
        for action in self.sequence.actions:
            c = action.curve
            items.append({"kind": action.kind, "name": action.name, "label": action.label,
                          "start_frame": c.start_frame, "end_frame": c.end_frame,
                          "start": list(c.start), "end": list(c.end), "law": c.law,
                          "keys": [[f, list(v)] for f, v in c.keys],
                          "side": action.side if action.kind == "au" else None})
        first, last, morphs = self.sequence.first_frame, self.sequence.last_frame, []
        if self.conformation is not None:
            morphs = self.conformation.morphs()
            first = self.conformation.first_frame if len(self.sequence) == 0 else \
                min(first, self.conformation.first_frame)
            last = max(last, self.conformation.last_frame)
        return {"path": self.path, "fps": self.sequence.fps, "first": first, "last": last,
                "frame": self.frame, "actions": items, "error": self.error,
                "conformation": self.conformation.name if self.conformation else None, "morphs": morphs}


def action_item(action: Action) -> dict[str, Any]:
    """An action as the page describes it in an edit."""
    c = action.curve
    return {"kind": action.kind, "name": action.name, "start_frame": c.start_frame,
            "end_frame": c.end_frame, "start": list(c.start), "end": list(c.end), "law": c.law,
            "side": {"both": "both", "left": "l", "right": "r"}[action.side] if action.kind == "au" else None}


def _curve(item: dict[str, Any], spec: dict[str, Any], law: str, old: Action | None) -> Curve:
    """The edited action's curve: through the keys given, its keys moved with a moved or
    stretched span, or from start to end."""
    keys = item.get("keys")
    if keys:
        try:
            pairs = [(k[0], k[1][0] if isinstance(k[1], list) else k[1]) for k in keys]
        except (TypeError, IndexError, KeyError):
            raise ProtocolError("script_edit: keys are [[frame, value], ...]") from None
        shape = ((old.curve.tension, old.curve.continuity, old.curve.bias)
                 if old is not None and law == "spline" and old.curve.law == "spline" else (0.0, 0.0, 0.0))
        return Curve.through(pairs, law, *shape)
    if old is not None and old.curve.keys and not ({"start", "end"} & set(item)):
        # a keyed action moved or stretched: its keys keep their places relative to its span
        s0, e0 = old.curve.start_frame, old.curve.end_frame
        s1, e1 = int(spec["start_frame"]), int(spec["end_frame"])
        span0 = max(e0 - s0, 1)
        moved = [(s1 + round((f - s0) * (e1 - s1) / span0), v) for f, v in old.curve.keys]
        frames = [f for f, _ in moved]
        if len(set(frames)) != len(frames):
            raise UserError("the action is too short for its keys; stretch it further")
        return Curve.through(moved, old.curve.law, old.curve.tension, old.curve.continuity, old.curve.bias)
    start, end = spec.get("start", [0.0]), spec.get("end", [1.0])
    return Curve.between(int(spec.get("start_frame", 0)), int(spec.get("end_frame", 10)),
                         start[0] if isinstance(start, list) else start,
                         end[0] if isinstance(end, list) else end, law)
