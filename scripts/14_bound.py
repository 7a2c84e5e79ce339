"""Certified lower bounds per objective, and how far known cycles are from them.

    python scripts/14_bound.py [--robot models/irb6400fhd.toml] [--time-limit 600]
        [--objectives angle energy time combined] [--out runs/bound] [--resume] [--compare S.json ...]
        [--existing] [--commit | --committed]

1. `bound-cycle`'s search (gaik_sim.jobs.bound.bound_cycle) per objective for --time-limit seconds of wall time
   into OUT/<objective>.json (--resume continues those files): bound, best known (the committed
   models/solutions/gaik-<objective>.json; models/solutions/<arm>/ for another shipped arm), gap,
   iterations, wall and CPU time (the machine is shared:
   CPU time is the steadier figure).
2. Per objective, the paper's printed cycles (models/solutions/paper-*.json, the paper's arm only), our
   exact search's (gaik-*.json) and any --compare file: the criterion, (value - bound) / value, and whether the cycle
   is feasible in the exact formulation (the paper's are not: they miss the points, so their criterion
   may even lie below the bound).
--existing skips part 1's search and reads OUT/<objective>.json as it is (e.g. written by `bound-cycle --out`);
--commit copies each bound file without its cells (the search state: megabytes) to models/bounds/<objective>.json
(models/bounds/<arm>/<objective>.json for another arm),
which the energy report and the README's results table quote; --committed skips part 1 and measures part 2
against those committed bounds.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from gaik_sim.bound.settings import BOUND_OBJECTIVES
from gaik_sim.criteria.paper import evaluate_cycle, objective_value
from gaik_sim.fileio import write_json
from gaik_sim.jobs.bound import (
    BOUNDS_DIR,
    UNITS,
    BoundRun,
    arm_folder,
    bound_cycle,
    load_bound,
    solution_file,
)
from gaik_sim.model.points import load_points, points_path_for
from gaik_sim.model.robot import DEFAULT_ROBOT_PATH, MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.problems.analytic import CRITERION_KEYS, ExactProblem
from gaik_sim.solution import load_solution


def run_bounds(robot, points, objectives, time_limit_s, out: Path, resume: bool) -> dict:
    docs = {}
    for objective in objectives:
        path = out / f"{objective}.json"
        started, cpu = time.perf_counter(), time.process_time()
        if path.exists() and not resume:
            path.unlink()
        docs[objective] = bound_cycle(
            robot,
            points,
            BoundRun(objective, time_limit_s=time_limit_s),
            path,
            resume=resume and path.exists(),
        )
        d = docs[objective]
        print(
            f"1. {objective:<6} bound {d['bound']:.6g} {UNITS[objective]}, best known {d['best_known']['value']:.6g}, "
            f"gap {100 * d['gap']:.3f} %, {d['iterations']} iterations, {d['open_cells']:,} open cells; this run "
            f"{time.perf_counter() - started:.0f} s wall, {time.process_time() - cpu:.0f} s CPU "
            f"(in all {d['time']['wall_s']:.0f} s wall, {d['time']['cpu_s']:.0f} s CPU)",
            flush=True,
        )
    return docs


def distances(robot, points, docs: dict, compare: list[str]) -> list[dict]:
    rows = []
    objectives = ("time", "angle", "energy", "combined")
    files = [solution_file(robot, o, None) for o in objectives]
    if files[0].parent == MODELS_DIR / "solutions":  # the paper's arm: its printed cycles first
        files = [MODELS_DIR / "solutions" / f"paper-{o}.json" for o in objectives] + files
    for path in files + [Path(c) for c in compare]:
        sol = load_solution(path, robot)
        cycle = evaluate_cycle(robot, sol.joints_rad, points)
        crit = cycle.totals()
        for objective, d in docs.items():
            value = float(
                objective_value(cycle, objective)  # FF_combined: the paper's units
                if objective == "combined"
                else crit[CRITERION_KEYS[objective]]
            )
            feasible = bool(
                np.isfinite(
                    ExactProblem(robot, points, objective).evaluate(sol.joints_rad.reshape(1, -1))[
                        0
                    ]
                )
            )
            rows.append(
                {
                    "solution": path.name,
                    "objective": objective,
                    "value": value,
                    "feasible": feasible,
                    "distance": (value - d["bound"]) / value,
                    "D_tr_m": float(crit["D_tr_m"]),
                }
            )
            print(
                f"2. {path.name:<20} {objective:<6} {value:>10.5g} {UNITS[objective]:<3} D_tr {crit['D_tr_m']:.4f} m "
                f"{'feasible' if feasible else 'infeasible'}: {100 * rows[-1]['distance']:+.2f} % from the bound",
                flush=True,
            )
    return rows


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default=str(DEFAULT_ROBOT_PATH))
    p.add_argument("--time-limit", type=float, default=600.0)
    p.add_argument(
        "--objectives",
        nargs="+",
        default=["angle", "energy", "time"],
        choices=list(BOUND_OBJECTIVES),
    )
    p.add_argument("--out", default="runs/bound")
    p.add_argument("--resume", action="store_true")
    p.add_argument("--compare", nargs="*", default=[])
    p.add_argument("--existing", action="store_true")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--commit", action="store_true")
    group.add_argument("--committed", action="store_true")
    args = p.parse_args(argv)
    robot, points = load_robot(args.robot), load_points(points_path_for(args.robot))
    committed = arm_folder(robot, BOUNDS_DIR)
    if args.committed or args.existing:
        where = committed if args.committed else Path(args.out)
        docs = {o: load_bound(where / f"{o}.json", o) for o in args.objectives}
    else:
        docs = run_bounds(
            robot, points, args.objectives, args.time_limit, Path(args.out), args.resume
        )
    if args.commit:
        for objective, d in docs.items():
            committed.mkdir(exist_ok=True)
            write_json(
                committed / f"{objective}.json", {k: v for k, v in d.items() if k != "cells"}
            )
    return {"bounds": docs, "distances": distances(robot, points, docs, args.compare)}


if __name__ == "__main__":
    main()
