"""`faces farm render` on a two-node local Ray cluster: the frames are those `faces
render` writes, a resumed run renders only what is missing, and a worker killed mid-run
loses and duplicates no frame."""
from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest
from PIL import Image

from rig.cli import main

FRAMES = "10:13"           # 4 frames
SIZE = "64x64"


@pytest.fixture(scope="module")
def reference(script_file, tmp_path_factory):
    """The frames as `faces render` writes them."""
    out = tmp_path_factory.mktemp("reference")
    assert main(["render", str(script_file), "--out", str(out), "--frames", FRAMES, "--size", SIZE]) == 0
    return out


def pixels(path):
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


def same_frames(folder, reference):
    names = sorted(p.name for p in reference.glob("frame_*.png"))
    assert sorted(p.name for p in folder.glob("frame_*.png")) == names
    for name in names:
        assert np.array_equal(pixels(folder / name), pixels(reference / name)), name


def test_farm_frames_are_pixel_identical_to_faces_render(ray_cluster, script_file, reference, tmp_path, capsys):
    out = tmp_path / "farm"
    assert main(["farm", "render", str(script_file), "--out", str(out), "--frames", FRAMES,
                 "--size", SIZE, "--chunk", "2", "--workers", "2"]) == 0
    same_frames(out, reference)
    manifest = json.loads((out / "farm.json").read_text())
    assert sorted(int(t) for t in manifest["frames"]) == list(range(10, 14))
    import imageio.v3 as iio

    assert iio.imread(out / "video.mp4").shape[0] == 4
    assert not list(out.glob(".*.tmp"))
    assert "wrote 4 frames (10..13)" in capsys.readouterr().out


def test_resume_renders_only_the_missing_chunk(ray_cluster, script_file, reference, tmp_path):
    from rig.farm.render_farm import render_on_farm
    from rig.farm.render_job import RenderJob
    from rig.commands.farm import register
    import argparse

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["farm", "render", str(script_file), "--out", str(tmp_path), "--frames", FRAMES,
                              "--size", SIZE])
    job = RenderJob.from_args(args)
    first = render_on_farm(job, tmp_path, chunk=2, workers=1, progress=False)
    assert first.rendered == 4
    (tmp_path / "frame_0013.png").unlink()
    again = render_on_farm(job, tmp_path, chunk=2, workers=1, resume=True, progress=False)
    assert again.rendered == 2                 # frames 12 and 13 only
    same_frames(tmp_path, reference)
    nothing = render_on_farm(job, tmp_path, chunk=2, workers=1, resume=True, progress=False)
    assert nothing.rendered == 0


def test_a_killed_worker_loses_and_duplicates_no_frame(ray_cluster, script_file, reference, tmp_path):
    import argparse

    import ray

    from rig.commands.farm import register
    from rig.farm.render_farm import render_on_farm
    from rig.farm.render_job import RenderJob

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["farm", "render", str(script_file), "--out", str(tmp_path), "--frames", FRAMES,
                              "--size", SIZE])
    killed = []

    def kill_one(actors, done):
        if done == 1:
            pid = ray.get(actors[0].pid.remote())
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    result = render_on_farm(RenderJob.from_args(args), tmp_path, chunk=1, workers=2, progress=False,
                            on_chunk=kill_one)
    assert killed
    assert result.rendered == 4
    same_frames(tmp_path, reference)
    manifest = json.loads((tmp_path / "farm.json").read_text())
    assert sorted(int(t) for t in manifest["frames"]) == list(range(10, 14))


def test_a_node_that_dies_loses_no_frame(ray_cluster, script_file, reference, tmp_path):
    import argparse

    from rig.commands.farm import register
    from rig.farm.render_farm import render_on_farm
    from rig.farm.render_job import RenderJob

    node = ray_cluster.add_node(num_cpus=1)
    ray_cluster.wait_for_nodes()
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["farm", "render", str(script_file), "--out", str(tmp_path), "--frames", FRAMES,
                              "--size", SIZE])
    removed = []

    def remove_node(actors, done):
        if done == 1:
            ray_cluster.remove_node(node, allow_graceful=False)
            removed.append(node)

    result = render_on_farm(RenderJob.from_args(args), tmp_path, chunk=1, workers=3, progress=False,
                            on_chunk=remove_node)
    assert removed and result.rendered == 4
    same_frames(tmp_path, reference)
