"""The live rig end to end: simulated devices through their real transports into the loop,
a recorded take, its script, raw-log replay, a pulled cable, the demo and the HUD."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from devices.rawlog import read_raw_log
from repo import ROOT
from rig.show.performance import PerformOptions, perform

PYTHON = sys.executable
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
ENV.pop("DISPLAY", None)
ENV.pop("WAYLAND_DISPLAY", None)

FOUR_DEVICES = """\
[mapping]
name = "four simulated devices"
rest_seconds = 0.3

[devices]
puck = "sim+summa://?scenario={dir}/puck.scn"
faders = "sim+midi://?scenario={dir}/faders.scn&profile=generic"
box = "sim+can://?scenario={dir}/box.scn"
spacenav = "sim+hid://?scenario={dir}/head.scn&profile=spacenavigator"

[[control]]
input = "puck/x"
target = "gaze.x"
output = [-0.6, 0.6]

[[control]]
input = "faders/cc:1:1"
target = "AU12"
takeover = "jump"

[[control]]
input = "box/slider:1"
target = "AU26"
takeover = "jump"

[[control]]
input = "spacenav/axis:ry"
bipolar = ["AU52", "AU51"]
range = [-1.0, 1.0]

[[button]]
input = "faders/note:1:36"
action = "marker"
"""

SCENARIOS = {
    "puck.scn": "duration 1.6\ncurve x smooth 0:0.5 0.8:0.2 1.6:0.8\n",
    "faders.scn": "duration 1.6\ncurve slider:1 smooth 0:0 0.8:1 1.6:0.3\npress button:1 0.5 0.7\n",
    "box.scn": "duration 1.6\ncurve slider:1 smooth 0:0 0.6:0 1.2:0.7 1.6:0.7\n",
    "head.scn": "duration 1.6\ncurve axis:ry smooth 0:0 0.8:0.6 1.6:-0.4\n",
}


def write_rig(folder: Path, scenarios: dict[str, str] = SCENARIOS, text: str = FOUR_DEVICES) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, body in scenarios.items():
        (folder / name).write_text(body)
    mapping = folder / "rig.toml"
    mapping.write_text(text.format(dir=folder))
    return mapping


@pytest.fixture(scope="module")
def four_device_take(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rig")
    mapping = write_rig(folder)
    take_dir = folder / "take"
    # the generated head: this exercises the devices and the take, not the face
    result = perform(mapping, PerformOptions(headless=True, record=take_dir, size=(96, 96), status=False,
                                             head="default"))
    return result, take_dir


def test_four_simulators_into_a_take_and_its_script(four_device_take):
    from rig.takes.fitting import playback_error
    from faces_core.animate.script import read_facial_script
    from rig.takes.take import read_take

    result, take_dir = four_device_take
    take = read_take(take_dir)
    assert set(take.devices) == {"puck", "faders", "box", "spacenav"}
    for device in take.devices:
        assert take.consumed[device][-1] > 5, device     # every transport delivered
        assert (take_dir / f"{device}.raw").is_file()
    assert take.frames[-1] >= 60 and len(take.frames) >= 20   # about 1.6 s at 60 fps (a loaded machine misses some)
    assert np.all(np.diff(take.times) > 0)
    for target in ("AU12", "AU26", "gaze.x", "AU52", "AU51"):
        assert np.ptp(take.track(target)) > 0.05, target
    assert take.track("AU12").max() > 0.8
    assert any(m.kind == "marker" for m in take.marks)   # the pad dropped a marker
    assert result.script == take_dir / "take.scr"
    script = read_facial_script(result.script)
    assert playback_error(script, take) <= 0.01 + 1e-9
    assert result.video is not None and result.video.stat().st_size > 0
    import imageio.v2 as imageio
    with imageio.get_reader(result.video) as video:      # a slot without a frame shows the one before
        assert video.count_frames() == take.frames[-1] - take.frames[0] + 1
    assert result.storyboard is not None and result.storyboard.is_file()
    assert result.stats.frames == len(take.frames)
    assert result.summary["latency"]["p50_ms"] is not None


def test_raw_log_replay_is_exact_and_mismatches_are_found(four_device_take, tmp_path):
    import shutil

    from rig.takes.replay import describe, replay_take

    _, take_dir = four_device_take
    replay = replay_take(take_dir)
    assert replay.exact, describe(replay)
    assert sum(replay.events.values()) > 50
    # a value changed in frames.tsv is found, frame and target named
    copy = tmp_path / "changed"
    shutil.copytree(take_dir, copy)
    lines = (copy / "frames.tsv").read_text().splitlines()
    header = lines[0].split("\t")
    fields = lines[20].split("\t")
    column = header.index("AU12")
    fields[column] = repr(float(fields[column]) + 0.125)
    lines[20] = "\t".join(fields)
    (copy / "frames.tsv").write_text("\n".join(lines) + "\n")
    changed = replay_take(copy)
    assert not changed.exact
    assert changed.mismatch_count == 1
    assert changed.mismatches[0].target == "AU12" and changed.mismatches[0].frame == int(fields[0])
    assert "AU12" in describe(changed)


def test_a_cable_pulled_mid_take(tmp_path):
    from rig.takes.replay import replay_take
    from rig.takes.take import read_take

    text = """\
[mapping]
name = "tablet only"
rest_seconds = 0.2

[devices]
puck = "sim+summa://?scenario={dir}/puck.scn"

[[control]]
input = "puck/x"
target = "AU12"
filter = "none"
"""
    # out for a second and played on for 1.6 s after: a loaded machine may be slow to notice
    # the cable and to reopen the port and run the tablet's handshake, and the take ends with
    # the scenario
    scenario = {"puck.scn": "duration 3.4\ncurve x linear 0:0.8 3.4:0.8\nfault unplug 0.8 1.8\n"}
    mapping = write_rig(tmp_path, scenario, text)
    take_dir = tmp_path / "take"
    result = perform(mapping, PerformOptions(headless=True, record=take_dir, size=(64, 64), status=False,
                                             storyboard=False, script=False))
    take = read_take(take_dir)
    gaps = [m for m in take.marks if m.kind in ("gap-start", "gap-end")]
    assert [m.kind for m in gaps][:2] == ["gap-start", "gap-end"], take.marks
    assert gaps[0].detail == "puck"
    lost, back = gaps[0].time, gaps[1].time
    assert back > lost
    au12 = take.track("AU12")
    before = au12[take.times < lost - 0.05]
    assert before[-1] == pytest.approx(0.8, abs=0.02)
    # held, then eased back to rest while the cable is out
    during = au12[(take.times > lost + 0.25) & (take.times < back)]
    assert len(during) and during.max() < 0.05
    # it came back by itself and drives again
    after = au12[take.times > back + 0.2]
    assert len(after) and after[-1] == pytest.approx(0.8, abs=0.02)
    assert result.stats.frames == len(take.frames)
    assert replay_take(take_dir).exact


def test_perform_record_killed_mid_take_leaves_a_readable_take(tmp_path):
    from rig.takes.take import read_take

    text = FOUR_DEVICES
    scenarios = {name: body.replace("duration 1.6", "duration 30") for name, body in SCENARIOS.items()}
    mapping = write_rig(tmp_path, scenarios, text)
    take_dir = tmp_path / "take"
    child = subprocess.Popen([PYTHON, "-m", "rig", "perform", str(mapping), "--record", str(take_dir),
                              "--headless", "--size", "64x64", "--duration", "30"],
                             env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        frames = take_dir / "frames.tsv"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if frames.is_file() and frames.read_text().count("\n") > 40:
                break
            time.sleep(0.05)
        else:
            pytest.fail("the recorder never wrote 40 frames")
        time.sleep(0.3)
        child.send_signal(signal.SIGKILL)
        child.wait(10)
        dead_at = time.monotonic()
    finally:
        if child.poll() is None:
            child.kill()
    take = read_take(take_dir)
    last = take.t0 + float(take.times[-1])
    # the box's raw log, written line by line as its frames arrive (300 a second), says how far
    # the killed rig had got, even when a loaded machine held the rig back before the kill:
    # frames written as they go end with it, frames kept in a buffer would end well before it
    box = read_raw_log(take_dir / "box.raw")
    heard = box.records[-1][0]
    assert heard - last <= 0.1, f"the take ends {heard - last:.3f} s before the box's last frame"
    assert heard <= dead_at
    out = subprocess.run([PYTHON, "-m", "rig", "take", "script", str(take_dir), "--out", str(tmp_path / "k.scr")],
                         env=ENV, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "k.scr").is_file()


def test_perform_with_no_arguments_runs_the_demo_into_new_take_folders(tmp_path):
    from rig.takes.fitting import key_count, moved_tracks, playback_error
    from faces_core.animate.script import read_facial_script
    from rig.takes.take import read_take

    first = subprocess.run([PYTHON, "-m", "rig", "perform", "--duration", "5", "--size", "96x96"],
                           cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=180)
    assert first.returncode == 0, first.stderr
    take_dir = tmp_path / "faces-take-1"
    for name in ("take.toml", "frames.tsv", "take.scr", "take.mp4", "storyboard.png", "puck.raw", "box.raw"):
        assert (take_dir / name).is_file(), name
    assert str(take_dir / "take.scr") in first.stdout and "latency" in first.stdout
    take = read_take(take_dir)
    script = read_facial_script(take_dir / "take.scr")
    assert playback_error(script, take) <= 0.01 + 1e-9
    moved = moved_tracks(take)
    assert moved >= 4
    assert len(take.frames) * moved >= 10 * key_count(script)
    second = subprocess.run([PYTHON, "-m", "rig", "perform", "--duration", "1", "--size", "64x64"],
                            cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=180)
    assert second.returncode == 0, second.stderr
    assert (tmp_path / "faces-take-2" / "frames.tsv").is_file()
    assert (take_dir / "frames.tsv").read_text() == (tmp_path / "faces-take-1" / "frames.tsv").read_text()


def test_a_device_that_cannot_be_opened(tmp_path):
    text = """\
[mapping]
name = "missing scenario"

[devices]
faders = "sim+midi://?scenario={dir}/nowhere.scn&profile=generic"
box = "sim+can://?scenario={dir}/box.scn"

[[control]]
input = "faders/cc:1:1"
target = "AU12"

[[control]]
input = "box/slider:1"
target = "AU26"
"""
    mapping = write_rig(tmp_path, {"box.scn": SCENARIOS["box.scn"].replace("1.6", "0.5")}, text)
    out = subprocess.run([PYTHON, "-m", "rig", "perform", str(mapping), "--headless", "--duration", "0.5",
                          "--size", "32x32"], env=ENV, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert "faders" in out.stderr and "cannot be opened" in out.stderr and "Traceback" not in out.stderr
    recorded = subprocess.run([PYTHON, "-m", "rig", "perform", str(mapping), "--headless", "--duration", "0.5",
                               "--size", "32x32", "--record", str(tmp_path / "take")],
                              env=ENV, capture_output=True, text=True, timeout=120)
    assert recorded.returncode == 2 and "cannot be opened" in recorded.stderr
    assert not (tmp_path / "take").exists()        # no empty take left behind
    kept = subprocess.run([PYTHON, "-m", "rig", "perform", str(mapping), "--headless", "--duration", "0.5",
                           "--size", "32x32", "--keep-going", "--video", str(tmp_path / "v.mp4")],
                          env=ENV, capture_output=True, text=True, timeout=120)
    assert kept.returncode == 0, kept.stderr
    assert "going on without it" in kept.stderr
    assert (tmp_path / "v.mp4").is_file()


def test_list_targets():
    from rig.mapping.targets import list_targets

    out = subprocess.run([PYTHON, "-m", "rig", "perform", "--list-targets"], env=ENV, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0
    listed, _, unmapped = out.stdout.partition("# unmapped ARKit channels")
    assert listed.split() == list_targets()
    assert unmapped.split()[-5:] == ["mouthLeft", "mouthRight", "tongueOut", "leftEyeRoll", "rightEyeRoll"]


def test_hud_drawn_on_a_frame():
    from rig.show.hud import HudState, active_targets, draw_hud, hud_lines

    image = np.zeros((160, 200, 3), dtype=np.uint8)
    state = HudState(values={"AU12": 0.8, "AU26": 0.0, "gaze.x": -0.5}, rests={"AU12": 0.0, "AU26": 0.0,
                                                                                 "gaze.x": 0.0},
                     fps=59.8, frame_ms=9.5, latency_p50_ms=11.0, latency_p99_ms=20.5,
                     devices=[("puck", True, 0), ("box", False, 3)], recording=True, take_name="t1", elapsed=2.5)
    assert active_targets(state.values, state.rests) == ["AU12", "gaze.x"]
    drawn = draw_hud(image, state)
    assert drawn.shape == image.shape and image.max() == 0      # the frame itself is left alone
    lines = hud_lines(state)
    assert "59.8 fps" in lines[0] and "p99 20.5" in lines[0]
    assert "box:LOST drop 3" in lines[1] and lines[2].startswith("REC t1 2.5s")
    red = (drawn[..., 0] > 180) & (drawn[..., 1] < 80)
    assert red.any()                                              # REC and the lost device in red
    meters = drawn[120:, 60:, 2] > 180                           # the meters' blue bars, bottom left
    assert meters.any()
    quiet = draw_hud(image, HudState(values={"AU12": 0.0}, rests={"AU12": 0.0}, fps=60, frame_ms=1,
                                     latency_p50_ms=None, latency_p99_ms=None, devices=[], recording=False))
    assert not ((quiet[..., 0] > 180) & (quiet[..., 1] < 80)).any()


def test_learn_through_perform_writes_the_moved_control(tmp_path):
    from rig.mapping.state import load_mapping

    text = """\
# my faders
[mapping]
name = "learn"

[devices]
faders = "sim+midi://?scenario={dir}/learn.scn&profile=generic"

[[control]]
input = "faders/cc:1:1"
target = "AU12"
"""
    mapping = write_rig(tmp_path, {"learn.scn": "duration 1.0\ncurve slider:3 linear 0:0 0.3:0 0.8:1\n"}, text)
    out = subprocess.run([PYTHON, "-m", "rig", "perform", str(mapping), "--learn", "AU6", "--timeout", "20"],
                         env=ENV, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "faders/cc:1:3" in out.stdout
    learnt = load_mapping(mapping)
    assert [(c.device, c.control, c.targets) for c in learnt.controls][-1] == ("faders", "cc:1:3", ("AU6",))
    assert mapping.read_text().startswith("# my faders")


def test_headless_perform_without_a_take_writes_a_video(tmp_path):
    mapping = write_rig(tmp_path, {"box.scn": "duration 0.6\ncurve slider:1 linear 0:0 0.6:1\n"}, """\
[mapping]
name = "box"

[devices]
box = "sim+can://?scenario={dir}/box.scn"

[[control]]
input = "box/slider:1"
target = "AU26"
""")
    out = subprocess.run([PYTHON, "-m", "rig", "perform", str(mapping), "--headless", "--size", "32x32"],
                         cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "faces-perform-1.mp4").is_file()
    assert "faces-perform-1.mp4" in out.stdout
    assert "box:ok" in out.stderr          # the status line


def test_loop_figures_are_kept_in_constant_memory():
    from rig.show.loop import Histogram

    rng = np.random.default_rng(3)
    values = rng.gamma(2.0, 4.0, 5000)
    h = Histogram()
    for v in values:
        h.add(float(v))
    before = h.counts.nbytes
    for q in (50, 95, 99):
        assert h.percentile(q) == pytest.approx(np.percentile(values, q), abs=0.1)
    h.add(5000.0)                                   # beyond the last bin: the maximum
    assert h.percentile(100) == 5000.0 and h.counts.nbytes == before
    assert Histogram().percentile(50) is None


def test_ctrl_c_stops_cleanly_and_keeps_the_take(tmp_path):
    from rig.takes.take import read_take

    scenarios = {name: body.replace("duration 1.6", "duration 30") for name, body in SCENARIOS.items()}
    mapping = write_rig(tmp_path, scenarios)
    take_dir = tmp_path / "take"
    child = subprocess.Popen([PYTHON, "-m", "rig", "perform", str(mapping), "--record", str(take_dir),
                              "--headless", "--size", "48x48", "--duration", "30"],
                             env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        frames = take_dir / "frames.tsv"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (frames.is_file() and frames.read_text().count("\n") > 30):
            time.sleep(0.05)
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=120)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == 0, err
    assert "take.scr" in out
    take = read_take(take_dir)
    assert take.marks[-1].kind == "record-stop"
    assert (take_dir / "take.scr").is_file() and (take_dir / "take.mp4").is_file()
    assert take.duration < 20


def test_the_window_shows_frames_and_closing_it_stops(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    pygame = pytest.importorskip("pygame")
    from rig.show.loop import FrameReport
    from rig.show.output import Hud, Window, choose_outputs

    class Loop:          # what the HUD reads of a running loop, and the window's stop
        fps = 60.0
        status = {}
        stopped = False

        class stats:
            frames = 10
            recent_latency_ms = [5.0, 7.0]

        def stop(self):
            self.stopped = True

    outputs = choose_outputs(headless=False, size=(64, 48), fps=60.0, video=None)
    assert [type(o) for o in outputs] == [Hud, Window]
    hud, window = outputs
    loop = Loop()
    try:
        report = FrameReport(frame=3, time=0.05, values={"AU12": 0.5}, engine_ms=1.0, render_ms=2.0, frame_ms=3.0,
                             latency_ms=5.0, device_latency_ms={}, missed=0)
        image = np.full((48, 64, 3), 40, dtype=np.uint8)
        for listener in outputs:
            listener.frame_made(report, image, loop)
        assert not window.closed and not loop.stopped
        shown = pygame.surfarray.array3d(window.screen).swapaxes(0, 1)
        assert shown.shape == (48, 64, 3) and shown.max() > 40          # the frame and its HUD
        pygame.event.post(pygame.event.Event(pygame.QUIT))
        for listener in outputs:
            listener.frame_made(report, image, loop)
        assert window.closed and loop.stopped                           # closing it stops the show
    finally:
        window.stopped(loop)
