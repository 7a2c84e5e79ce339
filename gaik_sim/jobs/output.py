"""The files of an optimisation run beside its output NAME.json: checkpoint, run record, lock, and the
policy that only replaces an existing solution by a better one."""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..criteria.energy import DEFAULT_ENERGY_INTERVAL_S
from ..errors import InputError
from ..fileio import os_reason, read_json
from ..model.robot import Robot
from ..problems.in_loop import (
    LoopProblem,
)
from ..solution import load_solution, solution_document
from .settings import RunSettings

__all__ = [
    "CHECKPOINT_FORMAT",
    "MAX_GENERATIONS_PER_S",
    "RunResult",
    "check_writable",
    "existing_output",
    "load_checkpoint",
    "output_lock",
    "run_fingerprint",
    "sidecar_paths",
    "solution_for_run",
]

CHECKPOINT_FORMAT = "gaik-sim/optimize-checkpoint@1"


# A checkpoint claiming more generations per second of wall time than this is refused (the GA makes
# about 2,700/s here, the exact search a few hundred: 40 x the fastest).
MAX_GENERATIONS_PER_S = 1e5


def sidecar_paths(out: Path) -> tuple[Path, Path]:
    """(checkpoint, run record) paths beside `out`."""
    return out.with_name(out.stem + ".checkpoint.json"), out.with_name(out.stem + ".run.json")


@dataclass
class RunResult:
    document: dict
    written: bool  # whether best.json was (re)written
    stop: str  # "generations", "time-limit", "interrupted" or "failed"
    wall_time_s: float
    message: str
    signal: int | None = None  # the signal (SIGINT, SIGTERM) that stopped an "interrupted" run


def check_writable(out: Path) -> None:
    if out.is_dir():
        raise InputError(f"{out}: is a directory, expected a file path for the solution")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out.parent, prefix=f".{out.name}.", suffix=".probe"):
            pass
    except OSError as exc:
        raise InputError(f"{out}: cannot write ({os_reason(exc)})") from None


def run_fingerprint(robot: Robot, points_m: np.ndarray, run: RunSettings) -> dict:
    return {
        "robot": robot.name,
        "points_m": np.asarray(points_m).tolist(),
        **run.optimizer_settings(),
    }


def load_checkpoint(path: Path, fingerprint: dict, search) -> float:
    """Restore `search` from a checkpoint; returns the wall time already spent [s]."""
    data = read_json(path, "checkpoint")
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise InputError(f"{path}: not a {CHECKPOINT_FORMAT} checkpoint")
    stored = data.get("run")
    if stored != fingerprint:
        keys = sorted(set(fingerprint) | set(stored if isinstance(stored, dict) else {}))
        diff = [
            k for k in keys if not isinstance(stored, dict) or stored.get(k) != fingerprint.get(k)
        ]
        raise InputError(
            f"{path}: checkpoint belongs to a different run ({', '.join(diff) or 'run'} differ)"
        )
    try:
        elapsed = data["elapsed_s"]
        if (
            isinstance(elapsed, bool)
            or not isinstance(elapsed, (int, float))
            or not 0 <= elapsed < 1e12
        ):
            raise ValueError(
                f"elapsed_s = {str(elapsed)[:40]}, expected a non-negative number of seconds"
            )
        state = data["state"]
        if not isinstance(state, dict):
            raise TypeError("state is not an object")
        search.load_state_dict(state)
        if search.generation > MAX_GENERATIONS_PER_S * max(float(elapsed), 1.0):
            raise ValueError(
                f"{search.generation} generations in {float(elapsed):.3g} s of wall time"
            )
        return float(elapsed)
    except (KeyError, TypeError, ValueError, IndexError, OverflowError) as exc:
        raise InputError(
            f"{path}: corrupt checkpoint ({type(exc).__name__}: {str(exc)[:200]})"
        ) from None


def existing_output(
    out: Path, robot: Robot, run: RunSettings, problem
) -> tuple[float, bool] | None:
    """(fitness, complete) of an existing output, None if there is none; refuses a foreign or invalid one."""
    if not out.exists():
        return None
    sol = load_solution(out, robot)
    if (sol.objective, sol.formulation) != (run.objective, run.formulation):
        raise InputError(
            f"{out}: holds a {sol.objective}/{sol.formulation} solution, "
            f"not {run.objective}/{run.formulation}; choose another --out"
        )
    stored = sol.optimizer.get("settings", {})
    models = {
        k: stored.get(k, d)
        for k, d in (
            ("energy_model", "analytic"),
            ("time_model", "analytic"),
            ("uncertainty", 0),
            ("energy_interval_s", DEFAULT_ENERGY_INTERVAL_S),
        )
    }
    wanted = {
        "energy_model": run.energy_model,
        "time_model": run.time_model,
        "uncertainty": run.uncertainty,
        "energy_interval_s": run.energy_interval_s,
    }
    if models != wanted:
        diff = ", ".join(f"{k} {models[k]!r}" for k in models if models[k] != wanted[k])
        raise InputError(
            f"{out}: holds a solution optimised with {diff}, not this run's; choose another --out"
        )
    if sol.points_m.shape != problem.points_m.shape or not np.allclose(
        sol.points_m, problem.points_m, atol=0
    ):
        raise InputError(f"{out}: holds a solution for other points; choose another --out")
    f = float(problem.evaluate(sol.joints_rad.reshape(1, -1))[0])
    return (f if np.isfinite(f) else np.inf), bool(sol.optimizer.get("complete", True))


def solution_for_run(
    robot: Robot, problem, search, run: RunSettings, stop: str, failure: str | None = None
) -> dict:
    s = run.stop_generations
    optimizer = {
        "name": "paper-ga" if run.formulation == "paper" else "ik-branch-dp",
        "settings": run.optimizer_settings(),
        "seed": run.seed,
        "generations": search.generation,
        "evaluations": search.evaluations,
        "stop": stop,
        "complete": stop not in ("interrupted", "failed"),
        "fitness": float(search.best_fitness),
        "generations_requested": s,
        "energy_model": run.energy_model,
        "time_model": run.time_model,
    }
    if failure is not None:
        optimizer["failure"] = failure
    loop = isinstance(problem, LoopProblem)
    if loop:
        optimizer.update(problem.record(search.best_x))
        key = f"{problem.model}_{problem.figure}"
        sets = (
            f", mean over {run.uncertainty} parameter sets (seed {run.seed})"
            if run.uncertainty
            else ""
        )
        measured = f"{problem.objective} in the fitness is optimizer.{key} ({problem.model}{sets})"
    if run.formulation == "paper":
        notes = (
            f"FF_{run.objective} of the paper's eqs. (10)-(13), weights acting on D in {run.weights.D_unit} "
            f"and E in {run.weights.E_unit}. Wall time is in the .run.json beside this file."
        )
        if loop:
            notes += f" The {measured}; criteria hold eqs. (4) and (5)."
        weights = run.weights
    else:
        optimizer["nearest_reachable_m"] = problem.d_min_m.tolist()
        optimizer["restarts"] = search.restarts
        optimizer["criterion"] = f"{key} ({problem.model})" if loop else problem.criterion_key
        criterion = (
            f"{problem.model} {problem.objective} ({key}{sets})" if loop else problem.criterion_key
        )
        notes = (
            f"Exact formulation: reachable points reached, points out of reach within {run.slack_m} m (shared) "
            f"of their nearest reachable distance (nearest_reachable_m), {criterion} minimised. "
            "Wall time is in the .run.json beside this file."
        )
        weights = run.weights if run.objective == "combined" else None
    return solution_document(
        robot,
        problem.joints(search.best_x),
        problem.points_m,
        objective=run.objective,
        formulation=run.formulation,
        optimizer=optimizer,
        weights=weights,
        notes=notes,
    )


@contextlib.contextmanager
def output_lock(out: Path):
    """Hold an exclusive lock on the output for a whole run (`fcntl.flock` on NAME.lock beside it): a second
    run on the same output is refused with an InputError, creating nothing. The lock file is removed on exit."""
    path = out.with_name(out.stem + ".lock")
    for _ in range(5):
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise InputError(f"{path}: cannot write ({os_reason(exc)})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise InputError(
                f"{out}: another optimize-cycle run is writing it ({path.name} is locked); "
                "wait for it or choose another --out"
            ) from None
        # The holder before us may have removed the file between our open and our lock: lock the live one.
        try:
            if os.stat(path).st_ino == os.fstat(fd).st_ino:
                break
        except FileNotFoundError:
            pass
        os.close(fd)
    else:
        raise InputError(f"{path}: lock file keeps changing; is another run starting on {out}?")
    try:
        yield
    finally:
        path.unlink(missing_ok=True)
        os.close(fd)
