"""Tasks run to completion on a backend (serial, threads or Ray), each result reported as it finishes:
what a sweep runs its entries on (populations are the executors' job, `executors`)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from typing import Any

from ..stopping import StopRequest
from .executors import connect_ray, error_line, import_ray

__all__ = ["describe", "task_completions"]


def describe(exc: BaseException) -> str:
    """An exception as one line: its type and the first line of its message."""
    return f"{type(exc).__name__}: {error_line(exc)}"


def task_completions(
    fn: Callable,
    tasks: list[tuple[Any, tuple]],
    executor: str,
    workers: int,
    ray_address: str | None,
    max_retries: int,
    request: StopRequest,
) -> Iterator[tuple[Any, Any, str | None]]:
    """(key, fn(*args), None) or (key, None, error line) for each task (key, args), in the order they
    finish, on `executor` ("serial", "threads" or "ray" with `workers`; a Ray task lost is retried
    `max_retries` times). Once `request` is set no task starts; running ones see the request (they
    finish their step), Ray tasks are cancelled."""
    if executor == "serial":
        for key, args in tasks:
            if request.requested:
                return
            try:
                yield key, fn(*args), None
            except Exception as exc:  # noqa: BLE001 - one failed task must not lose the others
                yield key, None, describe(exc)
        return
    if executor == "threads":
        with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="gaik-sweep") as pool:
            futures = {pool.submit(fn, *args): key for key, args in tasks}
            waiting = set(futures)
            while waiting:
                done, waiting = wait(waiting, timeout=0.5, return_when=FIRST_COMPLETED)
                if request.requested:
                    for fut in waiting:
                        fut.cancel()  # not started yet: dropped
                for fut in done:
                    if fut.cancelled():
                        continue
                    exc = fut.exception()
                    yield (
                        futures[fut],
                        (None if exc else fut.result()),
                        (describe(exc) if exc else None),
                    )
        return
    ray = import_ray()
    owns = connect_ray(ray_address, num_cpus=workers)
    try:
        task = ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=False)(fn)
        refs = {task.remote(*args): key for key, args in tasks}
        waiting, cancelled = list(refs), False
        while waiting:
            ready, waiting = ray.wait(waiting, num_returns=1, timeout=0.5)
            if request.requested and not cancelled:
                for ref in waiting:
                    # a running task gets KeyboardInterrupt (an optimisation saves its best so far)
                    ray.cancel(ref)
                cancelled = True
            if not ready:
                continue
            key = refs[ready[0]]
            try:
                yield key, ray.get(ready[0]), None
            except ray.exceptions.TaskCancelledError:
                continue
            except ray.exceptions.RayTaskError as exc:
                cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                if cancelled and isinstance(cause, KeyboardInterrupt):
                    continue
                yield key, None, describe(cause)
            except ray.exceptions.RayError as exc:
                yield key, None, f"worker lost after {max_retries} retries: {describe(exc)}"
    finally:
        if owns:
            ray.shutdown()
