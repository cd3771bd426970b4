"""The ARKit -> FACS table: every channel listed, sides right, the source's swap flags applied."""
from __future__ import annotations

import pytest

from devices.arkit import ANGLES, BLENDSHAPES
from faces_base.errors import FileFormatError
from rig.mapping.face_table import DEFAULT_TABLE, load_face_table, mirrored


@pytest.fixture(scope="module")
def table():
    return load_face_table()


def test_every_channel_is_listed_in_apples_order(table):
    assert list(table.routes()) == list(BLENDSHAPES) + list(ANGLES)
    assert len(BLENDSHAPES) == 52 and len(ANGLES) == 9


@pytest.mark.parametrize("shape, au", [
    ("mouthSmileLeft", "AU12L"), ("mouthSmileRight", "AU12R"), ("browInnerUp", "AU1"), ("jawOpen", "AU26"),
    ("eyeBlinkLeft", "AU45L"), ("noseSneerLeft", "AU9L"), ("cheekSquintLeft", "AU6L"), ("jawForward", "AU29"),
    ("jawLeft", "AU30L"), ("jawRight", "AU30R"), ("eyeLookInLeft", "AU62L"), ("eyeLookInRight", "AU61R"),
    ("eyeLookOutLeft", "AU61L"), ("mouthPressRight", "AU24"), ("cheekPuff", "AU34")])
def test_published_pairings_with_the_subjects_sides(table, shape, au):
    assert table.routes()[shape].targets == (au,)
    assert table.routes("arkit")[shape].targets == (au,)


def test_every_sided_shape_drives_its_own_side(table):
    for shape, route in table.routes().items():
        if route.targets and not route.bipolar and shape.endswith(("Left", "Right")):
            au = route.targets[0]
            if au.endswith(("L", "R")):
                side = "L" if shape.endswith("Left") else "R"
                assert au.endswith(side), (shape, au)


def test_unmapped_shapes(table):
    assert table.unmapped == ["mouthLeft", "mouthRight", "tongueOut", "leftEyeRoll", "rightEyeRoll"]


def test_mirror_flag_swaps_every_side(table):
    image = table.routes("image")
    assert image["mouthSmileLeft"].targets == ("AU12R",)
    assert image["eyeBlinkRight"].targets == ("AU45L",)
    assert image["browInnerUp"].targets == ("AU1",)                       # no side: unchanged
    assert image["leftEyeYaw"].targets == ("AU62R", "AU61R")
    assert mirrored("AU30L") == "AU30R" and mirrored("AU26") == "AU26"


def test_swap_pairs_exchange_the_named_channels_only(tmp_path, table):
    live = table.routes("livelink")
    assert live["mouthLeft"].targets == () and live["mouthSmileLeft"].targets == ("AU12L",)
    text = DEFAULT_TABLE.read_text().replace('swap = [["mouthLeft", "mouthRight"]]',
                                             'swap = [["mouthSmileLeft", "mouthSmileRight"]]')
    path = tmp_path / "t.toml"
    path.write_text(text)
    swapped = load_face_table(path).routes("livelink")
    assert swapped["mouthSmileLeft"].targets == ("AU12R",) and swapped["mouthSmileRight"].targets == ("AU12L",)
    assert swapped["mouthFrownLeft"].targets == ("AU15L",)
    assert load_face_table(path).routes()["mouthSmileLeft"].targets == ("AU12L",)     # no source: as listed


def test_inverse_sends_an_au_as_its_shapes(table):
    inverse = table.inverse()
    assert inverse["AU12L"] == ["mouthSmileLeft"] and inverse["AU24"] == ["mouthPressLeft", "mouthPressRight"]
    assert "tongueOut" not in sum(inverse.values(), [])


@pytest.mark.parametrize("change, message", [
    (('jawOpen = { au = "AU26"', 'jawOpen = { au = "AU260"'), "jawOpen"),
    (('tongueOut = { meta = "TongueOut", facs = "AD19" }', ''), "lacks tongueOut"),
    (('cheekPuff = {', 'cheekPuf = { au = "AU34" }\ncheekPuff = {'), "cheekPuf: not an ARKit"),
    (('headYaw = { positive = "AU51", negative = "AU52" }', 'headYaw = { positive = "AU51" }'), "both"),
])
def test_mistakes_name_the_line(tmp_path, change, message):
    path = tmp_path / "bad.toml"
    path.write_text(DEFAULT_TABLE.read_text().replace(*change))
    with pytest.raises(FileFormatError, match=message) as info:
        load_face_table(path)
    assert "bad.toml:" in str(info.value)
