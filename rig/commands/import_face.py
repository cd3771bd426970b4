"""`faces import-face FACE.obj --landmarks LANDMARKS.toml`: make a rigged head from a foreign mesh."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from faces_core.head.head import Head
from faces_core.head.rigging import face_units
from faces_base.errors import UserError

if TYPE_CHECKING:
    from faces_core.head.importer import ImportReport

EPILOG = """\
examples:
  faces import-face scan.obj --landmarks scan_landmarks.toml
  faces import-face scan.obj --landmarks scan_landmarks.toml --out scan.head
  faces import-face digitised.pts --landmarks digitised_landmarks.toml --out man.head
  faces render smile.txt --head scan.head --out frames/

The landmarks file is TOML, one 0-based vertex index per landmark name (for a
.pts file, the points counted from 0 in file order):
  nose_tip = 1
  mouth_corner_l = 291      # the subject's left
Every landmark rigging needs must be there (inner_brow_l/r, outer_brow_l/r,
upper_lid_mid_l/r, lower_lid_mid_l/r, eye_inner_l/r, eye_outer_l/r, nose_tip,
mouth_corner_l/r, upper_lip_mid, lower_lip_mid, upper_lip_inner, lower_lip_inner,
chin, cheek_l/r, forehead_mid, forehead_top, jaw_angle_l/r); a missing one is named.
Optional ones improve the fit: nasion, subnasale, ear_l/r, neck_front, neck_back.
A full head (skull, ears, neck, shoulders) works as well as a face mask: parts are
found along the surface from their landmarks, openings the mesh already has are
used as they are, and a neck below the jaw gets rows that hold the shoulders still.
A mesh's own eyes, teeth, tongue and lashes are used when its OBJ groups (or objects)
are named for them ("eye", "teeth"/"tooth" with "upper"/"lower", "tongue", "lash"):
the eyes place the eyeballs, the lower teeth and tongue move with the jaw, the lashes
follow the lids. Sockets lined with inward-turned skin are cut at the lid margins, and
lips that touch without being joined are left as they are; a mesh without teeth or a
tongue has them fitted behind its lips. Every import is calibrated so its action units
move as far as the default head's, at its own face size.
The import's time, parts, openings (found or cut) and neck rows are printed, with a
warning for a part that looks too large or too far from its landmarks. Without --out
a summary of the imported head is printed too.
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "import-face", help="turn a face mesh (.obj or .pts) and its landmarks into a rigged head",
        description="Import a face of any topology: normalise it into the head box, open the\n"
                    "eyes and mouth, add eyeballs and a mouth interior, mark lids, lips and\n"
                    "regions from the landmarks, and place the muscles.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("mesh", type=Path, metavar="FACE.obj",
                        help="the face mesh: Wavefront .obj, or a thesis head data file .pts")
    parser.add_argument("--landmarks", type=Path, required=True, metavar="LANDMARKS.toml",
                        help="landmark name = 0-based vertex index, one per line")
    parser.add_argument("--out", type=Path, metavar="HEAD.head",
                        help="write the rigged head here (.head keeps everything; .pts and "
                             ".obj keep only the geometry)")
    parser.set_defaults(func=run)


def summary(head: Head) -> str:
    """A few lines describing an imported head."""
    units = face_units(head)
    lo, hi = head.positions.min(axis=0), head.positions.max(axis=0)
    kinds = {k: sum(m.kind == k for m in head.muscles) for k in ("linear", "sphincter", "sheet")}
    return "\n".join([
        f"head {head.name!r}: {head.vertex_count} vertices, {len(head.triangles)} triangles "
        f"(skin {len(head.group('skin'))}, eyeballs {len(head.group('eyeball_l'))} + "
        f"{len(head.group('eyeball_r'))}, mouth {len(head.groups.get('mouth', []))})",
        f"box: x {lo[0]:+.3f}..{hi[0]:+.3f}  y {lo[1]:+.3f}..{hi[1]:+.3f}  z {lo[2]:+.3f}..{hi[2]:+.3f}",
        f"eye span {units.span:.3f}, face height {units.height:.3f} (head units)",
        f"muscles: {len(head.muscles)} ({kinds['linear']} linear, {kinds['sphincter']} sphincter, "
        f"{kinds['sheet']} sheet)",
        f"lids: upper {len(head.group('lid_upper_l'))}/{len(head.group('lid_upper_r'))}, "
        f"lower {len(head.group('lid_lower_l'))}/{len(head.group('lid_lower_r'))} vertices; "
        f"lips {len(head.group('lips'))}; jaw-following {int(np.sum(head.weights['jaw'] > 0.5))}",
    ])


def print_report(report: ImportReport) -> None:
    """The import's findings on stdout, its warnings on stderr."""
    for line in report.lines():
        if line.startswith("warning: "):
            print(line, file=sys.stderr)
        else:
            print(line)


def run(args: argparse.Namespace) -> int:
    if not args.mesh.is_file():
        raise UserError(f"face mesh not found: {args.mesh}")
    if not args.landmarks.is_file():
        raise UserError(f"landmarks file not found: {args.landmarks}")
    from faces_core.head.importer import import_face_with_report  # scipy: loaded when importing only

    head, report = import_face_with_report(args.mesh, args.landmarks)
    print_report(report)
    if args.out is None:
        print(summary(head))
        return 0
    try:
        from faces_core.head.files import write_head
    except ImportError:
        raise UserError("writing head files is not available in this installation "
                        "(faces_core.head.files is missing)") from None
    write_head(head, args.out)
    print(f"wrote {args.out} ({head.vertex_count} vertices, {len(head.muscles)} muscles)")
    return 0
