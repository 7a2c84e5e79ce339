"""Evaluation backends: one population evaluated in chunks, serially, in threads or on Ray actors.

An *evaluator factory* is a picklable callable with no arguments that builds an *evaluator*: any
object with `evaluate(chunk) -> array (k,) | dict of (k,) arrays`, whose result for a candidate does
not depend on the other candidates of its chunk (every problem in `gaik_sim.problems.analytic` and
`sim.batch.BatchSimulator` qualify). Each worker builds its own evaluator once (a thread's own
MjData, a Ray actor's own MuJoCo model) and keeps it for the whole run. `evaluate(population)`
splits the population into contiguous chunks (`chunk_slices`), evaluates them on the workers and
concatenates the results in order, so every executor returns the same numbers for the same input.

    executor = make_executor("ray", factory, workers=2, ray_address="auto")
    problem = ExecutorProblem(factory(), executor)   # the GA sees an ordinary problem
    ...
    executor.close()

Ray (`pip install "gaik-sim[ray]"`) is imported only by the "ray" executor. Its actors are restarted
by Ray when their process dies (`max_restarts`), and the chunk they held is retried
(`max_task_retries`); when the retries run out the executor raises ExecutorError naming the
worker and the candidates it held.
"""

from __future__ import annotations

import inspect
import logging
import queue
import socket
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from itertools import pairwise
from typing import Any, Protocol
from urllib.parse import urlsplit

import numpy as np

from ..errors import ExecutorError, GaikError, InputError

__all__ = [
    "EXECUTORS",
    "Evaluator",
    "EvaluatorFactory",
    "ExecutorError",
    "ExecutorProblem",
    "RayExecutor",
    "SerialExecutor",
    "ThreadExecutor",
    "check_ray_address",
    "chunk_slices",
    "concat_results",
    "connect_ray",
    "error_line",
    "import_ray",
    "make_executor",
]

RAY_CONNECT_TIMEOUT_S = 5.0
DEFAULT_MAX_RESTARTS = 3


class Evaluator(Protocol):
    def evaluate(self, chunk: np.ndarray) -> np.ndarray | dict[str, np.ndarray]: ...


EvaluatorFactory = Callable[[], Evaluator]


def chunk_slices(n: int, n_chunks: int) -> list[slice]:
    """At most `n_chunks` contiguous, non-empty slices covering range(n), sizes differing by at most 1."""
    bounds = np.linspace(0, n, min(max(1, n_chunks), max(1, n)) + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in pairwise(bounds) if b > a]


def concat_results(
    parts: Sequence[np.ndarray | dict[str, np.ndarray]],
) -> np.ndarray | dict[str, np.ndarray]:
    """Concatenate chunk results in order: arrays along axis 0, dicts key by key."""
    if isinstance(parts[0], dict):
        return {k: np.concatenate([np.asarray(p[k]) for p in parts]) for k in parts[0]}
    return np.concatenate([np.asarray(p) for p in parts])


class _Executor:
    """What every backend shares: `with make_executor(...) as ex:` closes it."""

    @classmethod
    def build(cls, factory: EvaluatorFactory, **options):
        """The backend over `factory`, given the options its constructor takes (the others do not
        apply to it: a serial executor has no workers, only Ray has an address)."""
        taken = inspect.signature(cls.__init__).parameters
        return cls(factory, **{k: v for k, v in options.items() if k in taken})

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class SerialExecutor(_Executor):
    """One evaluator in this process; the whole population in one call (the reference backend)."""

    def __init__(self, factory: EvaluatorFactory):
        self.workers = 1
        self._evaluator = factory()

    def evaluate(self, population: np.ndarray) -> np.ndarray | dict[str, np.ndarray]:
        return self._evaluator.evaluate(np.asarray(population))

    def close(self) -> None:
        self._evaluator = None


class ThreadExecutor(_Executor):
    """`workers` evaluators, one per thread (MjData is not thread-safe), `chunks_per_worker` chunks each.

    Pays off where the evaluator releases the GIL (MuJoCo rollout, numba `nogil` kernels, large numpy ops).
    """

    def __init__(self, factory: EvaluatorFactory, workers: int = 2, chunks_per_worker: int = 1):
        self.workers = int(workers)
        self.n_chunks = self.workers * int(chunks_per_worker)
        self._idle: queue.SimpleQueue = queue.SimpleQueue()
        for _ in range(self.workers):
            self._idle.put(factory())
        self._pool = ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="gaik-eval")

    def _run(self, chunk: np.ndarray):
        evaluator = self._idle.get()
        try:
            return evaluator.evaluate(chunk)
        finally:
            self._idle.put(evaluator)

    def evaluate(self, population: np.ndarray) -> np.ndarray | dict[str, np.ndarray]:
        population = np.asarray(population)
        slices = chunk_slices(population.shape[0], self.n_chunks)
        return concat_results(list(self._pool.map(self._run, [population[s] for s in slices])))

    def close(self) -> None:
        self._pool.shutdown(wait=True)
        while not self._idle.empty():
            self._idle.get()


class _EvaluatorHost:
    """Body of a Ray actor: builds its evaluator once, then evaluates the chunks it is sent."""

    def __init__(self, factory: EvaluatorFactory):
        self._evaluator = factory()

    def ready(self) -> bool:
        return True

    def evaluate(self, chunk: np.ndarray):
        return self._evaluator.evaluate(chunk)


def import_ray():
    try:
        import ray
    except ImportError:
        raise ExecutorError(
            'the ray executor needs Ray: pip install "gaik-sim[ray]" (or "ray[client]>=2.9")'
        ) from None
    return ray


def check_ray_address(address: str, timeout_s: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """Fail fast with one line when nothing listens at `host:port` or `ray://host:port`."""
    parts = urlsplit(address if "://" in address else f"//{address}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host, port = None, None
    if not host or port is None:
        raise InputError(
            f"--ray-address {address!r}: expected 'auto', 'host:port' or 'ray://host:port'"
        )
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as exc:
        raise ExecutorError(
            f"Ray address {address!r} is unreachable: {host}:{port} {exc.strerror or exc}"
        ) from None


def connect_ray(
    address: str | None, num_cpus: int | None = None, timeout_s: float = RAY_CONNECT_TIMEOUT_S
) -> bool:
    """Join the Ray cluster at `address` ("auto", "host:port", "ray://host:port") or, with None, start
    a local one with `num_cpus` CPUs. Returns True when this call started/joined Ray (the caller then
    owns `ray.shutdown()`), False when Ray was already initialised in this process."""
    ray = import_ray()
    if address not in (None, "auto"):
        check_ray_address(address, timeout_s)
    if ray.is_initialized():
        return False
    try:
        # "local" always starts a fresh instance, even where a stale /tmp/ray/ray_current_cluster names a dead one
        ray.init(
            address="local" if address is None else address,
            num_cpus=num_cpus if address is None else None,
            include_dashboard=False,
            log_to_driver=False,
            logging_level=logging.ERROR,
        )
    except (ConnectionError, ValueError, RuntimeError, TimeoutError) as exc:
        where = "a local Ray instance" if address is None else f"Ray address {address!r}"
        raise ExecutorError(f"cannot connect to {where}: {error_line(exc)}") from None
    return True


class RayExecutor(_Executor):
    """`workers` long-lived Ray actors (1 CPU each), each building its evaluator once.

    Chunk i of a population goes to actor i mod workers; `chunks_per_worker` > 1 trades overhead for
    balance on uneven chunks. A dead actor is restarted up to `max_restarts` times and its chunk retried.
    """

    def __init__(
        self,
        factory: EvaluatorFactory,
        workers: int = 2,
        ray_address: str | None = None,
        chunks_per_worker: int = 1,
        max_restarts: int = DEFAULT_MAX_RESTARTS,
    ):
        self._ray = import_ray()
        self.workers = int(workers)
        self.n_chunks = self.workers * int(chunks_per_worker)
        self.max_restarts = int(max_restarts)
        self._owns_ray = connect_ray(ray_address, num_cpus=self.workers)
        host = self._ray.remote(
            num_cpus=1, max_restarts=max_restarts, max_task_retries=max_restarts
        )(_EvaluatorHost)
        self._actors = [host.remote(factory) for _ in range(self.workers)]
        try:
            self._get([a.ready.remote() for a in self._actors], "starting")
        except BaseException:
            self.close()
            raise

    def _get(self, refs: list, what: str, spans: Sequence[slice] | None = None) -> list:
        """Results of `refs` in order; a worker lost for good or an evaluator's exception -> ExecutorError."""
        ray, out = self._ray, []
        for i, ref in enumerate(refs):
            held = f" (candidates {spans[i].start}..{spans[i].stop - 1})" if spans else ""
            try:
                out.append(ray.get(ref))
            except ray.exceptions.RayActorError as exc:
                raise ExecutorError(
                    f"Ray worker {i % self.workers} died {what}{held} and its "
                    f"{self.max_restarts} restarts ran out: {error_line(exc)}"
                ) from None
            except ray.exceptions.RayTaskError as exc:
                cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                if isinstance(cause, GaikError):
                    raise cause from None
                raise ExecutorError(
                    f"Ray worker {i % self.workers} failed {what}{held}: "
                    f"{type(cause).__name__}: {error_line(cause)}"
                ) from None
        return out

    def evaluate(self, population: np.ndarray) -> np.ndarray | dict[str, np.ndarray]:
        population = np.asarray(population)
        slices = chunk_slices(population.shape[0], self.n_chunks)
        refs = [
            self._actors[i % self.workers].evaluate.remote(population[s])
            for i, s in enumerate(slices)
        ]
        return concat_results(self._get(refs, "evaluating", slices))

    def close(self) -> None:
        for actor in getattr(self, "_actors", []):
            self._ray.kill(actor, no_restart=True)
        self._actors = []
        if self._owns_ray and self._ray.is_initialized():
            self._ray.shutdown()
        self._owns_ray = False


def error_line(exc: BaseException) -> str:
    """The first line of an exception's message (its type name if it has none)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


# The registry of evaluation backends: each class by name, built through its `build` classmethod.
EXECUTORS = {"serial": SerialExecutor, "threads": ThreadExecutor, "ray": RayExecutor}


def make_executor(
    kind: str,
    factory: EvaluatorFactory,
    *,
    workers: int = 2,
    ray_address: str | None = None,
    chunks_per_worker: int = 1,
    max_restarts: int = DEFAULT_MAX_RESTARTS,
):
    """The executor named `kind` (one of EXECUTORS) over evaluators built by `factory`."""
    if kind not in EXECUTORS:
        raise InputError(f"executor={kind!r}, expected one of {', '.join(EXECUTORS)}")
    return EXECUTORS[kind].build(
        factory,
        workers=workers,
        ray_address=ray_address,
        chunks_per_worker=chunks_per_worker,
        max_restarts=max_restarts,
    )


class ExecutorProblem:
    """A problem whose `evaluate(population)` runs on an executor; every other attribute is `problem`'s."""

    def __init__(self, problem: Any, executor):
        self._problem = problem
        self.executor = executor

    def evaluate(self, population: np.ndarray):
        return self.executor.evaluate(population)

    def __getattr__(self, name: str):
        return getattr(self._problem, name)
