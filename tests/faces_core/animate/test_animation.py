import copy

import numpy as np
import pytest

from faces_core.animate.animation import Animation, load_animation
from faces_core.engine.engine import Engine
from faces_core.head.load import load_head
from faces_core.construct.metamorphosis import ConformationSequence, Metamorphosis
from faces_core.animate.script import read_script
from faces_core.animate.sequence import FacialSequence
from faces_base.errors import FileFormatError, UserError

SURPRISE = """EXPR 4 surprise
START_FRAME 10
END_FRAME 14
START_TENSION 0.0
END_TENSION 1.0
LAW accelerate
BLUSH
START_FRAME 10
END_FRAME 14
START_TENSION 0.0
END_TENSION 0.6
"""


@pytest.fixture(scope="module")
def head():
    return load_head()


def long_head(head):
    """The default head with a longer face: same topology, different shape."""
    other = copy.deepcopy(head)
    other.name = "long"
    other.positions = (other.positions * np.array([1.0, 1.15, 1.0], dtype=np.float32)).astype(np.float32)
    if other.skull_positions is not None:
        other.skull_positions = (other.skull_positions * np.array([1.0, 1.15, 1.0])).astype(np.float32)
    other.anchors = {k: v * np.array([1.0, 1.15, 1.0]) for k, v in other.anchors.items()}
    for m in other.muscles:
        m.origin = m.origin * np.array([1.0, 1.15, 1.0])
        m.insertion = m.insertion * np.array([1.0, 1.15, 1.0])
    return other


def test_surprise_at_its_end_frame_drops_the_chin(tmp_path, head):
    path = tmp_path / "surprise.scr"
    path.write_text(SURPRISE)
    anim = load_animation(path, head=head)
    assert (anim.first_frame, anim.last_frame, anim.fps) == (10, 14, 25)
    chin = head.landmarks["chin"]
    neutral, _ = anim.frame(0)
    end, state = anim.frame(14)
    assert state.intensities == {"surprise": 1.0}
    assert state.tint["blush"] == pytest.approx(0.6)
    assert end.positions[chin, 1] < neutral.positions[chin, 1] - 0.005
    assert end.positions.shape == head.positions.shape and end.normals.dtype == np.float32
    assert anim.engine_at(0) is anim.engine_at(14)  # one engine for the one head


def test_conformation_in_betweens_are_neutral_without_a_facial_sequence(head):
    long = long_head(head)
    conf = ConformationSequence([Metamorphosis("current", "long", 0, 10, "linear")])
    anim = Animation(None, conf, head, {"long": long})
    assert (anim.first_frame, anim.last_frame) == (0, 10)
    mid = anim.head_at(5)
    assert np.allclose(mid.positions, (head.positions + long.positions) / 2, atol=1e-6)
    assert anim.head_at(10) is long and anim.head_at(0) is head
    frame, state = anim.frame(5)
    assert state.intensities == {}
    assert np.allclose(frame.positions, Engine(mid).evaluate({}).positions, atol=1e-6)
    # The engine of an in-between frame drives that frame's head: built once, kept while
    # the frame is asked for again, and another frame has its own head and engine.
    engine = anim.engine_at(5)
    assert engine.head is mid and np.allclose(engine.head.positions, mid.positions)
    assert anim.engine_at(5) is engine
    other = anim.engine_at(4)
    assert other is not engine
    assert np.allclose(other.head.positions, 0.6 * head.positions + 0.4 * long.positions, atol=1e-6)
    assert anim.engine_at(10).head is long and anim.engine_at(0).head is head


def test_facial_sequence_applies_to_in_between_heads(head):
    long = long_head(head)
    facial = FacialSequence()
    facial.add_expression("surprise", 0, 10, 1.0, 1.0)
    conf = ConformationSequence([Metamorphosis("current", "long", 0, 10, "accelerate-decelerate")])
    anim = Animation(facial, conf, head, {"long": long})
    chin = head.landmarks["chin"]
    frame, _ = anim.frame(5)
    neutral = Engine(anim.head_at(5)).evaluate({})
    assert frame.positions[chin, 1] < neutral.positions[chin, 1] - 0.005


def test_topology_mismatch_and_unknown_head(head):
    small = copy.deepcopy(head)
    small.positions = small.positions[:-1]
    conf = ConformationSequence([Metamorphosis("current", "small", 0, 4)])
    with pytest.raises(UserError, match="vertex count"):
        Animation(None, conf, head, {"small": small})
    with pytest.raises(UserError, match="'ghost'"):
        Animation(None, ConformationSequence([Metamorphosis("current", "ghost", 0, 4)]), head)


def test_missing_head_file_names_the_script_line(tmp_path, head):
    path = tmp_path / "morph.scr"
    path.write_text("/* morph */\nFROM current\nTO man\nSTART_FRAME 1\nEND_FRAME 4\nLAW accelerate\n")
    with pytest.raises(FileFormatError) as info:
        load_animation(path, head=head)
    assert info.value.line == 2
    assert "man.head" in str(info.value) and str(tmp_path) in str(info.value)


def test_facial_and_conformation_scripts_together(tmp_path, head):
    headfile = pytest.importorskip("faces_core.head.files")
    heads = tmp_path / "heads"
    heads.mkdir()
    headfile.write_head(long_head(head), heads / "long.head")
    face = tmp_path / "face.scr"
    face.write_text(SURPRISE)
    morph = tmp_path / "morph.scr"
    morph.write_text("FROM current\nTO long\nSTART_FRAME 0\nEND_FRAME 20\nLAW linear\n")
    anim = load_animation([face, morph], head=head, heads_dir=heads)
    assert (anim.first_frame, anim.last_frame) == (0, 20)
    assert anim.state(14).intensities == {"surprise": 1.0}
    mid = anim.head_at(10)
    assert mid.vertex_count == head.vertex_count
    assert not np.allclose(mid.positions, head.positions)
    assert read_script(morph).metamorphoses[0].to_head == "long"


def test_head_files_beside_the_script_and_with_suffix(tmp_path, head):
    headfile = pytest.importorskip("faces_core.head.files")
    headfile.write_head(long_head(head), tmp_path / "long.head")
    morph = tmp_path / "morph.scr"
    morph.write_text("FROM current\nTO long.head\nSTART_FRAME 0\nEND_FRAME 4\nLAW decelerate\n"
                     "FROM long.head\nTO current\nSTART_FRAME 5\nEND_FRAME 9\n")
    anim = load_animation(morph, head=head)
    assert np.allclose(anim.head_at(4).positions, long_head(head).positions, atol=1e-6)
    assert anim.head_at(9) is anim.head and "~long@" in anim.head_at(2).name
    frame, state = anim.frame(2)
    assert state.intensities == {} and frame.positions.shape == head.positions.shape


def test_default_names_the_built_in_head(tmp_path, head):
    morph = tmp_path / "morph.scr"
    morph.write_text("FROM current\nTO default\nSTART_FRAME 0\nEND_FRAME 4\n")
    anim = load_animation(morph, head=long_head(head))
    assert np.allclose(anim.head_at(4).positions, head.positions)
    assert not np.allclose(anim.head_at(0).positions, head.positions)
