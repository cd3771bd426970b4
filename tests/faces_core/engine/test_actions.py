"""The action table: contents, validation errors and name resolution."""
from __future__ import annotations

import pytest

from faces_core.engine.actions import ActionTable, UnknownActionError
from faces_base.errors import FileFormatError, UserError

THESIS_ACTIONS = {  # Table 6.1 and SPEC 4, with FACS numbering
    "AU0": "Neutral-Face", "AU1": "Inner-Brow-Raiser", "AU2": "Outer-Brow-Raiser",
    "AU4": "Brow-Lowerer", "AU5": "Upper-Lid-Raiser", "AU6": "Cheek-Raiser",
    "AU7": "Lid-Tightener", "AU8": "Lips-Towards-Each-Other", "AU9": "Nose-Wrinkler",
    "AU10": "Upper-Lip-Raiser", "AU12": "Lip-Corner-Puller", "AU15": "Lip-Corner-Depressor",
    "AU16": "Lower-Lip-Depressor", "AU17": "Chin-Raiser", "AU20": "Lip-Stretcher",
    "AU24": "Lip-Pressor", "AU25": "Lips-Part", "AU26": "Jaw-Drop", "AU34": "Cheek-Puff",
    "AU35": "Cheek-Suck", "AU43": "Eyes-Closed", "AU51": "Turn-Left", "AU52": "Turn-Right",
    "AU53": "Head-Up", "AU54": "Head-Down", "AU55": "Tilt-Left", "AU56": "Tilt-Right",
    "AU68": "Pupil-Dilation",
}
FURTHER = ["AU11", "AU13", "AU14", "AU18", "AU22", "AU23", "AU27", "AU28", "AU38", "AU39",
           "AU41", "AU42", "AU44", "AU45", "AU46", "AU57", "AU58", "AU61", "AU62", "AU63",
           "AU64", "AU65", "AU66"]


@pytest.fixture(scope="module")
def table() -> ActionTable:
    return ActionTable.default()


def test_table_has_the_thesis_actions_with_their_names(table):
    for code, name in THESIS_ACTIONS.items():
        assert table.get(code).name == name
    for code in FURTHER:
        assert code in table.actions
    for action in table.actions.values():
        assert action.basis, action.code


def test_every_action_drives_something_except_neutral(table):
    for action in table.actions.values():
        drives = (action.muscles, action.jaw, action.jaw_thrust, action.jaw_sideways,
                  action.lid_upper, action.lid_lower, action.pose_angle,
                  any(action.translate), action.gaze_yaw, action.gaze_pitch, action.gaze_outward,
                  action.pupil, action.push, action.narrow)
        assert any(drives) == (action.code != "AU0"), action.code


@pytest.mark.parametrize("name, key", [
    ("AU12", "AU12"), ("AU12L", "AU12L"), ("AU12R", "AU12R"), ("au12l", "AU12L"),
    ("AU 12", "AU12"), ("AU-61", "AU61"), ("Lip-Corner-Puller", "AU12"),
    ("Lip_Corner_Puller", "AU12"), ("lip corner puller", "AU12"), ("Upper_Lid_Raiser", "AU5"),
    ("Lip_Corner_Puller_L", "AU12L"), ("Neutral-Face", "AU0"), ("AU46", "AU46L"),
])
def test_names_resolve(table, name, key):
    assert table.resolve(name).key == key


def test_explicit_side_overrides_the_name(table):
    assert table.resolve("AU5", side="left").key == "AU5L"
    assert table.resolve("Upper_Lid_Raiser", side="both").key == "AU5"
    with pytest.raises(UserError, match="expected both, left or right"):
        table.resolve("AU5", side="up")


def test_unknown_names_list_the_nearest(table):
    with pytest.raises(UnknownActionError) as err:
        table.resolve("Lip_Corner_Pusher")
    assert "Lip-Corner-Puller" in str(err.value)
    assert isinstance(err.value, KeyError) and isinstance(err.value, UserError)
    with pytest.raises(UnknownActionError, match="AU12"):
        table.resolve("AU12X")
    with pytest.raises(UnknownActionError, match="happiness"):
        table.resolve("hapiness", also_valid=["happiness"])


def test_one_side_of_a_midline_action_is_refused(table):
    with pytest.raises(UserError, match="both sides only"):
        table.resolve("AU26L")


def test_unknown_muscle_names_list_the_heads_muscles(table):
    with pytest.raises(FileFormatError) as err:
        table.check_muscles(["zygomaticus_major_l", "zygomaticus_major_r"])
    message = str(err.value)
    assert "au_table.toml:" in message and "zygomaticus_major_l" in message


def _write(tmp_path, text):
    path = tmp_path / "table.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, line, expected", [
    ('[AU1]\nname = "A"\n[AU2]\nname = "B"\njaw = "wide"\n', 3, "jaw must be a number"),
    ('[AU1]\nname = "A"\nbilateral = "yes"\n', 1, "bilateral must be true or false"),
    ('[AU1]\nbasis = "x"\n', 1, "needs a name"),
    ('[AU1]\nname = "A"\ncolour = 1\n', 1, "unknown field"),
    ('[Smile]\nname = "A"\n', 1, "FACS code"),
    ('[AU1]\nname = "A"\nmuscles = { frontalis = -1 }\n', 1, "must be >= 0"),
    ('[AU1]\nname = "A"\npose = { axis = [0, 1], angle = 1 }\n', 1, "list of 3 numbers"),
    ('[AU1]\nname = "A"\nlids = { middle = 1 }\n', 1, "unknown key"),
    ('[AU1]\nname = "A"\npush = { landmark = "cheek", radius = 0, depth = 1 }\n', 1, "radius must be > 0"),
    ('[AU1\nname = "A"\n', 1, "not valid TOML"),
])
def test_bad_tables_name_file_line_and_expectation(tmp_path, text, line, expected):
    path = _write(tmp_path, text)
    with pytest.raises(FileFormatError) as err:
        ActionTable.load(path)
    assert err.value.line == line
    assert str(path) in str(err.value) and expected in str(err.value)


def test_missing_table_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="cannot read"):
        ActionTable.load(tmp_path / "absent.toml")


def test_eyes_track_explains_that_it_takes_a_target(table):
    with pytest.raises(UnknownActionError, match="takes a target"):
        table.resolve("Eyes_Track")
