"""What a farm render renders (rig.farm.render_job) and how its frames are split, without Ray."""
from __future__ import annotations

import argparse

import pytest

from faces_base.errors import UserError
from rig.commands.farm import register
from rig.farm.chunks import split_frames
from rig.farm.manifest import RenderManifest
from rig.farm.render_job import RenderJob


def job_for(*argv):
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    return RenderJob.from_args(parser.parse_args(["farm", "render", *map(str, argv)]))


def test_a_take_folder_without_frames_plays_its_script(script_file, tmp_path):
    take = tmp_path / "take_001"
    take.mkdir()
    (take / "take.scr").write_text(script_file.read_text())
    _, from_take, frames = job_for(take, "--out", tmp_path / "o").load()
    _, from_script, script_frames = job_for(script_file, "--out", tmp_path / "o").load()
    assert list(frames) == list(script_frames) == list(range(10, 16))
    assert from_take.fps == from_script.fps


def test_a_folder_that_is_no_take_is_refused(tmp_path):
    with pytest.raises(UserError, match="not a take folder"):
        job_for(tmp_path, "--out", tmp_path / "o").load()


def test_the_fingerprint_follows_options_and_input_bytes(script_file, tmp_path):
    base = job_for(script_file, "--out", tmp_path / "a").fingerprint()
    assert job_for(script_file, "--out", tmp_path / "b", "--workers", "3", "--chunk", "2").fingerprint() == base
    assert job_for(script_file, "--out", tmp_path / "a", "--size", "64x64").fingerprint() != base
    copy = tmp_path / "edited.txt"
    copy.write_text(script_file.read_text().replace("END_TENSION 1.0", "END_TENSION 0.8"))
    assert job_for(copy, "--out", tmp_path / "a").fingerprint() != job_for(script_file, "--out", "x").fingerprint()


def test_chunks_cover_every_frame_once():
    assert split_frames(range(10, 17), 3) == [[10, 11, 12], [13, 14, 15], [16]]
    with pytest.raises(UserError):
        split_frames(range(3), 0)


def test_a_manifest_of_other_inputs_is_refused_on_resume(tmp_path):
    RenderManifest("one", {3: "abc"}).save(tmp_path)
    assert RenderManifest.load(tmp_path, "one").frames == {3: "abc"}
    with pytest.raises(UserError, match="other inputs"):
        RenderManifest.load(tmp_path, "two")
    assert not RenderManifest.load(tmp_path, "one").finished(tmp_path, [3])   # the frame file is missing


def test_a_job_from_render_arguments_is_the_commands_job(script_file, tmp_path):
    from rig.farm.render_job import render_job

    assert render_job([str(script_file), "--size", "64x64"]).options == \
        job_for(script_file, "--out", tmp_path / "o", "--size", "64x64").options


def test_a_recorded_take_plays_its_frames(tmp_path):
    from rig.takes.take import TakeRecorder

    take = tmp_path / "take_002"
    with TakeRecorder.create(take, {"fps": 25.0, "head": "default"}, ["AU12", "AU26"], ["tablet"]) as rec:
        for frame in range(3, 7):
            rec.write_frame(frame, frame / 25.0, {"AU12": frame / 10.0, "AU26": 0.2}, {"tablet": frame})
    _, source, frames = job_for(take, "--out", tmp_path / "o").load()
    assert list(frames) == [3, 4, 5, 6] and source.fps == 25.0
    assert source.state(5).intensities["AU12"] == 0.5
