"""parallel.pool: workers forked from the fork server with their modules imported; deferred calls give the
same result on a worker, here, and after a worker died."""

from __future__ import annotations

import os
import signal

import pytest

from gaik_sim.parallel import pool

# Builtins only: a worker can unpickle them without importing this test module.
_MODULES_IMPORTED = f"[m in __import__('sys').modules for m in {pool.WORKER_MODULES!r}]"
_SLEEP_THEN_PID = "__import__('time').sleep(2) or __import__('os').getpid()"


def test_a_deferred_call_runs_on_a_worker_forked_with_its_modules_imported():
    pool.stop_workers()
    try:
        here = os.getpid()
        assert pool.deferred(os.getpid, workers=False)() == here
        pid, parent = pool.deferred(os.getpid)(), pool.deferred(os.getppid)()
        assert pid != here and parent != here  # forked by the fork server, not by this process
        assert all(pool.deferred(eval, _MODULES_IMPORTED)())
    finally:
        pool.stop_workers()


def test_a_deferred_call_whose_worker_dies_runs_here():
    pool.stop_workers()
    try:
        pool.start_workers(2)
        wait = pool.deferred(eval, _SLEEP_THEN_PID)
        for pid in pool.worker_pids():
            os.kill(pid, signal.SIGKILL)
        assert wait() == os.getpid()
        assert pool.pool_size() == 0
        assert pool.deferred(eval, "6 * 7")() == 42  # the workers start again
    finally:
        pool.stop_workers()


def test_gather_waits_for_every_call_before_it_raises_the_first_error():
    calls = []

    def ok(v):
        calls.append(v)
        return v

    def bad(exc):
        calls.append(type(exc).__name__)
        raise exc

    waiters = [
        lambda: bad(ValueError("first")),
        lambda: ok(1),
        lambda: bad(KeyError("x")),
        lambda: ok(2),
    ]
    with pytest.raises(ValueError, match="first"):
        pool.gather(waiters)
    assert calls == ["ValueError", 1, "KeyError", 2]
    assert pool.gather([lambda: ok(3), lambda: ok(4)]) == [3, 4]
