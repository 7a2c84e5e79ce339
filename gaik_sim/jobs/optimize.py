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

import signal
import sys
import time
from pathlib import Path
from typing import TextIO

import numpy as np

from ..errors import GaikError, InputError, OutputError, SearchFailed
from ..fileio import write_json
from ..model.robot import Robot
from ..solution import save_solution
from ..stopping import graceful_stop
from .output import (
    CHECKPOINT_FORMAT,
    RunResult,
    check_writable,
    existing_output,
    load_checkpoint,
    output_lock,
    run_fingerprint,
    sidecar_paths,
    solution_for_run,
)
from .settings import RunSettings, build_search

__all__ = ["optimize"]

_NO_LIMIT = 2**62


def _progress_line(problem, search, elapsed: float) -> str:
    if search.best_x is None:
        return f"gen {search.generation:>9d}  (no feasible cycle yet)  {elapsed:6.0f} s"
    c = problem.criteria(search.best_x)
    return (
        f"gen {search.generation:>9d}  best {search.best_fitness:.6g}  "
        f"D {float(c.D_tr_m):.4f} m  T {float(c.T_s):.3f} s  "
        f"A {float(c.A_rad):.3f} rad  E {float(c.E_Ws):.0f} W*s  {elapsed:6.0f} s"
    )


def optimize(
    robot: Robot,
    points_m: np.ndarray,
    run: RunSettings,
    out: str | Path,
    *,
    resume: bool = False,
    progress: TextIO | None = sys.stderr,
    progress_interval_s: float | None = None,
    executor=None,
) -> RunResult:
    """Run a search to its stopping rule (or Ctrl-C / SIGTERM), with checkpoints; write the best
    solution by the output policy. `executor` (gaik_sim.parallel.executors, paper formulation only)
    evaluates the GA's populations; the caller closes it.

    Only one run at a time writes an output (a second is refused, InputError). An InputError leaves no file
    this run created. An exception inside the search ends the run as "failed": the best so far (complete:
    false, optimizer.failure) and the checkpoint are still written, then SearchFailed is raised. A write that
    fails (OutputError: no space, quota, I/O error) stops the run; the other outputs are still attempted (each
    keeps its previous complete version if it cannot be written), then OutputError is raised naming the first.
    A first SIGINT or SIGTERM ends the run as "interrupted" after the current generation (result.signal)."""
    out = Path(out)
    check_writable(out)
    with output_lock(out):
        checkpoint, record = sidecar_paths(out)
        new_files = [p for p in (out, checkpoint, record) if not p.exists()]
        try:
            return _optimize_locked(
                robot, points_m, run, out, resume, progress, progress_interval_s, executor
            )
        except (SearchFailed, OutputError):
            raise  # its best so far and checkpoint (whatever could be written) are the point of it
        except GaikError:
            for p in new_files:
                p.unlink(missing_ok=True)
            raise


def _optimize_locked(
    robot,
    points_m,
    run: RunSettings,
    out: Path,
    resume: bool,
    progress,
    progress_interval_s,
    executor,
) -> RunResult:
    checkpoint, record = sidecar_paths(out)
    problem, search = build_search(robot, points_m, run, executor)
    existing = existing_output(out, robot, run, problem)
    fingerprint = run_fingerprint(robot, problem.points_m, run)
    spent = 0.0
    if resume:
        if not checkpoint.exists():
            raise InputError(f"{checkpoint}: no checkpoint to resume from")
        spent = load_checkpoint(checkpoint, fingerprint, search)
    tty = bool(progress is not None and getattr(progress, "isatty", lambda: False)())
    interval = progress_interval_s if progress_interval_s is not None else (0.25 if tty else 2.0)
    n_max, t_max = run.stop_generations, run.stop_time_s
    t0 = time.perf_counter()
    last_ckpt = last_print = t0
    gen0 = search.generation

    def elapsed() -> float:
        return spent + time.perf_counter() - t0

    def save_checkpoint() -> None:
        write_json(
            checkpoint,
            {
                "format": CHECKPOINT_FORMAT,
                "run": fingerprint,
                "state": search.state_dict(),
                "elapsed_s": elapsed(),
            },
        )

    stop, failure, write_error = "generations", None, None
    # The first Ctrl-C or SIGTERM lets the current generation finish (the state stays consistent for the
    # checkpoint); a second one interrupts at once and the unfinished generation is dropped (gaik_sim.stopping).
    with graceful_stop() as request:
        try:
            while not request.requested:
                if n_max is not None and search.generation >= n_max:
                    stop = "generations"
                    break
                if t_max is not None and elapsed() >= t_max:
                    stop = "time-limit"
                    break
                # a search may run several generations a step: at most those left
                search.step(n_max - search.generation if n_max is not None else _NO_LIMIT)
                now = time.perf_counter()
                if progress is not None and now - last_print >= interval:
                    progress.write(
                        _progress_line(problem, search, elapsed()) + ("\r" if tty else "\n")
                    )
                    progress.flush()
                    last_print = now
                if now - last_ckpt >= run.checkpoint_interval_s:
                    save_checkpoint()
                    last_ckpt = time.perf_counter()
        # the periodic checkpoint (after a whole generation): the run cannot go on
        except OutputError as exc:
            write_error = exc
        except KeyboardInterrupt as exc:
            search.discard_step()
            if request.signum is None:
                request.signum = getattr(exc, "signum", signal.SIGINT)
        except Exception as exc:  # noqa: BLE001 - whatever breaks inside the search, the best so far is kept
            search.discard_step()
            stop = "failed"
            failure = f"{type(exc).__name__} at generation {search.generation}: {(str(exc).splitlines() or [''])[0]}"
    if request.requested and failure is None:
        stop = "interrupted"
    # A write that fails (no space, quota, I/O error) ends the run; every other output is still attempted,
    # each atomic: what cannot be written keeps its previous complete version. Then one OutputError (exit 2).
    errors: list[OutputError] = []

    def attempt(write) -> bool:
        try:
            write()
            return True
        except OutputError as exc:
            errors.append(exc)
            return False

    if write_error is not None:
        errors.append(write_error)
        stop, failure = "failed", f"OutputError at generation {search.generation}: {write_error}"
    else:
        attempt(save_checkpoint)
    wall = time.perf_counter() - t0
    if search.best_x is None:
        if errors:
            raise OutputError(
                f"{errors[0]}; no feasible cycle found yet, {out.name} not written",
                path=errors[0].path,
            )
        if failure is not None:
            raise SearchFailed(
                f"search failed ({failure}) before any feasible cycle; {checkpoint.name} written",
                None,
            )
        raise InputError("no feasible cycle found before the run stopped")
    doc = solution_for_run(robot, problem, search, run, stop, failure)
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
        why = (
            "written"
            if written
            else f"kept the existing {'better' if f_old <= f else 'complete'} solution (fitness {f_old:.6g})"
        )
    if written and not attempt(lambda: save_solution(out, doc)):
        kept = "; its previous version is kept" if existing is not None else ""
        written, why = False, f"not written ({errors[-1].reason}{kept})"
    gens = search.generation - gen0
    attempt(
        lambda: write_json(
            record,
            {
                "solution": out.name,
                "stop": stop,
                "written": written,
                "wall_time_s": wall,
                "wall_time_total_s": spent + wall,
                "generations": search.generation,
                "generations_this_run": gens,
                "generations_per_s": gens / wall if wall > 0 else None,
                "evaluations": search.evaluations,
                "fitness": f,
                "resumed": resume,
                "failure": failure,
            },
        )
    )
    if progress is not None:
        progress.write(_progress_line(problem, search, elapsed()) + "\n")
    rate = f" ({gens / wall:.4g} generations/s)" if wall > 0 else ""
    how = (
        f"{stop} by {request.name}"
        if stop == "interrupted" and request.signum != signal.SIGINT
        else stop
    )
    message = f"{how}: best {f:.6g} after {search.generation} generations{rate}; {out}: {why}"
    result = RunResult(
        document=doc,
        written=written,
        stop=stop,
        wall_time_s=wall,
        message=message,
        signal=request.signum if stop == "interrupted" else None,
    )
    if errors:
        raise OutputError(
            f"{errors[0]}; the run stopped at generation {search.generation} with best {f:.6g}: "
            f"{out.name} {why}",
            path=errors[0].path,
        )
    if failure is not None:
        raise SearchFailed(
            f"search failed ({failure}); best so far {f:.6g}, {out}: {why} (incomplete); "
            f"{checkpoint.name} written, continue with --resume",
            result,
        )
    return result
