"""Scenario files: parsing, interpolation laws, sampling, and errors naming file and line."""
from __future__ import annotations

import math

import pytest

from faces_base.errors import FileFormatError, UserError
from sim.scenario import load_scenario, parse_scenario

from repo import ROOT


def test_curves_in_both_forms_and_all_laws():
    s = parse_scenario("""
        curve x linear
          0 0.0
          2 1.0
        curve y step 0:0.2 1:0.8
        curve slider:1 accelerate 0:0 1:1
        curve slider:2 decelerate 0:0 1:1
        curve slider:3 smooth 0:0 1:1
    """)
    assert s.value("x", 1.0) == pytest.approx(0.5)
    assert s.value("x", -1) == 0.0 and s.value("x", 5) == 1.0  # held outside the keys
    assert s.value("y", 0.99) == 0.2 and s.value("y", 1.0) == 0.8
    assert s.value("slider:1", 0.5) == pytest.approx(1 - math.cos(math.pi / 4))
    assert s.value("slider:2", 0.5) == pytest.approx(math.sin(math.pi / 4))
    assert s.value("slider:3", 0.25) == pytest.approx((1 - math.cos(math.pi * 0.25)) / 2)
    assert s.value("fader:9", 1.0, default=0.5) == 0.5
    assert s.duration == 2.0
    assert s.controls == ["x", "y", "slider:1", "slider:2", "slider:3"]


def test_presses_faults_and_state_queries():
    s = parse_scenario("""
        duration 3
        press button:1 0.5 1.0   # a click
        press button:2 0.8 2.0
        fault noise 1.0 8 42
        fault drop 1.2 3
        fault proximity 1.5 1.7
        fault unplug 2.0 2.5
    """)
    assert s.buttons_down(0.9) == {"button:1", "button:2"}
    assert s.buttons_down(1.0) == {"button:2"}
    assert s.out_of_proximity(1.6) and not s.out_of_proximity(1.7)
    assert s.unplugged(2.2) and not s.unplugged(1.9)
    # a whole pull between two looks (a simulator held back) is still seen
    assert s.unplug_passed(1.9, 2.6) and s.unplug_passed(-math.inf, 3.0)
    assert not s.unplug_passed(1.9, 2.4) and not s.unplug_passed(2.1, 2.6) and not s.unplug_passed(2.6, 3.0)
    noise = s.faults[0]
    assert (noise.kind, noise.start, noise.count, noise.seed) == ("noise", 1.0, 8, 42)
    assert s.duration == 3.0


def test_sample_ticks_carry_what_happened_since_the_last_tick():
    s = parse_scenario("curve x linear 0:0 1:1\npress button:1 0.25 0.30\nfault noise 0.5 4\n")
    samples = list(s.sample(10))
    assert [round(t, 6) for t, *_ in samples] == [round(k / 10, 6) for k in range(11)]
    assert samples[5].values["x"] == pytest.approx(0.5)
    by_tick = {round(smp.t, 1): smp for smp in samples}
    assert [b.pressed for b in by_tick[0.3].buttons] == [True, False]  # both fell in (0.2, 0.3]
    assert [f.kind for f in by_tick[0.5].faults] == ["noise"]
    assert sum(len(smp.buttons) for smp in samples) == 2
    t, values, buttons, faults = samples[0]  # plain tuple unpacking works
    assert t == 0.0 and values == {"x": 0.0} and buttons == [] and faults == []


@pytest.mark.parametrize("text, line, message", [
    ("curve x linear\n  1 0.5\n  0.5 0.2\n", 3, "key times must increase"),
    ("curve x wobbly 0:0\n", 1, "unknown interpolation"),
    ("\n\n0.5 0.2\n", 3, "must follow a 'curve' line"),
    ("curve x linear 0:1.5\n", 1, "normalised to \\[-1, 1\\]"),
    ("curve x linear\n", 1, "has no key points"),
    ("press button:1 1.0 0.5\n", 1, "must come after the press"),
    ("fault meteor 1 2\n", 1, "unknown fault 'meteor'"),
    ("fault noise 1\n", 1, "fault noise TIME COUNT"),
    ("fault unplug 2 1\n", 1, "must end"),
    ("duration soon\n", 1, "expected a time in seconds"),
    ("jump x 1\n", 1, "unknown statement 'jump'"),
    ("curve x linear 0:0\ncurve x linear 0:1\n", 2, "already has a curve"),
    ("press button:1 -1 2\n", 1, "must not be negative"),
])
def test_errors_name_the_file_and_line(text, line, message):
    with pytest.raises(FileFormatError, match=message) as info:
        parse_scenario(text, "take.scn")
    assert info.value.path == "take.scn" and info.value.line == line
    assert str(info.value).startswith(f"take.scn:{line}: ")


def test_missing_file_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="not found"):
        load_scenario(tmp_path / "absent.scn")


def test_a_scenario_with_a_byte_order_mark_reads_like_one_without(tmp_path):
    path = tmp_path / "bom.scn"
    path.write_bytes(b"\xef\xbb\xbfcurve x linear 0:0 1:1\n")
    assert load_scenario(path).controls == ["x"]


def test_example_scenarios_load():
    for path in sorted((ROOT / "sim" / "scenarios").glob("*.scn")):
        s = load_scenario(path)
        assert s.duration > 0 and (s.curves or s.buttons or s.faults), path


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

WORDS = st.sampled_from(["curve", "press", "fault", "duration", "x", "button:1", "linear", "step", "noise",
                         "drop", "proximity", "unplug", "0", "1.5", "-2", "0:0.5", "1:1", "nan", "#", "\n", " "])


@settings(max_examples=80, deadline=None)
@given(st.lists(WORDS, max_size=40).map(" ".join))
def test_any_text_parses_or_fails_with_a_file_format_error(text):
    try:
        scenario = parse_scenario(text, "fuzz.scn")
    except FileFormatError as exc:
        assert exc.path == "fuzz.scn" and exc.line is not None
        return
    for sample in scenario.sample(20):
        assert all(-1.0 <= v <= 1.0 for v in sample.values.values())


def test_unplayed_names_the_controls_a_simulator_cannot_send():
    scenario = parse_scenario("curve x linear 0:0 1:1\ncurve fader:1 step 0:0.5\npress button:9 0.1 0.2\n"
                              "press button:1 0.3 0.4\n")
    assert scenario.unplayed({"x", "y", "button:1"}) == ["button:9", "fader:1"]
    assert scenario.unplayed({"x", "fader:1", "button:1", "button:9"}) == []
