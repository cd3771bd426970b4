"""`faces ... | head`: a reader that stops early ends the command quietly with exit 0."""
from __future__ import annotations

import subprocess
import sys


def test_a_closed_pipe_ends_the_command_quietly(tmp_path):
    # Thousands of JSON lines: far more than a pipe holds, so writing blocks and then
    # fails once the reader has gone.
    script = tmp_path / "long.txt"
    script.write_text("AU 12 Lip_Corner_Puller\nSTART_FRAME 0\nEND_FRAME 3000\nSTART_TENSION 0.0\n"
                      "END_TENSION 1.0\nSIDE both\nLAW linear\n", encoding="utf-8")
    proc = subprocess.Popen([sys.executable, "-m", "rig", "script", "state", str(script), "--frames", "0:3000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first = proc.stdout.readline()
    proc.stdout.close()                      # what `head -1` does after its line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0
    assert first.startswith(b'{"frame": 0')
    assert err == ""                         # no traceback, no "Exception ignored" note
