"""The mapping file format: impossible values refused on their line, the caps, a parse that
grows with the file (not its square), the filter's default and the reference page."""
from __future__ import annotations

import sys

import pytest

from devices.base import ControlEvent
from faces_base.errors import FileFormatError
from rig.mapping import schema
from rig.mapping.file import load_mapping, parse_mapping
from rig.mapping.state import MappingState

from repo import ROOT

HEAD = """[mapping]
name = "test"
[devices]
box = "sim+midi://?scenario=sim/scenarios/midi_sliders.scn&profile=generic"
osc = "osc://127.0.0.1:8338?profile=faceosc"
"""
CONTROL = '[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\n'


def load(tmp_path, body: str):
    path = tmp_path / "m.toml"
    path.write_text(HEAD + body)
    return load_mapping(path)


def error(tmp_path, body: str) -> str:
    with pytest.raises(FileFormatError) as err:
        load(tmp_path, body)
    message = str(err.value)
    assert "\n" not in message
    return message


# ---------------------------------------------------------------- impossible values
@pytest.mark.parametrize("body, line, key, words", [
    (CONTROL + "range = [0.0, 1.5]\n", 9, "range", "within [-1, 1], got [0.0, 1.5]"),
    (CONTROL + "range = [-2.0, 0.5]\n", 9, "range", "within [-1, 1]"),
    (CONTROL + "output = [0.0, 3.0]\n", 9, "output", "goes outside AU12's range [0, 1]"),
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = ["AU12", "gaze.x"]\noutput = [-0.5, 0.5]\n', 9, "output",
     "[-0.5, 0.5] goes outside AU12's range [0, 1]"),
    ('[[control]]\ninput = "box/cc:1:300"\ntarget = "AU12"\n', 7, "input",
     "not a control of MIDI device 'box': 'cc:1:300': expected a controller number in [0, 127], got 300"),
    ('[[control]]\ninput = "box/cc:17:1"\ntarget = "AU12"\n', 7, "input", "expected a channel in [1, 16], got 17"),
    ('[[control]]\ninput = "box/slider:1"\ntarget = "AU12"\n', 7, "input", "expected a MIDI control name"),
    ('[[button]]\ninput = "box/note:1:128"\naction = "hold"\ntarget = "AU45"\n', 7, "input",
     "a note number in [0, 127], got 128"),
    (CONTROL + 'curve = "ease_out"\n', 9, "curve", "(did you mean 'ease-out'?)"),
    (CONTROL + 'curve = "Linear"\n', 9, "curve", "(did you mean 'linear'?)"),
    (CONTROL + 'takeover = "pickp"\n', 9, "takeover", "expected one of: pickup, jump, scale; got 'pickp' "
     "(did you mean 'pickup'?)"),
    (CONTROL + 'dead_zon = 0.1\n', 9, "dead_zon", "unknown (did you mean 'dead_zone'?)"),
    ('[[button]]\ninput = "box/note:1:36"\naction = "hold"\ntarget = "AU45"\nvalue = 2.0\n', 10, "value",
     "2 goes outside AU45's range [0, 1]"),
    ('[[button]]\ninput = "box/note:1:36"\naction = "trigger"\ntarget = "AU45"\nduration = 0\n', 10,
     "duration", "> 0 for a trigger"),
    (CONTROL + 'filter = "none"\nbeta = 2.0\n', 10, "beta", 'goes with filter = "one-euro"'),
])
def test_impossible_values_are_one_line_errors_on_their_line(tmp_path, body, line, key, words):
    message = error(tmp_path, body)
    assert message.startswith(f"{tmp_path / 'm.toml'}:{line}: key '{key}': "), message
    assert words in message, message


def test_an_unknown_curve_lists_the_curves_once(tmp_path):
    message = error(tmp_path, CONTROL + 'curve = "wiggly"\n')
    assert message.count("expected one of") == 1 and message.count("ease-in-out") == 1, message


def test_values_at_the_edges_and_faceosc_units_pass(tmp_path):
    m = load(tmp_path, '[[control]]\ninput = "box/pitchbend:1"\nbipolar = ["AU51", "AU52"]\nrange = [-1.0, 1.0]\n'
                       '[[control]]\ninput = "box/cc:1:2"\ntarget = "gaze.x"\noutput = [-1.0, 1.0]\n'
                       '[[control]]\ninput = "box/fader:1"\ntarget = "AU6"\ntouch = "fader:1:touch"\n'
                       '[[control]]\ninput = "box/nrpn:1:0x0102"\ntarget = "AU7"\n'
                       '[[control]]\ninput = "osc/faceosc:mouth/width"\ntarget = "AU20"\nrange = [10.0, 18.0]\n')
    assert [c.range for c in m.controls] == [(-1.0, 1.0), (0.0, 1.0), (0.0, 1.0), (0.0, 1.0), (10.0, 18.0)]


# ---------------------------------------------------------------- the filter's default
def test_a_step_reaches_the_face_within_one_frame_by_default(tmp_path):
    """No smoothing unless asked: a fader jumped from 0 to 1 reads 1 at the next frame."""
    s = MappingState(load(tmp_path, CONTROL))
    assert s.mapping.controls[0].smoothing is None
    s.feed(ControlEvent("box", "cc:1:1", 0, 0.0, 1.0))
    s.feed(ControlEvent("box", "cc:1:1", 127, 1.0, 1.01))
    assert s.values(1.01 + 1 / 60)["AU12"] >= 0.99
    assert s.values(1.01)["AU12"] == 1.0


def test_a_one_euro_setting_turns_the_filter_on(tmp_path):
    m = load(tmp_path, CONTROL + "beta = 4.0\n" + CONTROL.replace("cc:1:1", "cc:1:2") + 'filter = "one-euro"\n')
    assert [(c.smoothing.min_cutoff, c.smoothing.beta) for c in m.controls] == [(1.0, 4.0), (1.0, 0.0)]


# ---------------------------------------------------------------- caps and linear parsing
def many(n: int) -> str:
    return HEAD + "".join(f'[[control]]\ninput = "box/cc:{1 + i // 128 % 16}:{i % 128}"\ntarget = "AU12"\n'
                          for i in range(n))


def test_a_mapping_over_the_cap_is_refused_with_the_cap_named(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_text(many(20_000))
    with pytest.raises(FileFormatError, match=rf"huge.toml: 20000 \[\[control\]\] and \[\[button\]\] entries; "
                                              rf"a mapping holds at most {schema.MAX_ENTRIES}$"):
        load_mapping(path)


def test_a_file_over_the_size_cap_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text(HEAD + "# " + "x" * schema.MAX_FILE_BYTES + "\n")
    with pytest.raises(FileFormatError, match=r"big.toml: \d+ bytes is larger than a mapping may be"):
        load_mapping(path)


def test_too_many_devices_are_refused(tmp_path):
    devices = "".join(f'd{i} = "midi://x{i}"\n' for i in range(schema.MAX_DEVICES + 1))
    path = tmp_path / "devices.toml"
    path.write_text("[devices]\n" + devices + '[[control]]\ninput = "d0/cc:1:1"\ntarget = "AU12"\n')
    with pytest.raises(FileFormatError, match=f"{schema.MAX_DEVICES + 1} devices; a mapping holds at most"):
        load_mapping(path)


def calls_to_parse(tmp_path, n: int) -> int:
    """Python and C function calls made parsing n controls (a count, not a time)."""
    import tomllib
    text = many(n)
    data = tomllib.loads(text)
    count = 0

    def profile(frame, event, arg):
        nonlocal count
        if event in ("call", "c_call"):
            count += 1

    sys.setprofile(profile)
    try:
        parse_mapping(tmp_path / "m.toml", text, data)
    finally:
        sys.setprofile(None)
    return count


def test_parsing_grows_with_the_number_of_controls_not_its_square(tmp_path):
    small, large = calls_to_parse(tmp_path, 250), calls_to_parse(tmp_path, 1000)
    # 4x the controls: about 4x the work (reading with a line search per entry did 10x)
    assert large / small < 4 * 1.2, (small, large)


def test_last_line_numbers_are_found_for_every_entry(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(many(300))
    m = load_mapping(path)
    assert [c.line for c in m.controls][-2:] == [len(HEAD.splitlines()) + 1 + 3 * 298,
                                                 len(HEAD.splitlines()) + 1 + 3 * 299]


# ---------------------------------------------------------------- the reference page
def test_docs_mapping_holds_every_key_of_the_schema():
    page = (ROOT / "docs" / "reference" / "mapping-files.md").read_text()
    for table, title in schema.TABLE_TITLES.items():
        assert f"## {title}" in page, title
        assert schema.reference(table) in page, f"mapping-files.md: the {title} table differs from the schema:\n" \
                                                f"{schema.reference(table)}"
    for cap in (f"{schema.MAX_ENTRIES:,}", f"{schema.MAX_DEVICES}", f"{schema.MAX_FILE_BYTES // 1024 // 1024} MiB"):
        assert cap in page, cap


def test_lines_are_found_past_multi_line_values_and_in_calibration_tables(tmp_path):
    body = ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\ncurve = [\n  [0.0, 0.0],\n  [1.0, 1.0]\n]\n'
            '[[control]]\ninput = "box/cc:1:2"\ntarget = "AU6"\noutput = [0.0, 2.0]\n')
    assert error(tmp_path, body).startswith(f"{tmp_path / 'm.toml'}:16: key 'output': ")
    body = CONTROL + '[calibration.box]\n"cc:1:1" = [0.1, 0.9]\n"cc:1:2" = [0.2, 1.7]\n'
    assert error(tmp_path, body) == (f"{tmp_path / 'm.toml'}:11: key 'cc:1:2': expected [neutral, maximum] with "
                                     f"neutral < maximum within [-1, 1], got [0.2, 1.7]")
