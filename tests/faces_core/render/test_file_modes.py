"""Files written through a temporary file and a rename get an ordinary new file's mode
(0666 less the umask), like any file the user's programs make: mkstemp's 0600 would leave
a take's video and storyboard unreadable to the rest of the group, unlike its other files."""
from __future__ import annotations

import stat

import numpy as np
import pytest

from faces_base.textfile import write_text_atomic
from faces_core.export.baked import write_atomically
from faces_core.render.images import write_png
from faces_core.render.video import write_video

IMAGES = [np.full((16, 16, 3), v, dtype=np.uint8) for v in (0, 128, 255)]


def ordinary_mode(folder) -> int:
    """The mode the operating system gives a file made with open()."""
    with open(folder / "plain.txt", "w") as fh:
        fh.write("plain")
    return stat.S_IMODE((folder / "plain.txt").stat().st_mode)


@pytest.mark.parametrize("name", ["storyboard.png", "take.mp4", "take.gif", "take.glb", "take.toml"])
def test_written_files_have_an_ordinary_mode(tmp_path, name):
    target = tmp_path / name
    if name.endswith(".png"):
        write_png(target, IMAGES[0])
    elif name.endswith((".mp4", ".gif")):
        write_video(target, IMAGES, fps=10)
    elif name.endswith(".glb"):
        write_atomically(target, lambda tmp: tmp.write_bytes(b"glTF"), "glTF file")
    else:
        write_text_atomic(target, "fps = 60\n", "take manifest")
    mode = stat.S_IMODE(target.stat().st_mode)
    assert mode == ordinary_mode(tmp_path), f"{name}: {oct(mode)}"
    assert mode & stat.S_IRUSR and mode & stat.S_IWUSR


def test_a_rewritten_file_keeps_its_mode(tmp_path):
    target = tmp_path / "storyboard.png"
    write_png(target, IMAGES[0])
    target.chmod(0o640)
    write_png(target, IMAGES[1])
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
