"""The rendering demo: the expression library on the default head, and a short
animation rendered from a script, written to one folder [SPEC 9].

Outputs (names relative to the folder):
  expressions/neutral.png, expressions/happiness.png, ...   one image per expression
  expressions.png                                            the labelled contact sheet
  at_a_glance.png        the six generic expressions, front and three-quarter, at full and
                         half strength, beside neutral; then the single action units whose
                         signs are creases (AU1 AU2 AU4 AU6 AU9 AU12 AU15 AU17 AU20 AU26)
  look_before_after.png  the six generic expressions at 1.0 and 0.5, front and
                         three-quarter, in the faces look beside the natural look
  animation.mp4, animation.gif                               the demo script, rendered
  storyboard.png                                             consecutive frames of it
  demo_script.txt                                            the script itself
"""
from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

import numpy as np

from faces_base.errors import UserError
from faces_core.render.frames import frame_tint, progress_bar
from faces_core.render.images import write_png
from faces_core.render.renderer import Renderer
from faces_core.render.storyboard import GAP, SHEET_COLOR, contact_sheet, storyboard
from faces_core.render.video import VideoWriter

SCRIPT_NAME = "demo_script.txt"
STORYBOARD_FRAMES = range(30, 42)  # smile arriving: consecutive frames
GENERIC = ("happiness", "sadness", "disgust", "anger", "surprise", "fear")
CREASING_ACTIONS = ("AU1", "AU2", "AU4", "AU6", "AU9", "AU12", "AU15", "AU17", "AU20", "AU26")
THREE_QUARTER_DEG = 35.0


def demo_script_path() -> Path:
    """The shipped demo script."""
    return Path(str(resources.files("faces_core.render").joinpath(SCRIPT_NAME)))


def render_expressions(head, out: Path, size: tuple[int, int]) -> list[Path]:
    """Neutral plus every expression of the library at full intensity, one PNG each,
    and the labelled contact sheet; returns the paths written."""
    from faces_core.engine.engine import Engine
    from faces_core.engine.expressions import ExpressionLibrary

    engine = Engine(head)
    names = ["neutral", *ExpressionLibrary.default().names]
    written, images = [], []
    with Renderer(head, size=size) as renderer:
        for name in names:
            frame = engine.evaluate({} if name == "neutral" else {name: 1.0})
            image = renderer.render(frame)
            images.append(image)
            written.append(write_png(out / "expressions" / f"{name}.png", image))
    written.append(write_png(out / "expressions.png", contact_sheet(images, names, columns=4)))
    return written


def glance_page(head, size: tuple[int, int]) -> np.ndarray:
    """One labelled page: neutral and the six generic expressions in rows (front at 1.0
    and 0.5, three-quarter at 1.0 and 0.5), then neutral and the single creasing actions
    at 1.0, front view."""
    from faces_core.engine.engine import Engine

    engine = Engine(head)
    rows: list[tuple[list[np.ndarray], list[str]]] = []
    with Renderer(head, size=size) as renderer:
        for view, orbit in (("front", 0.0), ("3/4", THREE_QUARTER_DEG)):
            renderer.set_view(orbit_deg=orbit)
            for strength in (1.0, 0.5):
                images = [renderer.render(engine.evaluate({}))]
                labels = [f"neutral {view}"]
                for name in GENERIC:
                    images.append(renderer.render(engine.evaluate({name: strength})))
                    labels.append(f"{name} {strength:g} {view}")
                rows.append((images, labels))
        renderer.set_view(orbit_deg=0.0)
        images = [renderer.render(engine.evaluate({}))] + \
            [renderer.render(engine.evaluate({code: 1.0})) for code in CREASING_ACTIONS]
        labels = ["neutral"] + [f"{code} {engine.table.actions[code].name}" for code in CREASING_ACTIONS]
    expressions = contact_sheet([i for r in rows for i in r[0]], [t for r in rows for t in r[1]],
                                columns=1 + len(GENERIC))
    actions = contact_sheet(images, labels, columns=(len(images) + 1) // 2)
    width = max(expressions.shape[1], actions.shape[1])
    page = np.empty((expressions.shape[0] + actions.shape[0] - GAP, width, 3), dtype=np.uint8)
    page[:] = SHEET_COLOR
    page[:expressions.shape[0], :expressions.shape[1]] = expressions
    page[expressions.shape[0] - GAP:, :actions.shape[1]] = actions
    return page


def render_glance_page(head, out: Path, size: tuple[int, int]) -> list[Path]:
    """The page of glance_page() as at_a_glance.png; returns the path written."""
    return [write_png(out / "at_a_glance.png", glance_page(head, size))]


def look_sheet(head, size: tuple[int, int]) -> np.ndarray:
    """The before/after page: one row per generic expression; at 1.0 then 0.5, front
    then three-quarter, the faces look beside the natural look (multisampled)."""
    from faces_core.engine.engine import Engine

    engine = Engine(head)
    images: list[np.ndarray] = []
    labels: list[str] = []
    with Renderer(head, size=size, look="faces") as faces, \
            Renderer(head, size=size, look="natural", ctx=faces.ctx) as natural:
        for name in GENERIC:
            for strength in (1.0, 0.5):
                frame = engine.evaluate({name: strength})
                for view, orbit in (("front", 0.0), ("3/4", THREE_QUARTER_DEG)):
                    for look, renderer in (("faces", faces), ("natural", natural)):
                        renderer.set_view(orbit_deg=orbit)
                        images.append(renderer.render(frame))
                        labels.append(f"{name} {strength:g} {view} {look}")
    return contact_sheet(images, labels, columns=8)


def render_look_sheet(head, out: Path, size: tuple[int, int]) -> list[Path]:
    """The page of look_sheet() as look_before_after.png; returns the path written."""
    return [write_png(out / "look_before_after.png", look_sheet(head, size))]


HEAD_POSES = (("neutral", {}, None, 0.0), ("happiness", {"happiness": 1.0}, None, 0.0),
              ("surprise", {"surprise": 1.0}, None, 0.0), ("blink", {"AU45": 1.0}, None, 0.0),
              ("near gaze", {}, (0.1, 0.05, 0.6), 0.0), ("disgust", {"disgust": 1.0}, None, 0.0),
              ("turned 40", {}, None, 40.0), ("fear, turned 40", {"fear": 1.0}, None, 40.0))


def head_page(head, size: tuple[int, int]) -> np.ndarray:
    """A head at a glance, in the natural look: neutral, happiness, surprise, a blink, a
    near gaze, disgust, then neutral and fear turned 40 degrees; two rows, unlabelled."""
    from faces_core.engine.engine import Engine

    engine = Engine(head)
    images = []
    with Renderer(head, size=size) as renderer:
        for _, actions, gaze, orbit in HEAD_POSES:
            renderer.set_view(orbit_deg=orbit)
            images.append(renderer.render(engine.evaluate(actions, gaze=gaze)))
    half = len(images) // 2
    return np.concatenate([np.concatenate(images[:half], axis=1), np.concatenate(images[half:], axis=1)], axis=0)


def render_animation(head, out: Path, size: tuple[int, int], script: Path | None = None) -> list[Path]:
    """The demo script as an MP4, a half-size GIF and a storyboard; returns the paths."""
    from faces_core.animate.animation import load_animation

    script = script or demo_script_path()
    out.mkdir(parents=True, exist_ok=True)
    copy = out / SCRIPT_NAME
    if script.resolve() != copy.resolve():
        shutil.copyfile(script, copy)
    anim = load_animation(script, head=head)
    frames = range(anim.first_frame, anim.last_frame + 1)
    gif_size = (size[0] // 2, size[1] // 2)
    with Renderer(head, size=size) as big, Renderer(head, size=gif_size, ctx=big.ctx) as small, \
            VideoWriter(out / "animation.mp4", anim.fps) as mp4, \
            VideoWriter(out / "animation.gif", anim.fps) as gif:
        for t in progress_bar(frames, "animation"):
            frame, state = anim.frame(t)
            tint = frame_tint(state)
            mp4.append(big.render(frame, tint=tint))
            gif.append(small.render(frame, tint=tint))
    with Renderer(head, size=(160, 160)) as renderer:
        board = [t for t in STORYBOARD_FRAMES if anim.first_frame <= t <= anim.last_frame] or list(frames)
        sheet = storyboard(anim, renderer, board, columns=6)
    return [copy, mp4.path, gif.path, write_png(out / "storyboard.png", sheet)]


def run_demo(out: Path, size: tuple[int, int] = (384, 384), head: str | None = None) -> list[Path]:
    """Everything the demo makes, on the named head (a built-in name or a head file;
    default: the show head)."""
    from faces_core.head.load import BUILT_IN_HEADS, SHOW_HEAD, load_head

    name = head or SHOW_HEAD
    if name not in BUILT_IN_HEADS and not Path(name).is_file():
        raise UserError(f"{name}: head file not found (built-in heads: {', '.join(BUILT_IN_HEADS)})")
    shown = load_head(name)
    return (render_expressions(shown, out, size) + render_glance_page(shown, out, size)
            + render_look_sheet(shown, out, size) + render_animation(shown, out, size))
