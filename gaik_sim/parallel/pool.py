"""This process's pool of worker processes, shared by every batch simulator in it.

Not forked from this process (it may hold OpenMP and MuJoCo threads, which a fork does not copy): forked
from multiprocessing's fork server, a fresh process that imports the workers' modules once
(`WORKER_MODULES`) before any thread of those libraries runs, so a
worker starts in milliseconds with nothing to import (spawned workers each imported them again:
about 0.9 s of CPU each, measured in docs/simulation.md); spawned where there is no fork server
(Windows). A worker ignores SIGINT, since Ctrl-C is the parent's: it saves and stops the run.
Workers keep their own state (a simulator per robot and settings), so what a caller submits must be
a module-level function."""

from __future__ import annotations

import multiprocessing
import os
import signal
from concurrent.futures import Future, ProcessPoolExecutor

__all__ = [
    "WORKER_MODULES",
    "pool_size",
    "start_workers",
    "stop_workers",
    "submit",
    "usable_cpus",
    "worker_pids",
    "workers_ready",
]

WORKER_MODULES = ("gaik_sim.sim.batch",)  # what every worker runs
_POOL: ProcessPoolExecutor | None = None
_STARTED: list[Future] = []  # one start-up future per worker: its pid


def usable_cpus() -> int:
    """CPUs this process may use: OMP_NUM_THREADS when set (Ray sets it to an actor's CPUs, 1 for the
    executor's actors), else the CPUs of its affinity mask."""
    try:
        return max(1, int(os.environ["OMP_NUM_THREADS"]))
    except (KeyError, ValueError):
        return len(os.sched_getaffinity(0))


def _start_worker() -> None:
    """Ctrl-C is the parent's: it finishes its step, saves and stops the workers. SIGTERM keeps its
    default (the worker ends): the executor stops a broken pool's workers with it, and a parent whose
    worker died evaluates in its own process, so a group SIGTERM costs speed, not results."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _context():
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    # Read when the server starts, the first time this process starts workers: later pools reuse it.
    ctx.set_forkserver_preload(list(WORKER_MODULES))
    return ctx


def start_workers(processes: int, wait: bool = True) -> None:
    """Start `processes` workers if none run yet; `wait` until they are ready."""
    global _POOL, _STARTED
    if _POOL is None:
        _POOL = ProcessPoolExecutor(processes, mp_context=_context(), initializer=_start_worker)
        _STARTED = [_POOL.submit(os.getpid) for _ in range(processes)]
    if wait:
        for f in _STARTED:
            f.exception()


def workers_ready() -> bool:
    """Whether workers run and all have started."""
    return _POOL is not None and all(f.done() for f in _STARTED)


def pool_size() -> int:
    """Number of workers started (0 if none run)."""
    return len(_STARTED) if _POOL is not None else 0


def worker_pids() -> list[int]:
    """Process ids of the running workers (waits for them to start)."""
    return [f.result() for f in _STARTED] if _POOL is not None else []


def submit(fn, *args) -> Future:
    """Run `fn(*args)` on a worker (after all have started; a failed start raises here)."""
    for f in _STARTED:
        f.result()
    return _POOL.submit(fn, *args)


def stop_workers(wait: bool = True) -> None:
    """Stop this process's workers, if any run (the next large evaluations start them again)."""
    global _POOL, _STARTED
    if _POOL is not None:
        _POOL.shutdown(wait=wait, cancel_futures=True)
        _POOL, _STARTED = None, []
