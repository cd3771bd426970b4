"""Joining Ray: an embedded local instance on this machine's cores by default, or a
cluster named by --address / RAY_ADDRESS.

An address is checked with a short TCP connection first, so an unreachable one fails at
once with a one-line error instead of Ray's long retry loop.
"""
from __future__ import annotations

import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager

from faces_base.errors import UserError

CONNECT_TIMEOUT_S = 3.0
DEFAULT_GCS_PORT = 6379     # `ray start --head` listens here
DEFAULT_CLIENT_PORT = 10001  # ray:// (Ray Client)


def chosen_address(address: str | None) -> str | None:
    """--address, else RAY_ADDRESS, else None (an embedded local instance)."""
    if address:
        return address
    return os.environ.get("RAY_ADDRESS") or None


def check_reachable(address: str) -> None:
    """Fail with a one-line error unless a TCP connection to `address` opens; 'auto'
    (a cluster started on this machine by `ray start`) is left to Ray."""
    if address in ("auto", "local"):
        return
    text = address
    port = DEFAULT_GCS_PORT
    if text.startswith("ray://"):
        text, port = text[len("ray://"):], DEFAULT_CLIENT_PORT
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host = text
    else:
        try:
            port = int(port_text)
        except ValueError:
            raise UserError(f"address {address!r}: expected HOST:PORT (e.g. 10.0.0.5:6379)") from None
    try:
        with socket.create_connection((host.strip("[]"), port), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        raise UserError(f"cannot reach the Ray cluster at {address}: {exc.strerror or exc}") from None


@contextmanager
def ray_session(address: str | None = None, *, workers: int | None = None) -> Iterator[object]:
    """Ray, initialised for the length of the block and shut down after it when this call
    started it; a Ray already initialised in this process (a test's cluster) is used as it is."""
    import ray

    target = chosen_address(address)
    if target is not None:
        check_reachable(target)
    if ray.is_initialized():
        yield ray
        return
    if target is not None:
        kwargs: dict = {"address": target}
    else:
        # Embedded: this machine's cores; an address in the environment must not be picked up.
        kwargs = {"address": "local", "include_dashboard": False}
        if workers:
            kwargs["num_cpus"] = max(int(workers), os.cpu_count() or 1)
    try:
        ray.init(log_to_driver=False, configure_logging=False, **kwargs)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise UserError(f"cannot start or join Ray ({target or 'local'}): {str(exc).splitlines()[0]}") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def cluster_cpus() -> int:
    """CPUs the cluster offers (at least 1)."""
    import ray

    return max(1, int(ray.cluster_resources().get("CPU", 1)))
