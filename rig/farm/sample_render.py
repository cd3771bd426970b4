"""Rendering one dataset sample and its labels, in a Ray actor: the engine evaluates the
sample's action units and gaze, the head is posed, the Renderer (the path `faces render`
uses) draws the image and the ID pass (rig.farm.id_pass) the mask, normals and depth.

Every output is a function of the sample's spec alone, so a sample's files are the same
bytes whichever worker renders them.
"""
from __future__ import annotations

import io
import json
import math
import os
from dataclasses import dataclass, replace

import numpy as np
from PIL import Image

from faces_core.engine.engine import Engine, Frame
from faces_core.geometry import rotation_matrix
from faces_core.render.images import PNG_COMPRESS_LEVEL
from faces_core.render.renderer import Renderer
from rig.farm.camera_labels import extrinsics, intrinsics, linear_depth, to_camera
from rig.farm.id_pass import IdPass
from rig.farm.landmarks import surface_landmarks
from rig.farm.parts import part_ids
from rig.farm.sampler import Sampler, SampleSpec, facial_aus

FACS_SCALE = 5.0            # engine 0-1 -> FACS intensity 0-5 (A..E)
PRESENT_AT = 2.0            # presence (AUxx_c) at FACS intensity >= 2, as DISFA is scored
DECIMALS = 6


@dataclass(frozen=True)
class DatasetSpec:
    """What every worker needs: the heads (None = the built-in one), image size, sampler."""

    heads: tuple[str | None, ...]
    head_names: tuple[str, ...]
    size: int
    sampler: Sampler


def png_bytes(image: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG", compress_level=PNG_COMPRESS_LEVEL)
    return buffer.getvalue()


def npy_bytes(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=False)
    return buffer.getvalue()


def pose_matrix(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """Head rotation (degrees): roll about z, then pitch about x, then yaw about y."""
    return (rotation_matrix((0.0, 1.0, 0.0), math.radians(yaw))
            @ rotation_matrix((1.0, 0.0, 0.0), math.radians(pitch))
            @ rotation_matrix((0.0, 0.0, 1.0), math.radians(roll)))


def rotation_vector(matrix: np.ndarray) -> np.ndarray:
    """Axis times angle (radians) of a rotation matrix."""
    angle = math.acos(min(max((np.trace(matrix) - 1.0) / 2.0, -1.0), 1.0))
    if angle < 1e-12:
        return np.zeros(3)
    axis = np.array([matrix[2, 1] - matrix[1, 2], matrix[0, 2] - matrix[2, 0], matrix[1, 0] - matrix[0, 1]])
    return axis / (2.0 * math.sin(angle)) * angle


def _round(value):
    return np.round(np.asarray(value, dtype=np.float64), DECIMALS).tolist()


class HeadRig:
    """One head's engine, renderer and ID pass in a worker."""

    def __init__(self, head_path: str | None, size: int):
        from faces_core.head.load import load_head

        self.head = load_head(head_path)
        self.engine = Engine(self.head)
        self.renderer = Renderer(self.head, size=(size, size), mode="shaded", projection="perspective")
        self.id_pass = IdPass(self.renderer)
        self.palette = self.renderer.palette
        self.landmarks = surface_landmarks(self.head)
        self.eye_centres = [self._group_centre(f"eyeball_{side}") for side in "lr"]

    def _group_centre(self, name: str) -> np.ndarray | None:
        if name not in self.head.groups:
            return None
        return np.asarray(self.head.positions, dtype=np.float64)[self.head.groups[name]].mean(axis=0)


class SampleRenderer:
    """The actor behind `faces dataset`: renders shards of samples."""

    def __init__(self, spec: DatasetSpec):
        self.spec = spec
        self.rigs: dict[int, HeadRig] = {}
        self.aus = facial_aus()

    def pid(self) -> int:
        return os.getpid()

    def render_shard(self, indices: list[int]) -> list[dict[str, bytes]]:
        return [self.render_sample(self.spec.sampler.sample(k)) for k in indices]

    def render_shard_of(self, item: tuple[int, list[int]]) -> list[dict[str, bytes]]:
        """A (shard number, sample indices) work item."""
        return self.render_shard(item[1])

    def _rig(self, head: int) -> HeadRig:
        if head not in self.rigs:
            self.rigs[head] = HeadRig(self.spec.heads[head], self.spec.size)
        return self.rigs[head]

    def render_sample(self, sample: SampleSpec) -> dict[str, bytes]:
        rig = self._rig(sample.head)
        size = (self.spec.size, self.spec.size)
        frame = rig.engine.evaluate(sample.actions, gaze=sample.gaze)
        turn = pose_matrix(*sample.rotation_deg)
        shift = np.asarray(sample.translation, dtype=np.float64)
        positions = np.asarray(frame.positions, dtype=np.float64) @ turn.T + shift
        normals = np.asarray(frame.normals, dtype=np.float64) @ turn.T
        posed = Frame(positions.astype(np.float32), normals.astype(np.float32), frame.compression)
        palette = replace(rig.palette, light=replace(rig.palette.light, direction=sample.light_direction,
                                                      intensity=sample.light_intensity,
                                                      ambient=sample.light_ambient))
        renderer = rig.renderer
        if palette != renderer.palette:
            renderer.set_palette(palette)
        image = renderer.render(posed)
        mask, eye_normals, depth_buffer, shown = rig.id_pass.draw()
        camera = renderer.camera
        depth = linear_depth(camera, depth_buffer)
        cv_normals = eye_normals * np.array([1.0, -1.0, -1.0], dtype=np.float32)
        normals_png = np.where(mask[..., None] > 0, np.clip((cv_normals + 1.0) * 127.5, 0, 255), 0).astype(np.uint8)
        labels = self.labels(sample, rig, positions, turn, shift, mask, shown, camera, size)
        return {"png": png_bytes(image), "mask.png": png_bytes(mask), "depth.npy": npy_bytes(depth),
                "normals.png": png_bytes(normals_png),
                "json": json.dumps(labels, sort_keys=True, separators=(",", ":")).encode("utf-8")}

    def labels(self, sample: SampleSpec, rig: HeadRig, positions: np.ndarray, turn: np.ndarray,
               shift: np.ndarray, mask: np.ndarray, shown: np.ndarray, camera,
               size: tuple[int, int]) -> dict:
        level = rig.engine.intensities(sample.actions)          # (2, actions): left, right
        codes = list(rig.engine.codes)
        aus: dict[str, float | int] = {}
        engine_levels: dict[str, list[float]] = {}
        for code in self.aus:
            left, right = (float(level[s, codes.index(code)]) for s in (0, 1))
            facs = FACS_SCALE * max(left, right)
            column = f"AU{int(code[2:]):02d}"
            aus[f"{column}_r"] = round(facs, 4)
            aus[f"{column}_c"] = int(facs >= PRESENT_AT)
            engine_levels[code] = [round(left, DECIMALS), round(right, DECIMALS)]
        points = rig.landmarks.points(positions)
        cam_points = to_camera(camera, points)
        pixels = camera.project(points, size)
        w, h = size
        visible = []
        for (px, py), around in zip(pixels, rig.landmarks.around):
            col, row = int(math.floor(px)), int(math.floor(py))
            inside = 0 <= col < w and 0 <= row < h
            visible.append(bool(inside and mask[row, col] > 0 and int(shown[row, col]) in around))
        gaze = {}
        for side, centre in zip("lr", rig.eye_centres):
            if centre is None:
                continue
            target = np.asarray(sample.gaze if sample.gaze is not None else centre + (0.0, 0.0, 1.0))
            direction = turn @ (target - centre)
            direction = extrinsics(camera)[:3, :3] @ direction
            gaze[side] = _round(direction / np.linalg.norm(direction))
        head_in_camera = extrinsics(camera) @ np.block([[turn, shift[:, None]], [np.zeros((1, 3)), np.ones((1, 1))]])
        return {
            "index": sample.index, "seed": self.spec.sampler.seed,
            "head": self.spec.head_names[sample.head],
            "expression": sample.expression, "expression_strength": round(sample.expression_strength, DECIMALS),
            "aus": aus, "au_engine": engine_levels,
            "actions": {k: round(v, DECIMALS) for k, v in sample.actions.items()},
            "landmarks": {"scheme": rig.landmarks.scheme, "names": rig.landmarks.names, "parts": rig.landmarks.parts,
                          "points_2d": _round(pixels), "points_3d": _round(cam_points), "visible": visible},
            "head_pose": {"yaw_pitch_roll_deg": _round(sample.rotation_deg),
                          "rotation_vector": _round(rotation_vector(head_in_camera[:3, :3])),
                          "translation": _round(head_in_camera[:3, 3]), "matrix": _round(head_in_camera)},
            "gaze": gaze,
            "camera": {"intrinsics": _round(intrinsics(camera, size)), "extrinsics": _round(extrinsics(camera)),
                       "width": w, "height": h},
            "light": {"direction": _round(sample.light_direction), "intensity": round(sample.light_intensity, 6),
                      "ambient": round(sample.light_ambient, 6)},
            "parts": part_ids(),
        }
