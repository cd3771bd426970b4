"""Ambient occlusion baked once per head, per vertex, on the CPU.

Each vertex stands for a small disc (a third of the area of the facets around it, facing
along its normal). A vertex is occluded by the discs near it that lie above its tangent
plane, each by the solid angle it covers seen from there (Bunnell, GPU Gems 2 ch. 14).
A second pass lets every disc occlude only as much as it is itself lit, so stacked discs
(a nostril's walls, the folds of an ear) do not darken twice. Only discs within
`OCCLUSION_REACH` count: the bake darkens nostrils, mouth corners, eye sockets, the eyes
under the lids and ear folds, not the face as a whole.

The teeth and tongue are baked apart, against each other only: at rest the lips close in
front of them, but whenever they are seen the lips have parted, so the lips' shadow at
rest would paint the enamel grey in every open mouth (the mouth's lining behind them is
lit evenly by `MOUTH_LINING` whatever the bake at rest says, so its stretched walls read as
one soft dark, not lit stripes). The mouth is a cavity the light enters only through the
lips: `mouth_light` falls off with the depth behind the inner lips, so the incisors are
lit as the face is, the teeth towards the corners (the cheeks' shadow: a real open mouth's
dark corridors beside the teeth) and the throat less and less. It dims the mouth's parts'
occlusion here (the environment's light) and their albedo in the natural look (the
direct light the lips and cheeks keep out).

The result depends only on the head's rest geometry and is kept per head (by a digest
of its positions and triangles), so every renderer and export of one head bakes it once.
"""
from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np
from scipy.sparse import coo_matrix
from scipy.spatial import cKDTree

from faces_core.geometry import vertex_normals
from faces_core.head.head import Head

OCCLUSION_REACH = 0.09        # head units (a head is about 1 unit tall): about 2.5 cm
MOUTH_PARTS = ("teeth", "tongue")   # materials baked against each other only
MOUTH_LINING = 1.0            # the mouth's lining, evenly, before mouth_light
MOUTH_FRONT = 0.024           # head units (6 mm) behind the inner lips: lit as the face is (the incisors)
MOUTH_FALLOFF = 0.1           # head units: the light falls to 1/e this much further in ...
MOUTH_SCATTER = 0.2           # ... down to this share, scattered round the cavity's walls
_CACHE: OrderedDict[bytes, np.ndarray] = OrderedDict()
_CACHE_SIZE = 8


def head_digest(head: Head) -> bytes:
    """A key for the head's rest geometry."""
    digest = hashlib.blake2b(digest_size=16)
    digest.update(np.ascontiguousarray(head.positions, dtype=np.float32).tobytes())
    digest.update(np.ascontiguousarray(head.triangles, dtype=np.int32).tobytes())
    return digest.digest()


def vertex_areas(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(N,) a third of the area of the triangles around each vertex."""
    a, b, c = (positions[triangles[:, k]] for k in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    out = np.zeros(len(positions))
    for k in range(3):
        out += np.bincount(triangles[:, k], weights=area / 3.0, minlength=len(positions))
    return out


def bake_occlusion(positions: np.ndarray, triangles: np.ndarray, reach: float = OCCLUSION_REACH) -> np.ndarray:
    """(N,) float32 accessibility in [0, 1] (1 = open sky, 0 = fully enclosed)."""
    p = np.asarray(positions, dtype=np.float64)
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    n = vertex_normals(p.astype(np.float32), tri).astype(np.float64)
    area = vertex_areas(p, tri)
    pairs = cKDTree(p).query_pairs(reach, output_type="ndarray")
    if len(pairs) == 0:
        return np.ones(len(p), dtype=np.float32)
    i = np.concatenate([pairs[:, 0], pairs[:, 1]])     # receiver
    j = np.concatenate([pairs[:, 1], pairs[:, 0]])     # emitter
    v = p[j] - p[i]
    d2 = np.maximum(np.einsum("ij,ij->i", v, v), 1e-12)
    d = np.sqrt(d2)
    cos_receiver = np.einsum("ij,ij->i", n[i], v) / d
    cos_emitter = np.abs(np.einsum("ij,ij->i", n[j], v)) / d   # either face of a disc occludes
    solid = 1.0 - 1.0 / np.sqrt(1.0 + area[j] / (np.pi * d2))
    # Discs barely above the tangent plane are the vertex's own smooth neighbourhood.
    term = solid * np.clip(cos_emitter, 0.0, 1.0) * np.clip(4.0 * cos_receiver - 0.4, 0.0, 1.0)
    # Fade out towards the reach so the bake has no visible edge.
    term *= np.clip(1.0 - d / reach, 0.0, 1.0) ** 2 * 2.0
    m = coo_matrix((term, (i, j)), shape=(len(p), len(p))).tocsr()
    first = np.clip(1.0 - m @ np.ones(len(p)), 0.0, 1.0)
    second = np.clip(1.0 - m @ first, 0.0, 1.0)
    return (0.5 * (first + second)).astype(np.float32)


def mouth_parts(head: Head) -> np.ndarray:
    """(N,) bool: the teeth and tongue, which are baked against each other only."""
    return head.materials_mask(MOUTH_PARTS)


def mouth_light(head: Head) -> np.ndarray:
    """(N,) float32 share of the light that reaches each vertex of the mouth's inside (the
    teeth, tongue and lining) through the lips, by its depth behind the inner lips; 1
    elsewhere, and everywhere on a head without the inner lips' landmarks."""
    light = np.ones(head.vertex_count, dtype=np.float32)
    names = ("upper_lip_inner", "lower_lip_inner")
    inside = mouth_parts(head) | (head.material_mask("mouth") if "mouth" in head.material_names else False)
    if not all(n in head.landmarks for n in names) or not np.any(inside):
        return light
    p = np.asarray(head.positions, dtype=np.float64)
    front = float(np.mean([p[head.landmarks[n], 2] for n in names]))
    depth = np.maximum(front - p[inside, 2] - MOUTH_FRONT, 0.0)
    light[inside] = MOUTH_SCATTER + (1.0 - MOUTH_SCATTER) * np.exp(-depth / MOUTH_FALLOFF)
    return light


def head_occlusion(head: Head) -> np.ndarray:
    """(N,) float32 accessibility of the head's vertices at rest, baked once per head."""
    key = head_digest(head)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    ao = bake_occlusion(head.positions, head.triangles)
    parts = mouth_parts(head)
    if parts.any():
        tri = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
        own = tri[parts[tri].all(axis=1)]
        ids, local = np.unique(own, return_inverse=True)
        if len(ids):
            ao[ids] = bake_occlusion(np.asarray(head.positions)[ids], local.reshape(-1, 3))
    if "mouth" in head.material_names:
        lining = head.material_mask("mouth")
        ao[lining] = MOUTH_LINING
    ao *= mouth_light(head)
    _CACHE[key] = ao
    if len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return ao
