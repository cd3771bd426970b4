"""The face renderer: moderngl, headless by default [SPEC 9; thesis 7].

GPU resources are made once per renderer: the shader programs (Gouraud, flat, cornea
with its highlight, wireframe; Gouraud and flat again without creases), vertex buffers
for positions, normals, colours, surface flags, rest positions and the skin's
compression, the triangle and edge index buffers, a multisampled framebuffer and the
single-sample target it resolves into. Per frame only the position, normal and
compression buffers are written (compression when the frame brings it, zeros once when
it stops) and, when creases come or go, the skin's triangle order: facets touching
compressed skin are drawn creased, the rest with the cheaper programs. Then the image
is drawn, resolved and read back as an (h, w, 3) uint8 array, top row first.

That is the `faces` look (the thesis's). The default `natural` look (natural.py) shares
these buffers and the triangle order (its eye shader takes the whole eyeball) and adds its
own per-head data, programs and passes; it draws the shaded mode, flat and wire are the
same in both looks.

    from faces_core.render import Renderer
    with Renderer(head, size=(512, 512), mode="shaded") as renderer:
        image = renderer.render(frame)           # a Frame, or an (N, 3) array of positions
"""
from __future__ import annotations

import re
from importlib import resources
from typing import Any, Literal
from collections.abc import Mapping

import moderngl
import numpy as np

from faces_core.geometry import vertex_normals
from faces_core.head.head import Head
from faces_core.render.camera import Camera, Projection
from faces_core.render.lighting import LOOKS
from faces_core.render.palette import Palette
from faces_core.render.regions import eye_vertices
from faces_core.render.surface import cornea_vertices, surface_flags, unique_edges, vertex_colors
from faces_base.errors import UserError

Mode = Literal["shaded", "flat", "wire"]
MODES: tuple[str, ...] = ("shaded", "flat", "wire")
MAX_SIDE = 8192
PLAIN_BELOW = 2e-5  # compression strength below which a corner is drawn without creases
NEAR_CELL = 0.05    # head units (1.25 cm): the natural look draws its facets cell by cell, front to back


def front_to_back(centres: np.ndarray, cell: float | None = None) -> np.ndarray:
    """Order of facets with these (F, 3) rest centres, nearest the viewer (+z) first.
    With `cell`, by cubes of that size front to back and the facets of a cube together,
    nearest first: neighbouring facets drawn one after another, which the software
    rasteriser sets up and bins about a tenth faster than facets strewn across the
    face in depth order, with the depth test's early rejection about as good."""
    if cell is None or not len(centres):
        return np.argsort(-centres[:, 2], kind="stable")
    cube = np.floor((centres - centres.min(axis=0)) / cell).astype(np.int64)
    return np.lexsort((-centres[:, 2], cube[:, 0], cube[:, 1], -cube[:, 2]))


def shader_source(name: str) -> str:
    """Text of one shader file in faces_core/render/shaders/, with each line
    `#include "other.glsl"` replaced by that file's text (GLSL has no includes)."""
    text = resources.files("faces_core.render").joinpath("shaders", name).read_text("utf-8")
    return re.sub(r'^#include "([\w.]+)"$', lambda m: shader_source(m.group(1)), text, flags=re.M)


def without_creases(text: str) -> str:
    """A shader compiled with CREASES 0 (crease.glsl): no crease attributes or furrows."""
    version, _, rest = text.partition("\n")
    return f"{version}\n#define CREASES 0\n{rest}"


def program_vertex_array(ctx: moderngl.Context, program: moderngl.Program, attributes: list[tuple],
                         index_buffer: moderngl.Buffer) -> moderngl.VertexArray:
    """A vertex array of `program` over those of `attributes` (buffer, format, name) it
    uses: a program compiled without creases has no in_crease, the eye program no albedo."""
    used = [a for a in attributes if a[2] in program]
    return ctx.vertex_array(program, used, index_buffer=index_buffer, index_element_size=4)


def create_context() -> moderngl.Context:
    """A headless OpenGL 3.3 context (EGL; Mesa llvmpipe when there is no GPU)."""
    try:
        return moderngl.create_standalone_context(backend="egl")
    except Exception as exc:  # the GL stack raises plain Exceptions with driver text
        raise UserError(f"cannot create a headless OpenGL context (EGL): {exc}; "
                        "install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1") from None


class Renderer:
    """Draws frames of one head; see the module docstring.

    `colors` is a Palette, a Defaults read from a defaults file, or a mapping of colour
    overrides (skin, hair, iris, lip, teeth, mouth, background) on the built-in palette.
    `ctx` lets several renderers (or a window) share one OpenGL context; otherwise a
    headless one is made and owned. OpenGL sends every call to the thread's current
    context, and making a context makes it current: so each renderer makes its own
    context current before it touches the GPU, and renderers made, used and released in
    any order in one thread never draw with (or free) another's objects.
    `look` is "natural" (skin, eyes, brows and lashes
    under a studio light: natural.py; shaded mode only) or "faces" (the thesis's Gouraud
    look); `beard` is the natural look's beard shadow (0..1; default look.toml's).
    """

    def __init__(self, head: Head, size: tuple[int, int] = (512, 512), mode: Mode = "shaded",
                 colors: Palette | Mapping[str, Any] | None = None,
                 projection: Projection = "ortho", orbit_deg: float = 0.0, samples: int = 4,
                 ctx: moderngl.Context | None = None, look: str = "natural", beard: float | None = None):
        if look not in LOOKS:
            raise UserError(f"unknown look {look!r}; expected one of {', '.join(LOOKS)}")
        self.look = look
        self.beard = beard
        width, height = (int(v) for v in size)
        if not (0 < width <= MAX_SIDE and 0 < height <= MAX_SIDE):
            raise UserError(f"image size must be between 1x1 and {MAX_SIDE}x{MAX_SIDE}, "
                            f"got {width}x{height}")
        if samples < 0:
            raise UserError(f"samples must be >= 0 (0 or 1 = no anti-aliasing), got {samples}")
        self._triangles = np.ascontiguousarray(head.triangles, dtype=np.int32).reshape(-1, 3)
        self._n = head.vertex_count
        if len(self._triangles) == 0:
            raise UserError(f"head {head.name!r} has no triangles to render")
        if self._triangles.min() < 0 or self._triangles.max() >= self._n:
            raise UserError(f"head {head.name!r} has triangles naming vertices outside 0..{self._n - 1}")
        self.head = head
        self.size = (width, height)
        self.mode = mode
        self.camera = Camera(projection, float(orbit_deg), width / height)
        if isinstance(colors, Palette):
            self.palette = colors
        elif hasattr(colors, "light_direction"):  # a faces_core.animate.defaults.Defaults
            from faces_core.render.defaults_palette import palette_from_defaults

            self.palette = palette_from_defaults(colors)
        else:
            self.palette = Palette.default().with_colors(colors or {})
        self._owns_ctx = ctx is None
        self.ctx = ctx if ctx is not None else create_context()
        self.samples = min(int(samples), int(self.ctx.max_samples)) if samples > 1 else 0
        self._make_resources()
        self.set_palette(self.palette)
        self._update_camera()

    # -- set-up ---------------------------------------------------------------
    def make_current(self) -> None:
        """Make this renderer's context the thread's current one. Nothing is restored
        afterwards: whoever draws next makes its own context current the same way."""
        self.ctx.__enter__()

    def _make_resources(self) -> None:
        self.make_current()
        ctx, n = self.ctx, self._n
        vert = shader_source("face.vert")
        self.face_program = ctx.program(vertex_shader=vert, fragment_shader=shader_source("gouraud.frag"))
        self.flat_program = ctx.program(vertex_shader=vert, fragment_shader=shader_source("flat.frag"))
        self.cornea_program = ctx.program(vertex_shader=vert, fragment_shader=shader_source("cornea.frag"))
        self.wire_program = ctx.program(vertex_shader=shader_source("wire.vert"),
                                        fragment_shader=shader_source("wire.frag"))
        # The same surfaces without creases, for the facets no compressed skin touches.
        plain_vert = without_creases(vert)
        self.plain_face_program = ctx.program(vertex_shader=plain_vert,
                                              fragment_shader=without_creases(shader_source("gouraud.frag")))
        self.plain_flat_program = ctx.program(vertex_shader=plain_vert,
                                              fragment_shader=without_creases(shader_source("flat.frag")))
        self.programs = (self.face_program, self.flat_program, self.cornea_program, self.wire_program,
                         self.plain_face_program, self.plain_flat_program)
        self.position_buffer = ctx.buffer(reserve=n * 12, dynamic=True)
        self.normal_buffer = ctx.buffer(reserve=n * 12, dynamic=True)
        self.color_buffer = ctx.buffer(reserve=n * 12)
        self.surface_buffer = ctx.buffer(reserve=n * 12)
        # Creases: the frame's compression per vertex, laid out on the rest shape.
        self.crease_buffer = ctx.buffer(np.zeros((n, 3), dtype=np.float32).tobytes(), dynamic=True)
        self.rest_buffer = ctx.buffer(np.ascontiguousarray(self.head.positions, dtype=np.float32).tobytes())
        self._crease_uploaded = False   # whether the crease buffer holds anything but zeros
        # Cornea facets (pupil, iris) last, drawn by their own program: the only place
        # with specular light, so the rest of the face keeps a cheap fragment shader.
        # Within each part, facets nearest the viewer come first so that the depth test
        # rejects what lies behind them before it is shaded.
        # (the natural look draws the whole eyeball with its eye shader)
        eye_part = cornea_vertices(self.head) if self.look == "faces" else eye_vertices(self.head)
        cornea = eye_part[self._triangles].any(axis=1)
        centres = np.asarray(self.head.positions, dtype=np.float64)[self._triangles].mean(axis=1)
        # (the faces look keeps its plain depth order, so its pixels stay exactly as they were)
        front_first = front_to_back(centres, NEAR_CELL if self.look == "natural" else None)
        by_depth = self._triangles[front_first]
        cornea = cornea[front_first]
        # The skin's facets are split into those touching compressed skin, drawn creased
        # (first), and the rest, drawn by the plain programs: `_order_skin`.
        self._skin_triangles = np.ascontiguousarray(by_depth[~cornea])
        self._skin_corners = tuple(np.ascontiguousarray(self._skin_triangles[:, k]) for k in range(3))
        self._creased_facets: np.ndarray | None = None   # which skin facets are drawn creased
        ordered = np.concatenate([self._skin_triangles, by_depth[cornea]])
        self._skin_index_count = int((~cornea).sum()) * 3
        self._cornea_index_count = int(cornea.sum()) * 3
        self._creased_index_count = 0
        self.triangle_buffer = ctx.buffer(np.ascontiguousarray(ordered).tobytes(), dynamic=True)
        edges = unique_edges(self._triangles)
        self.edge_buffer = ctx.buffer(edges.tobytes())
        attributes = [(self.position_buffer, "3f", "in_position"), (self.normal_buffer, "3f", "in_normal"),
                      (self.color_buffer, "3f", "in_color"), (self.surface_buffer, "3f", "in_surface"),
                      (self.crease_buffer, "3f", "in_crease"), (self.rest_buffer, "3f", "in_rest")]

        def face_vao(program: moderngl.Program) -> moderngl.VertexArray:
            return program_vertex_array(ctx, program, attributes, self.triangle_buffer)

        self.face_vao = face_vao(self.face_program)
        self.flat_vao = face_vao(self.flat_program)
        self.cornea_vao = face_vao(self.cornea_program)
        self.plain_face_vao = face_vao(self.plain_face_program)
        self.plain_flat_vao = face_vao(self.plain_flat_program)
        self.wire_vao = ctx.vertex_array(
            self.wire_program,
            [(self.position_buffer, "3f", "in_position"), (self.color_buffer, "3f", "in_color"),
             (self.crease_buffer, "3f", "in_crease")],
            index_buffer=self.edge_buffer, index_element_size=4, mode=moderngl.LINES,
        )
        self._edge_count = len(edges) * 2
        size = self.size
        self._renderbuffers = (ctx.renderbuffer(size, 4, samples=self.samples),
                               ctx.depth_renderbuffer(size, samples=self.samples),
                               ctx.renderbuffer(size, 4))
        self.msaa_framebuffer = ctx.framebuffer(color_attachments=[self._renderbuffers[0]],
                                                depth_attachment=self._renderbuffers[1])
        self.resolve_framebuffer = ctx.framebuffer(color_attachments=[self._renderbuffers[2]])
        self._image = np.empty((size[1], size[0], 3), dtype=np.uint8)
        self.natural = None
        if self.look == "natural":
            from faces_core.render.natural import NaturalLook

            # without multisampling (the live loop) the skin is lit per vertex, as cheap as
            # the faces look; multisampled (offline) renders light every pixel
            self.natural = NaturalLook(self, self.beard, per_pixel=self.samples > 1)

    def _set(self, name: str, value: Any) -> None:
        """Set a uniform on every program that uses it."""
        for program in self.programs:
            if name in program:
                program[name].value = value

    def set_palette(self, palette: Palette) -> None:
        """Change colours and light; rewrites the colour buffers (not a per-frame cost)."""
        self.make_current()
        self.palette = palette
        self.color_buffer.write(vertex_colors(self.head, palette).tobytes())
        self.surface_buffer.write(surface_flags(self.head, palette).tobytes())
        light = palette.light
        self._set("u_light_color", tuple(float(c) * light.intensity for c in light.color))
        self._set("u_ambient", float(light.ambient))
        self._set("u_highlight_strength", float(palette.highlight_strength))
        self._set("u_highlight_shininess", float(palette.highlight_shininess))
        self._set("u_catchlight", tuple(float(c) for c in palette.catchlight))
        self._set("u_blush_color", tuple(float(c) for c in palette.blush_color))
        self._set("u_blush_strength", float(palette.blush_strength))
        self._set("u_pallor_desaturate", float(palette.pallor_desaturate))
        self._set("u_pallor_lighten", float(palette.pallor_lighten))
        self._set("u_crease_depth", float(palette.crease_depth))
        self._set("u_crease_spacing", float(palette.crease_spacing))
        self._set("u_crease_color", tuple(float(c) for c in palette.crease_color))
        bg = np.asarray(palette.background)
        contrast = (0.0, 0.0, 0.0) if float(bg @ (0.299, 0.587, 0.114)) > 0.5 else (1.0, 1.0, 1.0)
        self.wire_program["u_contrast"].value = contrast
        if self.natural is not None:
            self.natural.set_palette(palette)
        self._update_camera()

    def set_view(self, *, projection: Projection | None = None, orbit_deg: float | None = None) -> None:
        """Change the camera between frames (cheap: uniforms only)."""
        self.make_current()
        self.camera = Camera(projection or self.camera.projection,
                             self.camera.orbit_deg if orbit_deg is None else float(orbit_deg),
                             self.camera.aspect)
        self._update_camera()

    def _update_camera(self) -> None:
        view = self.camera.view_matrix()
        proj = self.camera.projection_matrix()
        to_light = view[:3, :3] @ self.palette.light.towards_light()
        for prog in self.programs:
            prog["u_view"].write(view.T.astype("f4").tobytes())
            prog["u_proj"].write(proj.T.astype("f4").tobytes())
        self._set("u_to_light", tuple(float(c) for c in to_light))
        self._set("u_perspective", int(self.camera.projection == "perspective"))
        if self.natural is not None:
            self.natural.update_camera(view, proj, self.camera.projection == "perspective")

    @property
    def mode(self) -> str:
        return self._mode

    @mode.setter
    def mode(self, value: str) -> None:
        if value not in MODES:
            raise UserError(f"unknown render mode {value!r}; expected one of {', '.join(MODES)}")
        self._mode = value

    # -- per frame ------------------------------------------------------------
    def render(self, frame_or_positions: Any, normals: np.ndarray | None = None,
               tint: Mapping[str, float] | None = None) -> np.ndarray:
        """Draw one frame and return it as an (h, w, 3) uint8 image, top row first.

        `frame_or_positions` is an engine Frame (with .positions and .normals) or an
        (N, 3) array; missing normals are computed from the head's triangles. `tint`
        is the frame's colour state, e.g. {"blush": 0.4, "pallor": 0.0}.
        """
        self.render_to(self.resolve_framebuffer, frame_or_positions, normals, tint)
        self.resolve_framebuffer.read_into(self._image, components=3)
        return self._image[::-1].copy()

    def render_to(self, target: moderngl.Framebuffer, frame_or_positions: Any,
                  normals: np.ndarray | None = None, tint: Mapping[str, float] | None = None) -> None:
        """Draw one frame and resolve it into `target` without reading it back: a window's
        `ctx.screen` when this renderer runs on the window's context."""
        self.make_current()
        positions, normals = self._frame_arrays(frame_or_positions, normals)
        self.position_buffer.write(positions.tobytes())
        if normals is not None:
            self.normal_buffer.write(normals.tobytes())
        self._upload_compression(getattr(frame_or_positions, "compression", None))
        tint = tint or {}
        if self.natural is not None and self._mode == "shaded":    # (its own programs: natural.set_tint)
            self._render_natural(target, positions, normals, tint)
            return
        self._set("u_blush", _unit(tint.get("blush", 0.0)))
        self._set("u_pallor", _unit(tint.get("pallor", 0.0)))
        self.draw(self.msaa_framebuffer)
        # Resolve into our own single-sample target first: a multisample buffer may only
        # be resolved into one of the same format, which a window's need not be.
        self.ctx.copy_framebuffer(self.resolve_framebuffer, self.msaa_framebuffer)
        if target is not self.resolve_framebuffer:
            self.ctx.copy_framebuffer(target, self.resolve_framebuffer)

    def _render_natural(self, target: moderngl.Framebuffer, positions: np.ndarray, normals: np.ndarray,
                        tint: Mapping[str, float]) -> None:
        """The natural look: multisampled and resolved, or drawn single-sample and
        anti-aliased by the post-process pass."""
        natural = self.natural
        natural.set_tint(_unit(tint.get("blush", 0.0)), _unit(tint.get("pallor", 0.0)))
        natural.pose_strands(positions)
        natural.shade_eyes(positions)
        if not self.samples and natural.antialiasing != "none":
            natural.find_outline(positions, normals)
        framebuffer = self.msaa_framebuffer if self.samples else natural.framebuffer
        framebuffer.use()
        r, g, b = self.palette.background
        framebuffer.clear(r, g, b, float(np.dot((r, g, b), (0.299, 0.587, 0.114))), depth=1.0)
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE)
        natural.draw(framebuffer)
        if self.samples:
            self.ctx.copy_framebuffer(self.resolve_framebuffer, self.msaa_framebuffer)
        else:
            natural.antialias()
        if target is not self.resolve_framebuffer:
            self.ctx.copy_framebuffer(target, self.resolve_framebuffer)

    def _upload_compression(self, compression: np.ndarray | None) -> None:
        """The frame's skin compression into the crease buffer; a frame without one (or
        bare positions) shows no creases, so zeros go up once after a creased frame."""
        if compression is None:
            if self._crease_uploaded:
                self.crease_buffer.write(np.zeros((self._n, 3), dtype=np.float32).tobytes())
                self._crease_uploaded = False
            self._order_skin(None)
            return
        compression = np.ascontiguousarray(compression, dtype=np.float32)
        if compression.shape != (self._n, 3):
            raise UserError(f"frame has compression of shape {compression.shape}; expected ({self._n}, 3)")
        if self.natural is not None and self._mode == "shaded":
            compression = self.natural.folds.smooth(compression)   # folds, not a grid (folds.py)
        self.crease_buffer.write(compression.tobytes())
        self._crease_uploaded = True
        self._order_skin(compression)

    def _order_skin(self, compression: np.ndarray | None) -> None:
        """Skin facets with a compressed corner first, for the creased programs, then the
        rest for the plain ones, each in front-to-back order; rewritten only when the set
        changes. A corner counts as compressed well below where crease.glsl starts to
        shade (strength 1e-4), so a facet drawn plain would have shaded as 1.0 to the last
        bit of the image."""
        creased = None
        if compression is not None:
            strong = np.einsum("ij,ij->i", compression, compression) > PLAIN_BELOW ** 2
            if strong.any():
                first, second, third = self._skin_corners
                creased = strong[first] | strong[second] | strong[third]
                if not creased.any():
                    creased = None
        if creased is None:
            if self._creased_index_count:
                self.triangle_buffer.write(self._skin_triangles.tobytes())
                self._creased_index_count = 0
            self._creased_facets = None
            return
        if self._creased_facets is not None and np.array_equal(creased, self._creased_facets):
            return                                      # a held face: the order stands
        order = np.concatenate([np.flatnonzero(creased), np.flatnonzero(~creased)])
        self.triangle_buffer.write(np.take(self._skin_triangles, order, axis=0).tobytes())
        self._creased_facets = creased
        self._creased_index_count = int(creased.sum()) * 3

    def on_context(self, ctx: moderngl.Context | None) -> Renderer:
        """A new renderer like this one (head, size, mode, palette, view, samples) on
        another context; None makes a headless one."""
        return Renderer(self.head, self.size, self.mode, self.palette, self.camera.projection,
                        self.camera.orbit_deg, self.samples, ctx=ctx, look=self.look, beard=self.beard)

    def draw(self, framebuffer: moderngl.Framebuffer) -> None:
        """Draw the current buffers into `framebuffer` (a window's screen, say)."""
        self.make_current()
        ctx = self.ctx
        framebuffer.use()
        r, g, b = self.palette.background
        framebuffer.clear(r, g, b, 1.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        skin, cornea = self._skin_index_count, self._cornea_index_count
        if self._mode == "wire":
            # Hidden-line wireframe: the surface fills the depth buffer only (pushed back a
            # little), then the edges in front of it are drawn.
            framebuffer.color_mask = (False, False, False, False)
            framebuffer.use()  # the mask takes effect when the framebuffer is bound
            ctx.polygon_offset = (1.0, 1.0)
            self.plain_face_vao.render(moderngl.TRIANGLES, vertices=skin + cornea)
            ctx.polygon_offset = (0.0, 0.0)
            framebuffer.color_mask = (True, True, True, True)
            framebuffer.use()
            self.wire_vao.render(moderngl.LINES, vertices=self._edge_count)
            return
        flat = self._mode == "flat"
        creased = self._creased_index_count
        if creased:
            (self.flat_vao if flat else self.face_vao).render(moderngl.TRIANGLES, vertices=creased)
        if skin - creased:
            (self.plain_flat_vao if flat else self.plain_face_vao).render(moderngl.TRIANGLES, vertices=skin - creased,
                                                                          first=creased)
        if cornea:
            self.cornea_program["u_flat"].value = int(flat)
            self.cornea_vao.render(moderngl.TRIANGLES, vertices=cornea, first=skin)

    def _frame_arrays(self, frame: Any, normals: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        if hasattr(frame, "positions"):
            positions = frame.positions
            if normals is None:
                normals = getattr(frame, "normals", None)
        else:
            positions = frame
        positions = np.ascontiguousarray(positions, dtype=np.float32)
        if positions.shape != (self._n, 3):
            raise UserError(f"frame has positions of shape {positions.shape}; head "
                            f"{self.head.name!r} needs ({self._n}, 3)")
        if self._mode == "wire":
            return positions, None  # edges need no normals
        if normals is None:
            normals = vertex_normals(positions, self._triangles)
        normals = np.ascontiguousarray(normals, dtype=np.float32)
        if normals.shape != (self._n, 3):
            raise UserError(f"frame has normals of shape {normals.shape}; expected ({self._n}, 3)")
        return positions, normals

    # -- lifetime -------------------------------------------------------------
    def release(self) -> None:
        """Free the GPU resources (and the context, if this renderer made it)."""
        self.make_current()
        if self.natural is not None:
            self.natural.release()
        for obj in (self.face_vao, self.flat_vao, self.cornea_vao, self.wire_vao,
                    self.plain_face_vao, self.plain_flat_vao,
                    self.position_buffer, self.normal_buffer, self.color_buffer,
                    self.surface_buffer, self.crease_buffer, self.rest_buffer,
                    self.triangle_buffer, self.edge_buffer,
                    self.msaa_framebuffer, self.resolve_framebuffer, *self.programs,
                    *self._renderbuffers):
            obj.release()
        if self._owns_ctx:
            self.ctx.release()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _unit(value: float) -> float:
    return float(min(max(float(value), 0.0), 1.0))
