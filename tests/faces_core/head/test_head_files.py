"""Head files: .head round trips losslessly, .pts and .obj carry geometry, bad files say where."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from faces_core.head.default import build_default_head
from faces_core.head.head import Head, Muscle
from faces_core.head.files import read_head, write_head
from faces_base.errors import FileFormatError, UserError


@pytest.fixture(scope="module")
def head():
    h = build_default_head()
    h.name = "default with muscles"
    h.elasticity = 0.7
    h.jaw_scale = {"AU26": 1.4985892230314715, "AU27": 0.9}
    h.muscles = [
        Muscle("zygomaticus_major_l", "linear", np.array([0.21, 0.013, 0.1234567891234]),
               np.array([0.081, -0.112, 0.305]), {"omega": 40.0, "rs": 0.055, "rf": 0.11, "k": 0.8},
               group="skin", side="l"),
        Muscle("orbicularis_oris", "sphincter", np.array([0.0, -0.115, 0.29]),
               np.array([0.0, -0.115, 0.39]),
               {"lx": 0.085, "ly": 0.04, "k": 0.6, "axis": (1.0, 0.0, 0.0)}, group="lips", side=""),
    ]
    return h


def assert_same_head(a: Head, b: Head) -> None:
    assert a.name == b.name and a.elasticity == b.elasticity and a.jaw_scale == b.jaw_scale
    assert a.material_names == b.material_names
    for field in ("positions", "triangles", "vertex_material", "skull_positions", "skull_triangles"):
        x, y = getattr(a, field), getattr(b, field)
        assert x.dtype == y.dtype and np.array_equal(x, y), field
    assert a.groups.keys() == b.groups.keys()
    for k in a.groups:
        assert a.groups[k].dtype == b.groups[k].dtype and np.array_equal(a.groups[k], b.groups[k]), k
    assert a.weights.keys() == b.weights.keys()
    for k in a.weights:
        assert np.array_equal(a.weights[k], b.weights[k]), k
    assert a.landmarks == b.landmarks
    assert a.anchors.keys() == b.anchors.keys()
    for k in a.anchors:
        assert np.array_equal(a.anchors[k], b.anchors[k]), k
    assert len(a.muscles) == len(b.muscles)
    for m, n in zip(a.muscles, b.muscles):
        assert (m.name, m.kind, m.side, m.group) == (n.name, n.kind, n.side, n.group)
        assert np.array_equal(m.origin, n.origin) and np.array_equal(m.insertion, n.insertion)
        assert m.params == n.params


def test_head_format_round_trips_losslessly(head, tmp_path):
    path = tmp_path / "face.head"
    write_head(head, path)
    back = read_head(path)
    assert_same_head(head, back)
    assert isinstance(back.muscles[1].params["axis"], tuple)
    write_head(back, tmp_path / "again.head")
    assert (tmp_path / "again.head").read_text() == path.read_text()


def test_head_format_is_plain_text(head, tmp_path):
    path = tmp_path / "face.head"
    write_head(head, path)
    text = path.read_text().splitlines()
    assert text[0] == "FACES_HEAD 1" and text[1] == "NAME default with muscles" and text[-1] == "END"
    assert "MUSCLE orbicularis_oris sphincter - lips" in text
    assert "PARAM axis 1.0 0.0 0.0" in text


def test_writes_replace_the_file_only_when_complete(head, tmp_path):
    path = tmp_path / "face.head"
    path.write_text("old")
    broken = Head(name="x", positions=head.positions, triangles=head.triangles,
                  groups={"two words": np.array([0], np.int32)})
    with pytest.raises(UserError, match="single words"):
        write_head(broken, path)
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["face.head"]


@pytest.mark.parametrize("suffix", [".pts", ".obj"])
def test_geometry_formats_round_trip(head, tmp_path, suffix):
    path = tmp_path / f"face{suffix}"
    write_head(head, path)
    back = read_head(path)
    assert np.array_equal(back.positions, head.positions)
    assert np.array_equal(back.triangles, head.triangles)
    assert back.name == "face"
    assert np.array_equal(back.group("skin"), np.arange(head.vertex_count))
    assert back.vertex_material.shape == (head.vertex_count,)


def test_pts_reads_the_thesis_layout(tmp_path):
    path = tmp_path / "mask.pts"
    path.write_text("/* half a mask,\n   digitised */\n"
                    "1 0.0 0.0 0.0\n2 1.0 0.0 0.0\n3 1.0 1.0 0.0  /* corner */\n4 0.0 1.0 0.0\n5 0.5 1.5 0.1\n"
                    "4 1 2 3 4\n3 4 3 5\n")
    h = read_head(path)
    assert h.vertex_count == 5
    assert h.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [3, 2, 4]]


def test_pts_with_bare_counts_and_any_first_index(tmp_path):
    path = tmp_path / "counted.pts"
    path.write_text("3\n10 0 0 0\n11 1 0 0\n12 0 1 0\n1\n3 10 11 12\n")
    h = read_head(path)
    assert h.vertex_count == 3 and h.triangles.tolist() == [[0, 1, 2]]


def test_obj_corner_forms_negative_indices_and_polygons(tmp_path):
    path = tmp_path / "quad.obj"
    path.write_text("# a quad\nmtllib x.mtl\no quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
                    "g front\nusemtl skin\ns 1\nf 1/1/1 2//1 3/1 -1\nf -4 -3 -1\n")
    h = read_head(path)
    assert h.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 3]]


def test_reads_a_foreign_obj_face(external_dir):
    h = read_head(external_dir / "mediapipe-canonical-face" / "canonical_face_model.obj")
    assert h.vertex_count == 468 and len(h.triangles) == 898
    assert h.triangles.max() == 467


BAD = [
    ("a.head", "FACES_HEAD 1\nNAME x\nVERTICES 2\n0 0 0\n1 1\nEND\n", 5, "expected 3 numbers"),
    ("b.head", "FACES_HEAD 2\n", 1, "version"),
    ("c.head", "FACES_HEAD 1\nVERTICES 1\n0 0 0\nTRIANGLES 1\n0 0 3\nEND\n", 4, "out of range"),
    ("d.head", "FACES_HEAD 1\nVERTICES 1\n0 0 zero\nEND\n", 3, "expected a number"),
    ("e.head", "FACES_HEAD 1\nVERTICES 1\n0 0 0\nWOBBLE 3\nEND\n", 4, "unknown statement"),
    ("f.head", "FACES_HEAD 1\nVERTICES 1\n0 0 0\nMUSCLE m linear - skin\nORIGIN 0 0 0\nEND\n", 6,
     "unknown muscle statement"),
    ("g.head", "FACES_HEAD 1\nVERTICES 1\n0 0 0\nMUSCLE m springy - skin\n", 4, "unknown muscle kind"),
    ("h.head", "FACES_HEAD 1\nVERTICES 2\n0 0 0\n", 3, "file ends early"),
    ("i.head", "FACES_HEAD 1\nVERTICES 1\n0 0 0\nGROUP skin 3\n0 0\nLANDMARK a 0\nEND\n", 6,
     "expected 3 values"),
    ("s.head", "FACES_HEAD 1\nVERTICES 1\n0 0 0\nJAW_SCALE AU26 -1\nEND\n", 4, "jaw scale above 0"),
    ("t.head", "FACES_HEAD 1\nVERTICES 1\n0 0 0\nJAW_SCALE AU26\nEND\n", 4, "expected 2 values"),
    ("j.pts", "1 0 0 0\n2 1 0 0\n3 0 1 0\n3 1 2 9\n", 4, "does not define"),
    ("k.pts", "1 0 0 0\n2 1 0\n", 2, "index x y z"),
    ("l.pts", "POINTS 3\n1 0 0 0\n2 1 0 0\n3 0 1 0\nFACETS 1\n4 1 2 3\n", 6, "announces 4 points"),
    ("m.pts", "/* never closed\n1 0 0 0\n", 1, "never closed"),
    ("n.pts", "POINTS 3\n1 0 0 0\n2 1 0 0\nFACETS 1\n3 1 2 1\n", 4, "expected 3 points"),
    ("o.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n", 3, "only 2 vertices"),
    ("p.obj", "v 0 0 0\nv 1 0\n", 2, "expected 'v x y z'"),
    ("q.obj", "v 0 0 0\nbanana 1\n", 2, "unknown OBJ statement"),
    ("r.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 4, "start at 1"),
]


@pytest.mark.parametrize("name,text,line,words", BAD, ids=[b[0] for b in BAD])
def test_bad_files_name_file_and_line(tmp_path, name, text, line, words):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(FileFormatError) as err:
        read_head(path)
    assert err.value.line == line
    assert words in err.value.message
    assert str(path) in str(err.value)


def test_unknown_suffix_and_missing_file(tmp_path):
    with pytest.raises(UserError, match="unknown head file type"):
        read_head(tmp_path / "face.stl")
    with pytest.raises(UserError, match="no such head file"):
        read_head(tmp_path / "absent.head")
    with pytest.raises(UserError, match="unknown head file type"):
        write_head(build_default_head(), tmp_path / "face.ply")
    with pytest.raises(UserError, match="cannot write"):
        write_head(build_default_head(), tmp_path / "no" / "such" / "face.head")


def test_head_name_defaults_to_the_file_stem(tmp_path):
    path = tmp_path / "nameless.head"
    path.write_text("FACES_HEAD 1\nVERTICES 3\n0 0 0\n1 0 0\n0 1 0\nTRIANGLES 1\n0 1 2\nEND\n")
    h = read_head(Path(path))
    assert h.name == "nameless" and h.vertex_count == 3 and h.vertex_material is None
