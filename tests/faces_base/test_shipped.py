"""Shipped data files are found through importlib.resources, and a path the docs give
relative to the repository (configs/..., sim/scenarios/...) is found from any folder."""
from __future__ import annotations

from importlib import resources
from pathlib import Path

import pytest

from faces_base.shipped import is_shipped_name, local_or_shipped, shipped_path


def test_shipped_paths_are_the_packages_files():
    demo = shipped_path("configs/demo.toml")
    assert demo.is_file() and demo == Path(str(resources.files("configs").joinpath("demo.toml")))
    assert shipped_path("configs/studio/page.toml").is_file()
    assert shipped_path("sim/scenarios/demo_puck.scn").is_file()
    assert shipped_path("faces_core/data").is_dir()
    assert not shipped_path("configs/no_such.toml").exists()      # a path, whether or not it ships


def test_only_paths_inside_the_shipped_packages_are_shipped_names():
    assert is_shipped_name("configs/demo.toml") and is_shipped_name("sim/scenarios/brows.scn")
    for name in ("demo.toml", "configs", "tests/repo.py", "numpy/__init__.py"):
        assert not is_shipped_name(name)
        with pytest.raises(ValueError, match="not a path inside a shipped package"):
            shipped_path(name)


def test_a_relative_shipped_name_is_found_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert local_or_shipped("configs/sliderbox.dbc") == shipped_path("configs/sliderbox.dbc")
    assert local_or_shipped("sim/scenarios/brows.scn") == shipped_path("sim/scenarios/brows.scn")
    # what is not shipped comes back as given, for the caller's own 'not found'
    assert local_or_shipped("configs/no_such.toml") == Path("configs/no_such.toml")
    assert local_or_shipped("mine.toml") == Path("mine.toml")
    assert local_or_shipped(tmp_path / "configs" / "demo.toml") == tmp_path / "configs" / "demo.toml"


def test_a_file_of_ones_own_comes_first(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "demo.toml").write_text("[mapping]\n")
    assert local_or_shipped("configs/demo.toml") == Path("configs/demo.toml")


def test_a_shipped_package_missing_from_the_install_is_one_clear_error(monkeypatch):
    """An install made before configs/ became a package (an old editable install)."""
    from faces_base.errors import UserError

    def not_installed(package):
        raise ModuleNotFoundError(f"No module named {package!r}")

    monkeypatch.setattr(resources, "files", not_installed)
    with pytest.raises(UserError, match=r"^configs/demo.toml: the package 'configs' that ships it is not "
                                        r"installed; reinstall faces-rig"):
        shipped_path("configs/demo.toml")
