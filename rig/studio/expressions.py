"""The studio's expressions: the library, the editor the AU sliders sculpt into, and the
expression sliders.

The AU sliders set the editor's intensities, so undo, redo and commit work on what the
sliders show; an expression slider sets that expression's level on top. A committed
expression is in the library (and a slider) at once; `save` writes the library file.
"""
from __future__ import annotations

from typing import Any

from faces_base.errors import UserError
from faces_core.engine.expressions import Expression, ExpressionEditor, ExpressionLibrary
from rig.studio.changes import Changes
from rig.studio.protocol import ProtocolError
from rig.studio.workspace import Workspace

LIBRARY_FILE = "expressions.toml"
SIDE_SUFFIX = {"both": "", "l": "L", "r": "R"}


class Expressions:
    """See the module docstring."""

    def __init__(self, library: ExpressionLibrary):
        self.library = library
        self.table = library.table
        self.editor = ExpressionEditor(library)
        self.levels: dict[str, float] = {}       # the expression sliders
        self.version = 0                          # one more on every commit

    @classmethod
    def of_workspace(cls, workspace: Workspace) -> Expressions:
        """The workspace's library file when it has one, else the shipped library."""
        path = workspace.path(LIBRARY_FILE)
        return cls(ExpressionLibrary.load(path) if path.exists() else ExpressionLibrary.default())

    def intensities(self) -> dict[str, float]:
        """What the sliders ask of the face: the sculpted actions and the expressions' levels."""
        values = self.editor.intensities
        for name, level in self.levels.items():
            if level > 0:
                values[name] = values.get(name, 0.0) + level
        return values

    def controls(self) -> list[tuple[str, float]]:
        """Every slider's (control, value), as studio:// devices hear them."""
        return list(self.editor.intensities.items()) + list(self.levels.items())

    def set(self, name: str, value: float, side: str = "both", drag: bool = False) -> Changes:
        """An AU slider (one side of it) or an expression slider moved."""
        if name in self.library:
            if side != "both":
                raise ProtocolError(f"set: expression {name} has no sides; use side 'both'")
            self.levels[name] = value
            return Changes(frame=True, values=True, controls=[(name, value)])
        try:
            action = self.table.get(name)
        except (UserError, KeyError):
            raise ProtocolError(f"set: unknown action {name[:40]!r}; expected an AU code like AU12 "
                                f"or an expression of the library") from None
        if side != "both" and not action.bilateral:
            raise ProtocolError(f"set: {action.code} ({action.name}) has no left and right; use side 'both'")
        key = action.code + SIDE_SUFFIX[side]
        self.editor.set(key, value, continues=drag)
        return Changes(frame=True, values=True, controls=[(key, value)])

    def reset(self) -> list[tuple[str, float]]:
        """Every slider back to 0 (the sculpted expression's reset is undoable); the controls moved."""
        controls = [(k, 0.0) for k in self.editor.intensities] + [(k, 0.0) for k in self.levels]
        self.editor.clear()
        self.levels = {}
        return controls

    def get(self, name: str) -> Expression:
        try:
            return self.library.get(name)
        except (UserError, KeyError):
            raise UserError(f"no expression {name!r} in the library; it has: "
                            f"{', '.join(self.library.names)}") from None

    def load(self, name: str) -> Changes:
        """Sculpt from an expression of the library."""
        self.editor.load(dict(self.get(name).actions))
        return Changes(frame=True, state=True)

    def undo(self, undo: bool) -> Changes:
        done = self.editor.undo() if undo else self.editor.redo()
        if not done:
            raise UserError(f"nothing to {'undo' if undo else 'redo'} in the expression")
        return Changes(frame=True, state=True)

    def commit(self, name: str, description: str = "", replace: bool = False) -> Changes:
        expression = self.editor.commit(name.strip(), description, replace=replace)
        self.version += 1
        return Changes(state=True, library=True, reply={"committed": expression.name, "index": expression.index})

    def save(self, workspace: Workspace, name: str | None) -> Changes:
        name = name or LIBRARY_FILE
        if not name.endswith(".toml"):
            raise UserError(f"{name}: an expression library is a .toml file")
        self.library.save(workspace.target(name))
        return Changes(reply={"saved": name})

    def json(self) -> dict[str, Any]:
        return {"editor": self.editor.intensities, "expressions": self.levels,
                "library": [{"name": e.name, "index": e.index, "description": e.description,
                             "actions": dict(e.actions)} for e in self.library],
                "library_version": self.version}
