"""An expression redefined (commit with replace, in the studio or through the library API)
drives the face by its new actions at once: the engine's per-frame drive matrices, kept by
the names a frame is called with, are worked out again when the library changes."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import Engine, load_head
from faces_core.engine.expressions import ExpressionEditor, ExpressionLibrary


@pytest.fixture(scope="module")
def head():
    return load_head()


def level(engine: Engine, code: str, values: dict[str, float]) -> float:
    """The left side's intensity of action `code` for `values`."""
    return float(engine.intensities(values)[0, engine.codes.index(code)])


def test_a_replaced_expression_drives_its_new_actions(head):
    library = ExpressionLibrary.default()
    engine = Engine(head, expressions=library)
    library.add("grin", {"AU12": 1.0})
    assert level(engine, "AU12", {"grin": 0.8}) == pytest.approx(0.8)
    library.add("grin", {"AU26": 1.0}, replace=True)
    assert level(engine, "AU12", {"grin": 0.8}) == 0.0
    assert level(engine, "AU26", {"grin": 0.8}) == pytest.approx(0.8)
    # the whole frame follows too
    alone = Engine(head, expressions=library).evaluate({"grin": 0.8})
    assert np.array_equal(engine.evaluate({"grin": 0.8}).positions, alone.positions)


def test_a_commit_with_replace_through_the_editor(head):
    library = ExpressionLibrary.default()
    engine = Engine(head, expressions=library)
    editor = ExpressionEditor(library)
    editor.set("AU1", 0.6)
    editor.commit("worry")
    assert level(engine, "AU1", {"worry": 1.0, "AU12": 0.2}) == pytest.approx(0.6)
    editor.clear()
    editor.set("AU4", 0.7)
    editor.commit("worry", replace=True)
    assert level(engine, "AU1", {"worry": 1.0, "AU12": 0.2}) == 0.0
    assert level(engine, "AU4", {"worry": 1.0, "AU12": 0.2}) == pytest.approx(0.7)


def test_a_library_put_in_place_of_another(head):
    """The studio gives its engine the workspace's library after building it."""
    engine = Engine(head)
    assert level(engine, "AU12", {"happiness": 1.0}) > 0.0
    other = ExpressionLibrary.default()
    other.add("happiness", {"AU15": 1.0}, replace=True)
    engine.expressions = other
    assert level(engine, "AU12", {"happiness": 1.0}) == 0.0
    assert level(engine, "AU15", {"happiness": 1.0}) == pytest.approx(1.0)
