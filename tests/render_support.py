"""A small synthetic head for rendering tests: a skin sphere with two eyeballs (sclera,
iris, pupil), eyebrow strips and lips, with the landmarks the renderer looks for. It keeps
the renderer's tests independent of the real head builder. The tests take it, a GL context
and NodAnimation through the fixtures in conftest.py; `read_mp4` decodes a written video
back into its frames."""
from __future__ import annotations

import numpy as np

from faces_core.head.head import MATERIALS, Head

SKIN, HAIR, SCLERA, IRIS, PUPIL, LIP = (MATERIALS.index(m) for m in
                                        ("skin", "hair", "sclera", "iris", "pupil", "lip"))


def uv_sphere(center, radius, rings: int, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """Sphere with its poles on +z / -z (so the +z pole faces the viewer), CCW outside."""
    cx, cy, cz = center
    pts = [(cx, cy, cz + radius)]
    for i in range(1, rings):
        theta = np.pi * i / rings
        for j in range(segments):
            phi = 2 * np.pi * j / segments
            pts.append((cx + radius * np.sin(theta) * np.cos(phi),
                        cy + radius * np.sin(theta) * np.sin(phi),
                        cz + radius * np.cos(theta)))
    pts.append((cx, cy, cz - radius))
    tris = []
    last = len(pts) - 1

    def ring(i, j):
        return 1 + (i - 1) * segments + (j % segments)

    for j in range(segments):
        tris.append((0, ring(1, j), ring(1, j + 1)))
        tris.append((last, ring(rings - 1, j + 1), ring(rings - 1, j)))
    for i in range(1, rings - 1):
        for j in range(segments):
            a, b, c, d = ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)
            tris += [(a, b, c), (a, c, d)]
    return np.array(pts, dtype=np.float32), np.array(tris, dtype=np.int32)


def sphere_head() -> Head:
    """Skin sphere of radius 0.4 with eyeballs, brows and a lip band."""
    positions, triangles, materials = [], [], []
    groups: dict[str, list[int]] = {}
    landmarks: dict[str, int] = {}

    def add(pts, tris, mats, group):
        base = sum(len(p) for p in positions)
        positions.append(pts)
        triangles.append(tris + base)
        materials.append(mats)
        groups.setdefault(group, []).extend(range(base, base + len(pts)))
        return base

    skin, skin_tris = uv_sphere((0.0, 0.0, 0.0), 0.4, 24, 48)
    skin_mat = np.full(len(skin), SKIN, dtype=np.int16)
    lips = (np.abs(skin[:, 0]) < 0.12) & (np.abs(skin[:, 1] + 0.2) < 0.035) & (skin[:, 2] > 0)
    skin_mat[lips] = LIP
    base = add(skin, skin_tris, skin_mat, "skin")
    for side, x in (("l", 0.15), ("r", -0.15)):
        eye_center = np.array([x, 0.1, 0.37])
        eye, eye_tris = uv_sphere(eye_center, 0.07, 12, 24)
        angle = np.degrees(np.arccos(np.clip((eye[:, 2] - eye_center[2]) / 0.07, -1, 1)))
        mat = np.where(angle < 20, PUPIL, np.where(angle < 40, IRIS, SCLERA)).astype(np.int16)
        b = add(eye, eye_tris, mat, f"eyeball_{side}")
        landmarks[f"pupil_{side}"] = b
        brow, brow_tris = uv_sphere((x, 0.22, 0.33), 0.03, 6, 12)
        brow[:, 0] = x + (brow[:, 0] - x) * 2.5
        add(brow, brow_tris, np.full(len(brow), HAIR, dtype=np.int16), f"brow_{side}")
        cheek = int(np.argmin(np.linalg.norm(skin - (x * 1.5, -0.08, 0.36), axis=1)))
        landmarks[f"cheek_{side}"] = base + cheek
    landmarks["nose_tip"] = base
    return Head(
        name="sphere",
        positions=np.concatenate(positions).astype(np.float32),
        triangles=np.concatenate(triangles).astype(np.int32),
        groups={k: np.array(v, dtype=np.int32) for k, v in groups.items()},
        landmarks=landmarks,
        vertex_material=np.concatenate(materials).astype(np.int16),
    )


class NodAnimation:
    """A stand-in for an animation loaded from a script: the sphere head drifts up and
    grows frame by frame and blushes more and more, so every frame differs."""

    def __init__(self, head: Head, first_frame: int = 0, last_frame: int = 5, fps: float = 25.0):
        self.head = head
        self.first_frame = first_frame
        self.last_frame = last_frame
        self.fps = fps
        self.calls: list[int] = []

    def frame(self, t: int):
        self.calls.append(t)
        u = (t - self.first_frame) / max(1, self.last_frame - self.first_frame)
        positions = self.head.positions * (1.0 + 0.1 * u) + np.array([0.0, 0.05 * u, 0.0], dtype=np.float32)
        return positions.astype(np.float32), {"blush": u, "pallor": 0.0}


def read_mp4(path) -> np.ndarray:
    """(frames, h, w, 3) uint8: every frame of an mp4, decoded through imageio-ffmpeg."""
    import imageio_ffmpeg

    frames = imageio_ffmpeg.read_frames(str(path))
    w, h = next(frames)["size"]
    return np.stack([np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3) for data in frames])
