"""Segmentation parts: their mask values and the head materials drawn as each (parts.toml)."""
from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources

import numpy as np

from faces_core.head.head import Head


@cache
def _table() -> dict:
    return tomllib.loads(resources.files("rig.farm").joinpath("parts.toml").read_text("utf-8"))


def part_ids() -> dict[str, int]:
    """Part name -> mask value."""
    return dict(_table()["parts"])


def material_part(material: str) -> str:
    """The part a head material is drawn as (skin for a material the table does not name)."""
    return _table()["materials"].get(material, "skin")


def vertex_parts(head: Head) -> np.ndarray:
    """(N,) uint8 mask value of every vertex, by its material."""
    ids = part_ids()
    table = np.array([ids[material_part(name)] for name in head.material_names], dtype=np.uint8)
    if head.vertex_material is None:
        return np.full(head.vertex_count, ids["skin"], dtype=np.uint8)
    parts = table[np.asarray(head.vertex_material, dtype=np.int64)]
    for rule in _table().get("refine", []):
        material = rule.get("material")
        if material is not None and material not in head.material_names:
            continue
        chosen = np.zeros(head.vertex_count, dtype=bool)
        for group in rule["groups"]:
            if group in head.groups:
                chosen[head.groups[group]] = True
        if material is not None:
            chosen &= head.material_mask(material)
        parts[chosen] = ids[rule["part"]]
    return parts


def part_names() -> dict[int, str]:
    """Mask value -> part name."""
    return {value: name for name, value in part_ids().items()}
