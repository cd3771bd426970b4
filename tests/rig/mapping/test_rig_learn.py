"""Learn mode through a simulated MIDI surface: the first control moved is written into
the mapping file, comments and order kept."""
from __future__ import annotations

import pytest

from devices.base import ControlEvent
from faces_base.errors import UserError
from rig.mapping.learn import entry_for, first_moved, learn
from rig.mapping.state import load_mapping

MAPPING = """# My rig: comments stay where they are.
[mapping]
name = "learnt"   # the name

[devices]
faders = "sim+midi://?scenario={scenario}&profile=generic"

# the smile
[[control]]
input = "faders/cc:1:1"
target = "AU12"
"""


def rig(tmp_path, scenario_text: str):
    scenario = tmp_path / "take.scn"
    scenario.write_text(scenario_text)
    path = tmp_path / "rig.toml"
    path.write_text(MAPPING.format(scenario=scenario))
    return path


def test_learn_maps_the_fader_that_moves(tmp_path):
    path = rig(tmp_path, "duration 0.6\ncurve slider:2 linear 0:0.5 0.2:0.5 0.3:0.51 0.35:0.5\n"
                         "curve slider:3 linear 0:0 0.3:0 0.5:1\n")
    before = path.read_text()
    entry = learn(path, "au6", timeout=10.0)
    assert entry == '[[control]]\ninput = "faders/cc:1:3"\ntarget = "AU6"\n'
    text = path.read_text()
    assert text.startswith(before)                       # comments and order kept
    m = load_mapping(path)
    assert [(c.input, c.targets) for c in m.controls] == [("faders/cc:1:1", ("AU12",)),
                                                         ("faders/cc:1:3", ("AU6",))]
    assert list(tmp_path.glob(".rig.toml.*")) == []        # no temporary file left


def test_learn_maps_a_pressed_button_as_hold(tmp_path):
    path = rig(tmp_path, "duration 0.5\npress button:2 0.2 0.3\n")
    entry = learn(path, "AU45", timeout=10.0)
    assert 'input = "faders/note:1:37"' in entry and 'action = "hold"' in entry
    assert load_mapping(path).buttons[0].targets == ("AU45",)


def test_relearning_a_control_retargets_its_entry(tmp_path):
    path = rig(tmp_path, "duration 0.5\ncurve slider:1 linear 0:0 0.2:0 0.4:1\n")
    learn(path, "AU15", timeout=10.0)
    m = load_mapping(path)
    assert [(c.input, c.targets) for c in m.controls] == [("faders/cc:1:1", ("AU15",))]
    assert "# the smile" in path.read_text()


def test_learn_a_mackie_fader_with_its_touch(tmp_path):
    scenario = tmp_path / "touch.scn"
    scenario.write_text("duration 0.6\npress touch:3 0.1 0.55\ncurve fader:3 linear 0:0 0.2:0 0.4:0.7\n")
    path = tmp_path / "rig.toml"
    path.write_text(f'[devices]\nsurface = "sim+midi://?scenario={scenario}&profile=mackie"\n'
                    '[[button]]\ninput = "surface/note:1:24"\naction = "marker"\n')
    entry = learn(path, "AU12", timeout=10.0)
    assert entry == '[[control]]\ninput = "surface/fader:3"\ntarget = "AU12"\ntouch = "fader:3:touch"\n'
    assert load_mapping(path).controls[0].touch == "fader:3:touch"


def test_learn_times_out_with_a_clear_message(tmp_path):
    path = rig(tmp_path, "duration 0.3\n")
    before = path.read_text()
    with pytest.raises(UserError, match="no control moved within 0.5 s on faders"):
        learn(path, "AU12", timeout=0.5)
    assert path.read_text() == before


def test_learn_rejects_an_unknown_target_before_opening_anything(tmp_path):
    path = rig(tmp_path, "duration 0.3\n")
    with pytest.raises(UserError, match="nearest: AU12"):
        learn(path, "AU12X", timeout=0.5)


def test_noise_does_not_count_as_a_move():
    events = [ControlEvent.connection("p", True, 0.0),
              ControlEvent("p", "proximity", 1, 1.0, 0.0, kind="status"),
              ControlEvent("p", "x", 0, 0.50, 0.1), ControlEvent("p", "x", 0, 0.52, 0.2),
              ControlEvent.button("p", "button:1", False, 0.25),
              ControlEvent("p", "y", 0, 0.3, 0.3), ControlEvent("p", "y", 0, 0.4, 0.4)]
    moved = first_moved(events)
    assert moved.control == "y" and entry_for(moved, "gaze.y", "p")[0] == "control"


def test_a_bipolar_axis_learnt_for_the_gaze_is_read_about_its_centre():
    moved = first_moved([ControlEvent("s", "axis:x", 0, 0.0, 0.0), ControlEvent("s", "axis:x", 0, -0.3, 0.1)])
    assert entry_for(moved, "gaze.x", "s") == ("control", {"input": "s/axis:x", "target": "gaze.x",
                                                        "range": [-1.0, 1.0], "output": [-0.5, 0.5]})


def test_a_new_entry_goes_after_the_last_of_its_kind_before_the_next_sections_comments(tmp_path):
    from rig.mapping.learn import write_entry
    path = tmp_path / "rig.toml"
    path.write_text('# top\n[devices]\na = "midi://x"\n\n# the smile\n[[control]]\ninput = "a/cc:1:1"\n'
                    'target = "AU12"   # kept\n\n# buttons from here on\n[[button]]\ninput = "a/note:1:36"\n'
                    'action = "marker"\n')
    written = write_entry(path, "control", {"input": "a/cc:1:2", "target": "AU6"})
    assert written == '[[control]]\ninput = "a/cc:1:2"\ntarget = "AU6"\n'
    assert path.read_text() == ('# top\n[devices]\na = "midi://x"\n\n# the smile\n[[control]]\ninput = "a/cc:1:1"\n'
                                'target = "AU12"   # kept\n\n[[control]]\ninput = "a/cc:1:2"\ntarget = "AU6"\n\n'
                                '# buttons from here on\n[[button]]\ninput = "a/note:1:36"\naction = "marker"\n')
    write_entry(path, "button", {"input": "a/note:1:37", "action": "hold", "target": "AU45"})
    assert path.read_text().endswith('action = "marker"\n\n[[button]]\ninput = "a/note:1:37"\naction = "hold"\n'
                                     'target = "AU45"\n')
    assert [b.input for b in load_mapping(path).buttons] == ["a/note:1:36", "a/note:1:37"]


def test_learning_a_target_another_control_drives_warns_with_its_line(tmp_path):
    path = rig(tmp_path, "duration 0.6\ncurve slider:3 linear 0:0 0.3:0 0.5:1\n")
    said = []
    learn(path, "AU12", timeout=10.0, say=said.append)
    assert said == [f"{path}:9: warning: AU12 is already driven by faders/cc:1:1; faders/cc:1:3 now drives "
                    f"it too (the control moved last leads)"]
    assert [c.input for c in load_mapping(path).controls] == ["faders/cc:1:1", "faders/cc:1:3"]


def test_learning_a_free_target_or_relearning_the_same_control_says_nothing(tmp_path):
    path = rig(tmp_path, "duration 0.5\ncurve slider:1 linear 0:0 0.2:0 0.4:1\n")
    said = []
    learn(path, "AU12", timeout=10.0, say=said.append)      # cc:1:1 drives AU12 itself: retargeted in place
    (tmp_path / "free").mkdir()
    path = rig(tmp_path / "free", "duration 0.6\ncurve slider:3 linear 0:0 0.3:0 0.5:1\n")
    learn(path, "AU6", timeout=10.0, say=said.append)         # nothing drives AU6 yet
    assert said == []
