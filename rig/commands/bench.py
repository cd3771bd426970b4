"""`faces bench NAME`: run a benchmark and print its figures beside its baseline."""
from __future__ import annotations

import argparse
import importlib
import pkgutil

from rig import benchmarks
from rig.benchmarks.report import print_report


#: modules of rig.benchmarks that the benchmarks use, not benchmarks themselves
SUPPORT_MODULES = ("report", "muscle_reference", "expression_classifier", "chromium_trace", "gl_floor")


def _names() -> list[str]:
    """Benchmark module names; a module named after a Python keyword ends in `_`
    (import_), and its benchmark is called without it (`faces bench import`)."""
    return sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__) if m.name not in SUPPORT_MODULES)


def _title(name: str) -> str:
    return name.rstrip("_")


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "bench",
        help="run a benchmark (engine, render, devices, ...) and print its figures",
        description="Run benchmarks. Each prints its figures and the ratio to a baseline run beside it.",
        epilog="examples:\n  faces bench engine\n  faces bench all --json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    bench_sub = parser.add_subparsers(dest="benchmark", metavar="NAME")
    for name in _names():
        module = importlib.import_module(f"rig.benchmarks.{name}")
        bp = bench_sub.add_parser(_title(name), help=(module.__doc__ or "").strip().splitlines()[0])
        bp.add_argument("--json", action="store_true", help="print one JSON object with the figures")
        module.register(bp)
        bp.set_defaults(func=_runner(name))
    allp = bench_sub.add_parser("all", help="run every benchmark")
    allp.add_argument("--json", action="store_true", help="print one JSON object per benchmark")
    allp.set_defaults(func=_run_all)
    parser.set_defaults(func=lambda args: parser.print_help())


def _runner(name: str):
    def run(args: argparse.Namespace) -> int:
        module = importlib.import_module(f"rig.benchmarks.{name}")
        print_report(_title(name), module.run(args), args.json)
        return 0

    return run


def _run_all(args: argparse.Namespace) -> int:
    for name in _names():
        module = importlib.import_module(f"rig.benchmarks.{name}")
        parser = argparse.ArgumentParser()
        module.register(parser)
        sub_args = parser.parse_args([])
        sub_args.json = args.json
        print_report(_title(name), module.run(sub_args), args.json)
    return 0
