import json

from rig.cli import main

SCRIPT = """AU 12 Lip_Corner_Puller
START_FRAME 0
END_FRAME 10
START_TENSION 0.0
END_TENSION 1.0
LAW linear
"""


def test_check_state_and_merge(tmp_path, capsys):
    a = tmp_path / "a.scr"
    a.write_text(SCRIPT)
    b = tmp_path / "b.scr"
    b.write_text("BLUSH\nSTART_FRAME 5\nEND_FRAME 20\nSTART_TENSION 0\nEND_TENSION 0.5\n")
    assert main(["script", "check", str(a), str(b)]) == 0
    out = capsys.readouterr().out
    assert "au 1; frames 0-10" in out and "tint 1; frames 5-20" in out
    assert main(["script", "state", str(a), "--frame", "5"]) == 0
    state = json.loads(capsys.readouterr().out)
    assert state["intensities"] == {"AU12": 0.5}
    assert main(["script", "state", str(a), "--frames", "0:2"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 3
    out_path = tmp_path / "ab.scr"
    assert main(["script", "merge", str(a), str(b), "--out", str(out_path)]) == 0
    assert "BLUSH" in out_path.read_text() and "AU 12 Lip_Corner_Puller" in out_path.read_text()


def test_bad_script_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.scr"
    bad.write_text(SCRIPT.replace("linear", "zigzag"))
    assert main(["script", "check", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{bad}:6:" in err and "zigzag" in err


def test_state_of_a_conformation_script(tmp_path, capsys):
    morph = tmp_path / "morph.scr"
    morph.write_text("FROM current\nTO man\nSTART_FRAME 1\nEND_FRAME 3\nLAW linear\n")
    assert main(["script", "state", str(morph), "--frames", "0:3"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [(r["from"], r["to"], r["fraction"]) for r in rows] == [
        ("current", "current", 0.0), ("current", "man", 0.0), ("current", "man", 0.5), ("current", "man", 1.0)]
