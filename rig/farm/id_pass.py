"""The ID pass of a dataset sample: the face drawn again, without lighting or
anti-aliasing, one flat value per part (parts.toml), with its camera-space normals and its
depth. It reads the positions and normals the Renderer has just drawn, through the same
camera, so the mask lines up with the image pixel for pixel."""
from __future__ import annotations

import moderngl
import numpy as np

from faces_core.render.renderer import Renderer
from rig.farm.parts import vertex_parts

VERTEX = """
#version 330
uniform mat4 u_view;
uniform mat4 u_proj;
in vec3 in_position;
in vec3 in_normal;
in float in_part;
flat out float v_part;
out vec3 v_normal;
void main() {
    vec4 eye = u_view * vec4(in_position, 1.0);
    gl_Position = u_proj * eye;
    v_part = in_part;
    v_normal = mat3(u_view) * in_normal;
}
"""

FRAGMENT = """
#version 330
flat in float v_part;
in vec3 v_normal;
layout(location = 0) out float f_part;
layout(location = 1) out vec4 f_normal;
void main() {
    f_part = v_part / 255.0;
    f_normal = vec4(normalize(v_normal), 1.0);
}
"""


class IdPass:
    """Part mask, normals and depth of whatever `renderer` drew last."""

    def __init__(self, renderer: Renderer):
        ctx = renderer.ctx
        self.renderer = renderer
        width, height = renderer.size
        self.program = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
        parts = vertex_parts(renderer.head).astype(np.float32)
        self.part_buffer = ctx.buffer(parts.tobytes())
        triangles = np.ascontiguousarray(renderer.head.triangles, dtype=np.int32)
        self.index_buffer = ctx.buffer(triangles.tobytes())
        self.vao = ctx.vertex_array(
            self.program, [(renderer.position_buffer, "3f", "in_position"),
                           (renderer.normal_buffer, "3f", "in_normal"),
                           (self.part_buffer, "1f", "in_part")],
            index_buffer=self.index_buffer, index_element_size=4)
        self.part_texture = ctx.texture((width, height), 1, dtype="f1")
        self.normal_texture = ctx.texture((width, height), 3, dtype="f4")
        self.depth_texture = ctx.depth_texture((width, height))
        self.framebuffer = ctx.framebuffer(color_attachments=[self.part_texture, self.normal_texture],
                                           depth_attachment=self.depth_texture)

    def draw(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(mask (h, w) uint8, normals (h, w, 3) float32 in eye space, depth (h, w) float32
        in [0, 1] as OpenGL stores it, 1 on the background), top row first."""
        ctx, camera = self.renderer.ctx, self.renderer.camera
        self.program["u_view"].write(camera.view_matrix().T.astype("f4").tobytes())
        self.program["u_proj"].write(camera.projection_matrix().T.astype("f4").tobytes())
        self.framebuffer.use()
        self.framebuffer.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        self.vao.render(moderngl.TRIANGLES)
        width, height = self.renderer.size
        mask = np.frombuffer(self.part_texture.read(alignment=1), dtype=np.uint8).reshape(height, width)
        normals = np.frombuffer(self.normal_texture.read(alignment=1), dtype=np.float32).reshape(height, width, 3)
        depth = np.frombuffer(self.depth_texture.read(alignment=1), dtype=np.float32).reshape(height, width)
        return mask[::-1].copy(), normals[::-1].copy(), depth[::-1].copy()

    def release(self) -> None:
        for obj in (self.vao, self.program, self.part_buffer, self.index_buffer, self.framebuffer,
                    self.part_texture, self.normal_texture, self.depth_texture):
            obj.release()
