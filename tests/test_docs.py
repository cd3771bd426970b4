"""The documentation's examples still work: the README and every page under docs/.

Per page, as a reader would type them: every Python example runs in order in one namespace
(unless it needs a file or a device of the reader's own, when it stops saying so), every
import line imports, and every `faces ...` command of a console block parses with the
`faces` command's own parser, so a renamed command or option fails here. Every file path and
module named in backticks exists, and the control-name tables are checked against the
profiles they describe."""
from __future__ import annotations

import re
import shlex
import textwrap
from pathlib import Path

import pytest
from repo import ROOT

from faces_base.errors import UserError

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
FENCE = re.compile(r"^( *)```(\w*)[^\n]*\n(.*?)^\1```", re.M | re.S)
IMPORT = re.compile(r"^\s*(from [\w.]+ import [\w, ()]+|import [\w., ]+)")
INLINE_IMPORT = re.compile(r"`(from [\w.]+ import [\w, ]+)`")


def name(page: Path) -> str:
    return page.relative_to(ROOT).as_posix()


def blocks(page: Path, language: str) -> list[str]:
    text = page.read_text(encoding="utf-8")
    return [textwrap.dedent(body) for indent, lang, body in FENCE.findall(text) if lang == language]


def commands(page: Path) -> list[str]:
    """The `faces ...` lines of a page's console blocks."""
    return [line.strip() for block in blocks(page, "console") for line in block.splitlines()
            if line.strip().startswith("faces ")]


PYTHON_PAGES = [p for p in PAGES if blocks(p, "python")]
CONSOLE_PAGES = [p for p in PAGES if commands(p)]
IMPORT_LINES = sorted({m.group(1).strip() for page in PAGES for block in blocks(page, "python")
                       for line in block.splitlines() if (m := IMPORT.match(line))}
                      | {m for page in PAGES for m in INLINE_IMPORT.findall(page.read_text(encoding="utf-8"))})


def test_the_pages_have_examples():
    assert name(PAGES[0]) == "README.md" and len(PAGES) >= 25
    assert len(PYTHON_PAGES) >= 12 and sum(len(blocks(p, "python")) for p in PAGES) >= 15
    assert len(CONSOLE_PAGES) >= 18


@pytest.mark.parametrize("line", IMPORT_LINES)
def test_every_import_line_imports(line):
    exec(line, {})


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize("page", PYTHON_PAGES, ids=name)
def test_every_example_runs_unless_it_needs_a_file_or_device(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for folder in ("configs", "sim"):
        (tmp_path / folder).symlink_to(ROOT / folder)
    namespace: dict = {"t": 1.0}   # the time an example's blink is asked for
    for block in blocks(page, "python"):
        try:
            exec(compile(block, name(page), "exec"), namespace)
        except UserError as exc:   # a take, a script or a serial port of the reader's own
            assert re.search(r"not found|does not exist|no such", str(exc), re.I), (name(page), block, exc)


@pytest.fixture(scope="module")
def faces_parser():
    from rig.cli import build_parser
    return build_parser()


@pytest.mark.parametrize("page", CONSOLE_PAGES, ids=name)
def test_every_command_parses(page, faces_parser, capsys):
    wrong = []
    for line in commands(page):
        try:
            faces_parser.parse_args(shlex.split(line, comments=True)[1:])
        except SystemExit:
            wrong.append(f"{line}\n    {capsys.readouterr().err.strip().splitlines()[-1]}")
    assert not wrong, f"{name(page)}: commands the faces parser refuses:\n" + "\n".join(wrong)


def test_the_readme_is_a_front_page_whose_links_resolve():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 250
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    assert len(targets) >= 30
    missing = [t for t in targets if "://" not in t and not (ROOT / t).exists()]
    assert not missing, missing


PATH = re.compile(r"^(faces_base|faces_core|devices|sim|rig|tests|configs|docs)/[\w./*-]*$")
DOTTED = re.compile(r"^(faces_base|faces_core|devices|sim|rig)(\.\w+)+")


def named_in_error(word: str) -> str | None:
    """Why a `path/to/file` or `package.module.name` in backticks does not exist, or None."""
    path = word.split("?")[0]
    if PATH.match(path):
        found = list(ROOT.glob(path)) if "*" in path else (ROOT / path).exists()
        return None if found else "no such file or folder"
    if not DOTTED.match(word):
        return None
    parts = DOTTED.match(word).group(0).split(".")
    for k in range(len(parts), 0, -1):
        base = ROOT.joinpath(*parts[:k])
        source = base.with_suffix(".py") if base.with_suffix(".py").is_file() else base / "__init__.py"
        if source.is_file():
            rest = parts[k:]
            if rest and not re.search(rf"\b{rest[0]}\b", source.read_text(encoding="utf-8")):
                return f"{'.'.join(parts[:k])} has no {rest[0]}"
            return None
    return "no such module"


@pytest.mark.parametrize("page", PAGES, ids=name)
def test_every_path_and_module_named_exists(page):
    words = set(re.findall(r"`([^`\s]+)`", page.read_text(encoding="utf-8")))
    wrong = {w: why for w in sorted(words) if (why := named_in_error(w))}
    assert not wrong, f"{name(page)} names what is not there: {wrong}"


# -- the control names page ----------------------------------------------------------------
CONTROL_NAMES = (ROOT / "docs" / "control-names.md").read_text(encoding="utf-8")


def table_after(heading: str) -> list[list[str]]:
    """The first table under a heading, as rows of cells without their backticks."""
    section = CONTROL_NAMES.split(heading, 1)[1]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    table = []
    for line in rows[2:]:
        table.append([cell.strip().replace("`", "") for cell in line.strip("|").split("|")])
        if not section.split(line, 1)[1].lstrip(" ").startswith("\n|"):
            break
    return [rows[0].replace("`", "").strip("|").split("|"), *table]


def expand(cell: str) -> set[str]:
    """'slider:1 … slider:8, button:1' -> every name it stands for."""
    names: set[str] = set()
    for part in cell.split(","):
        first, _, last = (p.strip() for p in part.partition("…"))
        if last:
            stem = first.rsplit(":", 1)[0]
            names |= {f"{stem}:{n}" for n in range(int(first.rsplit(":", 1)[1]), int(last.rsplit(":", 1)[1]) + 1)}
        else:
            names.add(first)
    return names


def test_the_midi_table_is_what_each_profile_sends():
    from devices.midi_profiles import load_midi_profile

    header, *rows = table_after("## MIDI surfaces")
    profiles = [h.strip() for h in header[1:]]
    assert profiles == ["generic", "cc14", "nrpn", "mackie"]
    listed = {p: {} for p in profiles}
    for control, *cells in rows:
        for profile, cell in zip(profiles, cells):
            if cell != "-":
                listed[profile][control] = cell
    for profile in profiles:
        sends = {c: m.event_control() for c, m in load_midi_profile(profile).controls.items()}
        assert listed[profile] == sends, profile
    assert listed["generic"]["button:2"] == "note:1:37"


def test_the_hid_and_can_tables_are_the_descriptors_and_the_dbc():
    from devices.can import load_dbc
    from devices.hid_descriptor import parse_report_descriptor
    from devices.hid_profiles import load_hid_profile

    _, *rows = table_after("## HID devices")
    assert {profile for profile, _ in rows} == {"spacenavigator", "sliderbox", "footswitch"}
    for profile, cell in rows:
        assert expand(cell) == set(parse_report_descriptor(load_hid_profile(profile).descriptor).controls), profile
    _, *rows = table_after("## CAN slider box")
    for dbc, cell in rows:
        assert expand(cell) == set(load_dbc(ROOT / dbc).controls)


# -- the site --------------------------------------------------------------------------------
def test_the_api_reference_is_read_from_source_not_imported():
    """griffe only reads the files (no GL context, numba or device library at build time),
    and every module the reference pages name is a file of the repository."""
    import yaml

    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    handler = next(p["mkdocstrings"] for p in config["plugins"] if isinstance(p, dict) and "mkdocstrings" in p)
    assert handler["handlers"]["python"]["options"]["allow_inspection"] is False
    modules = [m for page in (ROOT / "docs" / "api").glob("*.md")
               for m in re.findall(r"^::: ([\w.]+)", page.read_text(encoding="utf-8"), re.M)]
    assert len(modules) >= 15
    for module in modules:
        base = ROOT.joinpath(*module.split("."))
        assert base.with_suffix(".py").is_file() or (base / "__init__.py").is_file(), module
