"""The iBUG 68 and the pupils carried by the importer to the realistic head: stored with
the head (its group landmarks.ibug70, kept through a head file), read by datasets as the
ibug70 scheme, and projecting onto the right parts of a rendered face."""
from __future__ import annotations

import math

import numpy as np
import pytest

from faces_core.head.files import read_head, write_head
from faces_core.head.ibug import GROUP
from faces_core.head.load import load_head
from rig.farm.landmarks import surface_landmarks
from rig.farm.parts import part_names
from rig.farm.sample_render import HeadRig


@pytest.fixture(scope="module")
def rig():
    return HeadRig("realistic", 256)


def test_the_realistic_head_carries_the_70_points_and_keeps_them_in_its_file(tmp_path):
    head = load_head("realistic")
    assert len(head.groups[GROUP]) == 70
    path = tmp_path / "realistic.head"
    write_head(head, path)
    assert np.array_equal(read_head(path).groups[GROUP], head.groups[GROUP])
    marks = surface_landmarks(head)
    assert marks.scheme == "ibug70" and len(marks.names) == 70


def test_the_points_lie_in_the_ibug_order_on_the_face():
    head = load_head("realistic")
    p = surface_landmarks(head).points(head.positions)
    x, y = p[:, 0], p[:, 1]
    assert np.all(np.diff(x[0:17]) > 0)                                      # the jaw, right to left in x
    assert np.all(np.diff(y[0:7]) < 0) and np.all(np.diff(y[10:17]) > 0)    # the jaw runs down to the chin and up again
    assert y[8] < y[[0, 1, 2, 3, 4, 12, 13, 14, 15, 16]].min()
    assert np.all(x[17:22] < 0) and np.all(x[22:27] > 0)                     # brows: right, then left
    assert np.all(np.diff(y[27:31]) < 0)                                     # the nose ridge runs down
    assert x[36] < x[39] < 0 < x[42] < x[45]                                 # eye corners
    assert y[51] > y[62] >= y[66] > y[57]                                    # lips: outer top .. outer bottom
    eyes_y = y[36:48].mean()
    assert y[17:27].min() > eyes_y and y[27:31].max() <= y[17:27].min()      # brows above the eyes
    assert y[30] > y[33] > y[51]                                             # nose tip, its base, the lip


def test_the_points_project_onto_their_own_parts(rig):
    assert rig.landmarks.scheme == "ibug70"
    parts = rig.landmarks.parts
    assert parts[48] == parts[54] == "lips"
    vertices = rig.head.groups[GROUP]
    assert np.isin(vertices[17:22], rig.head.groups["brow_r"]).all()
    assert np.isin(vertices[22:27], rig.head.groups["brow_l"]).all()
    assert np.isin(vertices[[37, 38, 40, 41]], np.concatenate([rig.head.groups["lid_upper_r"],
                                                               rig.head.groups["lid_lower_r"]])).all()
    assert parts[68:] == ["pupil", "pupil"]
    frame = rig.engine.evaluate({})
    positions = np.asarray(frame.positions, dtype=np.float64)
    rig.renderer.render(frame)
    mask, _, _, shown = rig.id_pass.draw()
    names = part_names()
    pixels = rig.renderer.camera.project(rig.landmarks.points(positions), rig.renderer.size)
    on = seen = 0
    for i, ((px, py), part, around) in enumerate(zip(pixels, parts, rig.landmarks.around)):
        col, row = int(math.floor(px)), int(math.floor(py))
        if not (mask[row, col] > 0 and int(shown[row, col]) in around):
            continue
        seen += 1
        allowed = {part, "iris"} if part == "pupil" else {part}
        on += names[int(mask[row, col])] in allowed
        if i in (48, 54, 68, 69):                  # the lip corners on the lips, the pupils on the pupils
            assert names[int(mask[row, col])] in allowed, (i, part, names[int(mask[row, col])])
    assert seen >= 55                              # the lids under their lashes and the jaw under the chin are hidden
    assert on / seen >= 0.95


def test_an_imported_face_carries_them_onto_its_own_parts(external_dir, tmp_path):
    """`faces import-face` heads get the 70 points too: on the MediaPipe canonical face
    the lip corners land on its lips, the pupils on its eyes, the brows above the eyes."""
    from faces_core.head.importer import import_face

    folder = external_dir / "mediapipe-canonical-face"
    if not folder.is_dir():
        pytest.skip(f"{folder} not found")
    head = import_face(folder / "canonical_face_model.obj", folder / "landmarks.toml")
    assert len(head.groups[GROUP]) == 70
    path = tmp_path / "mediapipe.head"
    write_head(head, path)
    imported = HeadRig(str(path), 256)
    marks = imported.landmarks
    assert marks.scheme == "ibug70"
    assert marks.parts[48] == marks.parts[54] == "lips" and marks.parts[68:] == ["pupil", "pupil"]
    p = marks.points(imported.head.positions)
    assert p[17:27, 1].min() > p[36:48, 1].max()                             # the brows above the eyes
    assert p[48, 0] < p[51, 0] < p[54, 0] and p[51, 1] > p[57, 1]            # the mouth's corners and middle
