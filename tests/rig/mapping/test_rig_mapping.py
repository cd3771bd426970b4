"""Every mapping feature: ranges, dead zone, invert, curves, One Euro, soft takeover,
bipolar split, buttons, device loss, determinism, and the one-line errors."""
from __future__ import annotations

import math
import random

import pytest

from devices.base import ControlEvent
from faces_base.errors import FileFormatError, UserError
from rig.mapping.filters import OneEuro
from rig.mapping.state import Command, MappingState, load_mapping

HEAD = """[mapping]
name = "test"
rest_seconds = 0.5
[devices]
box = "sim+midi://?scenario=sim/scenarios/midi_sliders.scn&profile=generic"
pad = "sim+summa://?scenario=sim/scenarios/brows.scn"
"""


def mapping(tmp_path, body: str, name: str = "m.toml"):
    path = tmp_path / name
    path.write_text(HEAD + body)
    return load_mapping(path)


def state(tmp_path, body: str) -> MappingState:
    return MappingState(mapping(tmp_path, body))


def move(control: str, value: float, t: float, device: str = "box") -> ControlEvent:
    return ControlEvent(device, control, int(value * 127), value, t)


def press(control: str, down: bool, t: float, device: str = "box") -> ControlEvent:
    return ControlEvent.button(device, control, down, t)


def lost(t: float, device: str = "box") -> ControlEvent:
    return ControlEvent.connection(device, False, t)


def back(t: float, device: str = "box") -> ControlEvent:
    return ControlEvent.connection(device, True, t)


def one(tmp_path, extra: str, value: float, target: str = "AU12") -> float:
    s = state(tmp_path, f'[[control]]\ninput = "box/cc:1:1"\ntarget = "{target}"\nfilter = "none"\n{extra}\n')
    s.feed(move("cc:1:1", value, 1.0))
    return s.values(1.0)[target]


# ---------------------------------------------------------------- shaping
def test_input_and_output_range(tmp_path):
    extra = "range = [0.2, 0.8]\noutput = [0.1, 0.5]"
    assert one(tmp_path, extra, 0.5) == pytest.approx(0.3)
    assert one(tmp_path, extra, 0.1) == pytest.approx(0.1)
    assert one(tmp_path, extra, 0.95) == pytest.approx(0.5)


def test_dead_zone_and_invert(tmp_path):
    assert one(tmp_path, "dead_zone = 0.1", 0.05) == 0.0
    assert one(tmp_path, "dead_zone = 0.1", 0.55) == pytest.approx(0.5)
    assert one(tmp_path, "invert = true", 0.25) == pytest.approx(0.75)
    assert one(tmp_path, "invert = true\ndead_zone = 0.2", 0.9) == 0.0


@pytest.mark.parametrize("curve, u, expected", [
    ('"linear"', 0.3, 0.3),
    ('"gamma"\ngamma = 2.0', 0.5, 0.25),
    ('"gamma"', 0.5, 0.5 ** 2.2),
    ('"ease-in"', 0.5, 1 - math.cos(math.pi / 4)),
    ('"ease-out"', 0.5, math.sin(math.pi / 4)),
    ('"ease-in-out"', 0.25, (1 - math.cos(math.pi / 4)) / 2),
    ('"s-curve"', 0.25, 6 * 0.25 ** 5 - 15 * 0.25 ** 4 + 10 * 0.25 ** 3),
    ('[[0.0, 0.0], [0.5, 0.8], [1.0, 1.0]]', 0.25, 0.4),
    ('[[0.0, 0.0], [0.5, 0.8], [1.0, 1.0]]', 0.75, 0.9),
])
def test_each_curve(tmp_path, curve, u, expected):
    assert one(tmp_path, f"curve = {curve}", u) == pytest.approx(expected)


def test_centred_range_maps_about_its_centre(tmp_path):
    extra = 'range = [-1.0, 1.0]\noutput = [-0.5, 0.5]\ndead_zone = 0.1'
    assert one(tmp_path, extra, 0.05, "gaze.x") == 0.0
    assert one(tmp_path, extra, -1.0, "gaze.x") == pytest.approx(-0.5)
    assert one(tmp_path, extra, 0.55, "gaze.x") == pytest.approx(0.25)


def test_several_targets_at_once(tmp_path):
    s = state(tmp_path, '[[control]]\ninput = "box/cc:1:1"\ntarget = ["AU1", "AU2"]\nfilter = "none"\n')
    s.feed(move("cc:1:1", 0.6, 1.0))
    v = s.values(1.0)
    assert s.targets == ["AU1", "AU2"] and v["AU1"] == v["AU2"] == pytest.approx(0.6)


def test_bipolar_split(tmp_path):
    s = state(tmp_path, '[[control]]\ninput = "box/pitchbend:1"\nbipolar = ["AU51", "AU52"]\nfilter = "none"\n')
    s.feed(move("pitchbend:1", -0.5, 1.0))
    assert s.values(1.0) == {"AU51": pytest.approx(0.5), "AU52": 0.0}
    s.feed(move("pitchbend:1", 0.8, 1.1))
    assert s.values(1.1) == {"AU51": 0.0, "AU52": pytest.approx(0.8)}
    s.feed(move("pitchbend:1", 0.0, 1.2))
    assert s.values(1.2) == {"AU51": 0.0, "AU52": 0.0}


def test_bipolar_split_of_a_fader_is_about_its_middle(tmp_path):
    s = state(tmp_path, '[[control]]\ninput = "box/cc:1:1"\nbipolar = ["AU53", "AU54"]\n'
              'range = [0.0, 1.0]\nfilter = "none"\n')
    s.feed(move("cc:1:1", 0.25, 1.0))
    assert s.values(1.0) == {"AU53": pytest.approx(0.5), "AU54": 0.0}


# ---------------------------------------------------------------- One Euro
class ReferenceOneEuro:
    """The paper's formulas, written out again independently of rig.mapping.filters."""

    def __init__(self, mincutoff, beta, dcutoff):
        self.mincutoff, self.beta, self.dcutoff = mincutoff, beta, dcutoff
        self.first = True

    @staticmethod
    def smoothing(te, fc):
        tau = 1.0 / (2.0 * math.pi * fc)
        return 1.0 / (1.0 + tau / te)

    def __call__(self, x, t):
        if self.first:
            self.first, self.x_hat, self.dx_hat, self.t = False, x, 0.0, t
            return x
        te = t - self.t
        dx = (x - self.x_hat) / te
        self.dx_hat = self.dx_hat + self.smoothing(te, self.dcutoff) * (dx - self.dx_hat)
        fc = self.mincutoff + self.beta * abs(self.dx_hat)
        self.x_hat = self.x_hat + self.smoothing(te, fc) * (x - self.x_hat)
        self.t = t
        return self.x_hat


@pytest.mark.parametrize("mincutoff, beta, dcutoff", [(1.0, 0.0, 1.0), (0.5, 8.0, 1.0), (2.0, 0.3, 3.0)])
def test_one_euro_matches_the_papers_formulas_on_event_times(tmp_path, mincutoff, beta, dcutoff):
    s = state(tmp_path, f'[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\nfilter = "one-euro"\n'
              f'min_cutoff = {mincutoff}\nbeta = {beta}\nd_cutoff = {dcutoff}\n')
    ref = ReferenceOneEuro(mincutoff, beta, dcutoff)
    rng = random.Random(7)
    t, x = 10.0, 0.5
    for _ in range(300):
        t += rng.uniform(0.002, 0.05)                   # irregular arrivals
        x = min(1.0, max(0.0, x + rng.gauss(0.0, 0.05)))
        s.feed(move("cc:1:1", x, t))
        assert s.values(t)["AU12"] == pytest.approx(ref(x, t), abs=1e-12)


def test_one_euro_smooths_jitter_and_settles_between_events(tmp_path):
    s = state(tmp_path, '[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\nfilter = "one-euro"\n')
    s.feed(move("cc:1:1", 0.0, 1.0))
    s.feed(move("cc:1:1", 1.0, 1.01))
    assert 0.0 < s.values(1.01)["AU12"] < 0.2          # a step is smoothed ...
    assert s.values(3.0)["AU12"] > 0.9                 # ... and a fader at rest still arrives
    assert s.values(1.01)["AU12"] == s.values(1.01)["AU12"]


# ---------------------------------------------------------------- soft takeover
def takeover(tmp_path, mode: str) -> MappingState:
    s = state(tmp_path, f'[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\nfilter = "none"\n'
              f'takeover = "{mode}"\n')
    s.feed(move("cc:1:1", 0.2, 1.0))
    assert s.values(1.0)["AU12"] == pytest.approx(0.2)
    s.set_values({"AU12": 0.5})
    assert s.values(1.0)["AU12"] == 0.5 and not s.engaged("AU12")
    return s


def test_pickup_waits_until_the_control_crosses_the_value(tmp_path):
    s = takeover(tmp_path, "pickup")
    s.feed(move("cc:1:1", 0.3, 1.1))
    s.feed(move("cc:1:1", 0.45, 1.2))
    assert s.values(1.2)["AU12"] == 0.5
    s.feed(move("cc:1:1", 0.6, 1.3))                  # crossed 0.5
    assert s.values(1.3)["AU12"] == pytest.approx(0.6) and s.engaged("AU12")
    s.feed(move("cc:1:1", 0.1, 1.4))
    assert s.values(1.4)["AU12"] == pytest.approx(0.1)


def test_pickup_from_above(tmp_path):
    s = takeover(tmp_path, "pickup")
    s.feed(move("cc:1:1", 0.9, 1.1))                  # jumped past without a move across: wait
    assert s.values(1.1)["AU12"] == 0.5
    s.feed(move("cc:1:1", 0.7, 1.2))
    assert s.values(1.2)["AU12"] == 0.5
    s.feed(move("cc:1:1", 0.4, 1.3))
    assert s.values(1.3)["AU12"] == pytest.approx(0.4)


def test_jump_takes_the_control_at_once(tmp_path):
    s = takeover(tmp_path, "jump")
    s.feed(move("cc:1:1", 0.3, 1.1))
    assert s.values(1.1)["AU12"] == pytest.approx(0.3)


def test_scale_converges_on_the_control(tmp_path):
    s = takeover(tmp_path, "scale")
    s.feed(move("cc:1:1", 0.3, 1.1))                  # 0.5 + 0.1 * (1 - 0.5) / (1 - 0.2)
    assert s.values(1.1)["AU12"] == pytest.approx(0.5625)
    s.feed(move("cc:1:1", 0.1, 1.2))                  # down: 0.5625 - 0.2 * 0.5625 / 0.3
    assert s.values(1.2)["AU12"] == pytest.approx(0.5625 - 0.2 * 0.5625 / 0.3)
    s.feed(move("cc:1:1", 0.0, 1.3))                  # both at the bottom: engaged
    assert s.values(1.3)["AU12"] == pytest.approx(0.0) and s.engaged("AU12")
    s.feed(move("cc:1:1", 0.4, 1.4))
    assert s.values(1.4)["AU12"] == pytest.approx(0.4)


def test_set_values_at_the_controls_own_value_keeps_it_engaged(tmp_path):
    s = takeover(tmp_path, "pickup")
    s.feed(move("cc:1:1", 0.6, 1.1))
    s.set_values({"AU12": 0.6})
    assert s.engaged("AU12")


# ---------------------------------------------------------------- buttons
def test_trigger_rises_and_falls_over_its_duration_under_its_law(tmp_path):
    s = state(tmp_path, '[[button]]\ninput = "box/note:1:36"\naction = "trigger"\ntarget = "wink"\n'
              'duration = 0.4\nlaw = "linear"\nvalue = 0.8\n')
    assert s.feed(press("note:1:36", True, 2.0)) == []
    s.feed(press("note:1:36", False, 2.05))
    assert s.values(1.9)["wink"] == 0.0
    assert s.values(2.1)["wink"] == pytest.approx(0.4)
    assert s.values(2.2)["wink"] == pytest.approx(0.8)
    assert s.values(2.3)["wink"] == pytest.approx(0.4)
    assert s.values(2.4)["wink"] == pytest.approx(0.0, abs=1e-12)
    assert s.values(2.5)["wink"] == 0.0


def test_hold_while_held(tmp_path):
    s = state(tmp_path, '[[button]]\ninput = "box/note:1:36"\naction = "hold"\ntarget = "AU45"\n'
              'duration = 0.0\n')
    s.feed(press("note:1:36", True, 1.0))
    assert s.values(1.5)["AU45"] == 1.0
    s.feed(press("note:1:36", False, 2.0))
    assert s.values(2.0)["AU45"] == 0.0


def test_hold_ramps_over_its_duration(tmp_path):
    s = state(tmp_path, '[[button]]\ninput = "box/note:1:36"\naction = "hold"\ntarget = "AU45"\n'
              'duration = 0.1\nlaw = "linear"\n')
    s.feed(press("note:1:36", True, 1.0))
    assert s.values(1.05)["AU45"] == pytest.approx(0.5)
    assert s.values(1.2)["AU45"] == 1.0


def test_toggle_flips_on_each_press(tmp_path):
    s = state(tmp_path, '[[button]]\ninput = "box/note:1:36"\naction = "toggle"\ntarget = "blush"\n'
              'duration = 0.0\nvalue = 0.6\n')
    s.feed(press("note:1:36", True, 1.0))
    s.feed(press("note:1:36", False, 1.1))
    assert s.values(1.5)["blush"] == pytest.approx(0.6)
    s.feed(press("note:1:36", True, 2.0))
    s.feed(press("note:1:36", False, 2.1))
    assert s.values(2.5)["blush"] == 0.0


def test_buttons_add_to_a_control_on_the_same_target(tmp_path):
    s = state(tmp_path, '[[control]]\ninput = "box/cc:1:1"\ntarget = "AU45"\nfilter = "none"\n'
              '[[button]]\ninput = "box/note:1:36"\naction = "hold"\ntarget = "AU45"\nduration = 0.0\n'
              'value = 0.3\n')
    s.feed(move("cc:1:1", 0.5, 1.0))
    s.feed(press("note:1:36", True, 1.0))
    assert s.values(1.0)["AU45"] == pytest.approx(0.8)


def test_record_marker_and_punch_buttons_give_commands(tmp_path):
    s = state(tmp_path, '[[button]]\ninput = "box/note:1:36"\naction = "record"\n'
              '[[button]]\ninput = "box/note:1:37"\naction = "marker"\n'
              '[[button]]\ninput = "box/note:1:38"\naction = "punch"\n')
    assert s.targets == []
    assert s.feed(press("note:1:36", True, 1.0)) == [Command("record", 1.0, "box", "note:1:36", True)]
    assert s.feed(press("note:1:36", False, 1.1)) == []
    assert s.feed(press("note:1:37", True, 2.0)) == [Command("marker", 2.0, "box", "note:1:37", True)]
    assert s.feed(press("note:1:38", True, 3.0)) == [Command("punch", 3.0, "box", "note:1:38", True)]
    assert s.feed(press("note:1:38", False, 4.0)) == [Command("punch", 4.0, "box", "note:1:38", False)]


def test_touch_and_last_moved(tmp_path):
    s = state(tmp_path, '[[control]]\ninput = "box/fader:1"\ntarget = "AU12"\ntouch = "fader:1:touch"\n')
    assert s.last_moved("AU12") is None
    s.feed(press("fader:1:touch", True, 1.0))
    assert s.touched("AU12") and s.last_moved("AU12") == 1.0
    s.feed(move("fader:1", 0.4, 1.2))
    assert s.last_moved("AU12") == 1.2
    s.feed(move("fader:1", 0.4, 1.3))                 # no move
    assert s.last_moved("AU12") == 1.2
    s.feed(press("fader:1:touch", False, 1.5))
    assert not s.touched("AU12") and s.last_moved("AU12") == 1.5


# ---------------------------------------------------------------- device loss
def test_lost_device_holds_then_eases_to_rest_and_resumes(tmp_path):
    s = state(tmp_path, '[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\nfilter = "none"\n'
              '[[control]]\ninput = "pad/x"\ntarget = "gaze.x"\nfilter = "none"\noutput = [-0.5, 0.5]\n'
              '[[button]]\ninput = "box/note:1:36"\naction = "hold"\ntarget = "AU45"\nduration = 0.0\n')
    s.feed(move("cc:1:1", 0.8, 1.0))
    s.feed(move("x", 1.0, 1.0, device="pad"))
    s.feed(press("note:1:36", True, 1.0))
    s.feed(lost(2.0))
    assert s.lost_devices == {"box"}
    assert s.values(2.0)["AU12"] == pytest.approx(0.8)
    assert s.values(2.25)["AU12"] == pytest.approx(0.4)       # half-way, eased in and out
    assert 0.0 < s.values(2.1)["AU12"] < 0.8
    assert s.values(2.5)["AU12"] == 0.0 and s.values(9.0)["AU12"] == 0.0
    assert s.values(2.5)["AU45"] == 0.0
    assert s.values(2.5)["gaze.x"] == pytest.approx(0.5)      # the other device carries on
    s.feed(back(3.0))
    assert s.lost_devices == set() and s.values(3.0)["AU12"] == 0.0
    s.feed(move("cc:1:1", 0.6, 3.1))
    assert s.values(3.1)["AU12"] == pytest.approx(0.6)


def test_puck_out_of_proximity_returns_the_eyes_to_the_front(tmp_path):
    s = state(tmp_path, '[[control]]\ninput = "pad/x"\ntarget = "gaze.x"\nfilter = "none"\noutput = [-0.5, 0.5]\n')
    s.feed(move("x", 0.9, 1.0, device="pad"))
    s.feed(ControlEvent("pad", "proximity", 0, 0.0, 1.5, kind="status"))
    assert s.values(1.5)["gaze.x"] == pytest.approx(0.4)
    assert s.values(2.0)["gaze.x"] == 0.0
    s.feed(ControlEvent("pad", "proximity", 1, 1.0, 3.0, kind="status"))
    s.feed(move("x", 0.25, 3.0, device="pad"))
    assert s.values(3.0)["gaze.x"] == pytest.approx(-0.25)


# ---------------------------------------------------------------- determinism
def test_the_same_events_give_the_same_values(tmp_path):
    body = ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\nbeta = 4.0\ncurve = "s-curve"\n'
            '[[control]]\ninput = "box/pitchbend:1"\nbipolar = ["AU51", "AU52"]\n'
            '[[button]]\ninput = "box/note:1:36"\naction = "trigger"\ntarget = "wink"\n')
    rng = random.Random(3)
    events, t = [], 100.0
    for _ in range(400):
        t += rng.uniform(0.0, 0.02)
        kind = rng.random()
        if kind < 0.5:
            events.append(move("cc:1:1", rng.random(), t))
        elif kind < 0.9:
            events.append(move("pitchbend:1", rng.uniform(-1, 1), t))
        elif kind < 0.97:
            events.append(press("note:1:36", rng.random() < 0.5, t))
        else:
            events.append(lost(t) if rng.random() < 0.5 else back(t))

    def run():
        s = state(tmp_path, body)
        out = []
        frame_t = 100.0
        for e in events:
            while frame_t < e.time:
                out.append(s.values(frame_t))
                frame_t += 1 / 60
            s.feed(e)
        return out

    first, second = run(), run()
    assert len(first) > 100 and first == second


# ---------------------------------------------------------------- errors
@pytest.mark.parametrize("body, line, key, words", [
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = "hapiness"\n', 9, "target", "happiness"),
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\ncurve = "wiggly"\n', 10, "curve",
     "linear, gamma, ease-in"),
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\ntakeover = "grab"\n', 10, "takeover",
     "pickup, jump, scale"),
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\nfilter = "kalman"\n', 10, "filter",
     "one-euro, none"),
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\nrange = [1.0, 0.0]\n', 10, "range", "low < high"),
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\ndead_zone = -1\n', 10, "dead_zone", "in [0, 0.99]"),
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\nmin_cutoff = 0\n', 10, "min_cutoff", "> 0"),
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\ncolour = 1\n', 10, "colour", "takes input, target"),
    ('[[control]]\ninput = "knobs/cc:1:1"\ntarget = "AU12"\n', 8, "input", "box, pad"),
    ('[[control]]\ninput = "box/cc:1:1"\nbipolar = ["AU51"]\n', 9, "bipolar", "two different targets"),
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\ncurve = [[0.0, 0.0], [0.5]]\n', 10, "curve",
     "[x, y]"),
    ('[[button]]\ninput = "box/note:1:36"\naction = "wave"\n', 9, "action", "trigger, hold, toggle"),
    ('[[button]]\ninput = "box/note:1:36"\naction = "trigger"\ntarget = "wink"\nlaw = "bouncy"\n', 11, "law",
     "accelerate-decelerate"),
    ('[[button]]\ninput = "box/note:1:36"\naction = "marker"\ntarget = "wink"\n', 10, "target",
     "takes only input and action"),
    ('[[control]]\ntarget = "AU12"\n', 7, "input", "missing; every [[control]] needs input"),
    ('[[control]]\ninput = "box/cc:1:1"\n', 7, "target", "either target"),
    ('[[control]]\ninput = "box/cc:1:1"\ntarget = "AU1"\nbipolar = ["AU51", "AU52"]\n', 10, "bipolar",
     "one of the two"),
    ('[[button]]\ninput = "box/note:1:36"\n', 7, "action", "missing; expected one of: trigger"),
    ('[[button]]\ninput = "box/note:1:36"\naction = "hold"\n', 7, "target", "missing"),
])
def test_bad_mappings_get_one_line_errors(tmp_path, body, line, key, words):
    with pytest.raises(FileFormatError) as err:
        mapping(tmp_path, body)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"{tmp_path / 'm.toml'}:{line}: key '{key}': ")
    assert words in message


def test_mapping_level_errors(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[mapping]\nfps = -3\n[devices]\nbox = "midi://x"\n')
    with pytest.raises(FileFormatError, match=r"bad.toml:2: key 'fps': expected a frame rate > 0, got -3"):
        load_mapping(path)
    path.write_text('[mapping]\nname = "x"\n[devices]\nbox = "midi://x"\n')
    with pytest.raises(FileFormatError, match=r"nothing is mapped"):
        load_mapping(path)
    path.write_text('[mapping]\nname = "x"\n[devices]\nbox = "midi://x"\n[[control]]\ninput = "box/cc:1:1"\n'
                    'target = "AU12"\n[extra]\na = 1\n')
    with pytest.raises(FileFormatError, match=r"bad.toml:8: key 'extra': not a mapping table"):
        load_mapping(path)
    path.write_text('[mapping\n')
    with pytest.raises(FileFormatError, match=r"bad.toml:1: not valid TOML"):
        load_mapping(path)
    with pytest.raises(UserError, match="No such file"):
        load_mapping(tmp_path / "missing.toml")


def test_a_good_mapping_loads_with_its_settings(tmp_path):
    m = mapping(tmp_path, '[[control]]\ninput = "box/cc:1:1"\ntarget = "au12l"\ncurve = "gamma"\ngamma = 1.5\n'
                'beta = 2.0\n')
    c = m.controls[0]
    assert m.name == "test" and m.rest_seconds == 0.5 and set(m.devices) == {"box", "pad"}
    assert c.targets == ("AU12L",) and c.curve.gamma == 1.5 and c.line == 7
    assert c.smoothing == OneEuro(min_cutoff=1.0, beta=2.0, d_cutoff=1.0)   # a One Euro setting turns it on
    assert c.device == "box" and c.control == "cc:1:1" and c.takeover == "pickup"


def test_a_filter_settling_is_not_a_move(tmp_path):
    s = state(tmp_path, '[[control]]\ninput = "box/cc:1:1"\ntarget = "AU12"\nfilter = "one-euro"\n')
    s.feed(move("cc:1:1", 0.0, 1.0))
    s.feed(move("cc:1:1", 1.0, 1.01))
    before = s.values(1.01)["AU12"]
    s.feed(move("cc:1:1", 1.0, 1.5))                   # the same value again: the filter moves on
    assert s.values(1.5)["AU12"] > before
    assert s.last_moved("AU12") == 1.01
