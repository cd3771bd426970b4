"""`faces studio` from the command line: it serves, prints its address, and checks its options."""
from __future__ import annotations

import os
import subprocess
import sys
import urllib.request

import pytest

from rig.commands.studio import is_loopback

from repo import ROOT as _ROOT

ROOT = str(_ROOT)
ENV = {**os.environ, "PYTHONPATH": ROOT}


def test_faces_studio_serves_and_prints_its_address_with_the_token(tmp_path):
    (tmp_path / "smile.scr").write_text("AU 12\nSTART_FRAME 0\nEND_FRAME 5\nSTART_TENSION 0\nEND_TENSION 1\n")
    proc = subprocess.Popen([sys.executable, "-m", "rig", "studio", "--port", "0", "--no-browser", "--token",
                             "--workspace", str(tmp_path), "--script", str(tmp_path / "smile.scr")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=ENV)
    try:
        line = proc.stdout.readline()
        assert line.startswith("faces studio: serving"), line + proc.stderr.read() if not line else line
        url = line.split(" at ", 1)[1].strip()
        assert "?token=" in url
        with urllib.request.urlopen(url, timeout=20) as response:
            assert response.status == 200 and b"FACES studio" in response.read()
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(url.split("?")[0], timeout=20)
        assert proc.stdout.readline().startswith("faces studio: devices: studio://127.0.0.1:")
    finally:
        proc.terminate()
        proc.wait(20)


@pytest.mark.parametrize("args, words", [
    (["--workspace", "/no/such/folder"], "is not a folder"),
    (["--port", "70000"], "--port must be in 0..65535"),
    (["--head", "/no/such.head"], "no/such.head"),
])
def test_bad_options_are_one_line_errors(args, words):
    done = subprocess.run([sys.executable, "-m", "rig", "studio", "--no-browser", *args], capture_output=True,
                          text=True, cwd=ROOT, env=ENV, timeout=120)
    assert done.returncode == 2
    assert words in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_loopback_needs_no_token_other_hosts_do():
    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.20") and not is_loopback("studio.local")
