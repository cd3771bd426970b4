"""Mapping: reading a mapping file per 1,000 controls, at 1,000 and at 8,000, beside reading its TOML.

A generated mapping of N [[control]] entries on a MIDI surface (every entry with a range,
an output and a curve, so every check runs) is read by `rig.mapping.file.parse_mapping`
from its text and tables. The figure is seconds per 1,000 controls at each size; their
ratio (8k over 1k) is the growth: 1 when reading is linear in the controls, 8 if it
were quadratic. The baseline is tomllib reading the same text, which every load does
first, so `ratio_to_toml` says what checking costs over merely reading the TOML.
"""
from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

from rig.benchmarks.report import time_per_call

SIZES = (1000, 8000)


def register(parser: argparse.ArgumentParser) -> None:
    parser.description = __doc__.split("\n\n")[0]
    parser.epilog = "examples:\n  faces bench mapping\n  faces bench mapping --min-time 1 --json"
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--min-time", type=float, default=0.5,
                        help="seconds to spend timing each size (default 0.5)")


def mapping_text(controls: int) -> str:
    """A mapping of `controls` entries on one generic MIDI surface's 16 x 128 controllers."""
    rows = ['[mapping]\nname = "benchmark"\n[devices]\nbox = "midi://bench?profile=generic"\n']
    for i in range(controls):
        rows.append(f'[[control]]\ninput = "box/cc:{1 + i // 128 % 16}:{i % 128}"\ntarget = "AU12"\n'
                    f'range = [0.0, 1.0]\noutput = [0.0, 0.8]\ncurve = "ease-out"\ntakeover = "jump"\n')
    return "".join(rows)


def run(args: argparse.Namespace) -> dict:
    from rig.mapping.file import parse_mapping

    figures: dict = {}
    for n in SIZES:
        text = mapping_text(n)
        data = tomllib.loads(text)
        toml_s = time_per_call(lambda text=text: tomllib.loads(text), min_time=args.min_time, min_calls=3)
        parse_s = time_per_call(lambda text=text, data=data: parse_mapping(Path("bench.toml"), text, data),
                                min_time=args.min_time, min_calls=3)
        figures[f"controls_{n}"] = {"parse_s_per_1000": parse_s * 1000 / n,
                                    "baseline_toml_s_per_1000": toml_s * 1000 / n,
                                    "ratio_to_toml": parse_s / toml_s}
    small, large = (figures[f"controls_{n}"]["parse_s_per_1000"] for n in SIZES)
    figures["growth_8k_over_1k"] = large / small
    return figures
