import numpy as np
import pytest

from faces_core.head.head import Head, Muscle
from faces_core.construct.metamorphosis import ConformationSequence, Metamorphosis, interpolate_heads
from faces_base.errors import UserError


def grid_head(name: str, scale: float = 1.0, n: int = 4) -> Head:
    """A small curved grid standing in for a head, with a skull, anchors, muscles and weights."""
    xs, ys = np.meshgrid(np.linspace(-0.4, 0.4, n), np.linspace(-0.4, 0.4, n))
    pos = np.stack([xs.ravel(), ys.ravel() * scale, 0.2 - 0.5 * xs.ravel() ** 2], axis=1).astype(np.float32)
    tris = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            tris += [(a, a + 1, a + n), (a + 1, a + n + 1, a + n)]
    return Head(
        name=name, positions=pos, triangles=np.array(tris, dtype=np.int32),
        groups={"skin": np.arange(n * n, dtype=np.int32)}, landmarks={"chin": 1},
        anchors={"neck_pivot": np.array([0.0, -0.4 * scale, -0.1])},
        muscles=[Muscle("zygomaticus_major_l", "linear", np.array([0.3, 0.1 * scale, 0.0]),
                        np.array([0.1, -0.1 * scale, 0.1]),
                        {"omega": 40.0 * scale, "rs": 0.1, "rf": 0.2, "k": 1.0, "c": 0.3}),
                 Muscle("orbicularis_oris", "sphincter", np.zeros(3), np.array([0.0, 0.0, 1.0]),
                        {"lx": 0.1 * scale, "ly": 0.05, "k": 1.0,
                         "axis": (1.0, 0.0, 0.0) if scale == 1 else (0.0, 1.0, 0.0)})],
        weights={"jaw": np.linspace(0, 1, n * n).astype(np.float32) * scale},
        skull_positions=pos * 0.9, skull_triangles=np.array(tris, dtype=np.int32),
        elasticity=1.0 if scale == 1 else 0.5,
    )


def test_interpolate_heads_endpoints_are_the_heads():
    a, b = grid_head("a"), grid_head("b", 1.5)
    assert np.array_equal(interpolate_heads(a, b, 0.0).positions, a.positions)
    end = interpolate_heads(a, b, 1.0)
    assert np.array_equal(end.positions, b.positions)
    assert np.array_equal(end.skull_positions, b.skull_positions)


def test_interpolate_heads_midpoint_mixes_everything():
    a, b = grid_head("a"), grid_head("b", 1.5)
    mid = interpolate_heads(a, b, 0.5)
    assert np.allclose(mid.positions, (a.positions + b.positions) / 2)
    assert mid.positions.dtype == np.float32
    assert np.allclose(mid.skull_positions, (a.skull_positions + b.skull_positions) / 2)
    assert np.allclose(mid.anchors["neck_pivot"], [0.0, -0.5, -0.1])
    m = mid.muscles[0]
    assert np.allclose(m.insertion, [0.1, -0.125, 0.1])
    assert m.params["omega"] == pytest.approx(50.0)
    axis = np.array(mid.muscles[1].params["axis"])
    assert np.linalg.norm(axis) == pytest.approx(1.0)
    assert np.allclose(mid.weights["jaw"], a.weights["jaw"] * 1.25)
    assert mid.elasticity == pytest.approx(0.75)
    assert mid.landmarks == a.landmarks
    # the inputs are untouched
    assert np.array_equal(a.positions, grid_head("a").positions)


def test_topology_errors_say_what_differs():
    a = grid_head("a")
    with pytest.raises(UserError, match=r"vertex count 16 vs 25"):
        interpolate_heads(a, grid_head("big", n=5), 0.5)
    b = grid_head("b")
    b.triangles = b.triangles[:, ::-1].copy()
    with pytest.raises(UserError, match="different triangles"):
        interpolate_heads(a, b, 0.5)
    c = grid_head("c")
    c.muscles = c.muscles[:1]
    with pytest.raises(UserError, match="muscle count 2 vs 1"):
        interpolate_heads(a, c, 0.5)


def test_conformation_sequence_with_current():
    heads = {"current": grid_head("current"), "man": grid_head("man", 1.5), "woman": grid_head("woman", 0.8)}
    seq = ConformationSequence([Metamorphosis("man", "woman", 5, 8, "linear"),
                                Metamorphosis("current", "man", 1, 4, "accelerate")])
    resolve = heads.__getitem__
    assert seq.first_frame == 1 and seq.last_frame == 8
    assert seq.head_names == ("current", "man", "woman")
    assert seq.head_at(0, resolve) is heads["current"]       # before: the FROM head
    assert seq.head_at(1, resolve) is heads["current"]
    assert seq.head_at(4, resolve) is heads["man"]
    mid = seq.head_at(2.5, resolve)
    u = 1 - np.cos(0.5 * np.pi / 2)  # accelerate at u = 0.5
    expected = heads["current"].positions + (heads["man"].positions - heads["current"].positions) * u
    assert np.allclose(mid.positions, expected, atol=1e-6)
    assert seq.head_at(8, resolve) is heads["woman"]
    assert seq.head_at(20, resolve) is heads["woman"]        # after: the last TO head stays


def test_empty_sequence_is_the_current_head():
    head = grid_head("current")
    assert ConformationSequence().head_at(3, {"current": head}.__getitem__) is head


def test_bad_metamorphoses():
    with pytest.raises(UserError, match="before its start"):
        Metamorphosis("current", "man", 5, 2)
    with pytest.raises(UserError, match="law"):
        Metamorphosis("current", "man", 1, 2, "wobbly")
