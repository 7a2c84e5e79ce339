"""Sweeps: objectives x formulations x weight sets x seeds, one optimisation run folder per entry.

A sweep file (TOML, `gaik-sim/sweep@1`; every key but `objectives` optional):

    format = "gaik-sim/sweep@1"
    objectives = ["time", "energy"]          # of criteria.OBJECTIVES
    formulations = ["paper", "exact"]        # default ["paper"]
    seeds = [0, 1, 2]                        # default [0]
    generations = 200                        # GA generations per entry (default: the optimiser's)
    time_limit_s = 60.0                      # wall-time limit per entry (default: none)
    energy_model = "analytic"                # or "simulated" / "electrical" (MuJoCo in the loop)
    energy_interval_s = 0.01                 # with those two: their energy grid [s] (default 0.01, <= 0.05)
    points = "points.toml"                   # operating points, relative to the sweep file (default: the paper's)
    [ga]                                     # GASettings fields, e.g. population_size = 60
    [weights.paper]                          # named weight sets (criteria.Weights fields); default: one
    [weights.metres]                         #   set "paper" with the paper's weights
    D_unit = "m"

Entry `<objective>-<formulation>-<weights>-seed<seed>` runs in `<out>/<entry>/`: the run's files
(best.json, ...) and, written last, `result.json` (the entry's settings, its criteria, wall time).
An entry whose result.json matches its settings is finished and skipped on a re-run; one whose
settings changed is refused (use another --out) rather than overwritten. The runs fan out as Ray
tasks (1 CPU each; a task whose worker dies is retried `max_retries` times), as threads or one after
another; each finished entry is written the moment it returns, so a failure loses only itself.
`summary.json` / `summary.md` in `<out>` list every entry. Runs return their files as bytes and the
driver writes them, so a cluster's workers need no shared file system.
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..criteria.energy import DEFAULT_ENERGY_INTERVAL_S
from ..criteria.paper import Weights
from ..errors import ExecutorError, InputError
from ..fileio import (
    atomic_write_bytes,
    atomic_write_text,
    read_json,
    write_json,
)
from ..parallel.executors import EXECUTORS
from ..parallel.tasks import task_completions
from ..search.ga import GASettings
from ..stopping import graceful_stop
from .sweep_file import Sweep, SweepEntry

__all__ = [
    "RESULT_FILE",
    "RESULT_FORMAT",
    "Runner",
    "SUMMARY_COLUMNS",
    "SweepOutcome",
    "format_summary",
    "run_entry",
    "run_sweep",
]

RESULT_FORMAT = "gaik-sim/sweep-result@1"


RESULT_FILE = "result.json"


Runner = Callable[[dict, str], dict]


def run_entry(entry: dict, folder: str) -> dict:
    """The default runner: `jobs.optimize.optimize` of one entry into `folder/best.json` (no progress line).

    Returns the figures of the summary table: fitness, D_tr_m, T_s, A_rad, E_Ws, generations, evaluations, stop.
    """
    import numpy as np

    from ..model.points import load_points
    from ..model.robot_file import load_robot
    from .optimize import optimize
    from .settings import RunSettings

    points = (
        load_points() if entry["points_m"] is None else np.asarray(entry["points_m"], dtype=float)
    )
    run = RunSettings(
        objective=entry["objective"],
        formulation=entry["formulation"],
        seed=entry["seed"],
        generations=entry["generations"],
        time_limit_s=entry["time_limit_s"],
        ga=GASettings(**entry["ga"]),
        weights=Weights(**entry["weights"]),
        energy_model=entry["energy_model"],
        energy_interval_s=entry.get("energy_interval_s", DEFAULT_ENERGY_INTERVAL_S),
    )
    result = optimize(load_robot(), points, run, Path(folder) / "best.json", progress=None)
    crit, opt = result.document["criteria"], result.document["optimizer"]
    return {
        "fitness": opt["fitness"],
        **{k: crit[k] for k in ("D_tr_m", "T_s", "A_rad", "E_Ws")},
        "generations": opt["generations"],
        "evaluations": opt["evaluations"],
        "stop": result.stop,
    }


@dataclass
class SweepOutcome:
    """One entry's fate: status "done" (ran now), "kept" (finished earlier), "failed" (error says why) or
    "interrupted" (stopped by SIGINT/SIGTERM: its best so far and checkpoint written, no result.json, so a
    re-run runs it again)."""

    entry: SweepEntry
    status: str
    result: dict | None = None
    error: str | None = None


def _run_entry_files(runner: Runner, entry: dict) -> dict:
    """Run one entry in a scratch folder; returns {"files": {name: bytes}, "result": dict}."""
    with tempfile.TemporaryDirectory(prefix="gaik-sweep-") as tmp:
        started = time.perf_counter()
        result = runner(entry, tmp)
        wall_s = time.perf_counter() - started
        files = {
            p.name: p.read_bytes()
            for p in sorted(Path(tmp).iterdir())
            if p.is_file() and p.name != RESULT_FILE
        }
    return {"files": files, "result": {**result, "wall_s": wall_s}}


def _finished(folder: Path, entry: SweepEntry) -> dict | None:
    """The earlier result of `entry` in `folder`, None if it never finished; refuses changed settings."""
    path = folder / RESULT_FILE
    if not path.exists():
        return None
    doc = read_json(path, "sweep result")
    if not isinstance(doc, dict) or doc.get("format") != RESULT_FORMAT:
        raise InputError(
            f"{path}: not a sweep result ({RESULT_FORMAT}); remove it or use another --out"
        )
    if doc.get("entry") != _jsonable(entry.as_dict()):
        raise InputError(
            f"{path}: entry {entry.name} was run with other settings; use another --out"
        )
    return doc


def _jsonable(obj):
    return json.loads(json.dumps(obj))


def _write_outcome(folder: Path, entry: SweepEntry, payload: dict, finished: bool = True) -> dict:
    """The entry's files, then (`finished`) result.json, which marks the entry done for a re-run."""
    for name, data in payload["files"].items():
        atomic_write_bytes(folder / name, data)
    doc = {"format": RESULT_FORMAT, "entry": entry.as_dict(), "result": payload["result"]}
    if finished:
        write_json(folder / RESULT_FILE, doc)
    return doc


def run_sweep(
    sweep: Sweep,
    out_dir: str | Path,
    runner: Runner = run_entry,
    *,
    executor: str = "ray",
    workers: int = 2,
    ray_address: str | None = None,
    max_retries: int = 3,
    progress: Callable[[str], None] | None = None,
) -> list[SweepOutcome]:
    """Run every unfinished entry of `sweep` into `out_dir/<entry>/`, then write summary.json/.md.

    `runner(entry_dict, folder) -> result dict` runs one entry, writing its files into `folder`
    (picklable for Ray: a module-level function). Returns one outcome per entry, in sweep order.
    """
    if executor not in EXECUTORS:
        raise InputError(f"executor={executor!r}, expected one of {', '.join(EXECUTORS)}")
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(
            f"{out_dir}: exists and is not a folder (a sweep writes one folder per entry)"
        )
    outcomes = {}
    for entry in sweep.entries:
        doc = _finished(out_dir / entry.name, entry)
        if doc is not None:
            outcomes[entry.name] = SweepOutcome(entry, "kept", doc["result"])
    pending = [e for e in sweep.entries if e.name not in outcomes]
    say = progress or (lambda line: None)
    say(
        f"sweep: {len(sweep.entries)} entries, {len(outcomes)} finished earlier, {len(pending)} to run ({executor})"
    )
    # The first SIGINT/SIGTERM: no entry starts, running ones stop after their generation and are written
    # (best so far, checkpoint) without result.json; a second stops at once (gaik_sim.stopping).
    try:
        with graceful_stop() as request:
            tasks = [(entry, (runner, entry.as_dict())) for entry in pending]
            for entry, payload, error in task_completions(
                _run_entry_files, tasks, executor, workers, ray_address, max_retries, request
            ):
                if error is None:
                    interrupted = payload["result"].get("stop") == "interrupted"
                    doc = _write_outcome(
                        out_dir / entry.name, entry, payload, finished=not interrupted
                    )
                    status = "interrupted" if interrupted else "done"
                    outcomes[entry.name] = SweepOutcome(entry, status, doc["result"])
                    say(
                        f"  {status:<6} {entry.name} ({payload['result']['wall_s']:.1f} s)"
                        + ("; best so far kept, a re-run runs it again" if interrupted else "")
                    )
                else:
                    outcomes[entry.name] = SweepOutcome(entry, "failed", error=error)
                    say(f"  FAILED {entry.name}: {error}")
    finally:
        ordered = [outcomes[e.name] for e in sweep.entries if e.name in outcomes]
        if ordered:
            _write_summary(out_dir, sweep, ordered)
    if pending and all(o.status == "failed" for o in ordered):
        raise ExecutorError(f"no sweep entry could run; the first error: {ordered[0].error}")
    return ordered


SUMMARY_COLUMNS = (
    ("fitness", "{:.4g}"),
    ("D_tr_m", "{:.4f}"),
    ("T_s", "{:.3f}"),
    ("A_rad", "{:.3f}"),
    ("E_Ws", "{:.0f}"),
    ("generations", "{}"),
    ("wall_s", "{:.1f}"),
)


def format_summary(outcomes: list[SweepOutcome]) -> str:
    """A Markdown table: one row per entry, its status and the criteria of its best cycle."""
    head = ["entry", "status"] + [c for c, _ in SUMMARY_COLUMNS]
    rows = [head, ["---"] * len(head)]
    for o in outcomes:
        r = o.result or {}
        cells = [fmt.format(r[c]) if r.get(c) is not None else "" for c, fmt in SUMMARY_COLUMNS]
        rows.append([o.entry.name, o.status if o.error is None else f"failed: {o.error}"] + cells)
    return "\n".join("| " + " | ".join(row) + " |" for row in rows) + "\n"


def _write_summary(out_dir: Path, sweep: Sweep, outcomes: list[SweepOutcome]) -> None:
    doc = {
        "format": "gaik-sim/sweep-summary@1",
        "sweep": None if sweep.path is None else str(sweep.path),
        "entries": [
            {
                "name": o.entry.name,
                "status": o.status,
                "error": o.error,
                "result": o.result,
                "objective": o.entry.objective,
                "formulation": o.entry.formulation,
                "weights": o.entry.weights_name,
                "seed": o.entry.seed,
            }
            for o in outcomes
        ],
    }
    write_json(out_dir / "summary.json", doc)
    atomic_write_text(out_dir / "summary.md", format_summary(outcomes))
