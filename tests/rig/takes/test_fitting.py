"""A take becomes a script that replays it within the tolerance at every frame, with few keys."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core.animate.script import read_facial_script, write_script
from faces_core.animate.sequence import SPLINE
from rig.takes.fitting import fit_run, key_count, moved_tracks, playback_error, take_to_sequence
from rig.takes.take import TakeRecorder, read_take

FPS = 60


def smoothed(rng: np.random.Generator, n: int, holds: int, alpha: float) -> np.ndarray:
    """A puppeteer-like curve: random targets held a while, followed by a low-pass filter."""
    steps = np.repeat(rng.uniform(0.0, 1.0, holds), n // holds + 1)[:n]
    out = np.empty(n)
    y = 0.0
    for i, s in enumerate(steps):
        y += alpha * (s - y)
        out[i] = y
    return out


def performance(n: int = 900, seed: int = 3) -> dict[str, np.ndarray]:
    """Recorded-like tracks: steps, ramps, sines, noise-filtered curves, gaze per eye, pupil, blush."""
    rng = np.random.default_rng(seed)
    f = np.arange(n)
    tracks = {
        "AU12": np.where((f >= 50) & (f < 200), 0.8, 0.0) + np.where(f >= 600, 0.3, 0.0),
        "AU1L": np.clip((f - 100) / 150, 0, 1) * (f < 400),
        "AU2R": np.where(f > 300, 0.5 + 0.4 * np.sin(2 * np.pi * (f - 300) / 120), 0.0) * (f < 780),
        "happiness": smoothed(rng, n, 12, 0.08),
        "AU4": np.zeros(n),
        "gaze.x": 0.5 * np.sin(2 * np.pi * f / 300),
        "gaze.y": 0.2 * smoothed(rng, n, 8, 0.1) - 0.1,
        "gaze.z": np.full(n, 2.0),
        "gaze_l.x": np.where(f > 450, 0.1 * np.clip((f - 450) / 60, 0, 1), 0.0),
        "gaze_l.y": np.zeros(n), "gaze_l.z": np.zeros(n),
        "gaze_r.x": np.zeros(n), "gaze_r.y": np.zeros(n), "gaze_r.z": np.zeros(n),
        "pupil": np.where(f < 200, 0.5, 0.5 + 0.3 * np.clip((f - 200) / 200, 0, 1)),
        "blush": np.clip((f - 500) / 300, 0, 1) ** 2 * 0.6,
        "pallor": np.zeros(n),
    }
    return tracks


def record(tmp_path, tracks: dict[str, np.ndarray], name: str = "take"):
    targets = list(tracks)
    n = len(next(iter(tracks.values())))
    rec = TakeRecorder.create(tmp_path / name, {"fps": FPS, "t0": 100.0}, targets, [])
    for i in range(n):
        rec.write_frame(i, i / FPS, {t: float(tracks[t][i]) for t in targets}, {})
    rec.close()
    return read_take(tmp_path / name)


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    return record(tmp_path_factory.mktemp("fit"), performance())


@pytest.mark.parametrize("tolerance", [0.01, 0.002])
def test_script_replays_the_take_within_tolerance(take, tmp_path, tolerance):
    seq = take_to_sequence(take, tolerance)
    assert seq.fps == FPS
    assert playback_error(seq, take) <= tolerance
    path = tmp_path / "take.scr"
    write_script(seq, path)
    again = read_facial_script(path)             # the text a person edits plays the same
    assert again.fps == FPS
    assert playback_error(again, take) <= tolerance


def test_few_keys(take):
    seq = take_to_sequence(take, 0.01)
    moved = moved_tracks(take)
    # AU12, AU1L, AU2R, happiness, blush, pupil, gaze left and right (they differ after frame 450)
    assert moved == 8
    names = {(a.kind, a.name) for a in seq.actions}
    assert ("au", "AU4") not in names and ("tint", "pallor") not in names   # never moved: nothing written
    assert {("gaze", "l"), ("gaze", "r"), ("pupil", "pupil"), ("tint", "blush")} <= names
    ratio = len(take.frames) * moved / key_count(seq)
    assert ratio >= 10, f"only {ratio:.1f} frames x moved targets per key"


def test_steps_and_holds_are_exact_and_cheap():
    frames = np.arange(200)
    values = np.where((frames >= 40) & (frames < 120), 0.8, 0.0)[:, None]
    (curve,) = fit_run(frames, values, 0.01)
    assert len(curve.keys) == 6          # rest to 39, up at 40, held to 119, down at 120, rest
    for f in frames:
        assert abs(curve.value(f)[0] - values[f, 0]) <= 0.01


def test_a_sine_is_keyed_at_its_turns():
    frames = np.arange(241)
    values = (0.5 + 0.4 * np.cos(2 * np.pi * frames / 120))[:, None]
    (curve,) = fit_run(frames, values, 0.01)
    assert [f for f, _ in curve.keys] == [0, 60, 120, 180, 240]
    assert curve.law in ("accelerate-decelerate", SPLINE)
    assert max(abs(curve.value(f)[0] - values[f, 0]) for f in frames) <= 0.01


def test_each_stretch_takes_the_law_that_fits_it():
    """An ease in and out, then a slow start speeding up: two curves, each with its own law."""
    frames = np.arange(121)
    u1 = np.clip(frames / 60, 0, 1)
    u2 = np.clip((frames - 60) / 60, 0, 1)
    ease = 0.8 * (1 - np.cos(np.pi * u1)) / 2
    values = np.where(frames <= 60, ease, 0.8 - 0.7 * (1 - np.cos(u2 * np.pi / 2)))[:, None]
    curves = fit_run(frames, values, 0.01)
    assert [c.law for c in curves] == ["accelerate-decelerate", "accelerate"]
    assert sum(len(c.keys) for c in curves) <= 5
    for f in frames:
        value = next(c for c in curves if c.covers(f)).value(f)[0]
        assert abs(value - values[f, 0]) <= 0.01


def test_noise_needs_many_keys_but_stays_within_tolerance(tmp_path):
    rng = np.random.default_rng(1)
    tracks = {"AU12": rng.uniform(0, 1, 120), "pupil": rng.uniform(0, 1, 120)}
    take = record(tmp_path, tracks)
    seq = take_to_sequence(take, 0.01)
    assert playback_error(seq, take) <= 0.01


def test_a_still_take_writes_only_its_length(tmp_path):
    take = record(tmp_path, {"AU12": np.zeros(50), "gaze.x": np.zeros(50), "gaze.z": np.full(50, 2.0),
                             "pupil": np.full(50, 0.5)})
    seq = take_to_sequence(take)
    (span,) = seq.actions                     # no pallor over the take's frames: the face stays at rest
    assert (span.kind, span.name, span.start_frame, span.end_frame) == ("tint", "pallor", 0, 49)
    assert playback_error(seq, take) == 0.0
    assert len(take_to_sequence(take, whole_take=False)) == 0


def test_one_frame_take(tmp_path):
    take = record(tmp_path, {"AU12": np.array([0.7])})
    seq = take_to_sequence(take)
    assert playback_error(seq, take) <= 0.01 and len(seq) == 1


def test_missed_frames_and_a_late_start(tmp_path):
    """Frame numbers that skip (missed frames) and a first frame after the take's start keep
    their place: the script's frames are the take's, and it starts at the take's start."""
    frames = [f for f in range(100, 400) if f % 37]
    rec = TakeRecorder.create(tmp_path / "t", {"fps": 30, "t0": 0.0}, ["AU12", "pupil"], [])
    for f in frames:
        rec.write_frame(f, f / 30, {"AU12": 0.5 + 0.4 * np.sin(f / 20), "pupil": 0.5 + 0.2 * np.cos(f / 30)}, {})
    rec.close()
    take = read_take(tmp_path / "t")
    seq = take_to_sequence(take)
    assert seq.first_frame == 0 and seq.last_frame == 399
    assert min(a.start_frame for a in seq.actions if a.kind == "au") == 100
    assert playback_error(seq, take) <= 0.01


def test_a_script_keeps_the_takes_frames_and_times(tmp_path):
    """take -> script -> CSV: the script's frame f is the take's frame f, f/fps seconds into
    the take; the CSV starts at the take's start, not at the first move."""
    import csv

    from rig.cli import main

    fps = 30
    rec = TakeRecorder.create(tmp_path / "t", {"fps": fps, "t0": 0.0}, ["AU12"], [])
    first, moves, last = 12, 32, 90            # the devices opened by frame 12; the smile starts at 32
    for f in range(first, last + 1):
        rec.write_frame(f, f / fps, {"AU12": 0.8 * min(1.0, max(0.0, (f - moves) / 20))}, {})
    rec.close()
    take = read_take(tmp_path / "t")
    script = tmp_path / "take.scr"
    write_script(take_to_sequence(take), script)
    seq = read_facial_script(script)
    assert (seq.first_frame, seq.last_frame) == (0, last)
    (smile,) = [a for a in seq.actions if a.name == "AU12"]
    assert smile.start_frame == moves                    # the first key at its real frame
    assert playback_error(seq, take) <= 0.01
    out = tmp_path / "take.csv"
    assert main(["export", str(script), "--out", str(out)]) == 0
    with open(out, newline="") as fh:
        rows = [{k.strip(): v.strip() for k, v in row.items()} for row in csv.DictReader(fh)]
    assert len(rows) == last + 1                          # frame 0 (the take's start) to its last
    for f, row in enumerate(rows):                        # row f is the take's frame f, at its time
        assert float(row["timestamp"]) == pytest.approx(f / fps, abs=1e-3)
        assert float(row["AU12_r"]) == pytest.approx(5 * take.values[max(0, f - first), 0], abs=0.06)
    moved = [f for f, row in enumerate(rows) if float(row["AU12_r"]) > 0]
    assert moved[0] == moves + 1


def test_an_empty_take(tmp_path):
    TakeRecorder.create(tmp_path / "t", {"fps": 30, "t0": 0.0}, ["AU12"], []).close()
    take = read_take(tmp_path / "t")
    assert len(take.frames) == 0 and take.values.shape == (0, 1)
    assert len(take_to_sequence(take)) == 0


def test_one_eye_moving_alone_keeps_the_other_still(tmp_path):
    """Only the left eye's offset moves: the right eye needs its own (resting) track, or it
    would follow the left."""
    f = np.arange(120)
    take = record(tmp_path, {"gaze.x": np.zeros(120), "gaze.z": np.full(120, 2.0),
                             "gaze_l.x": np.where(f > 30, 0.2 * np.sin(f / 15), 0.0)})
    seq = take_to_sequence(take, whole_take=False)
    assert {a.name for a in seq.actions} == {"l", "r"}
    assert playback_error(seq, take) <= 0.01
