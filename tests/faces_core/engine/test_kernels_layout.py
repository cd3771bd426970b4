"""The compiled loops live in faces_core.engine.kernels, one module per concept, and
faces_core.engine.compiled still gives every one of them under its old name."""
import importlib

import pytest

from faces_core.engine import compiled

# name in faces_core.engine.compiled -> the kernels module that defines it
KERNELS = {
    "series": ["HALF_PI", "COS_TAYLOR", "SIN_TAYLOR", "_cos_small", "_cos_half_pi", "cos_sin", "acos_near",
               "_fall_off"],
    "muscle_pulls": ["LINEAR", "SPHINCTER", "SHEET", "LANES", "THREADED_STAGE",
                     "_pull", "_pull_linear", "_pull_sphincter", "_pull_sheet", "add_offsets", "add_zone_offsets",
                     "muscle_stage", "muscle_stage_threaded",
                     "muscle_fractions_into", "listed_tensions_into", "listed_levels_into"],
    "muscle_frame": ["soft_tissue_into", "stage_from_rest_into"],
    "turns": ["rotate_weighted_into", "rotate_scaled_into", "jaw_into"],
    "eyes": ["hold_seam_into", "eye_into", "eyes_into", "place_eyeball_into"],
    "surface": ["pose_into", "vertex_normals_into", "positions_and_normals_into",
                "posed_positions_and_normals_into"],
    "compression": ["crease_into"],
    "jit": ["AVAILABLE", "njit", "prange", "get_num_threads"],
}


@pytest.mark.parametrize("module", sorted(KERNELS))
def test_every_kernel_keeps_its_name_in_compiled(module):
    kernels = importlib.import_module(f"faces_core.engine.kernels.{module}")
    for name in KERNELS[module]:
        assert getattr(compiled, name) is getattr(kernels, name), name


def test_the_muscle_layout_stays_in_compiled():
    from faces_core.engine.compiled import (CompiledFallbackWarning, CompiledPull, CompiledStage,  # noqa: F401
                                            agrees_with_kernel, angular_fall_off)
    assert compiled.PARAMETERS == 20 and compiled.AGREEMENT == 1e-9
