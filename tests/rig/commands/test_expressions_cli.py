"""`faces expressions`: listing, showing and defining expressions from the command line."""
from __future__ import annotations

import numpy as np

from faces_core.engine.expressions import ExpressionLibrary
from rig.cli import main


def test_list_prints_the_library_with_indices(capsys):
    assert main(["expressions", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:2] == ["0", "happiness"] and lines[6].split()[:2] == ["6", "wink"]


def test_actions_lists_every_action_unit(capsys):
    assert main(["expressions", "actions"]) == 0
    out = capsys.readouterr().out
    assert "AU12  Lip-Corner-Puller" in out and "AU68" in out and "AU26  Jaw-Drop" in out


def test_show_an_action_and_an_expression(capsys):
    assert main(["expressions", "show", "Lip_Corner_Puller"]) == 0
    assert "zygomaticus_major" in capsys.readouterr().out
    assert main(["expressions", "show", "surprise"]) == 0
    assert "AU26" in capsys.readouterr().out


def test_define_saves_a_new_expression(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    assert main(["expressions", "define", "smirk", "AU12L=0.8", "Dimpler_L=0.3", "--library", str(path),
                 "--description", "half a smile"]) == 0
    assert "index 7" in capsys.readouterr().out
    library = ExpressionLibrary.load(path)
    assert library.get("smirk").actions == {"AU12L": 0.8, "AU14L": 0.3}
    assert main(["expressions", "list", "--library", str(path)]) == 0
    assert "smirk" in capsys.readouterr().out


def test_bad_input_is_one_line_not_a_traceback(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    assert main(["expressions", "define", "smirk", "AU12L=1.8", "--library", str(path)]) == 2
    assert main(["expressions", "define", "smirk", "AU12", "--library", str(path)]) == 2
    assert main(["expressions", "show", "hapiness"]) == 2
    assert main(["expressions", "list", "--library", str(tmp_path / "absent.toml")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 4 and all(line.startswith("faces expressions: error:") for line in err)
    assert "happiness" in err[2]
    assert not path.exists()


def test_preview_renders_the_new_expression(tmp_path, capsys):
    from PIL import Image

    png = tmp_path / "smirk.png"
    assert main(["expressions", "define", "smirk", "AU12L=0.9", "--library", str(tmp_path / "l.toml"),
                 "--preview", str(png)]) == 0
    neutral = tmp_path / "neutral.png"
    assert main(["expressions", "show", "AU0", "--preview", str(neutral)]) == 0
    a = np.asarray(Image.open(png).convert("RGB"), dtype=np.int32)
    b = np.asarray(Image.open(neutral).convert("RGB"), dtype=np.int32)
    assert a.shape == b.shape == (512, 512, 3)
    differ = np.abs(a - b).sum(axis=2) > 30
    ys, xs = np.nonzero(differ)
    assert len(xs) > 50 and xs.mean() > 256  # the subject's left (+x) is on the viewer's right
