"""expressions: how many of the seven expressions an outside classifier reads as meant.

Neutral and the six generic expressions at full strength, front view, on three rigs: the
generated `default` head and the `realistic` head driven by their muscles, and the
realistic head posed on its own ARKit blendshapes through the ARKit -> FACS table read
backwards (what the rig's ARKit outputs send; rig.show.arkit_sheet). Each render is scored
by face-api's expression model, trained on photographs (rig.benchmarks.expression_classifier),
on the box of its face detector, or on the face box from the head's landmarks where the
detector finds no face (or with `--box landmarks`, without the detector).

Per rig: how many of the 7 read as meant (the classifier's top class is the expression's),
and the mean probability it gives the meant class. The baseline, from the same run: the
rig's still face scored against all seven labels (a rig whose expressions do not move
reads 1 of 7 when its still face reads neutral).
"""
from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from faces_base.errors import UserError

#: the expressions scored (neutral, then the six generic ones) and the classifier's class for each
INTENDED = {"neutral": "neutral", "happiness": "happy", "sadness": "sad", "surprise": "surprised",
            "fear": "fearful", "anger": "angry", "disgust": "disgusted"}
RIGS = ("default", "realistic", "realistic_arkit")
BOXES = ("detector", "landmarks")

# The face box from landmarks, shaped like the detector's boxes on the still faces of both
# heads: as wide as 1.47 outer-brow spans, from 0.35 brow-to-chin heights above the brows
# to 0.08 below the chin, centred on the chin.
BOX_WIDTH_PER_BROW_SPAN = 1.47
BOX_ABOVE_BROWS = 0.35
BOX_BELOW_CHIN = 0.08


def register(parser: argparse.ArgumentParser) -> None:
    parser.epilog = ("examples:\n  faces bench expressions\n  faces bench expressions --box landmarks --json\n"
                     "  faces bench expressions --rigs realistic realistic_arkit --out scored/")
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--rigs", nargs="+", choices=RIGS, default=list(RIGS), metavar="RIG",
                        help=f"rigs to score (default all: {', '.join(RIGS)})")
    parser.add_argument("--size", type=int, default=448, help="image side in pixels (default 448)")
    parser.add_argument("--box", choices=BOXES, default="detector",
                        help="the face crop scored: the detector's (landmarks where it finds no face; default) "
                             "or the landmarks' alone (quicker)")
    parser.add_argument("--backend", choices=("cpu", "webgl"), default="cpu",
                        help="TensorFlow.js backend in chromium (default cpu; webgl runs on SwiftShader)")
    parser.add_argument("--out", metavar="DIR", help="also write each image and a labelled sheet (scored.png) here")


@dataclass
class Render:
    """One expression rendered on one rig, with the face box its landmarks give."""

    rig: str
    expression: str
    image: np.ndarray
    box: tuple[float, float, float, float]


def landmark_box(head, positions: np.ndarray, camera, size: tuple[int, int]) -> tuple[float, float, float, float]:
    """x, y, width, height (pixels) of the face, from the posed brows and chin."""
    names = ("outer_brow_l", "outer_brow_r", "chin")
    missing = [name for name in names if name not in head.landmarks]
    if missing:
        raise UserError(f"head {head.name!r} has no landmark {', '.join(missing)} to find its face box by")
    brow_l, brow_r, chin = camera.project(np.array([positions[head.landmarks[n]] for n in names]), size)
    brow_y = (brow_l[1] + brow_r[1]) / 2.0
    height = chin[1] - brow_y
    width = BOX_WIDTH_PER_BROW_SPAN * abs(brow_l[0] - brow_r[0])
    top = brow_y - BOX_ABOVE_BROWS * height
    bottom = chin[1] + BOX_BELOW_CHIN * height
    return float(chin[0] - width / 2.0), float(top), float(width), float(bottom - top)


def _poser(rig: str, head, library) -> Callable[[str], object]:
    """The rig's pose of an expression at 1.0 ('neutral': at rest): an engine frame for the
    muscles, blendshape positions for the ARKit peer."""
    if rig == "realistic_arkit":
        from faces_core.head.realistic import arkit_rig
        from rig.mapping.face_table import load_face_table
        from rig.show.arkit_sheet import expression_blendshapes

        table, blendshapes = load_face_table(), arkit_rig(head)
        return lambda expression: blendshapes.pose(expression_blendshapes(
            {} if expression == "neutral" else library.get(expression).actions, table))
    from faces_core.engine.engine import Engine

    engine = Engine(head, expressions=library)
    return lambda expression: engine.evaluate({} if expression == "neutral" else {expression: 1.0})


def renders(rigs: list[str], size: int) -> Iterator[Render]:
    """Neutral and the six expressions at 1.0 on each rig, front view, the natural look."""
    from faces_core.engine.expressions import ExpressionLibrary
    from faces_core.head.load import load_head
    from faces_core.render.renderer import Renderer

    library = ExpressionLibrary.default()
    heads: dict = {}
    for rig in rigs:
        name = "default" if rig == "default" else "realistic"
        if name not in heads:
            heads[name] = load_head(name)
        head = heads[name]
        pose = _poser(rig, head, library)
        with Renderer(head, size=(size, size)) as renderer:
            for expression in INTENDED:
                frame = pose(expression)
                positions = getattr(frame, "positions", frame)
                yield Render(rig, expression, renderer.render(frame),
                             landmark_box(head, positions, renderer.camera, (size, size)))


def check(size: int, box: str) -> None:
    """The image side and the face box asked for, before chromium is started."""
    if size < 128 or size > 1024:
        raise UserError(f"--size must be between 128 and 1024 pixels, got {size}")
    if box not in BOXES:
        raise UserError(f"unknown face box {box!r}; expected one of {', '.join(BOXES)}")


def score_rigs(classifier, rigs: list[str], size: int, box: str = "detector", out: str | None = None) -> dict:
    """Every render of `renders` scored; the figures `faces bench expressions` prints."""
    check(size, box)
    figures: dict = {}
    images, labels = [], []
    for render in renders(rigs, size):
        score = classifier.score(render.image, render.box, detect=box == "detector")
        meant = INTENDED[render.expression]
        figures.setdefault(render.rig, {})[render.expression] = {
            "meant": meant, "top": score.top, "top_probability": score.probabilities[score.top],
            "meant_probability": score.probabilities[meant], "reads": score.top == meant,
            "box": "detector" if score.detected else "landmarks",
            "detector_score": score.detector_score, "ms": score.ms,
            "probabilities": score.probabilities,
        }
        if out:
            images.append(render.image)
            labels.append(f"{render.rig} {render.expression}: {score.top} {score.probabilities[score.top]:.2f}")
    summary = {}
    for rig, scored in figures.items():
        neutral = scored["neutral"]["probabilities"]
        still_top = max(neutral, key=neutral.__getitem__)
        summary[rig] = {
            "reads": sum(s["reads"] for s in scored.values()), "of": len(scored),
            "mean_meant_probability": float(np.mean([s["meant_probability"] for s in scored.values()])),
            "baseline_still_face_reads": sum(still_top == meant for meant in INTENDED.values()),
            "baseline_still_face_mean_probability": float(np.mean([neutral[m] for m in INTENDED.values()])),
            "detected": sum(s["box"] == "detector" for s in scored.values()),
        }
    if out:
        _write_images(Path(out), images, labels, len(INTENDED))
    return {"summary": summary, "images": figures}


def _write_images(folder: Path, images: list[np.ndarray], labels: list[str], columns: int) -> None:
    from faces_core.render.images import write_png
    from faces_core.render.storyboard import contact_sheet

    for image, label in zip(images, labels):
        write_png(folder / (label.split(":")[0].replace(" ", "_") + ".png"), image)
    write_png(folder / "scored.png", contact_sheet(images, labels, columns=columns))


def run(args: argparse.Namespace) -> dict:
    from rig.benchmarks.expression_classifier import PACKAGE, ExpressionClassifier

    check(args.size, args.box)
    with ExpressionClassifier(backend=args.backend) as classifier:
        figures = score_rigs(classifier, list(dict.fromkeys(args.rigs)), args.size, args.box, args.out)
        ms = [s["ms"] for rig in figures["images"].values() for s in rig.values()]
        return {
            "classifier": f"{PACKAGE} {classifier.version} (face_expression_model, "
                          f"TensorFlow.js {classifier.tfjs_version}, {classifier.backend})",
            "box": args.box, "size": args.size,
            **figures,
            "ms_per_image": float(np.mean(ms)),
            "requests_off_loopback": len(classifier.refused),
        }
