"""`faces dataset --count N --out DIR --seed S`: labelled face images for training
action-unit, landmark, pose and segmentation models, rendered over Ray."""
from __future__ import annotations

import argparse
from pathlib import Path

from faces_base.errors import UserError
from rig.commands.farm import add_cluster_options

EPILOG = """\
examples:
  faces dataset --count 1000 --out faces1k/ --seed 1
  faces dataset --count 200 --out pairs/ --seed 2 --sampler combinations --aus 1,2,4,12,25
  faces dataset --count 500 --out posed/ --seed 3 --pose yaw=-40:40,pitch=-20:20 --gaze --lights jitter
  faces dataset --count 1000 --out hf/ --seed 1 --format imagefolder --size 128
  faces dataset --count 1000 --out faces1k/ --seed 1 --resume
  faces dataset --count 100000 --out big/ --seed 7 --address 10.0.0.5:6379

Sample k depends only on the seed and k: the files are the same bytes with any --workers.
DIR/README.md is the dataset card; DIR/dataset.json lists the finished shards (--resume).
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "dataset", help="render a labelled face dataset (AUs, landmarks, pose, masks) over Ray",
        description="Render N face images with their labels: action-unit intensities, the "
                    "expression, landmarks, head pose, gaze, camera, part mask, depth and normals.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, required=True, metavar="N", help="number of samples")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the dataset")
    parser.add_argument("--seed", type=int, required=True, metavar="S", help="seed of the sampler")
    parser.add_argument("--heads", default="default", metavar="LIST",
                        help="comma-separated heads: built-in ones by name (default, ...) and head files "
                             "(default: default)")
    parser.add_argument("--sampler", default="expressions", choices=("expressions", "random", "combinations"),
                        help="how action units are drawn (default expressions)")
    parser.add_argument("--aus", default=None, metavar="LIST",
                        help="action units that may move, e.g. 1,2,4,12 (default: every facial AU)")
    parser.add_argument("--pose", default=None, metavar="RANGES",
                        help="head pose ranges, e.g. yaw=-30:30,pitch=-15:15,roll=-5:5 (degrees)")
    parser.add_argument("--gaze", action="store_true", help="vary the gaze (default: looking ahead)")
    parser.add_argument("--lights", choices=("fixed", "jitter"), default="fixed",
                        help="jitter the light's direction and strength per sample")
    parser.add_argument("--size", type=int, default=256, metavar="PX", help="square image side (default 256)")
    parser.add_argument("--format", default="webdataset", choices=("webdataset", "parquet", "imagefolder"),
                        help="tar shards for webdataset, Parquet shards, or a Hugging Face imagefolder "
                             "(default webdataset)")
    parser.add_argument("--shard-size", type=int, default=100, metavar="N",
                        help="samples per shard, the unit of work and of resuming (default 100)")
    parser.add_argument("--resume", action="store_true", help="finish an interrupted dataset in DIR")
    add_cluster_options(parser)
    parser.set_defaults(func=run)


def build_job(args: argparse.Namespace):
    """The dataset job the options describe; every option is checked here, before Ray."""
    from rig.farm.dataset import DatasetJob
    from rig.farm.heads import check_heads, parse_heads
    from rig.farm.sample_render import DatasetSpec
    from rig.farm.sampler import Sampler, parse_aus, parse_pose

    aus = parse_aus(args.aus)
    pose = parse_pose(args.pose)
    paths, names = parse_heads(args.heads)
    sampler = Sampler(args.seed, args.sampler, heads=len(paths), aus=tuple(aus) if aus else None, pose=pose,
                      gaze=args.gaze, lights=args.lights == "jitter")
    job = DatasetJob(DatasetSpec(paths, names, args.size, sampler), args.count, args.format, args.shard_size)
    check_heads(paths)
    return job


def run(args: argparse.Namespace) -> int:
    from rig.farm.cluster import cluster_cpus, ray_session
    from rig.farm.dataset import make_dataset

    if args.workers is not None and args.workers <= 0:
        raise UserError(f"--workers must be at least 1, got {args.workers}")
    job = build_job(args)
    with ray_session(args.address, workers=args.workers):
        result = make_dataset(job, args.out, workers=args.workers or cluster_cpus(), resume=args.resume)
    print(f"wrote {result.samples} samples in {result.shards} shards to {args.out}/ "
          f"({result.rendered} rendered now); card: {args.out / 'README.md'}")
    return 0
