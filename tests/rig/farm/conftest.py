"""One local two-node Ray cluster (ray.cluster_utils.Cluster) for the farm's tests, with
its temporary files and its authentication token under a temporary folder; RAY_ADDRESS from the environment is
ignored, and Ray is shut down after the tests."""
from __future__ import annotations

import secrets
import shutil
import tempfile

import pytest

# A smile that grows then fades, with the upper lids raised on the way.
SCRIPT = """\
EXPR 0 happiness
START_FRAME 10
END_FRAME 15
START_TENSION 0.0
END_TENSION 1.0
LAW accelerate

AU 5 Upper_Lid_Raiser
START_FRAME 12
END_FRAME 15
START_TENSION 0.0
END_TENSION 0.5
SIDE both
LAW linear
"""


@pytest.fixture(scope="session")
def ray_cluster():
    ray = pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    mp = pytest.MonkeyPatch()
    mp.delenv("RAY_ADDRESS", raising=False)
    # A short path: Ray's socket names must fit in 107 bytes.
    temp = tempfile.mkdtemp(prefix="rayt")
    mp.setenv("RAY_TMPDIR", temp)             # Ray's session files and its ray_current_cluster
    mp.setenv("RAY_AUTH_TOKEN", secrets.token_hex(32))   # Ray would otherwise write ~/.ray/auth_token
    cluster = Cluster(initialize_head=True, head_node_args={
        "num_cpus": 1, "include_dashboard": False})
    cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    ray.init(address=cluster.address, log_to_driver=False, configure_logging=False)
    try:
        yield cluster
    finally:
        ray.shutdown()
        cluster.shutdown()
        mp.undo()
        shutil.rmtree(temp, ignore_errors=True)


@pytest.fixture(scope="session")
def script_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scripts") / "smile.txt"
    path.write_text(SCRIPT)
    return path
