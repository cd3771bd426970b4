"""The dataset card, DIR/README.md: what was rendered, with which seed, heads and versions,
and how its labels are distributed. It is made from the manifest alone, so it is the same
bytes however many workers rendered the dataset."""
from __future__ import annotations

from importlib import metadata

from rig.farm.label_stats import INTENSITY_BINS

PACKAGES = ("faces-rig", "ray", "numpy", "moderngl", "pillow")


def versions() -> dict[str, str]:
    found = {}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def dataset_card(settings: dict, stats: dict) -> str:
    n = max(1, stats["samples"])
    lines = [
        "---",
        "pretty_name: FACES synthetic faces with action-unit labels",
        "task_categories: [image-classification, image-segmentation, keypoint-detection]",
        "size_categories: [n<1K]" if n < 1000 else "size_categories: [1K<n<1M]",
        "---",
        "",
        "# FACES synthetic faces",
        "",
        f"{stats['samples']} images of {settings['size']}x{settings['size']} pixels rendered by "
        "`faces dataset` (faces-rig), each with action-unit intensities (engine 0-1 and FACS 0-5, "
        "OpenFace-style `AUxx_r` / `AUxx_c` columns, present at intensity >= 2), the expression "
        "played, 2D and 3D landmarks with visibility, head pose, gaze, camera intrinsics and "
        "extrinsics, a part segmentation mask, depth and normals.",
        "",
        "## How it was made",
        "",
        "| setting | value |",
        "|---|---|",
    ]
    for key in sorted(settings):
        lines.append(f"| {key} | `{settings[key]}` |")
    lines += ["", "## Versions", "", "| package | version |", "|---|---|"]
    lines += [f"| {name} | {version} |" for name, version in versions().items()]
    lines += ["", "## Heads", "", "| head | samples |", "|---|---|"]
    lines += [f"| {name} | {count} |" for name, count in sorted(stats["heads"].items())]
    lines += ["", "## Expressions", "", "| expression | samples | share |", "|---|---|---|"]
    lines += [f"| {name} | {count} | {count / n:.1%} |" for name, count in sorted(stats["expressions"].items())]
    header = " | ".join(f"{b}-{b + 1}" for b in range(INTENSITY_BINS))
    lines += ["", "## Action units", "",
              "Present: the share of samples with the AU at FACS intensity >= 2. The other columns "
              "count the samples with the AU active, by intensity on the 0-5 scale.", "",
              f"| AU | present | {header} |", "|---|---|" + "---|" * INTENSITY_BINS]
    for au in sorted(stats["intensity"]):
        bins = stats["intensity"][au]
        if not any(bins):
            continue
        lines.append(f"| {au} | {stats['present'].get(au, 0) / n:.1%} | " + " | ".join(str(b) for b in bins) + " |")
    last = max(0, settings.get("shards", 1) - 1)
    if settings["format"] == "webdataset":
        loading = ["import webdataset as wds",
                   f'dataset = wds.WebDataset("train/shard-{{000000..{last:06d}}}.tar").decode("pil")']
    elif settings["format"] == "parquet":
        loading = ["from datasets import load_dataset",
                   'dataset = load_dataset("parquet", data_dir="train")']
    else:
        loading = ["from datasets import load_dataset",
                   'dataset = load_dataset("imagefolder", data_dir="train")']
    lines += ["", "## Loading", "", "```python", *loading, "```", ""]
    return "\n".join(lines)
