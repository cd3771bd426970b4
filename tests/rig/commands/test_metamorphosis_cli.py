import numpy as np
import pytest

from faces_core.animate import laws
from faces_core.head.load import load_head
from rig.cli import main


def test_interpolate_heads_command_writes_the_in_between(tmp_path, capsys):
    headfile = pytest.importorskip("faces_core.head.files")
    head = load_head()
    long = load_head()
    long.positions = (long.positions * np.array([1.0, 1.1, 1.0], dtype=np.float32)).astype(np.float32)
    headfile.write_head(long, tmp_path / "long.head")
    out = tmp_path / "half.head"
    assert main(["interpolate-heads", "default", str(tmp_path / "long.head"), "--at", "0.5",
                 "--law", "accelerate", "--out", str(out)]) == 0
    f = laws.fraction(0.5, "accelerate")
    back = headfile.read_head(out)
    assert np.allclose(back.positions, head.positions + (long.positions - head.positions) * f, atol=1e-5)
    assert "29.3%" in capsys.readouterr().out


def test_interpolate_heads_command_errors(tmp_path, capsys):
    assert main(["interpolate-heads", "default", "default", "--at", "1.5", "--out", str(tmp_path / "x.head")]) == 2
    assert "[0, 1]" in capsys.readouterr().err
    assert main(["interpolate-heads", "default", str(tmp_path / "missing.head"), "--at", "0.5",
                 "--out", str(tmp_path / "x.head")]) == 2
    assert "missing.head" in capsys.readouterr().err
