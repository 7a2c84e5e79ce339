"""The run driver of `optimize-cycle`: search loop, progress line, checkpoints, resume, Ctrl-C, output policy.

Files beside the output `DIR/NAME.json`:
  DIR/NAME.json             the best solution (`gaik-sim/solution@1`); deterministic: same seed, settings
                            and --generations give the same bytes (no wall time in it),
  DIR/NAME.checkpoint.json  the search state, rewritten atomically every `checkpoint_interval_s`,
  DIR/NAME.run.json         wall time, generations per second, why the run stopped (not deterministic),
  DIR/NAME.lock             held (fcntl.flock) for the whole run: a second run on the same output is refused.
An existing NAME.json is only replaced by a better complete result (or a partial one by a better partial one).
A run that fails inside the search still writes its best so far (complete: false) and its checkpoint.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import signal
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from ..criteria.paper import OBJECTIVES, Weights
from ..errors import GaikError, InputError
from ..search.exact import CycleSearch, SearchSettings
from ..parallel.executors import ExecutorProblem
from ..fileio import read_json, write_json
from ..search.ga import GASettings, GeneticAlgorithm
from ..problems.in_loop import (
    ENERGY_MODELS,
    MAX_UNCERTAINTY_SETS,
    TIME_MODELS,
    LoopProblem,
    loop_problem,
)
from ..problems.analytic import ExactProblem, PaperProblem
from ..model.robot import Robot
from ..solution import load_solution, save_solution, solution_document

__all__ = ["CHECKPOINT_FORMAT", "FORMULATIONS", "GASearch", "RunResult", "RunSettings", "SearchFailed", "build_problem", "build_search", "optimize", "sidecar_paths"]

FORMULATIONS = ("paper", "exact")
CHECKPOINT_FORMAT = "gaik-sim/optimize-checkpoint@1"
PAPER_GENERATIONS = 750_000  # the paper's protocol
EXACT_TIME_LIMIT_S = 300.0
# A checkpoint claiming more generations per second of wall time than this is refused (the GA makes
# about 2,700/s here, the exact search a few hundred: 40 x the fastest).
MAX_GENERATIONS_PER_S = 1e5
MEMORY_BUDGET_BYTES = 2 * 2**30  # a search estimated to need more (GeneticAlgorithm / CycleSearch.working_bytes) is refused


@dataclass(frozen=True)
class RunSettings:
    """What a run is: objective, formulation, seed, stopping rule and the optimiser's settings.

    generations / time_limit_s: stop at whichever comes first; with neither, the paper formulation runs
    the paper's 750,000 generations and the exact one 300 s. slack_m [m]: exact formulation,
    the positioning slack the points out of reach share (ExactProblem). energy_model / time_model: the
    energy or time of the objective from eq. (4) / (5) ("analytic") or measured in the loop (`loop`);
    uncertainty: with a simulated or electrical energy model, the mean over that many parameter sets
    drawn with the run's seed (0: the nominal robot).
    """

    objective: str
    formulation: str
    seed: int = 0
    generations: int | None = None
    time_limit_s: float | None = None
    ga: GASettings = field(default_factory=GASettings)
    search: SearchSettings = field(default_factory=SearchSettings)
    weights: Weights = field(default_factory=Weights)
    slack_m: float = 0.9e-3
    energy_model: str = "analytic"
    time_model: str = "analytic"
    uncertainty: int = 0
    checkpoint_interval_s: float = 5.0

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise InputError(f"objective {self.objective!r} is unknown, expected one of {', '.join(OBJECTIVES)}")
        if self.formulation not in FORMULATIONS:
            raise InputError(f"formulation {self.formulation!r} is unknown, expected one of {', '.join(FORMULATIONS)}")
        if self.energy_model not in ENERGY_MODELS:
            raise InputError(f"energy model {self.energy_model!r} is unknown, expected one of {', '.join(ENERGY_MODELS)}")
        if self.energy_model != "analytic" and self.objective != "energy":
            raise InputError(f"--energy-model {self.energy_model} needs --objective energy, found {self.objective}")
        if self.time_model not in TIME_MODELS:
            raise InputError(f"time model {self.time_model!r} is unknown, expected one of {', '.join(TIME_MODELS)}")
        if self.time_model != "analytic" and self.objective != "time":
            raise InputError(f"--time-model {self.time_model} needs --objective time, found {self.objective}")
        u = self.uncertainty
        if isinstance(u, bool) or not isinstance(u, (int, np.integer)) or not 0 <= u <= MAX_UNCERTAINTY_SETS:
            raise InputError(f"--uncertainty must be an integer in [0, {MAX_UNCERTAINTY_SETS}], found {u!r}")
        if u and self.energy_model == "analytic":
            raise InputError("--uncertainty needs --energy-model simulated or electrical (eq. (4) has no uncertain parameters)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or not 0 <= self.seed < 2**63:
            raise InputError(f"seed must be an integer in [0, 2**63), found {self.seed!r}")
        if self.generations is not None and self.generations <= 0:
            raise InputError(f"generations must be positive, found {self.generations}")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise InputError(f"time limit must be positive, found {self.time_limit_s}")

    @property
    def stop_generations(self) -> int | None:
        if self.generations is None and self.time_limit_s is None and self.formulation == "paper":
            return PAPER_GENERATIONS
        return self.generations

    @property
    def stop_time_s(self) -> float | None:
        if self.generations is None and self.time_limit_s is None and self.formulation == "exact":
            return EXACT_TIME_LIMIT_S
        return self.time_limit_s

    def optimizer_settings(self) -> dict:
        """The settings that define the search (stored in best.json and checked on --resume)."""
        out = {"objective": self.objective, "formulation": self.formulation, "seed": self.seed}
        if self.energy_model != "analytic":
            out["energy_model"] = self.energy_model
        if self.time_model != "analytic":
            out["time_model"] = self.time_model
        if self.uncertainty:
            out["uncertainty"] = self.uncertainty
        if self.formulation == "paper":
            out["ga"] = self.ga.as_dict()
            out["weights"] = self.weights.as_dict()
        else:
            out["search"] = self.search.as_dict()
            out["slack_m"] = self.slack_m
            if self.objective == "combined":
                out["weights"] = self.weights.as_dict()
        return out


class GASearch:
    """The paper's GA on a problem, behind the driver's interface (`step`, `best_x`, `state_dict`, ...)."""

    def __init__(self, problem, settings: GASettings, seed: int):
        self.problem = problem
        self.ga = GeneticAlgorithm(problem.lower, problem.upper, settings, seed)

    def step(self) -> None:
        if self.ga.population is None:
            self.ga.tell(self.problem.evaluate(self.ga.ask()))
        self.ga.tell(self.problem.evaluate(self.ga.ask()))

    generation = property(lambda self: self.ga.generation)
    evaluations = property(lambda self: self.ga.evaluations)
    best_x = property(lambda self: self.ga.best_x)
    best_fitness = property(lambda self: self.ga.best_fitness)

    def discard_step(self) -> None:
        """Forget a generation interrupted between ask and tell."""
        self.ga.discard()

    def state_dict(self) -> dict:
        return self.ga.state_dict()

    def load_state_dict(self, state: dict) -> None:
        """Restore a state; its fitness values must be those of its genes (re-evaluated; for a slow
        in-the-loop model, `loop`, only the best, one simulation, not the whole population)."""
        self.ga.load_state_dict(state)
        ga = self.ga
        if ga.best_x is not None:
            true = float(self.problem.evaluate(ga.best_x[None])[0])
            if not abs(ga.best_fitness - true) <= 1e-9 * abs(true):
                raise ValueError(f"best_fitness = {ga.best_fitness}, but best_x's fitness is {true:.9g}")
        if ga.population is not None and not getattr(self.problem, "slow", False):
            true = self.problem.evaluate(ga.population)
            true = np.where(np.isfinite(true), true, np.inf)
            if not np.allclose(ga.fitness, true, rtol=1e-9, atol=0.0):
                raise ValueError("the population's fitness values are not those of its genes")


def build_problem(robot: Robot, points_m: np.ndarray, run: RunSettings):
    """The problem of a run (picklable through `functools.partial`: executors build one per worker)."""
    if run.formulation == "paper":
        problem = PaperProblem(robot, points_m, run.objective, run.weights)
    else:
        problem = ExactProblem(robot, points_m, run.objective, run.weights, slack_m=run.slack_m)
    return loop_problem(problem, run.energy_model, run.time_model, run.uncertainty, run.seed)


def _check_memory(n_points: int, run: RunSettings) -> None:
    """Refuse a number of points whose search would not fit in MEMORY_BUDGET_BYTES (before building anything:
    the GA's population grows as points^2, the exact DP's table as points x bank^2)."""
    def need(n: int) -> int:
        if run.formulation == "paper":
            return GeneticAlgorithm.working_bytes(6 * n, run.ga)
        return CycleSearch.working_bytes(n, run.search)

    if need(n_points) > MEMORY_BUDGET_BYTES:
        most = next((n for n in range(n_points, 0, -1) if need(n) <= MEMORY_BUDGET_BYTES), 0)
        raise InputError(f"{n_points} points: the {run.formulation} search would need about {need(n_points) / 2**30:.1f} GiB "
                         f"(budget {MEMORY_BUDGET_BYTES / 2**30:.0f} GiB); it holds at most {most} points")


def build_search(robot: Robot, points_m: np.ndarray, run: RunSettings, executor=None):
    """(problem, search) for a run. With an executor (paper formulation only: the GA evaluates whole
    populations, the exact search one cycle at a time) the GA's populations are evaluated on it.
    InputError if the search would need more than MEMORY_BUDGET_BYTES for these points."""
    _check_memory(len(points_m), run)
    problem = build_problem(robot, points_m, run)
    if run.formulation == "paper":
        ga_problem = problem if executor is None else ExecutorProblem(problem, executor)
        return problem, GASearch(ga_problem, run.ga, run.seed)
    if executor is not None:
        raise InputError("an executor serves the paper formulation's GA populations; the exact search "
                         "evaluates one cycle at a time (spread exact runs with --sweep)")
    return problem, CycleSearch(problem, run.search, run.seed)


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


def _check_writable(out: Path) -> None:
    if out.is_dir():
        raise InputError(f"{out}: is a directory, expected a file path for the solution")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out.parent, prefix=f".{out.name}.", suffix=".probe"):
            pass
    except OSError as exc:
        raise InputError(f"{out}: cannot write ({exc.strerror or exc})") from None


def _fingerprint(robot: Robot, points_m: np.ndarray, run: RunSettings) -> dict:
    return {"robot": robot.name, "points_m": np.asarray(points_m).tolist(), **run.optimizer_settings()}


def _load_checkpoint(path: Path, fingerprint: dict, search) -> float:
    """Restore `search` from a checkpoint; returns the wall time already spent [s]."""
    data = read_json(path, "checkpoint")
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise InputError(f"{path}: not a {CHECKPOINT_FORMAT} checkpoint")
    stored = data.get("run")
    if stored != fingerprint:
        keys = sorted(set(fingerprint) | set(stored if isinstance(stored, dict) else {}))
        diff = [k for k in keys if not isinstance(stored, dict) or stored.get(k) != fingerprint.get(k)]
        raise InputError(f"{path}: checkpoint belongs to a different run ({', '.join(diff) or 'run'} differ)")
    try:
        elapsed = data["elapsed_s"]
        if isinstance(elapsed, bool) or not isinstance(elapsed, (int, float)) or not 0 <= elapsed < 1e12:
            raise ValueError(f"elapsed_s = {str(elapsed)[:40]}, expected a non-negative number of seconds")
        state = data["state"]
        if not isinstance(state, dict):
            raise TypeError("state is not an object")
        search.load_state_dict(state)
        if search.generation > MAX_GENERATIONS_PER_S * max(float(elapsed), 1.0):
            raise ValueError(f"{search.generation} generations in {float(elapsed):.3g} s of wall time")
        return float(elapsed)
    except (KeyError, TypeError, ValueError, IndexError, OverflowError) as exc:
        raise InputError(f"{path}: corrupt checkpoint ({type(exc).__name__}: {str(exc)[:200]})") from None


def _existing(out: Path, robot: Robot, run: RunSettings, problem) -> tuple[float, bool] | None:
    """(fitness, complete) of an existing output, None if there is none; refuses a foreign or invalid one."""
    if not out.exists():
        return None
    sol = load_solution(out, robot)
    if (sol.objective, sol.formulation) != (run.objective, run.formulation):
        raise InputError(f"{out}: holds a {sol.objective}/{sol.formulation} solution, not {run.objective}/{run.formulation}; choose another --out")
    stored = sol.optimizer.get("settings", {})
    models = {k: stored.get(k, d) for k, d in (("energy_model", "analytic"), ("time_model", "analytic"), ("uncertainty", 0))}
    wanted = {"energy_model": run.energy_model, "time_model": run.time_model, "uncertainty": run.uncertainty}
    if models != wanted:
        diff = ", ".join(f"{k} {models[k]!r}" for k in models if models[k] != wanted[k])
        raise InputError(f"{out}: holds a solution optimised with {diff}, not this run's; choose another --out")
    if sol.points_m.shape != problem.points_m.shape or not np.allclose(sol.points_m, problem.points_m, atol=0):
        raise InputError(f"{out}: holds a solution for other points; choose another --out")
    f = float(problem.evaluate(sol.joints_rad.reshape(1, -1))[0])
    return (f if np.isfinite(f) else np.inf), bool(sol.optimizer.get("complete", True))


def _progress_line(problem, search, elapsed: float) -> str:
    if search.best_x is None:
        return f"gen {search.generation:>9d}  (no feasible cycle yet)  {elapsed:6.0f} s"
    c = problem.criteria(search.best_x)
    return (f"gen {search.generation:>9d}  best {search.best_fitness:.6g}  D {float(c.D_tr_m):.4f} m  T {float(c.T_s):.3f} s  "
            f"A {float(c.A_rad):.3f} rad  E {float(c.E_Ws):.0f} W*s  {elapsed:6.0f} s")


def _document(robot: Robot, problem, search, run: RunSettings, stop: str, failure: str | None = None) -> dict:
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
        sets = f", mean over {run.uncertainty} parameter sets (seed {run.seed})" if run.uncertainty else ""
        measured = f"{problem.objective} in the fitness is optimizer.{key} ({problem.model}{sets})"
    if run.formulation == "paper":
        notes = (f"FF_{run.objective} of the paper's eqs. (10)-(13), weights acting on D in {run.weights.D_unit} "
                 f"and E in {run.weights.E_unit}. Wall time is in the .run.json beside this file.")
        if loop:
            notes += f" The {measured}; criteria hold eqs. (4) and (5)."
        weights = run.weights
    else:
        optimizer["nearest_reachable_m"] = problem.d_min_m.tolist()
        optimizer["restarts"] = search.restarts
        optimizer["criterion"] = f"{key} ({problem.model})" if loop else problem.criterion_key
        criterion = f"{problem.model} {problem.objective} ({key}{sets})" if loop else problem.criterion_key
        notes = (f"Exact formulation: reachable points reached, points out of reach within {run.slack_m} m (shared) "
                 f"of their nearest reachable distance (nearest_reachable_m), {criterion} minimised. "
                 "Wall time is in the .run.json beside this file.")
        weights = run.weights if run.objective == "combined" else None
    return solution_document(robot, problem.joints(search.best_x), problem.points_m, objective=run.objective,
                             formulation=run.formulation, optimizer=optimizer, weights=weights, notes=notes)


class SearchFailed(Exception):
    """The search raised mid-run; the best cycle so far and a resumable checkpoint were saved.

    `result` is the run's RunResult (stop "failed"), or None if no feasible cycle had been found yet."""

    def __init__(self, message: str, result: RunResult | None):
        super().__init__(message)
        self.result = result


@contextlib.contextmanager
def _output_lock(out: Path):
    """Hold an exclusive lock on the output for a whole run (`fcntl.flock` on NAME.lock beside it): a second
    run on the same output is refused with an InputError, creating nothing. The lock file is removed on exit."""
    path = out.with_name(out.stem + ".lock")
    for _ in range(5):
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise InputError(f"{path}: cannot write ({exc.strerror or exc})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise InputError(f"{out}: another optimize-cycle run is writing it ({path.name} is locked); "
                             "wait for it or choose another --out") from None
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


def optimize(robot: Robot, points_m: np.ndarray, run: RunSettings, out: str | Path, *, resume: bool = False,
             progress: TextIO | None = sys.stderr, progress_interval_s: float | None = None, executor=None) -> RunResult:
    """Run a search to its stopping rule (or Ctrl-C), with checkpoints; write the best solution by the output policy.
    `executor` (gaik_sim.parallel.executors, paper formulation only) evaluates the GA's populations; the caller closes it.

    Only one run at a time writes an output (a second is refused, InputError). An InputError leaves no file
    this run created. An exception inside the search ends the run as "failed": the best so far (complete:
    false, optimizer.failure) and the checkpoint are still written, then SearchFailed is raised."""
    out = Path(out)
    _check_writable(out)
    with _output_lock(out):
        checkpoint, record = sidecar_paths(out)
        new_files = [p for p in (out, checkpoint, record) if not p.exists()]
        try:
            return _optimize_locked(robot, points_m, run, out, resume, progress, progress_interval_s, executor)
        except GaikError:
            for p in new_files:
                p.unlink(missing_ok=True)
            raise


def _optimize_locked(robot, points_m, run: RunSettings, out: Path, resume: bool, progress, progress_interval_s,
                     executor) -> RunResult:
    checkpoint, record = sidecar_paths(out)
    problem, search = build_search(robot, points_m, run, executor)
    existing = _existing(out, robot, run, problem)
    fingerprint = _fingerprint(robot, problem.points_m, run)
    spent = 0.0
    if resume:
        if not checkpoint.exists():
            raise InputError(f"{checkpoint}: no checkpoint to resume from")
        spent = _load_checkpoint(checkpoint, fingerprint, search)
    tty = bool(progress is not None and getattr(progress, "isatty", lambda: False)())
    interval = progress_interval_s if progress_interval_s is not None else (0.25 if tty else 2.0)
    n_max, t_max = run.stop_generations, run.stop_time_s
    t0 = time.perf_counter()
    last_ckpt = last_print = t0
    gen0 = search.generation

    def elapsed() -> float:
        return spent + time.perf_counter() - t0

    def save_checkpoint() -> None:
        write_json(checkpoint, {"format": CHECKPOINT_FORMAT, "run": fingerprint, "state": search.state_dict(), "elapsed_s": elapsed()})

    stop, failure = "generations", None
    # The first Ctrl-C lets the current generation finish (the state stays consistent for the
    # checkpoint); a second one interrupts at once and the unfinished generation is dropped.
    pressed: list[bool] = []

    def on_sigint(signum, frame):
        if pressed:
            raise KeyboardInterrupt
        pressed.append(True)

    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, on_sigint) if in_main else None
    try:
        while not pressed:
            if n_max is not None and search.generation >= n_max:
                stop = "generations"
                break
            if t_max is not None and elapsed() >= t_max:
                stop = "time-limit"
                break
            search.step()
            now = time.perf_counter()
            if progress is not None and now - last_print >= interval:
                progress.write(_progress_line(problem, search, elapsed()) + ("\r" if tty else "\n"))
                progress.flush()
                last_print = now
            if now - last_ckpt >= run.checkpoint_interval_s:
                save_checkpoint()
                last_ckpt = time.perf_counter()
    except KeyboardInterrupt:
        search.discard_step()
        pressed.append(True)
    except Exception as exc:  # noqa: BLE001 - whatever breaks inside the search, the best so far is kept
        search.discard_step()
        stop = "failed"
        failure = f"{type(exc).__name__} at generation {search.generation}: {(str(exc).splitlines() or [''])[0]}"
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)
    if pressed and failure is None:
        stop = "interrupted"
    save_checkpoint()
    wall = time.perf_counter() - t0
    if search.best_x is None:
        if failure is not None:
            raise SearchFailed(f"search failed ({failure}) before any feasible cycle; {checkpoint.name} written", None)
        raise InputError("no feasible cycle found before the run stopped")
    doc = _document(robot, problem, search, run, stop, failure)
    complete = stop not in ("interrupted", "failed")
    f = float(search.best_fitness)
    if existing is None:
        written, why = True, "written"
    else:
        f_old, old_complete = existing
        if complete:
            written = f <= f_old or not old_complete
        else:
            written = not old_complete and f < f_old
        why = "written" if written else f"kept the existing {'better' if f_old <= f else 'complete'} solution (fitness {f_old:.6g})"
    if written:
        save_solution(out, doc)
    gens = search.generation - gen0
    write_json(record, {
        "solution": out.name, "stop": stop, "written": written, "wall_time_s": wall, "wall_time_total_s": spent + wall,
        "generations": search.generation, "generations_this_run": gens,
        "generations_per_s": gens / wall if wall > 0 else None, "evaluations": search.evaluations,
        "fitness": f, "resumed": resume, "failure": failure,
    })
    if progress is not None:
        progress.write(_progress_line(problem, search, elapsed()) + "\n")
    rate = f" ({gens / wall:.4g} generations/s)" if wall > 0 else ""
    message = f"{stop}: best {f:.6g} after {search.generation} generations{rate}; {out}: {why}"
    result = RunResult(document=doc, written=written, stop=stop, wall_time_s=wall, message=message)
    if failure is not None:
        raise SearchFailed(f"search failed ({failure}); best so far {f:.6g}, {out}: {why} (incomplete); "
                           f"{checkpoint.name} written, continue with --resume", result)
    return result
