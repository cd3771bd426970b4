"""Motorised faders follow the face: the bytes a simulated surface receives, the inverse mapping."""
from __future__ import annotations

import re

import mido
import pytest

from devices import open_device
from devices.events import ControlEvent
from devices.midi_messages import MidiDecoder, encode
from devices.midi_profiles import load_midi_profile
from faces_base.errors import FileFormatError
from faces_core.animate.script import write_script
from faces_core.animate.sequence import FacialSequence
from rig.mapping.curves import ResponseCurve
from rig.mapping.entries import ControlEntry
from rig.mapping.state import MappingState, load_mapping
from rig.show.feedback import FaderFeedback, FaderPosition, feedback_for, midi_control
from rig.show.listener import ShowListener
from rig.cli import main
from rig.show.overdub_pass import overdub
from sim.simulator import simulator_of

FRAMES = 30   # the script: one second at 30 fps

MOTORISED = """\
[mapping]
name = "motor faders"

[devices]
surface = {{ url = "sim+midi://?scenario={dir}/still.scn&profile=mackie", feedback = true }}
plain = "sim+midi://?scenario={dir}/still.scn&profile=generic"

[[control]]
input = "surface/fader:1"
touch = "fader:1:touch"
target = "AU12"
filter = "none"

[[control]]
input = "surface/fader:2"
target = "AU1"
output = [0.0, 0.8]
curve = "ease-in"
filter = "none"

[[control]]
input = "plain/cc:1:1"
target = "AU4"
filter = "none"
"""


class Surfaces(ShowListener):
    """Keeps the show's devices, to read what their simulators received."""

    def started(self, loop) -> None:
        self.devices = dict(loop.devices)

    def received(self, name: str) -> list[mido.Message]:
        return [mido.Message.from_bytes(list(b)) for b in simulator_of(self.devices[name]).received_bytes()]


@pytest.fixture(scope="module")
def overdubbed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("feedback")
    (folder / "still.scn").write_text("duration 1.5\n")   # nobody moves a fader: they follow the script
    mapping = folder / "rig.toml"
    mapping.write_text(MOTORISED.format(dir=folder))
    seq = FacialSequence(fps=30)
    seq.add_au(12, 0, FRAMES - 1, 0.0, 0.8, "linear")
    seq.add_au(1, 0, FRAMES - 1, 0.2, 0.6, "linear")
    seq.add_au(4, 0, FRAMES - 1, 0.0, 0.5, "linear")
    script = folder / "base.scr"
    write_script(seq, script)
    surfaces = Surfaces()
    result = overdub(script, mapping, ["AU12"], out=folder / "out.scr", render=False, listeners=[surfaces])
    return load_mapping(mapping), result, surfaces


def test_an_overdub_moves_the_mackie_faders_with_the_script_in_14_bit_pitch_bend(overdubbed):
    mapping, result, surfaces = overdubbed
    messages = surfaces.received("surface")
    assert messages and all(m.type == "pitchwheel" for m in messages), messages[:5]
    fader1 = [m.pitch + 8192 for m in messages if m.channel == 0]
    fader2 = [m.pitch + 8192 for m in messages if m.channel == 1]
    # one message a frame at most, and only when the fader moves: never the same position twice running
    assert 0 < len(fader1) <= result.frames_played and 0 < len(fader2) <= result.frames_played
    assert all(a != b for a, b in zip(fader1, fader1[1:]))
    # AU12 is linear over the whole travel: the position is the script's value in 14 bits, exactly
    script = [result.sequence.state(k).intensities.get("AU12", 0.0) for k in range(FRAMES)]
    base = [0.8 * k / (FRAMES - 1) for k in range(FRAMES)]
    assert set(fader1) <= {round(v * 16383) for v in base}
    assert fader1[0] == 0 and fader1[-1] == round(0.8 * 16383)
    assert script[-1] == pytest.approx(0.8, abs=1e-3)   # the untouched fader recorded the script back
    # AU1 through an ease-in curve onto [0, 0.8]: the fader sits where the mapping gives the script's value
    entry = next(c for c in mapping.controls if c.control == "fader:2")
    decoder = MidiDecoder("surface", "mackie")
    last = decoder.feed(bytes(messages[[m.channel for m in messages].index(1)].bytes()))[0]
    assert entry.outputs(entry.normalise(last.value))["AU1"] == pytest.approx(0.2, abs=1e-3)
    final = [m for m in messages if m.channel == 1][-1]
    value = decoder.feed(bytes(final.bytes()))[0].value
    assert entry.outputs(entry.normalise(value))["AU1"] == pytest.approx(0.6, abs=1e-3)


def test_nothing_is_sent_to_a_device_without_feedback(overdubbed):
    mapping, _, surfaces = overdubbed
    assert mapping.feedback == frozenset({"surface"})
    assert surfaces.received("plain") == []
    assert [c.motorised for c in mapping.controls] == [True, True, False]


def write(folder, text: str):
    path = folder / "rig.toml"
    path.write_text(text)
    return path


def generic_rig(folder, profile: str = "generic", feedback: str = "true"):
    (folder / "still.scn").write_text("duration 1\n")
    return load_mapping(write(folder, f"""\
[devices.faders]
url = "sim+midi://?scenario={folder}/still.scn&profile={profile}"
feedback = {feedback}

[[control]]
input = "faders/cc:1:1"
target = "AU12"

[[control]]
input = "faders/cc:1:2"
target = "AU26"
range = [0.2, 0.9]
invert = true

[[button]]
input = "faders/note:1:36"
action = "toggle"
target = "AU45"
"""))


def follow(mapping, frames):
    device = open_device(mapping.devices["faders"])
    try:
        feedback = FaderFeedback(mapping, {"faders": device})
        for shown in frames:
            feedback.follow(shown)
        return simulator_of(device).received_bytes()
    finally:
        device.close()


def test_cc_faders_get_7_bit_values_and_buttons_their_leds(tmp_path):
    mapping = generic_rig(tmp_path)
    sent = follow(mapping, [{"AU12": 0.25, "AU26": 0.0, "AU45": 0.0},
                            {"AU12": 0.25, "AU26": 0.0, "AU45": 0.0},     # the same: nothing sent
                            {"AU12": 0.252, "AU26": 0.0, "AU45": 0.0},    # less than a step (1/127): nothing
                            {"AU12": 1.0, "AU26": 1.0, "AU45": 1.0}])
    # AU26 at 0 is the inverted range's top (0.9: 115 is the first position at or above it),
    # at 1 its bottom (0.2: 25 the last at or below it); the toggle's LED off, then on
    assert sent == [bytes([0xB0, 1, 32]), bytes([0xB0, 2, 115]), bytes([0x90, 36, 0]),
                    bytes([0xB0, 1, 127]), bytes([0xB0, 2, 25]), bytes([0x90, 36, 127])]


def test_14_bit_cc_faders_get_msb_then_lsb(tmp_path):
    mapping = generic_rig(tmp_path, profile="cc14")
    sent = follow(mapping, [{"AU12": 0.25, "AU26": 0.0, "AU45": 0.0}])
    raw = round(0.25 * 16383)
    assert sent[:2] == [bytes([0xB0, 1, raw >> 7]), bytes([0xB0, 33, raw & 0x7F])]


def test_no_feedback_listener_without_feedback_true(tmp_path):
    mapping = generic_rig(tmp_path, feedback="false")
    assert mapping.feedback == frozenset() and not any(c.motorised for c in mapping.controls)
    assert feedback_for(mapping, {}) is None


def entry(**options) -> ControlEntry:
    return ControlEntry(input="s/fader:1", device="s", control="fader:1", targets=("AU12",), **options)


@pytest.mark.parametrize("options", [
    {}, {"invert": True}, {"range": (0.2, 0.9), "output": (0.1, 0.7)}, {"dead_zone": 0.1},
    {"curve": ResponseCurve("gamma", 2.2)}, {"curve": ResponseCurve("ease-out")}, {"curve": ResponseCurve("s-curve")},
    {"curve": ResponseCurve("table", points=((0.0, 0.0), (0.5, 0.8), (1.0, 1.0)))},
    {"range": (-1.0, 1.0), "curve": ResponseCurve("ease-in-out")},
])
@pytest.mark.parametrize("control", ["fader:1", "cc:1:7", "pitchbend:1"])
def test_the_inverse_mapping_round_trips_within_one_step(options, control):
    e = ControlEntry(input=f"s/{control}", device="s", control=control, targets=("AU12",), **options)
    profile = load_midi_profile("mackie" if control.startswith("fader") else "generic")
    fader = FaderPosition.of(e, *midi_control(control, profile))
    decoder = MidiDecoder("s", profile)
    lo, hi = min(fader.shows), max(fader.shows)
    for k in range(41):
        wanted = lo + (hi - lo) * k / 40
        position = fader.position(wanted)
        (event,) = decoder.feed(b"".join(encode(profile, fader.control, float(fader.values[position]))))
        got = e.outputs(e.normalise(event.value))["AU12"]
        assert abs(got - wanted) <= fader.step(position) / 2 + 1e-12, (wanted, got, position)
        if not options and control == "fader:1":
            assert abs(position - wanted * 16383) <= 0.5   # a linear range: the exact position


def test_a_bipolar_split_is_sent_as_one_centred_fader():
    e = ControlEntry(input="s/pitchbend:1", device="s", control="pitchbend:1", targets=("AU51", "AU52"),
                     bipolar=True, range=(-1.0, 1.0))
    fader = FaderPosition.of(e, *midi_control("pitchbend:1", load_midi_profile("generic")))
    assert fader.position(fader.wanted({"AU51": 0.0, "AU52": 0.0})) == 8192
    assert fader.position(fader.wanted({"AU51": 1.0, "AU52": 0.0})) == 0
    assert fader.position(fader.wanted({"AU51": 0.0, "AU52": 1.0})) == 16383


def test_a_motorised_fader_skips_the_soft_takeover(tmp_path):
    mapping = generic_rig(tmp_path)
    plain = generic_rig(tmp_path, feedback="false")
    for m, takes_over in ((mapping, True), (plain, False)):
        state = MappingState(m)
        state.feed(ControlEvent("faders", "cc:1:1", 0, 0.0, 1.0))
        state.set_values({"AU12": 0.8})                       # a script puts AU12 at 0.8
        state.feed(ControlEvent("faders", "cc:1:1", 25, 25 / 127, 2.0))   # the fader moves, far below it
        assert state.engaged("AU12") is takes_over
        assert state.values(2.0)["AU12"] == pytest.approx(25 / 127 if takes_over else 0.8)


def test_device_tables_are_checked_with_their_line(tmp_path):
    head = "[[control]]\ninput = \"s/cc:1:1\"\ntarget = \"AU12\"\n"
    cases = {
        '[devices]\ns = { url = "sim+midi://?profile=generic", feedbak = true }\n': (2, "did you mean 'feedback'"),
        '[devices.s]\nurl = "sim+midi://?profile=generic"\nfeedback = "yes"\n': (3, "feedback"),
        '[devices.s]\nfeedback = true\n': (1, "expected a device URL"),
        '[devices]\ns = { url = "sim+can://?scenario=x.scn", feedback = true }\n': (2, "for MIDI surfaces"),
    }
    for text, (line, words) in cases.items():
        with pytest.raises(FileFormatError) as err:
            load_mapping(write(tmp_path, text + head))
        assert f":{line}:" in str(err.value) and words in str(err.value), str(err.value)


REPLAYED = """\
[mapping]
name = "a Mackie fader"
fps = 30

[devices]
surface = {{ url = "sim+midi://?scenario={dir}/rise.scn&profile=mackie", feedback = true }}

[[control]]
input = "surface/fader:1"
target = "AU12"
filter = "none"
"""


def test_a_take_replay_moves_the_faders_through_the_take_again(tmp_path, capsys):
    from rig.show.show import Show
    from rig.takes.replay import replay_to_surfaces
    from rig.takes.take import read_take
    (tmp_path / "rise.scn").write_text("duration 0.8\ncurve fader:1 linear 0:0 0.6:0.9\n")
    mapping = write(tmp_path, REPLAYED.format(dir=tmp_path))
    take_dir = tmp_path / "take"
    with Show.open(mapping, record=take_dir, render=False) as show:
        show.run()
    assert show.feedback is not None and show.feedback.sent["surface"] > 0   # the show itself followed
    result, feedback = replay_to_surfaces(take_dir, realtime=False)
    assert result.exact and feedback is not None
    (surface,) = feedback.surfaces.values()
    sent = [mido.Message.from_bytes(list(b)) for b in simulator_of(surface.device).received_bytes()]
    assert sent and all(m.type == "pitchwheel" and m.channel == 0 for m in sent)
    # a linear mapping: each position sent is a frame's AU12 in 14 bits, the changes only, in order
    take = read_take(take_dir)
    frames = [round(v * 16383) for v in take.values[:, take.targets.index("AU12")]]
    changes = [v for i, v in enumerate(frames) if i == 0 or v != frames[i - 1]]
    assert [m.pitch + 8192 for m in sent] == changes
    assert feedback.sent == {"surface": len(sent)}
    assert main(["take", "replay", str(take_dir)]) == 0        # the command paces it at the take's rate
    out = capsys.readouterr().out
    assert f"surface followed the replay ({len(sent)} messages sent)" in out and "exactly" in out


TOUCHED = """\
[mapping]
name = "a touch-sensitive motor fader"

[devices]
surface = {{ url = "sim+midi://?scenario={dir}/touch.scn&profile=mackie", feedback = true }}

[[control]]
input = "surface/fader:1"
touch = "fader:1:touch"
target = "AU12"
filter = "none"
"""


def test_a_touch_overdub_lets_the_hand_have_the_fader_and_takes_it_back_on_release(tmp_path):
    # the finger rests on fader 1 from 0.3 s to 0.8 s and pushes it up to 0.9; the script holds AU12 at 0.3
    (tmp_path / "touch.scn").write_text("duration 1.5\npress touch:1 0.3 0.8\n"
                                        "curve fader:1 linear 0:0.3 0.35:0.3 0.6:0.9\n")
    mapping = write(tmp_path, TOUCHED.format(dir=tmp_path))
    seq = FacialSequence(fps=30)
    seq.add_au(12, 0, 44, 0.3, 0.3, "linear")
    script = tmp_path / "base.scr"
    write_script(seq, script)
    surfaces = Surfaces()
    result = overdub(script, mapping, ["AU12"], mode="touch", out=tmp_path / "out.scr", render=False,
                     listeners=[surfaces])
    held = round(0.3 * 16383)
    # the motor sets the fader on the script and lets go while it is touched; on release the
    # position is the hand's (where the fader is) for that frame, then the motor takes it back
    assert [m.pitch + 8192 for m in surfaces.received("surface")] == [held, round(0.9 * 16383), held]
    assert result.recorded["AU12"].max() > 0.8                     # the hand's move was recorded
    assert result.recorded["AU12"][-1] == pytest.approx(0.3)        # and the face is back on the script


def test_faces_overdub_moves_the_faders_and_says_how_many_messages(overdubbed, tmp_path, capsys):
    mapping, result, surfaces = overdubbed
    # the pass of the fixture: what it sent each surface is in its result, as the command prints it
    assert result.feedback_sent == {"surface": len(surfaces.received("surface"))}
    seq = FacialSequence(fps=30)
    seq.add_au(12, 0, 9, 0.0, 0.5, "linear")
    script = tmp_path / "short.scr"
    write_script(seq, script)
    out = tmp_path / "dubbed.scr"
    assert main(["overdub", str(script), str(mapping.path), "--targets", "AU4", "--headless", "--size", "32x32",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    sent = re.search(rf"{re.escape(str(out))}: surface followed the script \((\d+) messages sent\)", printed)
    # both faders were set, and fader 1 moved along AU12 (at most once a frame); the plain device is not a surface
    assert sent and 2 < int(sent.group(1)) <= 10 + 1 and "plain followed" not in printed, printed
    assert out.is_file()
