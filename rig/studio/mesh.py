"""What the page's WebGL viewport needs to draw a head as `faces render` does.

The mesh (once per head): triangles in the renderer's order (skin facets, then the cornea
facets its highlight program draws; the page reorders the skin per creased frame as the
renderer does), a quick frame's lighter triangles (the skin decimated, light_skin.py, then
the sclera's and the cornea's, decimated too), the wireframe's edges, per-vertex colours and surface
flags, and the palette's light and tint numbers; for the natural look its per-vertex
albedo, skin and eye data, its uniforms and the lid margins (`natural_look`). Per frame: positions and normals (only
the vertices that changed since the page's last frame, when that is smaller) and the
skin's compression (only its non-zero vertices), as one binary WebSocket message
(`frame_message`).
"""
from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np

from faces_core.head.head import Head
from faces_core.render.palette import Palette
from faces_core.render.renderer import PLAIN_BELOW
from faces_core.render.regions import eye_vertices
from faces_core.render.surface import cornea_vertices, surface_flags, unique_edges, vertex_colors
from rig.studio.light_skin import light_eyes, light_skin

FRAME_MAGIC = 0x46524D31          # "FRM1"
FRAME_HEADER = struct.Struct("<IIIIffIII")  # magic, seq, head_version, vertex count, blush, pallor,
                                             # 1 when the skin's compression (creases) follows,
                                             # vertices sent (all: no index list), compressed vertices


def natural_look(head: Head, palette: Palette) -> tuple[dict[str, Any], list[bytes]]:
    """The natural look's per-head data for the page (faces_core/render/natural.py): its
    uniforms, the light's directions (head coordinates) and SH, the lid margins (sorted by x
    and split between the eyes, as the renderer's eye program reads them), and the
    arrays albedo (rgb), skin (occlusion, roughness, wet, skin) and eye (direction, 1),
    then the brows' and lashes' ribbon vertices (hair.py, 16 float32 each) and their
    triangles (uint32): the refined frame's, then the live tier's (a quick frame's), all
    empty when the head grows no strands."""
    from faces_core.render.hair import head_strands, ribbon_indices, ribbon_vertices
    from faces_core.render.ao import head_occlusion
    from faces_core.render.eye_surface import eye_surface
    from faces_core.render.lighting import look_settings, studio_light
    from faces_core.render.natural import (LID_POINTS, LIVE_STRANDS, LIVE_STRIDE, _at_most, live_tier_first,
                                          look_uniforms, vertex_data)
    from faces_core.render.regions import lid_margins, skin_regions

    eyes = eye_surface(head)
    light = studio_light(palette)
    albedo, skin = vertex_data(head, palette, skin_regions(head), head_occlusion(head),
                               float(look_settings()["skin"]["beard"]))
    eye = np.zeros((head.vertex_count, 4), dtype=np.float32)
    eye[:, :3] = eyes.directions
    eye[:, 3] = eye_vertices(head)
    upper, lower = lid_margins(head, reach=0.008)
    # as the renderer's eye program (LID_SPLIT): each lid's points sorted by x, those of the
    # eye on the -x side first, so a vertex measures only its own eye's lids
    rest = np.asarray(head.positions)
    split_x = float(rest[eye[:, 3] > 0, 0].mean()) if eye[:, 3].any() else 0.0
    upper_lid, lower_lid = (lid[np.argsort(rest[lid, 0], kind="stable")]
                            for lid in (_at_most(np.flatnonzero(m > 0), LID_POINTS) for m in (upper, lower)))
    info = {
        "uniforms": {k: list(v) if isinstance(v, tuple) else v for k, v in look_uniforms(palette, light, eyes).items()},
        "key": light.key.tolist(), "fill": light.fill.tolist(), "rim": light.rim.tolist(),
        "sh": light.sh.astype(np.float32).reshape(-1).tolist(),
        "upper_lid": upper_lid.tolist(), "lower_lid": lower_lid.tolist(), "eye_split_x": split_x,
        "upper_split": int((rest[upper_lid, 0] < split_x).sum()),
        "lower_split": int((rest[lower_lid, 0] < split_x).sum()),
    }
    strands, live = head_strands(head), 0
    if strands is not None:      # in the renderer's order (NaturalLook): the live tier's first
        strands, live = live_tier_first(strands)
    ribbons = np.zeros((0, 16), dtype=np.float32) if strands is None else ribbon_vertices(strands)
    indices = np.zeros(0, dtype=np.uint32) if strands is None else ribbon_indices(strands.count).astype(np.uint32)
    # a quick frame draws the live tier's strands, as the renderer's live tier: the first
    # third, joining every LIVE_STRIDE-th point, this many times as wide; their indices
    # follow the refined frame's
    live_indices = ribbon_indices(live, LIVE_STRIDE).astype(np.uint32) if live else np.zeros(0, dtype=np.uint32)
    info["strand_indices"], info["live_strand_indices"] = int(len(indices)), int(len(live_indices))
    info["live_strand_width"] = float(LIVE_STRANDS)
    indices = np.concatenate([indices, live_indices])
    return info, [albedo.tobytes(), skin.tobytes(), eye.tobytes(), ribbons.tobytes(), indices.tobytes()]


def mesh_arrays(head: Head, palette: Palette) -> tuple[dict[str, Any], bytes]:
    """(JSON description, binary body) of a head's mesh: triangles (uint32), edges
    (uint32), colours (float32 rgb), surface flags (float32: blush weight, skin, cornea)."""
    triangles = np.ascontiguousarray(head.triangles, dtype=np.int32).reshape(-1, 3)
    # As the renderer orders them: within skin and cornea, facets nearest the viewer first,
    # so the depth test rejects what lies behind before it is shaded.
    cornea = cornea_vertices(head)[triangles].any(axis=1)
    depth = np.asarray(head.positions, dtype=np.float64)[triangles][:, :, 2].mean(axis=1)
    front_first = np.argsort(-depth, kind="stable")
    by_depth, cornea = triangles[front_first], cornea[front_first]
    # The sclera's facets end the skin part, so the natural look can draw them, with the
    # cornea's, by its eye shader (the faces look draws them with the skin).
    sclera = eye_vertices(head)[by_depth].any(axis=1) & ~cornea
    skin = by_depth[~cornea & ~sclera]
    ordered = np.concatenate([skin, by_depth[sclera], by_depth[cornea]]).astype(np.uint32)
    # A quick frame's element buffer: the skin decimated (light_skin.py: a third of its
    # facets, on its own vertices, where the colour changes kept) ...
    natural, natural_parts = natural_look(head, palette)
    albedo = np.frombuffer(natural_parts[0], dtype=np.float32).reshape(-1, 3)     # (as sent)
    occlusion = np.frombuffer(natural_parts[1], dtype=np.float32).reshape(-1, 4)[:, :1]
    quick_skin = light_skin(head, skin, np.hstack([albedo, occlusion]))
    # ... then the sclera's and the cornea's facets, each decimated (light_eyes: about half,
    # the limbus, the pupil's edge and the eyeball along the lids' edges kept)
    directions = np.frombuffer(natural_parts[2], dtype=np.float32).reshape(-1, 4)[:, :3]
    quick_sclera = light_eyes(head, by_depth[sclera], directions)
    quick_cornea = light_eyes(head, by_depth[cornea], directions)
    quick = np.concatenate([quick_skin, quick_sclera, quick_cornea]).astype(np.uint32)
    edges = unique_edges(triangles).astype(np.uint32)
    colors = vertex_colors(head, palette).astype(np.float32)
    flags = surface_flags(head, palette).astype(np.float32)
    rest = np.ascontiguousarray(head.positions, dtype=np.float32)     # where creases are laid out
    parts = [ordered.tobytes(), edges.tobytes(), colors.tobytes(), flags.tobytes(), rest.tobytes(), *natural_parts,
             quick.tobytes()]
    light = palette.light
    bg = np.asarray(palette.background)
    info = {
        "vertices": int(head.vertex_count),
        "skin_indices": int((~cornea).sum()) * 3, "cornea_indices": int(cornea.sum()) * 3,
        "edge_indices": int(len(edges)) * 2,
        "sclera_indices": int(sclera.sum()) * 3,
        "light_skin_indices": int(len(quick_skin)) * 3,    # a quick frame's skin, then its sclera and cornea
        "light_sclera_indices": int(len(quick_sclera)) * 3, "light_cornea_indices": int(len(quick_cornea)) * 3,
        "natural": natural,
        "plain_below": PLAIN_BELOW,    # compression below which a corner is drawn without creases
        "lengths": [len(p) for p in parts],
        "uniforms": {
            "u_light_color": [float(c) * light.intensity for c in light.color],
            "u_ambient": float(light.ambient),
            "u_highlight_strength": float(palette.highlight_strength),
            "u_highlight_shininess": float(palette.highlight_shininess),
            "u_catchlight": [float(c) for c in palette.catchlight],
            "u_blush_color": [float(c) for c in palette.blush_color],
            "u_blush_strength": float(palette.blush_strength),
            "u_pallor_desaturate": float(palette.pallor_desaturate),
            "u_pallor_lighten": float(palette.pallor_lighten),
            "u_crease_depth": float(getattr(palette, "crease_depth", 0.0)),
            "u_crease_spacing": float(getattr(palette, "crease_spacing", 0.02)),
            "u_crease_color": [float(c) for c in getattr(palette, "crease_color", (0.0, 0.0, 0.0))],
            "u_contrast": [0.0, 0.0, 0.0] if float(bg @ (0.299, 0.587, 0.114)) > 0.5 else [1.0, 1.0, 1.0],
        },
        "towards_light": [float(c) for c in light.towards_light()],
        "background": [float(c) for c in palette.background],
    }
    return info, b"".join(parts)


def mesh_message(head: Head, palette: Palette, head_version: int) -> bytes:
    """The mesh as one binary message: 'MSH1', JSON length, JSON, then the arrays."""
    info, body = mesh_arrays(head, palette)
    info["head_version"] = head_version
    text = json.dumps(info).encode("utf-8")
    pad = (-len(text)) % 4
    text += b" " * pad
    return b"MSH1" + struct.pack("<I", len(text)) + text + body


def frame_message(positions: np.ndarray, normals: np.ndarray, seq: int, head_version: int,
                  tint: dict[str, float], compression: np.ndarray | None = None,
                  before: tuple[np.ndarray, np.ndarray] | None = None) -> bytes:
    """One frame: header, then positions and normals, then (when the engine gave it) the
    skin's compression; float32 xyz each, uint32 vertex indices.

    `before` is the (positions, normals) the page already has: then only the vertices
    whose position or normal differ are sent, after their indices, when that is smaller
    than all of them. The compression is sent for its non-zero vertices only (the page
    zeros the rest). Values are sent as they are: the page's face is exactly the server's.
    """
    pos = np.ascontiguousarray(positions, dtype=np.float32)
    nor = np.ascontiguousarray(normals, dtype=np.float32)
    n = len(pos)
    parts: list[bytes] = []
    sent = n
    if before is not None and before[0].shape == pos.shape:
        changed = np.flatnonzero((pos != before[0]).any(axis=1) | (nor != before[1]).any(axis=1))
        if len(changed) * 28 < n * 24:        # index + position + normal vs all positions + normals
            sent = len(changed)
            parts += [changed.astype("<u4").tobytes(), pos[changed].tobytes(), nor[changed].tobytes()]
    if sent == n:
        parts += [pos.tobytes(), nor.tobytes()]
    compressed = 0
    if compression is not None:
        comp = np.ascontiguousarray(compression, dtype=np.float32)
        nonzero = np.flatnonzero(comp.any(axis=1))
        compressed = len(nonzero)
        parts += [nonzero.astype("<u4").tobytes(), comp[nonzero].tobytes()]
    header = FRAME_HEADER.pack(FRAME_MAGIC, seq & 0xFFFFFFFF, head_version, n,
                               float(tint.get("blush", 0.0)), float(tint.get("pallor", 0.0)),
                               int(compression is not None), sent, compressed)
    return header + b"".join(parts)
