"""Running work items over a set of Ray actors, results handled as they finish.

Actors are restarted when their worker process or node dies, and the items they held
are run again on the restarted actor (max_restarts / max_task_retries): results reach the
driver once per item, and only the driver writes files, so a death loses and duplicates
nothing. Each actor holds up to two items, so it never waits for the driver.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from faces_base.errors import UserError

ACTOR_RESTARTS = 4      # a worker or node dying this many times fails the run
ITEM_RETRIES = 4
IN_FLIGHT_PER_ACTOR = 2


def run_on_actors(actor_class: type, init_args: tuple, method: str, items: Iterable[Any], workers: int,
                  on_result: Callable[[Any, Any], None],
                  on_progress: Callable[[list, int], None] | None = None) -> None:
    """Call `actor_class(*init_args).method(item)` for every item on `workers` actors and
    `on_result(item, result)` in the driver as each one finishes (in finishing order).
    `on_progress(actors, finished)` follows each result (a test kills an actor there)."""
    import ray

    queue = list(items)
    if not queue:
        return
    remote = ray.remote(num_cpus=1, max_restarts=ACTOR_RESTARTS, max_task_retries=ITEM_RETRIES)(actor_class)
    actors = [remote.remote(*init_args) for _ in range(max(1, min(workers, len(queue))))]
    pending: dict = {}

    def feed(actor) -> None:
        if queue:
            item = queue.pop(0)
            pending[getattr(actor, method).remote(item)] = (actor, item)

    try:
        for _ in range(IN_FLIGHT_PER_ACTOR):
            for actor in actors:
                feed(actor)
        finished = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            actor, item = pending.pop(ready[0])
            try:
                result = ray.get(ready[0])
            except ray.exceptions.RayTaskError as exc:
                cause = exc.as_instanceof_cause()
                if isinstance(cause, UserError):
                    raise UserError(str(cause).splitlines()[0]) from None
                raise UserError(f"a worker failed: {str(exc).splitlines()[-1]}") from None
            except ray.exceptions.RayError as exc:
                raise UserError(f"a worker was lost for good: {str(exc).splitlines()[0]}") from None
            feed(actor)
            if not any(a is actor for a, _ in pending.values()):
                # Idle for good: free its CPU now, so an actor restarted after a node died
                # finds room and the items it holds run again.
                ray.kill(actor)
            on_result(item, result)
            finished += 1
            if on_progress is not None:
                on_progress(actors, finished)
    finally:
        for actor in actors:
            ray.kill(actor)
