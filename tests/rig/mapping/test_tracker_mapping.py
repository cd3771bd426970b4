"""Face trackers through a mapping: ARKit channels to action units with the source's sides,
shared targets, calibration, and each simulator through its transport into a recorded take."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from devices.base import ControlEvent
from faces_base.errors import FileFormatError
from rig.mapping.state import MappingState, load_mapping

RIG = '''[mapping]
name = "phone"
[devices]
phone = "livelink://127.0.0.1:0"
[[tracker]]
device = "phone"
source = "{source}"
filter = "none"
{extra}
'''


def mapping(tmp_path: Path, source: str = "livelink", extra: str = ""):
    path = tmp_path / "phone.toml"
    path.write_text(RIG.format(source=source, extra=extra))
    return load_mapping(path)


def feed(state: MappingState, t: float, **values: float) -> dict[str, float]:
    for name, value in values.items():
        state.feed(ControlEvent("phone", "arkit:" + name, 0, value, t))
    return state.values(t)


def test_channels_drive_their_action_units_on_the_subjects_side(tmp_path):
    state = MappingState(mapping(tmp_path))
    out = feed(state, 1.0, mouthSmileLeft=0.8, jawOpen=0.5, browInnerUp=0.3, headYaw=-0.5, jawLeft=0.4)
    assert out["AU12L"] == pytest.approx(0.8) and out["AU12R"] == 0.0
    assert out["AU26"] == pytest.approx(0.5) and out["AU1"] == pytest.approx(0.3)
    assert out["AU52"] == pytest.approx(0.5) and out["AU51"] == 0.0        # negative yaw: the negative AU
    assert out["AU30L"] == pytest.approx(0.4)
    assert "AU45L" in out and not any(t.startswith("mouthLeft") for t in out)


def test_a_mirrored_source_swaps_the_sides(tmp_path):
    state = MappingState(mapping(tmp_path, "image"))
    out = feed(state, 1.0, mouthSmileLeft=0.8, eyeBlinkRight=1.0)
    assert out["AU12R"] == pytest.approx(0.8) and out["AU12L"] == 0.0 and out["AU45L"] == pytest.approx(1.0)


def test_channels_sharing_a_target_the_larger_leads(tmp_path):
    state = MappingState(mapping(tmp_path))
    assert feed(state, 1.0, mouthPressLeft=0.3, mouthPressRight=0.6)["AU24"] == pytest.approx(0.6)
    assert feed(state, 1.1, mouthPressLeft=0.9)["AU24"] == pytest.approx(0.9)
    assert feed(state, 1.2, mouthPressLeft=0.1)["AU24"] == pytest.approx(0.6)


def test_calibration_sets_neutral_and_maximum(tmp_path):
    extra = '[calibration.phone]\n"arkit:jawOpen" = [0.1, 0.6]\n"arkit:headYaw" = [0.1, 0.5]\n'
    state = MappingState(mapping(tmp_path, extra=extra))
    out = feed(state, 1.0, jawOpen=0.1, headYaw=0.1)
    assert out["AU26"] == 0.0 and out["AU51"] == 0.0 and out["AU52"] == 0.0     # the neutral face is rest
    out = feed(state, 1.1, jawOpen=0.35, headYaw=0.3)
    assert out["AU26"] == pytest.approx(0.5) and out["AU51"] == pytest.approx(0.5)
    assert feed(state, 1.2, jawOpen=0.9)["AU26"] == 1.0


def test_invert_and_skip(tmp_path):
    state = MappingState(mapping(tmp_path, extra='invert = ["headYaw"]\nskip = ["jawOpen"]'))
    out = feed(state, 1.0, headYaw=-0.5, jawOpen=1.0)
    assert out["AU51"] == pytest.approx(0.5) and "AU26" not in out


@pytest.mark.parametrize("extra, message", [
    ('invert = ["headYawn"]', "not an ARKit channel"),
    ('table = "nowhere.toml"', "nowhere.toml"),
    ('colour = 1', "unknown"),
])
def test_mistakes_name_the_line(tmp_path, extra, message):
    with pytest.raises(FileFormatError, match=message):
        mapping(tmp_path, extra=extra)
    with pytest.raises(FileFormatError, match="no source 'nobody'"):
        mapping(tmp_path, source="nobody")


SIMULATED = {
    "livelink": ("sim+livelink://?scenario={scn}&rate=60",
                 "curve arkit:mouthSmileLeft linear 0:0 0.8:0.9\ncurve arkit:jawOpen linear 0:0 0.8:0.6\n",
                 '[[tracker]]\ndevice = "face"\nsource = "livelink"\nfilter = "none"\n'),
    "vmc": ("sim+osc://?scenario={scn}&profile=vmc&rate=60",
            "curve arkit:mouthSmileLeft linear 0:0 0.8:0.9\ncurve arkit:jawOpen linear 0:0 0.8:0.6\n",
            '[[tracker]]\ndevice = "face"\nsource = "arkit"\nfilter = "none"\n'),
    "openface": ("sim+openface://?scenario={scn}&rate=30",
                 "curve openface:AU12_r linear 0:0 0.8:0.9\ncurve openface:AU26_r linear 0:0 0.8:0.6\n",
                 '[[control]]\ninput = "face/openface:AU12_r"\ntarget = "AU12L"\nfilter = "none"\ntakeover = "jump"\n'
                 '[[control]]\ninput = "face/openface:AU26_r"\ntarget = "AU26"\nfilter = "none"\ntakeover = "jump"\n'),
}


@pytest.mark.parametrize("kind", SIMULATED)
def test_simulated_tracker_into_a_recorded_take(tmp_path, kind):
    from rig.show.performance import PerformOptions, perform
    from rig.takes.take import read_take

    url, scenario, entries = SIMULATED[kind]
    scn = tmp_path / "face.scn"
    scn.write_text("duration 1.0\n" + scenario)
    rig = tmp_path / "rig.toml"
    rig.write_text(f'[mapping]\nname = "{kind}"\nfps = 30\n[devices]\nface = "{url.format(scn=scn)}"\n' + entries)
    take_dir = tmp_path / "take"
    perform(rig, PerformOptions(headless=True, record=take_dir, render=False, status=False, storyboard=False,
                                script=False))
    take = read_take(take_dir)
    smile, jaw = take.track("AU12L"), take.track("AU26")
    assert smile.max() == pytest.approx(0.9, abs=0.02) and jaw.max() == pytest.approx(0.6, abs=0.02)
    assert np.all(np.diff(smile) >= -1e-6) and smile[0] < 0.2        # it rose through the take
    assert take.consumed["face"][-1] > 10
    assert (take_dir / "face.raw").is_file()
