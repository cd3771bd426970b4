"""The `faces` command.

Each subcommand lives in its own module under `rig.commands` and exposes
`register(subparsers)`; the module is discovered, so adding a command never
touches this file.
"""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from rig import commands
from faces_base.errors import UserError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="faces",
        description="FACES rig: muscle-based facial animation driven live by control surfaces.",
        epilog="Run 'faces COMMAND --help' for a command's options and examples.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"rig.commands.{info.name}")
        module.register(sub)
    return parser


def quiet_stdout_after_broken_pipe() -> None:
    """The reader of our output (`faces ... | head`) has gone: point stdout at /dev/null
    so the interpreter's final flush does not fail again and print a traceback."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # stdout without a file descriptor (e.g. captured)
        pass


def main(argv: list[str] | None = None) -> int:
    try:
        try:
            parser = build_parser()
        except UserError as exc:     # a command could not be set up (its shipped data is missing)
            print(f"faces: error: {exc}", file=sys.stderr)
            return 2
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 0
        try:
            return int(args.func(args) or 0)
        except UserError as exc:
            print(f"faces {args.command}: error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"faces {args.command}: interrupted", file=sys.stderr)
            return 130
    except BrokenPipeError:
        # Like other Unix tools, stop quietly and successfully when the reader has
        # had enough.
        quiet_stdout_after_broken_pipe()
        return 0


if __name__ == "__main__":
    sys.exit(main())
