import subprocess
import sys

from rig.cli import main


def test_help_lists_commands(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    assert "bench" in out


def test_module_entry_point_runs():
    result = subprocess.run([sys.executable, "-m", "rig", "--help"], capture_output=True, text=True)
    assert result.returncode == 0
    assert "usage: faces" in result.stdout
