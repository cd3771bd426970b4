"""Muscles: rigging and zone preparation per head, and each muscle kind's contraction beside the per-vertex reference.

On the default head: how long rigging takes (placing every muscle, domains, jaw and
neck weights), how long importing its skin as a foreign mesh takes (reading, opening,
eyeballs, lids, regions and rigging), how long preparing the candidate zones takes, and
for each kind (linear, sphincter, sheet) the mean time of one contraction at T = 0.7
from the vectorised kernel and from the plain per-vertex reference
(rig.benchmarks.muscle_reference) over the same domain.
"""
from __future__ import annotations

import argparse
import copy
import tempfile
from pathlib import Path

import numpy as np

from rig.benchmarks import muscle_reference
from rig.benchmarks.report import time_per_call

def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--min-time", type=float, default=0.3, metavar="S",
                        help="seconds to spend timing each figure (default 0.3)")
    parser.add_argument("--no-reference", action="store_true",
                        help="skip timing the per-vertex reference")


def _import_ms(head, min_time: float) -> float:
    """Importing the default head's skin and lids as if it were a foreign OBJ mesh."""
    from faces_core.head.importer import import_face
    from faces_core.head.rigging import REQUIRED_LANDMARKS

    keep = np.unique(np.concatenate([head.group(g) for g in (
        "skin", "lid_upper_l", "lid_upper_r", "lid_lower_l", "lid_lower_r")]))
    inside = np.zeros(head.vertex_count, bool)
    inside[keep] = True
    renumber = np.full(head.vertex_count, -1)
    renumber[keep] = np.arange(len(keep))
    tris = renumber[head.triangles[inside[head.triangles].all(axis=1)]]
    with tempfile.TemporaryDirectory() as folder:
        mesh, marks = Path(folder) / "face.obj", Path(folder) / "face.toml"
        mesh.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in head.positions[keep])
                        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in tris))
        marks.write_text("".join(f"{n} = {renumber[head.landmarks[n]]}\n" for n in REQUIRED_LANDMARKS))
        return 1e3 * time_per_call(lambda: import_face(mesh, marks), min_time=min_time, min_calls=3)


def run(args: argparse.Namespace) -> dict:
    from faces_core import load_head
    from faces_core.engine.muscles import contract, prepare_head_muscles
    from faces_core.head.rigging import rig_head

    head = load_head()
    bare = copy.deepcopy(head)
    bare.muscles = []
    figures: dict = {"vertices": head.vertex_count, "muscles": len(head.muscles)}
    figures["rig_head_ms"] = 1e3 * time_per_call(lambda: rig_head(bare), min_time=args.min_time)
    figures["prepare_ms"] = 1e3 * time_per_call(lambda: prepare_head_muscles(head), min_time=args.min_time)
    figures["import_face_ms"] = _import_ms(head, args.min_time)
    prepared = prepare_head_muscles(head)
    reference = None if args.no_reference else muscle_reference
    work = head.positions.copy()
    for kind in ("linear", "sphincter", "sheet"):
        of_kind = [pm for pm in prepared if pm.muscle.kind == kind]

        def contract_kind(of_kind=of_kind) -> None:
            for pm in of_kind:
                contract(work, pm, 0.7, head.elasticity)

        kernel_us = 1e6 * time_per_call(contract_kind, min_time=args.min_time) / len(of_kind)
        row = {"count": len(of_kind),
               "candidates_mean": float(np.mean([len(pm.indices) for pm in of_kind])),
               "kernel_us": kernel_us}
        if reference is None:
            row["reference_us"] = "skipped"
        else:
            fn = reference.REFERENCE[kind]

            def reference_kind(of_kind=of_kind, fn=fn) -> None:
                for pm in of_kind:
                    m = pm.muscle
                    fn(head.positions, m, 0.7, head.elasticity, head.group(m.group), head.weights.get(m.group))

            row["reference_us"] = 1e6 * time_per_call(reference_kind, min_time=args.min_time,
                                                      min_calls=2) / len(of_kind)
            row["ratio_reference_to_kernel"] = row["reference_us"] / kernel_us
        figures[kind] = row
    return figures
