"""The expression library and the expression editor [SPEC 4, thesis 6.6.5-6.6.6].

An expression is a named, indexed set of action intensities (the six generic
expressions of Ekman and Friesen, then user-defined ones such as wink). Scripts select
expressions by index (EXPR 4 surprise). The editor sculpts a new expression from
actions with a stack-based undo; committing it adds it to the library at once.
"""
from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from faces_core.engine.actions import ActionTable, unknown_name_error
from faces_base.textfile import read_toml_file, toml_line, write_text_atomic
from faces_base.fields import is_number, is_whole
from faces_base.errors import FileFormatError, UserError
from faces_core.data import DATA_DIR

DEFAULT_LIBRARY = DATA_DIR / "expressions.toml"
_NAME = re.compile(r"^[a-z][a-z0-9_\-]*$")


@dataclass
class Expression:
    """A static expression: action key ('AU12', 'AU46L') -> intensity at full strength."""

    name: str
    index: int
    actions: dict[str, float] = field(default_factory=dict)
    description: str = ""
    # where each action comes from: source name ('thesis', 'ekman_friesen') -> action keys
    sources: dict[str, list[str]] = field(default_factory=dict)


def _check_name(name: str, table: ActionTable) -> None:
    if not isinstance(name, str) or not _NAME.match(name):
        raise UserError(f"expression name {name!r}: expected lowercase letters, digits, '_' or '-', "
                        "starting with a letter (like 'smirk')")
    if re.fullmatch(r"au[\s_\-]*\d+.*", name):
        raise UserError(f"expression name {name!r} looks like an action code; choose another")


def _canonical_actions(actions: Mapping[str, float], table: ActionTable,
                       where: str) -> dict[str, float]:
    """Resolve action names to canonical keys and check intensities are in [0, 1]."""
    out: dict[str, float] = {}
    for name, value in actions.items():
        try:
            key = table.resolve(name).key
        except UserError as exc:
            raise type(exc)(f"{where}: {exc}") from None
        if not is_number(value) or not 0.0 <= value <= 1.0:
            raise UserError(f"{where}: intensity of {name} must be a number in [0, 1], got {value!r}")
        if value > 0:
            out[key] = float(value)
    return out


def _sources(sources: object, actions: Mapping[str, float], table: ActionTable,
             where: str) -> dict[str, list[str]]:
    """`sources = { thesis = ["AU1", ...], ... }`: each action of the expression listed under
    exactly one source, and nothing listed that the expression lacks."""
    if not isinstance(sources, dict) or not all(isinstance(v, list) for v in sources.values()):
        raise UserError(f"{where}: sources must be a table of lists of action names, "
                        'like sources = { thesis = ["AU4"] }')
    out: dict[str, list[str]] = {}
    seen: dict[str, str] = {}
    for source, names in sources.items():
        keys = []
        for name in names:
            key = table.resolve(str(name)).key
            if key not in actions:
                raise UserError(f"{where}: sources.{source} lists {name}, which is not among the actions")
            if key in seen:
                raise UserError(f"{where}: {name} is listed under both sources.{seen[key]} and sources.{source}")
            seen[key] = source
            keys.append(key)
        out[str(source)] = keys
    if out and set(seen) != set(actions):
        missing = ", ".join(sorted(set(actions) - set(seen)))
        raise UserError(f"{where}: sources do not say where {missing} come(s) from")
    return out


class ExpressionLibrary:
    """Expressions by name and by thesis index (happiness 0 ... fear 5, wink 6, then yours)."""

    def __init__(self, expressions: list[Expression] | None = None, table: ActionTable | None = None):
        self.table = table or ActionTable.default()
        self._by_name: dict[str, Expression] = {}
        #: counts the changes: what was worked out from the library (an engine's drives)
        #: is stale once it moves on
        self.version = 0
        for expression in expressions or []:
            self._insert(expression)

    # ---------------------------------------------------------------- loading
    @classmethod
    def default(cls) -> ExpressionLibrary:
        """The shipped library: the six generic expressions and wink (a fresh copy)."""
        return cls.load(DEFAULT_LIBRARY)

    @classmethod
    def load(cls, path: str | Path, table: ActionTable | None = None) -> ExpressionLibrary:
        """Read a library file; errors name the file, the line and what was expected."""
        path = Path(path)
        table = table or ActionTable.default()
        text, data = read_toml_file(path, "expression library")
        library = cls(table=table)
        for name, row in data.items():
            line = toml_line(text, table=name)
            if not isinstance(row, dict):
                raise FileFormatError(path, line, f"[{name}] expected a table with index and actions")
            index, actions = row.get("index"), row.get("actions")
            if not is_whole(index) or index < 0:
                raise FileFormatError(path, line, f"[{name}] needs index = a whole number >= 0")
            if not isinstance(actions, dict):
                raise FileFormatError(path, line, f"[{name}] needs actions = {{ AU12 = 1.0, ... }}")
            description = row.get("description", "")
            try:
                _check_name(name, table)
                canonical = _canonical_actions(actions, table, f"[{name}]")
                expression = Expression(name, index, canonical, str(description),
                                        _sources(row.get("sources", {}), canonical, table, f"[{name}]"))
                library._insert(expression)
            except UserError as exc:
                raise FileFormatError(path, line, str(exc)) from None
        return library

    def _insert(self, expression: Expression) -> None:
        for other in self._by_name.values():
            if other.index == expression.index and other.name != expression.name:
                raise UserError(f"expression {expression.name!r} has index {expression.index}, "
                                f"already used by {other.name!r}")
        self._by_name[expression.name] = expression
        self.version += 1

    # --------------------------------------------------------------- queries
    @property
    def names(self) -> list[str]:
        """Expression names in index order."""
        return [e.name for e in sorted(self._by_name.values(), key=lambda e: e.index)]

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def __iter__(self) -> Iterator[Expression]:
        return iter(sorted(self._by_name.values(), key=lambda e: e.index))

    def __len__(self) -> int:
        return len(self._by_name)

    def get(self, name: str) -> Expression:
        """The expression called `name`; unknown names list the nearest."""
        try:
            return self._by_name[name]
        except KeyError:
            raise unknown_name_error(name, self._by_name, "expression") from None

    def by_index(self, index: int) -> Expression:
        """The expression with this script index (EXPR 4 -> surprise)."""
        for expression in self._by_name.values():
            if expression.index == index:
                return expression
        listing = ", ".join(f"{e.index} {e.name}" for e in self)
        raise UserError(f"no expression with index {index}; the library has: {listing}")

    # -------------------------------------------------------------- changing
    def add(self, name: str, actions: Mapping[str, float], description: str = "",
            index: int | None = None, replace: bool = False) -> Expression:
        """Add (or with replace=True redefine) an expression; it is usable at once."""
        _check_name(name, self.table)
        if name in self._by_name and not replace:
            raise UserError(f"expression {name!r} already exists (index {self._by_name[name].index}); "
                            "pass replace to redefine it")
        if index is None:
            index = self._by_name[name].index if name in self._by_name else \
                max((e.index for e in self._by_name.values()), default=-1) + 1
        expression = Expression(name, index, _canonical_actions(actions, self.table, name), description)
        self._insert(expression)
        return expression

    def save(self, path: str | Path) -> None:
        """Write the library as TOML (through a temporary file and a rename): one table per
        expression, its actions and sources inline as in the shipped library."""
        import tomlkit

        path = Path(path)
        doc = tomlkit.document()
        doc.add(tomlkit.comment("FACES expression library: index, description, actions (intensity 0..1)."))
        for expression in self:
            row = tomlkit.table()
            row.add("index", expression.index)
            row.add("description", expression.description)
            actions = tomlkit.inline_table()
            actions.update({key: float(value) for key, value in expression.actions.items()})
            row.add("actions", actions)
            if expression.sources:
                sources = tomlkit.inline_table()
                sources.update({source: list(keys) for source, keys in expression.sources.items()})
                row.add("sources", sources)
            doc.add(tomlkit.nl())
            doc.add(expression.name, row)
        write_text_atomic(path, tomlkit.dumps(doc), "expression library", create_folder=True)


class ExpressionEditor:
    """Sculpt a new static expression from actions, with a stack-based undo [6.6.6]."""

    def __init__(self, library: ExpressionLibrary, start: str | None = None):
        self.library = library
        self._current: dict[str, float] = dict(library.get(start).actions) if start else {}
        self._undo: list[dict[str, float]] = []
        self._redo: list[dict[str, float]] = []
        self._last_key: str | None = None

    @property
    def intensities(self) -> dict[str, float]:
        """The expression as sculpted so far (action key -> intensity), for the engine."""
        return dict(self._current)

    @property
    def undo_depth(self) -> int:
        """How many changes can be undone."""
        return len(self._undo)

    def set(self, action: str, intensity: float, *, continues: bool = False) -> None:
        """Set one action's intensity (0 removes it); undoable. `continues` folds the change
        into the last step when that step set the same action (a slider being dragged is
        one step, however many values it passes through)."""
        key = self.library.table.resolve(action).key
        if not is_number(intensity) or not 0.0 <= intensity <= 1.0:
            raise UserError(f"intensity of {action} must be a number in [0, 1], got {intensity!r}")
        state = dict(self._current)
        if intensity > 0:
            state[key] = float(intensity)
        else:
            state.pop(key, None)
        if continues and self._undo and self._last_key == key:
            self._current = state
            self._redo.clear()
        else:
            self._push(state)
        self._last_key = key

    def clear(self) -> None:
        """Back to the neutral face; undoable."""
        self._push({})

    def load(self, actions: dict[str, float]) -> None:
        """Start from these intensities (an expression of the library, say); undoable."""
        self._push({self.library.table.resolve(k).key: float(v) for k, v in actions.items() if v > 0})

    def _push(self, state: dict[str, float]) -> None:
        self._last_key = None
        self._undo.append(self._current)
        self._current = state
        self._redo.clear()

    def undo(self) -> bool:
        """Undo the last change; False when there is nothing to undo."""
        if not self._undo:
            return False
        self._last_key = None
        self._redo.append(self._current)
        self._current = self._undo.pop()
        return True

    def redo(self) -> bool:
        """Redo the last undone change; False when there is nothing to redo."""
        if not self._redo:
            return False
        self._last_key = None
        self._undo.append(self._current)
        self._current = self._redo.pop()
        return True

    def commit(self, name: str, description: str = "", replace: bool = False) -> Expression:
        """Name the sculpted expression and add it to the library (usable at once)."""
        if not self._current:
            raise UserError("the expression is empty: set at least one action before saving it")
        return self.library.add(name, self._current, description, replace=replace)

