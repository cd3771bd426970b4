"""The three-layer head: skin (with its features), skull, and the muscles between them.

A `Head` is plain data. Every renderable vertex (skin, eyeballs, lids, brows, lips,
teeth ...) lives in one array, `positions`, in one vertex order that the engine's frames
keep. Vertex groups name sets of those vertices (bones, skull and face regions,
features); landmarks name single vertices; anchors name points that are not vertices
(eye centres, the jaw's hinge, the neck pivot). Muscles run from the skull (origin) to
the skin (insertion) [SPEC 2-3].

Group names used across the engine (a head may have more):
  skin                      every vertex of the face surface (the muscles' domain)
  eyeball_l, eyeball_r      eyeball vertices (sclera + iris + pupil)
  iris_l, iris_r, pupil_l, pupil_r, sclera_l, sclera_r
  lid_upper_l, lid_upper_r, lid_lower_l, lid_lower_r
  brow_l, brow_r            eyebrow strips
  lips, lip_upper, lip_lower, nose_lower, mandible, neck_upper, neck_lower
  bone.frontal_l, bone.frontal_r, bone.nasal, bone.zygomatic_l, bone.zygomatic_r,
  bone.mandible
  skull.upper, skull.middle, skull.lower        (regions of the skin over them)
  face.upper, face.middle, face.lower
Anchors: eye_center_l, eye_center_r, jaw_pivot_l, jaw_pivot_r, neck_pivot.
Jaw scale: per action unit, how many times the AU table's jaw turn this head's jaw turns
  (an imported head's are calibrated to the jaw drop's millimetres, faces_core/data/
  magnitudes.toml; a unit not named turns as the table says, as on the default head).
Materials: every vertex has one material index into `material_names`
  (skin, hair, sclera, iris, pupil, lip, teeth, mouth); colours belong to the renderer.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

MuscleKind = Literal["linear", "sphincter", "sheet"]
MATERIALS: tuple[str, ...] = ("skin", "hair", "sclera", "iris", "pupil", "lip", "teeth", "mouth")


@dataclass
class Muscle:
    """One muscle placed on a head, in head coordinates [SPEC 3, Table 4.1].

    linear:    origin = V1 (bone), insertion = V2 (skin); params omega (deg), rs, rf, k, c
    sphincter: origin = centre C, insertion = a point fixing the muscle plane's normal
               direction (origin + normal); params lx, ly, k and 'axis' (3 floats, the
               in-plane x direction)
    sheet:     origin = H (bone), insertion = tail; params rf, width, xt, k
    `group` names the vertex group the muscle may move; `side` is 'l', 'r' or '' (midline).
    """

    name: str
    kind: MuscleKind
    origin: np.ndarray
    insertion: np.ndarray
    params: dict[str, float | tuple[float, float, float]] = field(default_factory=dict)
    group: str = "skin"
    side: str = ""


@dataclass
class Head:
    """A head ready for the engine; see the module docstring for the names it carries."""

    name: str
    positions: np.ndarray                      # (N, 3) float32, neutral pose
    triangles: np.ndarray                      # (M, 3) int32
    groups: dict[str, np.ndarray] = field(default_factory=dict)      # name -> int32 indices
    landmarks: dict[str, int] = field(default_factory=dict)          # name -> vertex index
    anchors: dict[str, np.ndarray] = field(default_factory=dict)     # name -> (3,) float
    muscles: list[Muscle] = field(default_factory=list)              # applied in this order
    vertex_material: np.ndarray | None = None  # (N,) int16 index into material_names
    material_names: tuple[str, ...] = MATERIALS
    weights: dict[str, np.ndarray] = field(default_factory=dict)     # name -> (N,) float32
    skull_positions: np.ndarray | None = None  # (S, 3) float32, the skull's own mesh
    skull_triangles: np.ndarray | None = None  # (T, 3) int32
    elasticity: float = 1.0                    # E in k = T*K*E: the head's age [SPEC 3]
    jaw_scale: dict[str, float] = field(default_factory=dict)        # action -> times the table's jaw turn

    @property
    def vertex_count(self) -> int:
        return int(self.positions.shape[0])

    def group(self, name: str) -> np.ndarray:
        """Indices of a vertex group; a clear KeyError lists what the head has."""
        try:
            return self.groups[name]
        except KeyError:
            raise KeyError(f"head {self.name!r} has no vertex group {name!r}; "
                           f"it has: {', '.join(sorted(self.groups))}") from None

    def material_mask(self, name: str) -> np.ndarray:
        """Boolean mask of the vertices made of material `name`."""
        if self.vertex_material is None:
            return np.full(self.vertex_count, name == "skin")
        return self.vertex_material == self.material_names.index(name)

    def materials_mask(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        """Boolean mask of the vertices made of any of the materials `names` that this head
        has (a part a head lacks, such as teeth or a pupil, adds nothing)."""
        mask = np.zeros(self.vertex_count, dtype=bool)
        for name in names:
            if name in self.material_names:
                mask |= self.material_mask(name)
        return mask
