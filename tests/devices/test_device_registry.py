"""The registry names only the real drivers: the simulators register their sim+ schemes
themselves when `sim` is imported, so the device layer never names the layer above it."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys

from repo import ROOT

SIMULATED = {"sim+summa", "sim+wacom4", "sim+midi", "sim+hid", "sim+can", "sim+livelink", "sim+osc", "sim+openface"}


def in_a_fresh_interpreter(code: str) -> dict:
    """What `code` prints as JSON, run where nothing has been imported yet."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60,
                         cwd=ROOT)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_the_device_layer_alone_knows_no_simulated_scheme_and_imports_no_simulator():
    got = in_a_fresh_interpreter(
        "import json, sys, importlib\n"
        "import devices\n"
        "from devices.registry import _SCHEMES\n"
        "for target, _ in _SCHEMES.values():\n"
        "    importlib.import_module(target.partition(':')[0])\n"   # every real driver, as opened
        "print(json.dumps({'schemes': sorted(devices.schemes()),\n"
        "                  'loaded': sorted(m for m in sys.modules if m.split('.')[0] in ('sim', 'rig'))}))\n")
    assert not [s for s in got["schemes"] if s.startswith("sim+")]
    assert got["loaded"] == []
    assert {"summa", "wacom4", "midi", "hid", "can", "studio", "livelink", "osc", "openface"} <= set(got["schemes"])


def test_importing_sim_registers_every_simulated_scheme():
    got = in_a_fresh_interpreter(
        "import json\n"
        "import devices, sim\n"
        "print(json.dumps(sorted(devices.schemes())))\n")
    assert SIMULATED <= set(got)


def test_the_rig_imports_sim_so_its_commands_open_simulators():
    got = in_a_fresh_interpreter(
        "import json\n"
        "import devices, rig.cli\n"
        "print(json.dumps(sorted(devices.schemes())))\n")
    assert SIMULATED <= set(got)


def test_no_device_module_names_a_simulator_module():
    """Not even as a string for importlib, where the import contracts cannot see it."""
    named = re.compile(r"""["'](sim|rig)\.[a-z_]+""")
    offenders = [f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
                 for path in sorted((ROOT / "devices").rglob("*.py"))
                 for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
                 if named.search(line)]
    assert offenders == []


def test_the_import_contracts_hold_and_cover_the_rig_layers():
    lint = ROOT / ".venv" / "bin" / "lint-imports"
    command = [str(lint)] if lint.is_file() else [os.path.join(os.path.dirname(sys.executable), "lint-imports")]
    out = subprocess.run(command, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True,
                         timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    for contract in ("The devices never import the simulators",
                     "The rig: CLI, then commands, then benchmarks, then the studio, then the library"):
        assert f"{contract} KEPT" in " ".join(out.stdout.split()), out.stdout
