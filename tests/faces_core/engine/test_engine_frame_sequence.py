"""A changing sequence of default-head frames pinned bit for bit: every frame's positions,
normals and compression have the SHA-256 digests recorded from the engine before its frame
path was made leaner (tests/faces_core/engine/data/frame_sequence.json), and each frame is
also the frame a fresh engine computes for the same input, so nothing kept from one frame
changes the next. The sequence changes every action, then a few (the muscles kept up to
the first change), holds them (the frame copied, the soft tissue kept under a moving
gaze), poses the head and not, aims each eye on its own target, and rests.

The digests are of the numpy, numba and BLAS builds and the processor kind they were
recorded on (the file says which): elsewhere the matrix products may round differently, so
the digests are not compared there (the test is skipped, saying why); the fresh-engine
check runs everywhere. `record_digests()` writes them again (python -c "from
test_engine_frame_sequence import record_digests; record_digests()" from
tests/faces_core/engine) when a change is meant to move the frames."""
from __future__ import annotations

import hashlib
import json
import platform
from pathlib import Path

import numpy as np
import pytest

from faces_core import load_head
from faces_core.engine import compiled
from faces_core.engine.engine import Engine

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed")

DIGESTS = Path(__file__).parent / "data" / "frame_sequence.json"


def frame_inputs(codes: list[str]) -> list[tuple[dict, object, float | None]]:
    """(intensities, gaze, pupil) of each frame, in order."""
    every = [c for c in codes if c != "AU0"]
    rng = np.random.default_rng(20261224)
    gaze = (0.1, 0.05, 1.5)
    frames: list[tuple[dict, object, float | None]] = [
        ({c: 0.6 for c in every}, gaze, 0.6),
        ({c: 0.61 for c in every}, (0.12, 0.04, 1.5), 0.6),
        ({c: 0.61 for c in every}, (0.12, 0.04, 1.5), 0.6),            # the same frame again
        ({c: 0.61 for c in every}, (0.08, 0.06, 1.4), 0.5),            # intensities held, eyes moving
        ({**{c: 0.61 for c in every}, "AU12": 0.7, "AU25": 0.3}, gaze, 0.5),    # a few actions change
        ({**{c: 0.61 for c in every}, "AU12": 0.75, "AU25": 0.35}, gaze, 0.5),
        ({**{c: 0.61 for c in every}, "AU12": 0.75, "AU25": 0.35, "AU1": 0.2}, gaze, 0.5),
    ]
    for _ in range(4):       # random sets of actions, some at rest
        chosen = rng.choice(every, size=len(every) // 2, replace=False)
        frames.append(({str(c): float(v) for c, v in zip(chosen, rng.random(len(chosen)))},
                       {"l": (0.2, 0.0, 1.2), "r": (-0.1, 0.1, 1.6)}, float(rng.random())))
    unposed = [c for c in ("AU12", "AU6", "AU26", "AU4", "AU45", "AU9", "AU28") if c in codes]
    frames += [
        ({c: 0.8 for c in unposed}, None, None),
        ({c: 0.5 for c in unposed}, gaze, 0.3),
        ({"happiness": 0.7, "AU12L": 0.4, "AU26": 0.5}, (0.0, -0.1, 2.0), 0.9),
        ({}, None, None),                                               # rest
        ({}, gaze, None),                                               # rest, eyes aimed
        ({c: 0.6 for c in every}, gaze, 0.6),
    ]
    return frames


def _digests(frame) -> list[str]:
    return [hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()
            for a in (frame.positions, frame.normals, frame.compression)]


def sequence_digests() -> list[list[str]]:
    engine = Engine(load_head())
    return [_digests(engine.evaluate(values, gaze=gaze, pupil=pupil))
            for values, gaze, pupil in frame_inputs(engine.codes)]


def builds() -> dict[str, str]:
    """What the frames' last bits depend on besides the engine's code: numpy's own BLAS
    (another package's, which the suite may have loaded too, does not take part)."""
    import numba
    from threadpoolctl import threadpool_info

    loaded = [i for i in threadpool_info() if i.get("user_api") == "blas"]
    numpy_dir = Path(np.__file__).resolve().parent
    own = [i for i in loaded if _numpys(Path(i.get("filepath", "")).resolve(), numpy_dir)]
    blas = [f"{i.get('internal_api')} {i.get('version')} {i.get('architecture')}" for i in own or loaded]
    return {"machine": platform.machine(), "numpy": np.__version__, "numba": numba.__version__,
            "blas": ", ".join(blas)}


def _numpys(library: Path, numpy_dir: Path) -> bool:
    """True for a library numpy's wheel carries (numpy.libs beside it, or inside it)."""
    return library.is_relative_to(numpy_dir) or library.is_relative_to(numpy_dir.parent / "numpy.libs")


def record_digests() -> None:
    DIGESTS.parent.mkdir(exist_ok=True)
    DIGESTS.write_text(json.dumps({"builds": builds(), "frames": sequence_digests()}, indent=1) + "\n")


def test_a_changing_sequence_of_frames_is_the_recorded_one_bit_for_bit():
    recorded = json.loads(DIGESTS.read_text())
    here = builds()
    if recorded["builds"] != here:
        pytest.skip(f"the digests were recorded with {recorded['builds']}, this is {here}: "
                    "their last bits may differ")
    expected = recorded["frames"]
    got = sequence_digests()
    assert len(got) == len(expected)
    for k, (frame, pinned) in enumerate(zip(got, expected)):
        for name, digest, pin in zip(("positions", "normals", "compression"), frame, pinned):
            assert digest == pin, f"frame {k}: {name} differ from the recorded ones"


def test_each_frame_of_the_sequence_is_the_frame_a_fresh_engine_computes():
    head = load_head()
    engine = Engine(head)
    for k, (values, gaze, pupil) in enumerate(frame_inputs(engine.codes)):
        got = engine.evaluate(values, gaze=gaze, pupil=pupil)
        fresh = Engine(head).evaluate(values, gaze=gaze, pupil=pupil)
        for name in ("positions", "normals", "compression"):
            assert np.array_equal(getattr(got, name), getattr(fresh, name)), f"frame {k}: {name}"
