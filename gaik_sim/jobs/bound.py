"""The run driver of `bound-cycle`: best known cycle, iterations, progress line, bound.json, resume, Ctrl-C.

bound.json (`gaik-sim/bound@1`, written atomically after every iteration and on exit):
  objective, criterion (T_s / A_rad / E_Ws / FF_combined), bound (a certified lower bound of the exact formulation's
  optimum), best_known {value, solution}, gap = (best - bound) / best, open_cells (count) and cells (the
  open cells per point, [lat_lo, lat_hi, lon_lo, lon_hi] [rad], or with wrist cells [q4_lo, q4_hi, q5_lo,
  q5_hi, q6_lo, q6_hi] [rad]: the whole search state), closed_cells,
  iterations, time {wall_s, cpu_s} (summed over resumed runs), stop (iterations / time-limit /
  interrupted / closed: no open cell is left, the best known cycle is optimal), settings (the bound's
  settings, points, slack, robot), history [[iteration, bound, wall_s], ...].
`--resume` continues from it when its settings, points and best known value are those of the run.
"""

from __future__ import annotations

import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from ..bound.search import BoundSearch
from ..bound.settings import BOUND_OBJECTIVES, BoundSettings, default_settings
from ..errors import InputError, OutputError
from ..fileio import atomic_write_text, dumps_json, read_json
from ..model.robot import DEFAULT_ROBOT_PATH, MODELS_DIR, Robot
from ..problems.analytic import CRITERION_KEYS, ExactProblem
from ..solution import load_solution
from ..stopping import graceful_stop

__all__ = [
    "BOUNDS_DIR",
    "BOUND_FORMAT",
    "BoundRun",
    "arm_folder",
    "best_known",
    "bound_cycle",
    "load_bound",
    "solution_file",
]

BOUND_FORMAT = "gaik-sim/bound@1"
DEFAULT_TIME_LIMIT_S = 600.0
# FF_combined is in the paper's mixed units: D [mm] + 5 E [W*h] + 10 T [s] + 5 A [rad] (criteria.paper.Weights)
UNITS = {"time": "s", "angle": "rad", "energy": "W*s", "combined": "(paper units)"}
# the committed bounds (<objective>.json, cells dropped: `scripts/14_bound.py --commit`)
BOUNDS_DIR = MODELS_DIR / "bounds"
# A bound file holds every open cell (about 130 bytes each): a long run's outgrows the 32 MiB of other
# inputs, and a run must always be able to resume its own output, so bound files have a limit of their own.
BOUND_FILE_MAX_BYTES = 4 * 2**30


@dataclass(frozen=True)
class BoundRun:
    """What a bound run is: objective, stopping rule (time_limit_s and/or iterations; neither: 600 s),
    slack_m (the exact formulation's, `ExactProblem`) and the branch and bound's settings (None: the robot's
    `default_settings`, `settings_for`)."""

    objective: str
    time_limit_s: float | None = None
    iterations: int | None = None
    slack_m: float = 0.9e-3
    settings: BoundSettings | None = None

    def __post_init__(self):
        if self.objective not in BOUND_OBJECTIVES:
            raise InputError(
                f"objective {self.objective!r}: bounds exist for {', '.join(BOUND_OBJECTIVES)}"
            )
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise InputError(f"time limit must be positive, found {self.time_limit_s}")
        if self.iterations is not None and self.iterations <= 0:
            raise InputError(f"iterations must be positive, found {self.iterations}")

    def settings_for(self, robot: Robot) -> BoundSettings:
        return default_settings(self.objective, robot) if self.settings is None else self.settings

    @property
    def stop_time_s(self) -> float | None:
        return (
            DEFAULT_TIME_LIMIT_S
            if self.time_limit_s is None and self.iterations is None
            else self.time_limit_s
        )


def best_known(
    problem: ExactProblem, solution_path: str | Path | None, sol=None
) -> tuple[float, str]:
    """(criterion value, path) of the best known cycle: `solution_path`, or the committed
    models/solutions/gaik-<objective>.json (sol: that file already loaded); it must be feasible in the exact
    formulation on these points."""
    path = solution_file(problem.robot, problem.objective, solution_path)
    sol = load_solution(path, problem.robot) if sol is None else sol
    if sol.points_m.shape != problem.points_m.shape or not np.allclose(
        sol.points_m, problem.points_m, atol=1e-12
    ):
        raise InputError(
            f"{path}: its points are not the points bounded (pass --solution with a cycle for them)"
        )
    value = float(problem.evaluate(sol.joints_rad.reshape(1, -1))[0])
    if not np.isfinite(value):
        raise InputError(
            f"{path}: the cycle is not feasible in the exact formulation (a point beyond its limit), "
            "so it cannot serve as the best known cycle"
        )
    try:  # the committed files by their repository path, so bound.json does not depend on the checkout
        shown = str(path.resolve().relative_to(MODELS_DIR.parent))
    except ValueError:
        shown = str(path)
    return value, shown


def arm_folder(robot: Robot, folder: Path) -> Path:
    """Where a committed file of `robot` lives under `folder` (models/solutions, models/bounds): the folder
    itself for the default robot, its subfolder named by the robot file's stem for another."""
    source = Path(robot.source)
    return folder if source.resolve() == DEFAULT_ROBOT_PATH.resolve() else folder / source.stem


def solution_file(robot: Robot, objective: str, solution_path: str | Path | None) -> Path:
    """`solution_path`, else the committed best known cycle: models/solutions/gaik-<objective>.json for the
    default robot, models/solutions/<robot file's stem>/gaik-<objective>.json for another shipped one."""
    if solution_path is not None:
        return Path(solution_path)
    return arm_folder(robot, MODELS_DIR / "solutions") / f"gaik-{objective}.json"


def _settings_record(robot: Robot, problem: ExactProblem, run: BoundRun) -> dict:
    return {
        "bound": run.settings_for(robot).as_dict(),
        "slack_m": run.slack_m,
        "points_m": problem.points_m.tolist(),
        "robot": robot.name,
        "limit_m": problem.limit_m.tolist(),
    }


def _document(
    search: BoundSearch,
    run: BoundRun,
    best: tuple[float, str],
    record: dict,
    elapsed: dict,
    history: list,
    stop: str,
) -> dict:
    value, path = best
    bound = search.bound if np.isfinite(search.bound) else None
    return {
        "format": BOUND_FORMAT,
        "objective": run.objective,
        "criterion": CRITERION_KEYS[run.objective],
        "bound": bound,
        "best_known": {"value": value, "solution": path},
        "gap": None if bound is None else (value - bound) / value,
        "open_cells": search.open_cells,
        "closed_cells": search.closed,
        "iterations": search.iteration,
        "time": elapsed,
        "stop": stop,
        "settings": record,
        "history": history,
        "cells": search.state_dict()["cells"],
    }


def _load(out: Path, search: BoundSearch, run: BoundRun, best: tuple[float, str], record: dict):
    doc = read_json(out, "bound file", BOUND_FILE_MAX_BYTES)
    if not isinstance(doc, dict) or doc.get("format") != BOUND_FORMAT:
        raise InputError(f"{out}: not a bound file (format must be '{BOUND_FORMAT}')")
    for key, want in (("objective", run.objective), ("settings", record)):
        if doc.get(key) != want:
            raise InputError(
                f"{out}: was run with another {key} ({doc.get(key)!r:.80}); cannot resume"
            )
    if doc.get("best_known", {}).get("value") != best[0]:
        raise InputError(
            f"{out}: was bounded against a best known value of {doc.get('best_known', {}).get('value')}, "
            f"this run's is {best[0]}; cannot resume"
        )
    try:
        search.load_state_dict(
            {
                "iteration": doc["iterations"],
                "bound": doc["bound"],
                "closed": doc["closed_cells"],
                "cells": doc["cells"],
            }
        )
        elapsed = {"wall_s": float(doc["time"]["wall_s"]), "cpu_s": float(doc["time"]["cpu_s"])}
        history = [list(h) for h in doc["history"]]
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{out}: malformed bound file ({exc})") from None
    return elapsed, history


def load_bound(path: str | Path, objective: str) -> dict:
    """A bound file's document (`bound-cycle --out`, or its committed copy without the cells, models/bounds/), checked
    to be a finite, positive bound of `objective`; InputError (one line) otherwise."""
    doc = read_json(path, "bound file", BOUND_FILE_MAX_BYTES)
    if (
        not isinstance(doc, dict)
        or doc.get("format") != BOUND_FORMAT
        or doc.get("objective") != objective
    ):
        raise InputError(
            f"{path}: not a bound file of the {objective} objective (format '{BOUND_FORMAT}')"
        )
    bound, best = (
        doc.get("bound"),
        doc.get("best_known", {}).get("value") if isinstance(doc.get("best_known"), dict) else None,
    )
    if not all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and 0 < x < 1e12
        for x in (bound, best)
    ):
        raise InputError(
            f"{path}: bound and best_known.value must be positive numbers, found {bound!r}, {best!r}"
        )
    return doc


def progress_line(search: BoundSearch, best: float, unit: str, wall_s: float, cpu_s: float) -> str:
    gap = (best - search.bound) / best * 100 if np.isfinite(search.bound) else float("nan")
    return (
        f"iteration {search.iteration}: bound {search.bound:.6g} {unit} (gap {gap:.3f} %, best {best:.6g}), "
        f"{search.open_cells:,} open cells, {sum(search.states_per_point):,} states, "
        f"{wall_s:.0f} s wall, {cpu_s:.0f} s CPU"
    )


def bound_cycle(
    robot: Robot,
    points_m: np.ndarray,
    run: BoundRun,
    out: str | Path,
    *,
    solution: str | Path | None = None,
    resume: bool = False,
    progress: TextIO | None = None,
) -> dict:
    """Run (or continue) the bound; returns the document written to `out`. A first SIGINT or SIGTERM ends the
    run after the current iteration (a second at once, the iteration dropped) with stop "interrupted"; the
    caller's `stopping.graceful_stop()` block, if any, holds which signal it was."""
    out = Path(out)
    if out.exists() and out.is_dir():
        raise InputError(f"{out}: is a directory, expected a bound file name")
    if out.exists() and not resume:
        raise InputError(f"{out}: exists; pass --resume to continue it, or remove it")
    if resume and not out.exists():
        raise InputError(f"{out}: bound file not found, nothing to resume")
    # a bad file is refused before the setup
    sol = load_solution(solution_file(robot, run.objective, solution), robot)
    problem = ExactProblem(robot, points_m, run.objective, slack_m=run.slack_m)
    best = best_known(problem, solution, sol)
    search = BoundSearch(problem, best[0], run.settings_for(robot), reference=sol.joints_rad)
    record = _settings_record(robot, problem, run)
    elapsed, history = {"wall_s": 0.0, "cpu_s": 0.0}, []
    if resume:
        elapsed, history = _load(out, search, run, best, record)
    unit = UNITS[run.objective]
    wall0, cpu0 = time.perf_counter() - elapsed["wall_s"], time.process_time() - elapsed["cpu_s"]
    spent = {"wall_s": elapsed["wall_s"], "cpu_s": elapsed["cpu_s"]}
    started = search.iteration
    stop = "iterations"

    def save(stop_reason: str) -> dict:
        doc = _document(search, run, best, record, dict(spent), history, stop_reason)
        text = dumps_json(doc)
        if len(text) > BOUND_FILE_MAX_BYTES:  # ASCII JSON: characters are bytes
            raise OutputError(
                f"{out}: {len(text)} bytes of cells, more than --resume reads "
                f"({BOUND_FILE_MAX_BYTES}); the file keeps the last state that fits"
            )
        atomic_write_text(out, text)
        return doc

    if not resume:
        save("running")  # an unwritable output fails now, not after the first iteration
    # The first Ctrl-C or SIGTERM lets the current iteration finish; a second drops it whole (gaik_sim.stopping).
    with graceful_stop() as request:
        while not request.requested:
            if search.open_cells == 0:
                stop = "closed"
                break
            if run.iterations is not None and search.iteration - started >= run.iterations:
                stop = "iterations"
                break
            if run.stop_time_s is not None and time.perf_counter() - wall0 >= run.stop_time_s:
                stop = "time-limit"
                break
            snapshot = search.state_dict()
            try:
                search.step()
            except KeyboardInterrupt as exc:
                search.load_state_dict(snapshot)  # the unfinished iteration is dropped whole
                if request.signum is None:
                    request.signum = getattr(exc, "signum", signal.SIGINT)
                break
            spent = {"wall_s": time.perf_counter() - wall0, "cpu_s": time.process_time() - cpu0}
            history.append(
                [
                    search.iteration,
                    search.bound if np.isfinite(search.bound) else None,
                    spent["wall_s"],
                ]
            )
            save("running")
            if progress is not None:
                print(
                    f"bound-cycle: {progress_line(search, best[0], unit, spent['wall_s'], spent['cpu_s'])}",
                    file=progress,
                    flush=True,
                )
    return save("interrupted" if request.requested else stop)
