"""Command-line options shared by the render, video, storyboard and play commands, and
turning them into a head, an animation, a palette and a renderer."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from faces_core.render.frames import FrameSource, parse_frame_range, parse_size
from faces_core.render.palette import Palette, parse_rgb
from faces_core.render.lighting import LOOKS
from faces_core.render.renderer import MODES, Renderer
from faces_base.errors import UserError

COLOR_OPTIONS: tuple[tuple[str, str], ...] = (
    ("skin", "skin tone"), ("hair", "eyebrows"), ("iris", "iris (eye colour)"),
    ("lip", "lips"), ("background", "background"),
)


def add_render_command(sub: argparse._SubParsersAction, name: str, *, help: str, description: str,
                       epilog: str) -> argparse.ArgumentParser:
    """The parser of one command that renders scripts (render, video, storyboard, play),
    with the script options already on it; the command adds its own, then the view options."""
    parser = sub.add_parser(name, help=help, description=description, epilog=epilog,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    add_script_options(parser)
    return parser


def add_fps_option(parser: argparse.ArgumentParser) -> None:
    """--fps, for the commands that play frames in time."""
    parser.add_argument("--fps", type=float, default=None, metavar="N",
                        help="frames per second (default: the script's)")


def chosen_fps(args: argparse.Namespace, source: FrameSource) -> float:
    """--fps when given, else the script's own frame rate."""
    return float(args.fps) if args.fps is not None else float(source.fps)


def add_script_options(parser: argparse.ArgumentParser) -> None:
    """SCRIPT [SCRIPT ...], --head, --heads-dir and --frames."""
    parser.add_argument("scripts", type=Path, nargs="+", metavar="SCRIPT",
                        help="animation scripts [SPEC 7], played together: facial scripts merge, "
                             "a conformation script morphs the head they play on")
    add_head_options(parser)


def add_head_options(parser: argparse.ArgumentParser) -> None:
    """--head, --heads-dir and --frames: the head scripts play on, and which frames."""
    parser.add_argument("--head", type=Path, default=None, metavar="H",
                        help="head file (.head, .pts, .obj), or a built-in head: default or realistic; "
                             "default: the built-in default head")
    parser.add_argument("--heads-dir", type=Path, default=None, metavar="DIR",
                        help="where a conformation script finds the heads it names")
    parser.add_argument("--frames", default=None, metavar="A:B",
                        help="first and last frame, inclusive (A:, :B and A also work); default: all")


def add_view_options(parser: argparse.ArgumentParser, *, size: str = "512x512") -> None:
    """--size, --mode, --orbit, --perspective, --samples, --defaults and the colours."""
    parser.add_argument("--size", default=None, metavar="WxH",
                        help=f"image size in pixels (default: the defaults file's XMAX, else {size})")
    parser.set_defaults(default_size=size)
    parser.add_argument("--mode", choices=MODES, default="shaded",
                        help="shaded (Gouraud), flat (one shade per facet) or wire (wireframe)")
    parser.add_argument("--look", choices=LOOKS, default="natural",
                        help="natural (skin, eyes, brows and lashes under a studio light; default) or "
                             "faces (the thesis's Gouraud look, exactly as before)")
    parser.add_argument("--beard", type=float, default=None, metavar="S",
                        help="beard shadow of the natural look, 0 (none, the default) to 1")
    parser.add_argument("--orbit", type=float, default=0.0, metavar="DEG",
                        help="turn the camera about the vertical axis; positive looks at the subject's left")
    parser.add_argument("--perspective", action="store_true",
                        help="perspective camera instead of the orthographic front view")
    parser.add_argument("--samples", type=int, default=4, metavar="N",
                        help="multisample anti-aliasing samples (0 = off; default 4)")
    parser.add_argument("--supersample", type=int, default=1, metavar="N",
                        help="draw N times the size each way and average it down (offline; default 1 = off)")
    parser.add_argument("--defaults", type=Path, default=None, metavar="FILE",
                        help="defaults file with BCOLOR, LT_* and MATERIAL/COLOR lines [SPEC 8]")
    for name, what in COLOR_OPTIONS:
        parser.add_argument(f"--{name}-color", default=None, metavar="R,G,B",
                            help=f"colour of the {what}, components in [0, 1]")


def load_palette(args: argparse.Namespace) -> Palette:
    """The built-in palette, then the defaults file, then --*-color overrides."""
    palette = Palette.default()
    if getattr(args, "defaults", None) is not None:
        from faces_core.render.defaults_palette import palette_from_defaults_file

        palette = palette_from_defaults_file(args.defaults, palette)
    overrides = {}
    for name, _ in COLOR_OPTIONS:
        text = getattr(args, f"{name}_color", None)
        if text is not None:
            overrides[name] = parse_rgb(text, f"--{name}-color")
    return palette.with_colors(overrides)


def load_head_for(args: argparse.Namespace) -> Any:
    """The head named by --head, or the built-in one (also --head default)."""
    from faces_core.head.load import BUILT_IN_HEADS, is_built_in_head, load_head

    path = getattr(args, "head", None)
    if path is not None and not Path(path).is_file() and not is_built_in_head(path):
        raise UserError(f"{path}: head file not found (built-in heads: {', '.join(BUILT_IN_HEADS)})")
    return load_head(path)


def load_source(args: argparse.Namespace, head: Any) -> FrameSource:
    """The animation the scripts describe together, on `head`."""
    from faces_core.animate.animation import load_animation

    return load_animation(list(args.scripts), head=head, heads_dir=getattr(args, "heads_dir", None))


def selected_frames(args: argparse.Namespace, source: FrameSource) -> range:
    return parse_frame_range(getattr(args, "frames", None), int(source.first_frame), int(source.last_frame))


def load_inputs(args: argparse.Namespace) -> tuple[Any, FrameSource, range]:
    """Head, animation and chosen frames; the scripts are checked first so a mistyped
    name fails at once, before the head is built."""
    for path in args.scripts:
        if not Path(path).is_file():
            raise UserError(f"{path}: script not found")
    head = load_head_for(args)
    source = load_source(args, head)
    return head, source, selected_frames(args, source)


def image_size(args: argparse.Namespace) -> tuple[int, int]:
    """--size, else the defaults file's frame size, else the command's default."""
    if args.size is not None:
        return parse_size(args.size)
    if getattr(args, "defaults", None) is not None:
        from faces_core.render.defaults_palette import frame_size_from_defaults_file

        return frame_size_from_defaults_file(args.defaults)
    return parse_size(args.default_size)


def make_renderer(args: argparse.Namespace, head: Any, *, size: tuple[int, int] | None = None) -> Renderer:
    """A renderer for the head with the view options in `args` (supersampled with
    --supersample N above 1)."""
    options = dict(mode=args.mode, colors=load_palette(args),
                   projection="perspective" if args.perspective else "ortho", orbit_deg=args.orbit,
                   samples=args.samples, look=getattr(args, "look", "natural"), beard=_beard(args))
    factor = getattr(args, "supersample", 1)
    if factor != 1:
        from faces_core.render.supersample import SupersampledRenderer

        return SupersampledRenderer(head, size=size or image_size(args), factor=factor, **options)
    return Renderer(head, size=size or image_size(args), **options)


def _beard(args: argparse.Namespace) -> float | None:
    value = getattr(args, "beard", None)
    if value is not None and not 0.0 <= value <= 1.0:
        raise UserError(f"--beard must be between 0 and 1, got {value}")
    return value

