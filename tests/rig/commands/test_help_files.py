"""Every shipped file a command's --help names exists: a user copies the examples."""
from __future__ import annotations

import argparse
import re

from repo import ROOT
from rig.cli import build_parser

SHIPPED = re.compile(r"\b((?:configs|sim/scenarios)/[\w./-]*\w\.(?:toml|dbc|scn|facets))")


def every_parser(parser: argparse.ArgumentParser, name: str = "faces"):
    """`parser` and all its subcommands' parsers, with their command lines."""
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, child in action.choices.items():
                yield from every_parser(child, f"{name} {sub}")


def test_every_help_names_only_shipped_files_that_exist():
    named = {}
    for command, parser in every_parser(build_parser()):
        for path in SHIPPED.findall(parser.format_help()):
            named.setdefault(path, command)
    missing = {path: command for path, command in named.items() if not (ROOT / path).is_file()}
    assert not missing, f"--help names files that do not exist: {missing}"
    assert "configs/midi_faders.toml" in named        # the examples do name shipped files
