"""The expression library and the expression editor."""
from __future__ import annotations

import pytest

from faces_core.engine.actions import UnknownActionError
from faces_core.engine.expressions import ExpressionEditor, ExpressionLibrary
from faces_base.errors import FileFormatError, UserError


@pytest.fixture
def library() -> ExpressionLibrary:
    return ExpressionLibrary.default()


def test_thesis_indices(library):
    assert library.names[:7] == ["happiness", "sadness", "disgust", "anger", "surprise", "fear", "wink"]
    for index, name in enumerate(library.names[:7]):
        assert library.by_index(index).name == name
        assert library.get(name).index == index


@pytest.mark.parametrize("name, actions", [
    ("happiness", {"AU1", "AU2", "AU6", "AU12"}),
    ("sadness", {"AU1", "AU2", "AU4", "AU64", "AU15"}),
    ("disgust", {"AU10", "AU17", "AU4"}),
    ("anger", {"AU4", "AU5", "AU24", "AU1"}),
    ("surprise", {"AU1", "AU2", "AU5", "AU26"}),
    ("fear", {"AU1", "AU2", "AU4", "AU5", "AU20"}),
])
def test_generic_expressions_hold_their_action_units(library, name, actions):
    assert actions <= set(library.get(name).actions)


def test_pupils_dilate_in_anger_surprise_and_fear(library):
    for name in ("anger", "surprise", "fear"):
        assert library.get(name).actions.get("AU68", 0) > 0
    for name in ("happiness", "sadness", "disgust"):
        assert "AU68" not in library.get(name).actions


def test_wink_is_one_sided(library):
    assert library.get("wink").actions["AU46L"] == 1.0


def test_unknown_expression_lists_the_nearest(library):
    with pytest.raises(UnknownActionError, match="surprise"):
        library.get("suprise")
    with pytest.raises(UserError, match="4 surprise"):
        library.by_index(99)


def test_add_save_and_load_round_trip(library, tmp_path):
    added = library.add("smirk", {"AU12L": 0.6, "Dimpler": 0.3}, "one-sided smile")
    assert added.index == 7 and added.actions == {"AU12L": 0.6, "AU14": 0.3}
    assert library.get("smirk") is added
    path = tmp_path / "lib" / "expressions.toml"
    library.save(path)
    again = ExpressionLibrary.load(path)
    assert again.names == library.names
    assert again.get("smirk").actions == added.actions
    assert again.get("smirk").description == "one-sided smile"
    assert [p.name for p in path.parent.iterdir()] == ["expressions.toml"]  # no temporary left


def test_add_refuses_duplicates_bad_names_and_intensities(library):
    with pytest.raises(UserError, match="already exists"):
        library.add("happiness", {"AU12": 1.0})
    library.add("happiness", {"AU12": 0.5}, replace=True)
    assert library.get("happiness").index == 0
    with pytest.raises(UserError, match="lowercase"):
        library.add("Big Smile", {"AU12": 1.0})
    with pytest.raises(UserError, match="action code"):
        library.add("au12", {"AU12": 1.0})
    with pytest.raises(UserError, match=r"in \[0, 1\]"):
        library.add("grin", {"AU12": 1.5})
    with pytest.raises(UnknownActionError):
        library.add("grin", {"AU99": 0.5})


@pytest.mark.parametrize("text, line, expected", [
    ('[joy]\nindex = 0\nactions = { AU12 = 1.0 }\n[glee]\nindex = "one"\nactions = {}\n', 4, "index"),
    ('[joy]\nindex = 0\n', 1, "needs actions"),
    ('[joy]\nindex = 0\nactions = { AU77 = 1.0 }\n', 1, "unknown action 'AU77'"),
    ('[joy]\nindex = 0\nactions = { AU12 = 2 }\n', 1, "in [0, 1]"),
    ('[joy]\nindex = 0\nactions = { AU12 = 1 }\n[glee]\nindex = 0\nactions = { AU6 = 1 }\n', 4,
     "already used"),
])
def test_bad_library_files_name_file_and_line(tmp_path, text, line, expected):
    path = tmp_path / "lib.toml"
    path.write_text(text)
    with pytest.raises(FileFormatError) as err:
        ExpressionLibrary.load(path)
    assert err.value.line == line and expected in str(err.value)


def test_editor_undo_redo_and_commit(library):
    editor = ExpressionEditor(library)
    editor.set("AU1", 0.4)
    editor.set("AU12", 0.8)
    editor.set("AU1", 0.0)
    assert editor.intensities == {"AU12": 0.8}
    assert editor.undo() and editor.intensities == {"AU1": 0.4, "AU12": 0.8}
    assert editor.undo() and editor.intensities == {"AU1": 0.4}
    assert editor.redo() and editor.intensities == {"AU1": 0.4, "AU12": 0.8}
    editor.set("Lip_Corner_Puller_L", 1.0)
    assert not editor.redo()  # a new change drops what was undone
    assert editor.undo() and editor.undo() and editor.undo()
    assert editor.intensities == {} and not editor.undo()
    editor.set("AU5", 0.7)
    expression = editor.commit("startle", "eyes wide")
    assert library.get("startle") is expression and expression.index == 7
    assert library.by_index(7).actions == {"AU5": 0.7}


def test_editor_starts_from_an_expression_and_refuses_empty_commits(library):
    editor = ExpressionEditor(library, start="surprise")
    assert editor.intensities == library.get("surprise").actions
    editor.clear()
    with pytest.raises(UserError, match="empty"):
        editor.commit("nothing")
    assert editor.undo() and editor.intensities == library.get("surprise").actions
    with pytest.raises(UserError, match=r"in \[0, 1\]"):
        editor.set("AU12", -0.5)


def test_saving_keeps_every_digit(library, tmp_path):
    library.add("subtle", {"AU12": 0.123456789, "AU6": 1 / 3})
    library.save(tmp_path / "lib.toml")
    assert ExpressionLibrary.load(tmp_path / "lib.toml").get("subtle").actions == {"AU12": 0.123456789, "AU6": 1 / 3}
