"""The rig's public API: every name `rig` exports resolves, and one show runs through it."""
import importlib

import pytest

import rig
from repo import ROOT


@pytest.mark.parametrize("name", rig.__all__)
def test_every_public_name_resolves_to_its_module(name):
    value = getattr(rig, name)
    assert getattr(importlib.import_module(rig._PUBLIC[name]), name) is value


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'Shwo'"):
        rig.Shwo  # noqa: B018


def test_a_show_records_a_take_through_the_public_api(tmp_path):
    with rig.Show.open(ROOT / "configs" / "demo.toml", head="default", record=tmp_path / "take1", headless=True,
                       render=False) as show:
        show.run(max_frames=30, realtime=False, handle_signals=False)
    take = rig.read_take(tmp_path / "take1")
    assert len(take.frames) > 0 and "AU12" in take.targets
