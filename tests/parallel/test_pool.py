"""parallel.pool: workers forked from the fork server, which has imported their modules."""

from __future__ import annotations

import os

from gaik_sim.parallel import pool

# Builtins only: a worker can unpickle them without importing this test module.
_MODULES_IMPORTED = f"[m in __import__('sys').modules for m in {pool.WORKER_MODULES!r}]"


def test_workers_are_forked_by_the_fork_server_with_their_modules_imported():
    pool.stop_workers()
    try:
        pool.start_workers(2)
        here = os.getpid()
        assert all(pid != here for pid in pool.worker_pids())
        assert pool.submit(os.getppid).result() != here  # forked by the server, not by this process
        assert all(pool.submit(eval, _MODULES_IMPORTED).result())
    finally:
        pool.stop_workers()
