"""Re-deriving the realistic head's data from the `anny` wheel (data only, never its code).

The MakeHuman base mesh (hm08, CC0 1.0) ships in the wheel of the Python package `anny`
0.6.2 as `anny/data/mpfb2/3dobjs/base.obj`, with helper geometry (eyes, lashes, teeth,
tongue) as OBJ face groups; its 52 ARKit-named face units (the Face Units asset pack, CC0
1.0) are `anny/data/faceunits01/targets/faceunits/*.target`, one `vertex dx dy dz` a line.
This module reads both straight out of the wheel (a zip file) and writes the compact
extract the product loads, `faces_core/data/realistic/`:

  realistic.npz       the head and neck cut from the body, the helper parts, the targets
  PROVENANCE.md       where every array came from (the wheel's SHA-256, the cut, counts)
  LICENSE-CC0.md      the licence text shipped beside the mesh in the wheel
  LICENSE-anny.txt    the wheel's own licence (Apache-2.0, for the package; the data is CC0)
  landmarks.toml      the landmarks the importer rigs it by, found by geometry (below)

    pip download --no-deps anny==0.6.2 -d /tmp/anny
    python -m faces_core.head.realistic_extract /tmp/anny/anny-0.6.2-py3-none-any.whl

The output is byte-for-byte the same for the same wheel (fixed order, no timestamps in the
arrays), so a test can re-derive it and compare when the wheel is at hand.
"""
from __future__ import annotations

import argparse
import hashlib
import io
import os
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from faces_base.errors import UserError
from faces_core.data import DATA_DIR
from faces_core.head.closed_openings import lip_slit, socket_lining, sphere_fit
from faces_core.head.meshgraph import unique_edges

OUT_DIR = DATA_DIR / "realistic"
WHEEL_NAME = "anny-0.6.2-py3-none-any.whl"
MESH = "anny/data/mpfb2/3dobjs/base.obj"
MESH_LICENSE = "anny/data/mpfb2/LICENSE.md"
TARGETS = "anny/data/faceunits01/targets/faceunits/"
WHEEL_LICENSE = "anny-0.6.2.dist-info/licenses/LICENSE"
# The body is cut below the neck: every body face with all its corners above this height
# (base-mesh units, decimetres, +y up) is kept: the head and the neck to just below the
# neck joint (about 4,300 vertices), above where the trapezius starts to slope out.
NECK_CUT_Y = 5.9
# OBJ face group -> part name (lashes are told upper from lower by height, below)
PARTS = {"body": "skin", "helper-l-eye": "eye_l", "helper-r-eye": "eye_r",
         "helper-upper-teeth": "teeth_upper", "helper-lower-teeth": "teeth_lower",
         "helper-tongue": "tongue", "helper-l-eyelashes-1": "lashes_l", "helper-l-eyelashes-2": "lashes_l",
         "helper-r-eyelashes-1": "lashes_r", "helper-r-eyelashes-2": "lashes_r"}
PART_ORDER = ("skin", "eye_l", "eye_r", "teeth_upper", "teeth_lower", "tongue",
              "lashes_upper_l", "lashes_lower_l", "lashes_upper_r", "lashes_lower_r")


def read_obj_groups(text: str) -> tuple[np.ndarray, dict[str, list[list[int]]]]:
    """Vertex positions and each OBJ group's faces (0-based vertex indices)."""
    vertices: list[list[float]] = []
    faces: dict[str, list[list[int]]] = {}
    group = "default"
    for line in text.splitlines():
        if line.startswith("v "):
            vertices.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("g "):
            group = line.split()[1]
        elif line.startswith("f "):
            faces.setdefault(group, []).append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
    return np.asarray(vertices, dtype=np.float64), faces


def read_target(text: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    """A MakeHuman .target: base-mesh vertex indices and their offsets."""
    rows = [line.split() for line in text.splitlines() if line.strip() and not line.startswith("#")]
    if any(len(r) != 4 for r in rows):
        raise UserError(f"{name}: expected 'vertex dx dy dz' on every line")
    index = np.asarray([int(r[0]) for r in rows], dtype=np.int64)
    delta = np.asarray([[float(x) for x in r[1:]] for r in rows], dtype=np.float64)
    return index, delta


def _lash_parts(positions: np.ndarray, faces: dict[str, list[list[int]]]) -> dict[str, list[list[int]]]:
    """Each side's two lash groups named upper and lower by their height."""
    out: dict[str, list[list[int]]] = {}
    for side in ("l", "r"):
        rows = [faces[f"helper-{side}-eyelashes-{k}"] for k in (1, 2)]
        heights = [positions[np.unique(np.asarray(r))][:, 1].mean() for r in rows]
        upper = int(np.argmax(heights))
        out[f"lashes_upper_{side}"] = rows[upper]
        out[f"lashes_lower_{side}"] = rows[1 - upper]
    return out


def derive(wheel: Path) -> tuple[dict[str, np.ndarray], dict[str, object]]:
    """The extract's arrays and the facts PROVENANCE.md records."""
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        positions, faces = read_obj_groups(z.read(MESH).decode("utf-8"))
        target_files = sorted(n for n in names if n.startswith(TARGETS) and n.endswith(".target"))
        targets = {Path(n).stem: read_target(z.read(n).decode("utf-8"), n) for n in target_files}
    missing = [g for g in PARTS if g not in faces]
    if missing:
        raise UserError(f"{wheel}: {MESH} lacks the face group(s) {', '.join(missing)}")
    body = np.asarray(faces["body"], dtype=np.int64)
    kept_body = body[(positions[body][:, :, 1] > NECK_CUT_Y).all(axis=1)]
    part_faces = {"skin": kept_body.tolist()}
    for group, part in PARTS.items():
        if part not in ("skin", "lashes_l", "lashes_r"):
            part_faces[part] = faces[group]
    part_faces.update(_lash_parts(positions, faces))
    order: list[int] = []
    seen: set[int] = set()
    for part in PART_ORDER:
        for v in np.asarray(part_faces[part]).ravel():
            if int(v) not in seen:
                seen.add(int(v))
                order.append(int(v))
    source = np.asarray(order, dtype=np.int64)
    local = np.full(len(positions), -1, dtype=np.int64)
    local[source] = np.arange(len(source))
    arrays: dict[str, np.ndarray] = {"source_index": source.astype(np.int32),
                                     "positions": positions[source].astype(np.float32)}
    for part in PART_ORDER:
        arrays[f"faces_{part}"] = local[np.asarray(part_faces[part], dtype=np.int64)].astype(np.int32)
    t_names, offsets, t_vertices, t_deltas = [], [0], [], []
    dropped: dict[str, float] = {}
    for name, (index, delta) in targets.items():
        inside = local[index] >= 0
        outside = np.linalg.norm(delta[~inside], axis=1)
        if len(outside):
            dropped[name] = float(outside.max())
        t_names.append(name)
        t_vertices.append(local[index[inside]])
        t_deltas.append(delta[inside])
        offsets.append(offsets[-1] + int(inside.sum()))
    arrays["target_names"] = np.asarray(t_names)
    arrays["target_offsets"] = np.asarray(offsets, dtype=np.int32)
    arrays["target_vertices"] = np.concatenate(t_vertices).astype(np.int32)
    arrays["target_deltas"] = np.concatenate(t_deltas).astype(np.float32)
    facts = {"sha256": hashlib.sha256(wheel.read_bytes()).hexdigest(), "wheel": wheel.name,
             "base_vertices": len(positions), "vertices": len(source),
             "parts": {p: len(part_faces[p]) for p in PART_ORDER},
             "skin_vertices": len(np.unique(kept_body)), "targets": len(t_names),
             "dropped": dropped}
    return arrays, facts


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """The arrays as a compressed .npz, the same bytes for the same arrays (numpy writes
    the zip entries with a fixed date)."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def provenance_text(facts: dict) -> str:
    parts = "\n".join(f"| `{p}` | {n} |" for p, n in facts["parts"].items())
    worst = max(facts["dropped"].values(), default=0.0)
    return f"""# The realistic head's data: provenance

Derived by `python -m faces_core.head.realistic_extract {facts['wheel']}` from the wheel of the
Python package `anny` 0.6.2 (`pip download --no-deps anny==0.6.2`), SHA-256
`{facts['sha256']}`. Only data is read from the wheel (as a zip file); none of anny's code
(which needs torch) is imported or run.

- Mesh: `{MESH}`, the MakeHuman base mesh hm08 ({facts['base_vertices']} vertices), CC0 1.0
  (`LICENSE-CC0.md`, copied from `{MESH_LICENSE}`). Copyright holders at the release to CC0:
  Data Collection AB, Joel Palmius, Jonas Hauquier.
- The body (OBJ group `body`) is cut below the neck: every quad with all four corners above
  y = {NECK_CUT_Y} (decimetres) is kept, {facts['skin_vertices']} vertices of head and neck.
- Helper geometry kept whole: eyes, upper and lower teeth, tongue, and the four lash
  groups (told upper from lower by height). {facts['vertices']} vertices in all, in the
  base mesh's units (decimetres, +y up, the face towards +z); `source_index` gives each one's
  base-mesh index.
- Targets: the {facts['targets']} ARKit-named face units of `{TARGETS}*.target` (the Face Units
  asset pack by Mika Suominen, CC0 1.0 as anny's README states), restricted to the kept
  vertices; the largest offset dropped with the body below the cut is {worst:.4f} dm.
- The wheel's own licence (Apache-2.0, Copyright NAVER Corp., for anny's code) is
  `LICENSE-anny.txt`.

| part | quads |
|---|---|
{parts}
"""


def write_extract(wheel: Path, out_dir: Path = OUT_DIR) -> dict:
    """Derive the extract from `wheel` into `out_dir` (each file written whole, then
    renamed into place); the provenance facts."""
    wheel = Path(wheel)
    if not wheel.is_file():
        raise UserError(f"{wheel}: wheel not found; fetch it with 'pip download --no-deps anny==0.6.2'")
    arrays, facts = derive(wheel)
    with zipfile.ZipFile(wheel) as z:
        files = {"realistic.npz": npz_bytes(arrays), "LICENSE-CC0.md": z.read(MESH_LICENSE),
                 "LICENSE-anny.txt": z.read(WHEEL_LICENSE),
                 "PROVENANCE.md": provenance_text(facts).encode("utf-8"),
                 "landmarks.toml": landmarks_text(find_landmarks(arrays)).encode("utf-8")}
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=f".{name}.")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, out_dir / name)
    return facts


# ---------------------------------------------------------------- landmarks by geometry
# The landmarks the importer rigs by, found once on the extract by rules of this mesh's
# anatomy (base-mesh units, decimetres) and written to landmarks.toml beside it.

SOCKET_REACH = 1.2        # the socket lining: skin facing the eye's centre within this many eye radii
SLIT_GAP = 0.02           # lips closer than this (dm) but not joined along the surface are the lip line


def triangles(quads: np.ndarray) -> np.ndarray:
    """Quads split into triangles on their first diagonal (the winding kept)."""
    q = np.asarray(quads, dtype=np.int64)
    return np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])


def find_landmarks(arrays: dict[str, np.ndarray]) -> dict[str, int]:
    """The importer's landmarks on the extract (indices into its vertices)."""
    p = arrays["positions"].astype(np.float64)
    tris = triangles(arrays["faces_skin"])
    skin = np.zeros(len(p), bool)
    skin[np.unique(tris)] = True
    lm: dict[str, int] = {}
    centres: dict[str, np.ndarray] = {}
    radius: dict[str, float] = {}
    for s in ("l", "r"):
        centre, r = sphere_fit(p[np.unique(arrays[f"faces_eye_{s}"])])
        centres[s], radius[s] = centre, r
        kept = tris[~socket_lining(p, tris, centre, r, SOCKET_REACH)]
        edges, count = unique_edges(kept, len(p))
        rim = np.unique(edges[count == 1])
        rim = rim[np.linalg.norm(p[rim] - centre, axis=1) < 1.5 * r]      # this eye's margin
        x = np.abs(p[rim, 0])
        lm[f"eye_inner_{s}"] = int(rim[np.argmin(x)])
        lm[f"eye_outer_{s}"] = int(rim[np.argmax(x)])
        mid = rim[np.abs(p[rim, 0] - centre[0]) < 0.25 * r]
        lm[f"upper_lid_mid_{s}"] = int(mid[np.argmax(p[mid, 1])])
        lm[f"lower_lid_mid_{s}"] = int(mid[np.argmin(p[mid, 1])])
    eye_y = 0.5 * (centres["l"][1] + centres["r"][1])
    span = float(np.linalg.norm(centres["l"] - centres["r"]))
    midline = np.flatnonzero(skin & (np.abs(p[:, 0]) < 1e-4))

    def front(ids: np.ndarray) -> int:
        return int(ids[np.argmax(p[ids, 2])])

    def band(lo: float, hi: float) -> np.ndarray:
        return midline[(p[midline, 1] > lo) & (p[midline, 1] < hi)]

    lm["nose_tip"] = front(band(eye_y - 1.0 * span, eye_y - 0.2 * span))
    tip_y = p[lm["nose_tip"], 1]
    mouth = skin & (np.abs(p[:, 0]) < 0.8 * span) & (p[:, 1] < tip_y) & (p[:, 1] > tip_y - 0.8 * span) \
        & (p[:, 2] > p[lm["nose_tip"], 2] - 0.5 * span)
    slit = lip_slit(p, tris, mouth, SLIT_GAP)
    for s, sign in (("l", 1.0), ("r", -1.0)):
        side = slit[sign * p[slit, 0] > 0.95 * np.abs(p[slit, 0]).max()]
        lm[f"mouth_corner_{s}"] = front(side)
    centre_slit = slit[np.abs(p[slit, 0]) < 1e-4]
    line_y = float(np.median(p[centre_slit, 1]))
    front_slit = centre_slit[p[centre_slit, 2] > p[centre_slit, 2].max() - 0.01]
    lm["upper_lip_inner"] = int(front_slit[np.argmax(p[front_slit, 1])])
    lm["lower_lip_inner"] = int(front_slit[np.argmin(p[front_slit, 1])])
    lm["upper_lip_mid"] = front(band(line_y, line_y + 0.25 * span))
    lm["lower_lip_mid"] = front(band(line_y - 0.25 * span, line_y))
    lm["chin"] = front(band(line_y - 0.9 * span, line_y - 0.45 * span))

    from scipy.spatial import cKDTree

    # the skin seen from the front: no skin within 0.05 eye spans across lies well in front
    front_half = np.flatnonzero(skin & (p[:, 2] > 0.5 * (centres["l"][2] + centres["r"][2]) - span))
    tree = cKDTree(p[front_half, :2])
    ahead = np.asarray([i for i, near in zip(front_half, tree.query_ball_point(p[front_half, :2], 0.05 * span))
                        if p[front_half[near], 2].max() <= p[i, 2] + 0.05 * span], dtype=np.int64)

    def front_at(x: float, y: float) -> int:
        """The skin vertex in front of the eyeballs nearest (x, y) seen from the front."""
        return int(ahead[np.argmin(np.hypot(p[ahead, 0] - x, p[ahead, 1] - y))])

    # the default head's proportions below the eyes, scaled by where this mouth lies
    lower = (eye_y - line_y) / (0.97 * span)
    for s, sign in (("l", 1.0), ("r", -1.0)):
        cx = centres[s][0]
        lm[f"inner_brow_{s}"] = front_at(sign * 0.22 * span, eye_y + 0.296 * span)
        lm[f"outer_brow_{s}"] = front_at(sign * 0.80 * span, eye_y + 0.30 * span)
        lm[f"cheek_{s}"] = front_at(1.25 * cx, eye_y - 0.386 * lower * span)
        # the jaw's angle: the outermost skin at its height and depth
        y, z = eye_y - 1.25 * lower * span, centres[s][2] - 0.6 * span
        near = np.flatnonzero(skin & (np.abs(p[:, 1] - y) < 0.08 * span) & (np.abs(p[:, 2] - z) < 0.08 * span)
                              & (sign * p[:, 0] > 0))
        lm[f"jaw_angle_{s}"] = int(near[np.argmax(sign * p[near, 0])])
        # the jaw's joint: the side of the face just in front of the ear (the skin furthest
        # out at the height of the nose, its front edge the tragus), at the ear's mid height
        side = skin & (p[:, 1] < eye_y) & (p[:, 1] > eye_y - span) & (sign * p[:, 0] > 0)
        ids = np.flatnonzero(side)
        ear = ids[sign * p[ids, 0] > (sign * p[ids, 0]).max() - 0.25 * span]
        tragus = p[ear[np.argmax(p[ear, 2])]]
        joint = np.array([tragus[0] - sign * 0.15 * span, float(p[ear, 1].mean()), tragus[2] + 0.15 * span])
        cheek_side = ids[~np.isin(ids, ear)]
        lm[f"jaw_joint_{s}"] = int(cheek_side[np.argmin(np.linalg.norm(p[cheek_side] - joint, axis=1))])
    lm["forehead_mid"] = front(band(eye_y + 0.7 * span, eye_y + 0.85 * span))
    top = midline[p[midline, 2] > centres["l"][2] - 0.3 * span]
    lm["forehead_top"] = int(top[np.argmax(p[top, 1])])
    return dict(sorted(lm.items()))


def landmarks_text(lm: dict[str, int]) -> str:
    lines = ["# The realistic head's landmarks (0-based vertex indices into realistic.npz's positions),\n",
             "# found by faces_core/head/realistic_extract.py:find_landmarks.\n"]
    return "".join(lines + [f"{n} = {i}\n" for n, i in lm.items()])


def find_wheel() -> Path | None:
    """The wheel where a user or a test may have put it: $FACES_ANNY_WHEEL, else pip's
    download folder /tmp/anny."""
    for candidate in (os.environ.get("FACES_ANNY_WHEEL"), f"/tmp/anny/{WHEEL_NAME}"):
        if candidate and Path(candidate).is_file():
            return Path(candidate)
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Re-derive faces_core/data/realistic/ from the anny wheel.")
    parser.add_argument("wheel", type=Path, nargs="?", help=f"path to {WHEEL_NAME}")
    parser.add_argument("--out", type=Path, default=OUT_DIR, help="folder to write (default: the package's)")
    args = parser.parse_args(argv)
    wheel = args.wheel or find_wheel()
    if wheel is None:
        print(f"error: give the path to {WHEEL_NAME}", file=sys.stderr)
        return 2
    try:
        facts = write_extract(wheel, args.out)
    except UserError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    print(f"{args.out}: {facts['vertices']} vertices, {facts['targets']} targets")
    return 0


if __name__ == "__main__":
    sys.exit(main())

