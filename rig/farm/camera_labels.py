"""Camera labels in the convention vision code expects (OpenCV: x right, y down, z forward
from the camera): intrinsics K, extrinsics [R|t] from head-box coordinates, the depth
buffer as distance along z, and points projected to pixels."""
from __future__ import annotations

import numpy as np

from faces_core.render.camera import Camera

GL_TO_CV = np.diag([1.0, -1.0, -1.0, 1.0])   # OpenGL eye space (looking down -z) -> OpenCV camera


def extrinsics(camera: Camera) -> np.ndarray:
    """4x4: world (head-box) coordinates -> OpenCV camera coordinates."""
    return GL_TO_CV @ camera.view_matrix()


def intrinsics(camera: Camera, size: tuple[int, int]) -> np.ndarray:
    """3x3 pinhole K of a perspective camera (pixel centres at +0.5)."""
    proj = camera.projection_matrix()
    w, h = size
    return np.array([[proj[0, 0] * w / 2.0, 0.0, w / 2.0],
                     [0.0, proj[1, 1] * h / 2.0, h / 2.0],
                     [0.0, 0.0, 1.0]])


def to_camera(camera: Camera, points: np.ndarray) -> np.ndarray:
    """(n, 3) world points in OpenCV camera coordinates."""
    pts = np.asarray(points, dtype=np.float64)
    return (np.c_[pts, np.ones(len(pts))] @ extrinsics(camera).T)[:, :3]


def linear_depth(camera: Camera, depth_buffer: np.ndarray) -> np.ndarray:
    """Camera-space z (distance along the optical axis) of each pixel; 0 where nothing was
    drawn (the buffer's 1.0)."""
    proj = camera.projection_matrix()
    ndc = depth_buffer.astype(np.float64) * 2.0 - 1.0
    if camera.projection == "perspective":
        a, b = proj[2, 2], proj[2, 3]
        z = b / (ndc + a)              # ndc = (a*z_eye + b) / -z_eye, with z_eye = -z
    else:
        z = -ndc / proj[2, 2]
    return np.where(depth_buffer < 1.0, z, 0.0).astype(np.float32)
