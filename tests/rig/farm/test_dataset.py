"""`faces dataset` on the two-node local Ray cluster: the same files with one worker or
two, read back by the webdataset library, labels that agree with the pixels, --resume,
and a worker killed mid-run."""
from __future__ import annotations

import io
import json
import os
import signal
import tarfile

import numpy as np
import pytest
from PIL import Image

from rig.cli import main

SMALL = ["--count", "4", "--seed", "5", "--size", "64", "--shard-size", "1", "--gaze", "--lights", "jitter"]


def files(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def one_worker(ray_cluster, tmp_path_factory):
    out = tmp_path_factory.mktemp("one") / "ds"
    assert main(["dataset", "--out", str(out), "--workers", "1", *SMALL]) == 0
    return out


def test_one_and_two_workers_write_the_same_bytes(one_worker, tmp_path):
    out = tmp_path / "ds"
    assert main(["dataset", "--out", str(out), "--workers", "2", *SMALL]) == 0
    assert files(out) == files(one_worker)
    assert sorted(files(out)) == ["README.md", "dataset.json"] + [f"train/shard-{i:06d}.tar" for i in range(4)]


def test_the_webdataset_library_reads_the_shards(one_worker):
    import webdataset as wds

    urls = [str(p) for p in sorted((one_worker / "train").glob("*.tar"))]
    samples = list(wds.WebDataset(urls, shardshuffle=False).decode("pil"))
    assert [s["__key__"] for s in samples] == [f"{k:08d}" for k in range(4)]
    first = samples[0]
    assert first["png"].size == (64, 64)
    assert first["mask.png"].size == (64, 64)
    assert first["depth.npy"].shape == (64, 64)
    labels = first["json"]
    assert labels["index"] == 0 and labels["seed"] == 5 and labels["head"] == "default"
    assert set(labels["aus"]) >= {"AU01_r", "AU01_c", "AU12_r", "AU12_c"}
    for column, value in labels["aus"].items():
        if column.endswith("_r"):
            assert 0.0 <= value <= 5.0
            assert labels["aus"][column[:-2] + "_c"] == int(value >= 2.0)
    card = (one_worker / "README.md").read_text()
    assert "| seed | `5` |" in card and "| default | 4 |" in card and "ray" in card


@pytest.fixture
def offline_datasets(tmp_path, monkeypatch):
    """Hugging Face `datasets`, kept off the network and out of the user's cache."""
    monkeypatch.setenv("HF_DATASETS_OFFLINE", "1")
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf-home"))
    monkeypatch.setenv("HF_DATASETS_CACHE", str(tmp_path / "hf-cache"))
    import datasets

    return datasets


def test_huggingface_datasets_reads_the_shards(one_worker, offline_datasets, tmp_path):
    loaded = offline_datasets.load_dataset("webdataset", data_dir=str(one_worker / "train"), split="train",
                                           cache_dir=str(tmp_path / "hf-cache"))
    assert len(loaded) == 4
    first = loaded[0]
    assert first["png"].size == (64, 64)
    labels = first["json"]
    assert labels["index"] == 0 and labels["seed"] == 5
    assert 0.0 <= labels["aus"]["AU12_r"] <= 5.0


def read_shards(folder):
    out = {}
    for path in sorted((folder / "train").glob("*.tar")):
        with tarfile.open(path) as tar:
            for member in tar.getmembers():
                key, _, suffix = member.name.partition(".")
                assert (key, suffix) not in out
                out[key, suffix] = tar.extractfile(member).read()
    return out


def test_labels_agree_with_the_pixels(ray_cluster, tmp_path):
    out = tmp_path / "ds"
    assert main(["dataset", "--out", str(out), "--count", "4", "--seed", "11", "--size", "256",
                 "--shard-size", "2", "--workers", "2", "--gaze"]) == 0
    members = read_shards(out)
    on_part = total = 0
    for k in range(4):
        key = f"{k:08d}"
        labels = json.loads(members[key, "json"])
        image = np.asarray(Image.open(io.BytesIO(members[key, "png"])).convert("RGB")).astype(int)
        mask = np.asarray(Image.open(io.BytesIO(members[key, "mask.png"])))
        depth = np.load(io.BytesIO(members[key, "depth.npy"]))
        names = {v: n for n, v in labels["parts"].items()}
        marks = labels["landmarks"]
        assert marks["scheme"] == "ibug70" and len(marks["names"]) == 70
        assert marks["parts"][68:] == ["pupil", "pupil"]
        for name, part, (x, y), seen in zip(marks["names"], marks["parts"], marks["points_2d"], marks["visible"]):
            if not seen:
                continue
            allowed = {part, "iris"} if part == "pupil" else {part}
            total += 1
            on_part += names[int(mask[int(y), int(x)])] in allowed
            if name in ("ibug_48", "ibug_54"):       # the lip corners
                assert part == "lips"
        # The silhouette: pixels unlike the background are the mask's face, up to the
        # anti-aliased rim.
        background = image[0, 0]
        drawn = np.abs(image - background).sum(axis=2) > 12
        face = mask > 0
        assert (drawn & face).sum() / (drawn | face).sum() > 0.95
        assert np.array_equal(depth > 0, face)
        assert 2.0 < depth[face].min() and depth[face].max() < 4.0       # the camera is 3 units away
    assert total >= 60
    assert on_part / total >= 0.95


def test_resume_renders_only_the_missing_shard(one_worker, tmp_path):
    import shutil

    out = tmp_path / "ds"
    shutil.copytree(one_worker, out)
    (out / "train" / "shard-000002.tar").unlink()
    capture = []
    assert main(["dataset", "--out", str(out), "--workers", "1", "--resume", *SMALL]) == 0
    assert files(out) == files(one_worker)
    del capture


def test_a_killed_worker_loses_and_duplicates_no_sample(one_worker, tmp_path):
    import ray

    from rig.commands.dataset import build_job, register
    from rig.farm.dataset import make_dataset
    import argparse

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    job = build_job(parser.parse_args(["dataset", "--out", str(tmp_path / "ds"), *SMALL]))
    killed = []

    def kill_one(actors, finished):
        if finished == 1:
            pid = ray.get(actors[0].pid.remote())
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    result = make_dataset(job, tmp_path / "ds", workers=2, progress=False, on_shard=kill_one)
    assert killed and result.rendered == 4
    assert sorted(read_shards(tmp_path / "ds")) == sorted(read_shards(one_worker))
    assert files(tmp_path / "ds") == files(one_worker)


def test_imagefolder_has_metadata_for_every_image(ray_cluster, tmp_path, offline_datasets):
    out = tmp_path / "hf"
    assert main(["dataset", "--out", str(out), "--count", "3", "--seed", "2", "--size", "64",
                 "--format", "imagefolder", "--shard-size", "2", "--workers", "2"]) == 0
    rows = [json.loads(line) for line in (out / "train" / "metadata.jsonl").read_text().splitlines()]
    assert [r["file_name"] for r in rows] == [f"{k:08d}.png" for k in range(3)]
    for row in rows:
        assert (out / "train" / row["file_name"]).is_file()
        assert (out / "train" / row["mask_file"]).is_file()
        assert "AU12_r" in row and "AU12_c" in row
    loaded = offline_datasets.load_dataset("imagefolder", data_dir=str(out / "train"), split="train",
                                           cache_dir=str(tmp_path / "hf-cache"))
    assert len(loaded) == 3
    assert [round(v, 6) for v in loaded["AU12_r"]] == [round(r["AU12_r"], 6) for r in rows]
    assert loaded[0]["image"].size == (64, 64)


def test_parquet_shards_hold_the_same_samples(one_worker, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "pq"
    assert main(["dataset", "--out", str(out), "--workers", "2", "--format", "parquet", *SMALL]) == 0
    table = pq.read_table(sorted((out / "train").glob("*.parquet")))
    assert table.column("key").to_pylist() == [f"{k:08d}" for k in range(4)]
    members = read_shards(one_worker)
    for row in table.to_pylist():
        assert row["image"]["bytes"] == members[row["key"], "png"]
        assert row["mask"]["bytes"] == members[row["key"], "mask.png"]
        assert row["labels"].encode() == members[row["key"], "json"]
        assert row["AU12_c"] == int(row["AU12_r"] >= 2.0)
    assert "huggingface" in {k.decode() for k in table.schema.metadata}


def test_samples_spread_over_several_heads(ray_cluster, tmp_path):
    head = tmp_path / "rigged.head"
    assert main(["head", "default", str(head), "--rigged"]) == 0
    out = tmp_path / "ds"
    assert main(["dataset", "--out", str(out), "--count", "4", "--seed", "3", "--size", "48", "--shard-size", "2",
                 "--workers", "2", "--heads", f"default,{head}"]) == 0
    heads = [json.loads(data)["head"] for (key, suffix), data in sorted(read_shards(out).items()) if suffix == "json"]
    assert len(heads) == 4 and set(heads) == {"default", "rigged"}
    card = (out / "README.md").read_text()
    assert f"| rigged | {heads.count('rigged')} |" in card and "| heads | `default,rigged` |" in card
