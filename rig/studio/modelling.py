"""Head modelling in the studio: Construct and Modify steps on the head, undone one at a time.

`HeadModelling` holds the head being reshaped (a Conformer), the steps made so far (a
conformation recipe, saved with `recipe_save`), the global change on trial (Skull- and
Face-Proportions, kept or ignored) and the engine that animates the head. A step is made
whole or not at all: a step the head cannot take (or after which the engine cannot
animate it) leaves head, steps, trial and engine exactly as they were. A step's values
must lie within its bar's range (rig/studio/construct_bars.toml).
"""
from __future__ import annotations

import tomllib
from importlib import resources
from typing import Any

import tomli_w

from faces_base.errors import UserError
from faces_core.construct.conformation import RECIPE_KEYS, Conformer, apply_recipe
from faces_core.engine.actions import ActionTable
from faces_core.engine.engine import Engine
from faces_core.engine.expressions import ExpressionLibrary
from faces_core.head.head import Head
from rig.studio.changes import Changes
from rig.studio.protocol import ProtocolError, finite_numbers
from rig.studio.workspace import Workspace

GLOBAL_CHANGES = ("skull_proportions", "face_proportions")
#: the bar (construct_bars.toml) that bounds each field of a step
BAR_OF_FIELD = {"skull_proportions": "skull_proportions", "face_proportions": "face_proportions",
                "at": "region", "to": "region", "shift": "shift", "scale": "scale", "rotate": "rotate"}


def bar_limits() -> dict[str, dict[str, float]]:
    """Each bar's min, max and rest (rig/studio/construct_bars.toml)."""
    text = resources.files("rig.studio").joinpath("construct_bars.toml").read_text("utf-8")
    return {name: {k: float(v) for k, v in bar.items()} for name, bar in tomllib.loads(text).items()}


def construct_bars() -> dict[str, Any]:
    """The Construct and Modify panel's choices, from the Conformer's own tables, and the
    bars' ranges."""
    from faces_core.construct import conformation as c

    return {"regions": list(c.REGIONS), "axes": list(c.AXES), "sides": list(c.SIDES),
            "bones": {name: paired for name, (_, paired) in c.BONES.items()},
            "features": {name: paired for name, (_, paired) in c.FEATURES.items()},
            "limits": bar_limits()}


def check_step(step: dict[str, Any], limits: dict[str, dict[str, float]]) -> str:
    """The step's change (one of RECIPE_KEYS), or ProtocolError naming what is wrong: not
    one change, a field the change does not take, a value outside its bar's range."""
    finite_numbers(step, "construct step")
    ops = [key for key in step if key in RECIPE_KEYS]
    if len(ops) != 1:
        raise ProtocolError(f"construct: a step has exactly one of {', '.join(RECIPE_KEYS)}")
    op = ops[0]
    # keep is the page's Keep / Ignore buttons, not a field of the step
    extra = (set(step) - {op} - RECIPE_KEYS[op]) | ({"keep"} & set(step))
    if extra:
        raise ProtocolError(f"construct: {op} does not take {', '.join(sorted(extra))}")
    for name, value in step.items():
        bar = BAR_OF_FIELD.get(name)
        if bar is None or isinstance(value, str):
            continue
        lo, hi = limits[bar]["min"], limits[bar]["max"]
        for number in value if isinstance(value, (list, tuple)) else [value]:
            if isinstance(number, bool) or not isinstance(number, (int, float)):
                raise ProtocolError(f"construct: {op} {name} must be numbers in [{lo:g}, {hi:g}], got {value!r}"[:200])
            if not lo <= number <= hi:
                raise ProtocolError(f"construct: {op} {name} = {number:g} is out of range [{lo:g}, {hi:g}]")
    return op


def recipe_text(steps: list[dict[str, Any]], source: str = "default",
                photos: list[dict[str, Any]] | None = None) -> str:
    """The steps as a conformation recipe (TOML [[step]] tables), in order, and the
    photographs modelled against ([[photo]] tables, faces_core/construct/recipe_photos.py)."""
    from faces_core.construct.recipe_photos import photo_toml

    header = (f"# Construct and Modify steps made in the studio on the head '{source}'.\n"
              f"# faces head conform {source} OUT.head --recipe THIS.toml reproduces the head.\n\n")
    tables: dict[str, Any] = {"step": steps} if steps else {}
    if photos:
        tables["photo"] = photo_toml(photos)
    return header + tomli_w.dumps(tables)


class HeadModelling:
    """The head being modelled; see the module docstring."""

    def __init__(self, head: Head, head_name: str, library: ExpressionLibrary, table: ActionTable):
        from faces_core.head.rigging import rig_head

        self.head_name = head_name
        self.conformer = Conformer(head if head.muscles else rig_head(head))
        self.library = library
        self.table = table
        self.limits = bar_limits()
        self.steps: list[dict[str, Any]] = []
        self.pending_step: dict[str, Any] | None = None     # a global change on trial
        self._last_bar: tuple | None = None
        self.engine = Engine(self.conformer.head)
        self.engine.expressions = library
        self.version = 0                                     # one more on every change of shape

    @property
    def head(self) -> Head:
        return self.conformer.head

    @property
    def undo_depth(self) -> int:
        return self.conformer.undo_depth

    # ------------------------------------------------------------------ steps
    def construct(self, step: dict[str, Any], drag: bool = False) -> Changes:
        """One Construct or Modify step (a recipe step). Skull- and Face-Proportions go on
        trial until kept or ignored; a bar still being dragged (`drag`) replaces its step."""
        step = dict(step)
        op = check_step(step, self.limits)
        bar = (op, str(step[op]) if isinstance(step[op], str) else "", step.get("axis"),
               step.get("side"), tuple(sorted(k for k in step if k not in ("at", "to"))))
        with self._whole("construct"):
            again = drag and self._last_bar == bar
            if again and self.pending_step is not None:
                self.conformer.undo()
                self.pending_step = None
            elif again and self.steps:
                self.conformer.undo()       # the bar is still being dragged: replace its step
                self.steps.pop()
            if self.pending_step is not None:           # another change keeps the one on trial
                self.steps.append(self.pending_step)
                self.pending_step = None
            if op in GLOBAL_CHANGES:
                getattr(self.conformer, op)(step[op], keep=False)
                self.pending_step = step
            else:
                apply_recipe(self.conformer, [step], "construct")
                self.steps.append(step)
            self._new_engine()
            self._last_bar = bar
        return Changes(frame=True, head=True, state=True)

    def keep(self) -> Changes:
        if self.pending_step is None:
            raise UserError("there is no global change to keep")
        self.conformer.keep()
        self.steps.append(self.pending_step)
        self.pending_step, self._last_bar = None, None
        return Changes(state=True)

    def ignore(self) -> Changes:
        if self.pending_step is None:
            raise UserError("there is no global change to ignore")
        with self._whole("ignore"):
            self.conformer.ignore()
            self.pending_step, self._last_bar = None, None
            self._new_engine()
        return Changes(frame=True, head=True, state=True)

    def undo(self) -> Changes:
        """Undo the last step (the one on trial first)."""
        if not self.conformer.undo_depth:
            raise UserError("nothing to undo in Construct and Modify")
        with self._whole("undo"):
            self.conformer.undo()
            if self.pending_step is not None:
                self.pending_step = None
            else:
                self.steps.pop()
            self._last_bar = None
            self._new_engine()
        return Changes(frame=True, head=True, state=True)

    def _whole(self, what: str) -> _Whole:
        return _Whole(self, what)

    def _new_engine(self) -> None:
        try:
            engine = Engine(self.conformer.head, table=self.table)
        except ValueError as exc:       # a muscle left with no skin to move, say
            raise UserError(f"the head cannot be animated after that change ({exc})") from None
        engine.expressions = self.library
        self.engine = engine
        self.version += 1

    # ------------------------------------------------------------------ files
    def save_head(self, workspace: Workspace, name: str) -> Changes:
        from faces_core.head.files import write_head

        if not name.endswith(".head"):
            raise UserError(f"{name}: save the head as a .head file (it keeps muscles and groups)")
        write_head(self.conformer.head, workspace.target(name))
        return Changes(reply={"saved": name})

    def save_recipe(self, workspace: Workspace, name: str, photos: list[dict[str, Any]] | None = None) -> Changes:
        """The steps, and the photographs modelled against, as a recipe file."""
        if not name.endswith(".toml"):
            raise UserError(f"{name}: a recipe is a .toml file")
        if self.pending_step is not None:
            raise UserError("keep or ignore the global change on trial before saving the recipe")
        if not self.steps and not photos:
            raise UserError("no Construct or Modify steps to save yet")
        workspace.write_text(name, recipe_text(self.steps, self.head_name, photos), "recipe")
        return Changes(reply={"saved": name})

    def open_recipe(self, steps: list[dict[str, Any]], source: str) -> Changes:
        """A recipe's steps made on the head as it is, each undone on its own; a step the
        head cannot take leaves everything as it was (the error names file and line). A
        global change the recipe says was ignored (keep = false) changes nothing and is left out."""
        from faces_core.construct.conformation import apply_recipe

        if self.pending_step is not None:
            raise UserError("keep or ignore the global change on trial before opening a recipe")
        with self._whole("recipe"):
            apply_recipe(self.conformer, steps, source)
            self.steps += [{k: v for k, v in step.items() if k not in ("_line", "keep")}
                           for step in steps if step.get("keep") is not False]
            self._last_bar = None
            self._new_engine()
        return Changes(frame=True, head=True, state=True, reply={"opened": source})

    def json(self) -> dict[str, Any]:
        return {"steps": [dict(s) for s in self.steps], "pending_step": self.pending_step}


class _Whole:
    """`with modelling._whole(what):` the change inside is made whole or not at all: on any
    failure head, steps, trial, bar and engine go back to what they were, and the reason
    is a UserError (without the recipe's 'construct: step 1: ' prefix)."""

    def __init__(self, modelling: HeadModelling, what: str):
        self.modelling, self.what = modelling, what

    def __enter__(self) -> None:
        m = self.modelling
        self.saved = (m.conformer.snapshot(), list(m.steps), m.pending_step, m._last_bar, m.engine, m.version)

    def __exit__(self, kind, exc, tb) -> bool:
        if exc is None:
            return False
        m = self.modelling
        snapshot, m.steps, m.pending_step, m._last_bar, m.engine, m.version = self.saved
        m.conformer.restore(snapshot)
        if isinstance(exc, (UserError, TypeError, ValueError)) and not isinstance(exc, ProtocolError):
            raise UserError(str(exc).removeprefix("construct: ").removeprefix("step 1: ")) from None
        return False
