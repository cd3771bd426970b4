"""The least a muscle stage on the GPU could cost on this machine's OpenGL.

A pass that reads every vertex's position and writes it back and does nothing else, timed
with the upload before it and the read-back after it (the compression, jaw, eyes and
normals that follow the muscles run on the CPU and need the positions back), as a compute
shader and as transform feedback. A GPU muscle stage does its pulls inside such a pass, so
it costs at least this: where the floor is not below the compiled muscle stage
(`muscles_all_ms` in `faces bench engine`), a GPU path cannot pay on this machine. Mesa's
llvmpipe (no GPU) runs the shaders on the CPU.
"""
from __future__ import annotations

from importlib.resources import files

import moderngl
import numpy as np

from faces_base.errors import UserError
from rig.benchmarks.report import time_per_call

COMPUTE_VERSION = 430   # compute shaders are OpenGL 4.3
GROUP = 64              # the compute shader's local_size_x


def _shader(name: str) -> str:
    return files("rig.benchmarks").joinpath(name).read_text(encoding="utf-8")


def gl_floor(vertex_count: int, min_time: float) -> dict:
    """{renderer, compute_ms, transform_feedback_ms} for `vertex_count` float32 positions:
    the median ms of upload, pass and read-back; compute_ms says why where the context has
    no compute shaders."""
    from faces_core.render.renderer import create_context

    ctx = create_context()
    try:
        rng = np.random.default_rng(0)
        points = rng.standard_normal((vertex_count, 3)).astype(np.float32)
        figures: dict = {"renderer": ctx.info["GL_RENDERER"]}
        figures["compute_ms"] = _compute_ms(ctx, points, min_time)
        figures["transform_feedback_ms"] = _transform_feedback_ms(ctx, points, min_time)
        return figures
    finally:
        ctx.release()


def _compute_ms(ctx: moderngl.Context, points: np.ndarray, min_time: float) -> float | str:
    if ctx.version_code < COMPUTE_VERSION:
        return f"skipped (OpenGL {ctx.version_code // 100}.{ctx.version_code // 10 % 10} has no compute shaders)"
    padded = np.zeros((len(points), 4), dtype=np.float32)   # std430 lays a vec3 array out as vec4s
    padded[:, :3] = points
    program = ctx.compute_shader(_shader("gl_floor.comp"))
    program["vertex_count"] = len(points)
    program["scale"] = 1.0
    buffer = ctx.buffer(reserve=padded.nbytes)
    buffer.bind_to_storage_buffer(0)
    back = np.empty_like(padded)

    def one_pass() -> None:
        buffer.write(padded)
        program.run((len(points) + GROUP - 1) // GROUP)
        buffer.read_into(back)

    ms = 1e3 * time_per_call(one_pass, min_time=min_time)
    _check(back[:, :3], points, "compute")
    return ms


def _transform_feedback_ms(ctx: moderngl.Context, points: np.ndarray, min_time: float) -> float:
    program = ctx.program(vertex_shader=_shader("gl_floor.vert"), varyings=["moved"])
    program["scale"] = 1.0
    source = ctx.buffer(reserve=points.nbytes)
    captured = ctx.buffer(reserve=points.nbytes)
    frame = ctx.simple_framebuffer((1, 1))   # the pass needs a complete framebuffer bound
    frame.use()
    ctx.enable(moderngl.RASTERIZER_DISCARD)
    vertex_array = ctx.vertex_array(program, [(source, "3f", "position")])
    back = np.empty_like(points)

    def one_pass() -> None:
        source.write(points)
        vertex_array.transform(captured, moderngl.POINTS, vertices=len(points))
        captured.read_into(back)

    ms = 1e3 * time_per_call(one_pass, min_time=min_time)
    ctx.disable(moderngl.RASTERIZER_DISCARD)
    _check(back, points, "transform feedback")
    return ms


def _check(back: np.ndarray, points: np.ndarray, what: str) -> None:
    """A pass that did not run (a driver that refuses it silently) would time nothing."""
    if not np.array_equal(back, points):
        raise UserError(f"OpenGL ({what}): the pass did not give the positions back unchanged; "
                        "the driver did not run it")
