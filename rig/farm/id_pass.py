"""The ID pass of a dataset sample: the face drawn again, without lighting or
anti-aliasing, one flat value per part (parts.toml), with its camera-space normals, its
depth and which triangle each pixel shows (for the landmarks' visibility).

A triangle is drawn as the part most of its corners belong to, so a border between parts
is drawn the same on both sides of the face whatever the triangles' corner order. The
pass reads the positions and normals the Renderer has just drawn, through the same
camera, so the mask lines up with the image pixel for pixel."""
from __future__ import annotations

import moderngl
import numpy as np

from faces_core.render.renderer import Renderer
from rig.farm.parts import vertex_parts

TEXTURE_WIDTH = 1024

VERTEX = """
#version 330
uniform mat4 u_view;
uniform mat4 u_proj;
in vec3 in_position;
in vec3 in_normal;
out vec3 v_normal;
void main() {
    vec4 eye = u_view * vec4(in_position, 1.0);
    gl_Position = u_proj * eye;
    v_normal = mat3(u_view) * in_normal;
}
"""

FRAGMENT = """
#version 330
uniform usampler2D u_parts;     // each triangle's part, TEXTURE_WIDTH to a row
in vec3 v_normal;
layout(location = 0) out float f_part;
layout(location = 1) out vec4 f_normal;
layout(location = 2) out int f_triangle;
void main() {
    uint part = texelFetch(u_parts, ivec2(gl_PrimitiveID % %WIDTH%, gl_PrimitiveID / %WIDTH%), 0).r;
    f_part = float(part) / 255.0;
    f_triangle = gl_PrimitiveID;
    f_normal = vec4(normalize(v_normal), 1.0);
}
"""


class IdPass:
    """Part mask, normals and depth of whatever `renderer` drew last."""

    def __init__(self, renderer: Renderer):
        ctx = renderer.ctx
        self.renderer = renderer
        width, height = renderer.size
        self.program = ctx.program(vertex_shader=VERTEX,
                                   fragment_shader=FRAGMENT.replace("%WIDTH%", str(TEXTURE_WIDTH)))
        triangles = np.ascontiguousarray(renderer.head.triangles, dtype=np.int32).reshape(-1, 3)
        parts = triangle_parts(vertex_parts(renderer.head), triangles)
        rows = -(-len(parts) // TEXTURE_WIDTH)
        table = np.zeros(rows * TEXTURE_WIDTH, dtype=np.uint8)
        table[:len(parts)] = parts
        self.part_table = ctx.texture((TEXTURE_WIDTH, rows), 1, table.tobytes(), dtype="u1")
        self.part_table.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.index_buffer = ctx.buffer(triangles.tobytes())
        self.vao = ctx.vertex_array(
            self.program, [(renderer.position_buffer, "3f", "in_position"),
                           (renderer.normal_buffer, "3f", "in_normal")],
            index_buffer=self.index_buffer, index_element_size=4)
        self.part_texture = ctx.texture((width, height), 1, dtype="f1")
        self.normal_texture = ctx.texture((width, height), 3, dtype="f4")
        self.triangle_texture = ctx.texture((width, height), 1, dtype="i4")
        self.depth_texture = ctx.depth_texture((width, height))
        self.framebuffer = ctx.framebuffer(color_attachments=[self.part_texture, self.normal_texture,
                                                              self.triangle_texture],
                                           depth_attachment=self.depth_texture)

    def draw(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(mask (h, w) uint8, normals (h, w, 3) float32 in eye space, depth (h, w) float32
        in [0, 1] as OpenGL stores it, 1 on the background, and the index of the head
        triangle each pixel shows (meaningless where the mask is background)), top row first."""
        ctx, camera = self.renderer.ctx, self.renderer.camera
        self.program["u_view"].write(camera.view_matrix().T.astype("f4").tobytes())
        self.program["u_proj"].write(camera.projection_matrix().T.astype("f4").tobytes())
        self.part_table.use(location=0)
        self.program["u_parts"].value = 0
        self.framebuffer.use()
        self.framebuffer.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        self.vao.render(moderngl.TRIANGLES)
        width, height = self.renderer.size
        mask = np.frombuffer(self.part_texture.read(alignment=1), dtype=np.uint8).reshape(height, width)
        normals = np.frombuffer(self.normal_texture.read(alignment=1), dtype=np.float32).reshape(height, width, 3)
        depth = np.frombuffer(self.depth_texture.read(alignment=1), dtype=np.float32).reshape(height, width)
        triangles = np.frombuffer(self.triangle_texture.read(alignment=1), dtype=np.int32).reshape(height, width)
        return mask[::-1].copy(), normals[::-1].copy(), depth[::-1].copy(), triangles[::-1].copy()

    def release(self) -> None:
        for obj in (self.vao, self.program, self.part_table, self.index_buffer, self.framebuffer,
                    self.part_texture, self.normal_texture, self.triangle_texture, self.depth_texture):
            obj.release()


def triangle_parts(vertex_part: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(T,) uint8: the part of two or three of each triangle's corners, else its first's."""
    corners = vertex_part[triangles]
    first, second, third = corners[:, 0], corners[:, 1], corners[:, 2]
    return np.where((second == third) & (second != first), second, first).astype(np.uint8)
