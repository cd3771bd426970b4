"""Running work items over a set of Ray actors, results handled as they finish.

When an actor's worker process or node dies, Ray fails the calls it held (RayActorError,
ActorUnavailableError); each of those items is queued again and the actor is replaced by
a new one, which Ray places wherever there is a free CPU. Results reach the driver once
per item, and only the driver writes files, so a death loses and duplicates nothing.
Each actor holds up to two items, so it never waits for the driver; an actor with nothing
left to do is released at once, freeing its CPU for a replacement.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from faces_base.errors import UserError

ITEM_RETRIES = 4        # an item whose actor dies this many times fails the run
IN_FLIGHT_PER_ACTOR = 2


def run_on_actors(actor_class: type, init_args: tuple, method: str, items: Iterable[Any], workers: int,
                  on_result: Callable[[Any, Any], None],
                  on_progress: Callable[[list, int], None] | None = None) -> None:
    """Call `actor_class(*init_args).method(item)` for every item on `workers` actors and
    `on_result(item, result)` in the driver as each one finishes (in finishing order).
    `on_progress(actors, finished)` follows each result (a test kills an actor there)."""
    import ray
    from ray.exceptions import ActorUnavailableError, RayActorError, RayError, RayTaskError

    queue = list(enumerate(items))
    if not queue:
        return
    remote = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(actor_class)
    actors = [remote.remote(*init_args) for _ in range(max(1, min(workers, len(queue))))]
    pending: dict = {}                 # object ref -> (actor, item number, item)
    failures: dict[int, int] = {}
    replaced: list = []               # dead actors already replaced (kept, so `is` stays exact)

    def feed(actor) -> None:
        if queue:
            number, item = queue.pop(0)
            pending[getattr(actor, method).remote(item)] = (actor, number, item)

    def busy(actor) -> bool:
        return any(a is actor for a, _, _ in pending.values())

    try:
        for _ in range(IN_FLIGHT_PER_ACTOR):
            for actor in actors:
                feed(actor)
        finished = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            actor, number, item = pending.pop(ready[0])
            try:
                result = ray.get(ready[0])
            except RayTaskError as exc:           # the item itself failed: no use retrying
                cause = exc.as_instanceof_cause()
                if isinstance(cause, UserError):
                    raise UserError(str(cause).splitlines()[0]) from None
                raise UserError(f"a worker failed: {str(exc).splitlines()[-1]}") from None
            except (RayActorError, ActorUnavailableError) as exc:
                failures[number] = failures.get(number, 0) + 1
                if failures[number] > ITEM_RETRIES:
                    raise UserError(f"work lost {ITEM_RETRIES} times, giving up: "
                                    f"{str(exc).splitlines()[0]}") from None
                queue.insert(0, (number, item))
                if not any(a is actor for a in replaced):
                    replaced.append(actor)
                    ray.kill(actor)
                    actors[actors.index(actor)] = new = remote.remote(*init_args)
                    for _ in range(IN_FLIGHT_PER_ACTOR):
                        feed(new)
                elif not any(busy(a) for a in actors):
                    feed(actors[0])
                continue
            except RayError as exc:
                raise UserError(f"Ray failed: {str(exc).splitlines()[0]}") from None
            feed(actor)
            if not busy(actor):
                ray.kill(actor)                  # done for good: free its CPU
            on_result(item, result)
            finished += 1
            if on_progress is not None:
                on_progress(actors, finished)
    finally:
        for actor in actors:
            ray.kill(actor)
