"""Robustness sweep of the exact search: every objective on many seeds at a short budget; does any run fail?

    python scripts/12_exact_seed_sweep.py [--seeds 0 1 ... 9] [--objectives time angle energy combined]
                                          [--budget-s 10] [--generations N] [--relaxed-directions N] [--out DIR]

Runs `jobs.optimize.optimize` (what `optimize-cycle --formulation exact` runs) once per objective x seed, each
into its own folder under --out (default: a temporary folder, removed afterwards), and prints per run:
its stop reason (a failure inside the search is "failed", with the exception), the best criterion,
iterations, restarts, how often a bank came out empty and was refilled (`CycleSearch.bank_fallbacks`,
read from the checkpoint), wall and CPU time. The last line counts the failed runs. --relaxed-directions
sets `SearchSettings.relaxed_directions` (the angle and energy runs' first iteration; default the search's
20,000, 15 s on an idle machine: a smaller grid keeps a sweep at a short budget short).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from gaik_sim.criteria.paper import OBJECTIVES
from gaik_sim.errors import SearchFailed
from gaik_sim.jobs.optimize import optimize
from gaik_sim.jobs.output import sidecar_paths
from gaik_sim.jobs.settings import RunSettings
from gaik_sim.model.points import load_points
from gaik_sim.model.robot_file import load_robot
from gaik_sim.search.exact import SearchSettings


def run_one(
    robot,
    points,
    objective: str,
    seed: int,
    budget_s: float | None,
    generations: int | None,
    folder: Path,
    search: SearchSettings | None = None,
) -> dict:
    """One exact run; never raises: a failure is reported in the row."""
    out = folder / f"{objective}-seed{seed}" / "best.json"
    run = RunSettings(
        objective,
        "exact",
        seed=seed,
        time_limit_s=budget_s,
        generations=generations,
        search=search or SearchSettings(),
    )
    wall0, cpu0 = time.perf_counter(), time.process_time()
    row = {"objective": objective, "seed": seed, "error": None}
    try:
        result = optimize(robot, points, run, out, progress=None)
        row.update(stop=result.stop, fitness=result.document["optimizer"]["fitness"])
    except SearchFailed as exc:
        row.update(
            stop="failed",
            error=str(exc),
            fitness=None if exc.result is None else exc.result.document["optimizer"]["fitness"],
        )
    except Exception as exc:  # noqa: BLE001 - the sweep reports every failure, whatever it is
        row.update(stop="crashed", error=f"{type(exc).__name__}: {exc}", fitness=None)
    row.update(wall_s=time.perf_counter() - wall0, cpu_s=time.process_time() - cpu0)
    checkpoint = sidecar_paths(out)[0]
    state = json.loads(checkpoint.read_text())["state"] if checkpoint.exists() else {}
    row.update(
        generations=state.get("generation"),
        restarts=state.get("restarts"),
        fallbacks=state.get("bank_fallbacks"),
    )
    return row


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    p.add_argument("--objectives", nargs="+", choices=OBJECTIVES, default=list(OBJECTIVES))
    p.add_argument(
        "--budget-s", type=float, default=10.0, help="wall time per run [s] (default 10)"
    )
    p.add_argument(
        "--generations",
        type=int,
        default=None,
        help="iterations per run (with --budget-s: whichever first)",
    )
    p.add_argument(
        "--relaxed-directions",
        type=int,
        default=SearchSettings().relaxed_directions,
        help="relaxation grid of the angle and energy runs (default: the search's)",
    )
    p.add_argument(
        "--out", default=None, help="keep the runs under this folder (default: a temporary one)"
    )
    args = p.parse_args(argv)
    robot, points = load_robot(), load_points()
    search = SearchSettings(relaxed_directions=args.relaxed_directions)
    print(
        f"exact search, {len(args.objectives)} objectives x {len(args.seeds)} seeds, budget {args.budget_s} s"
        f"{f' / {args.generations} iterations' if args.generations else ''} per run, "
        f"relaxed_directions {args.relaxed_directions}",
        flush=True,
    )
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.out) if args.out else Path(tmp)
        print(
            f"{'objective':<9} {'seed':>4} {'stop':<10} {'best':>12} {'iterations':>10} {'restarts':>8} "
            f"{'refilled':>8} {'wall [s]':>8} {'CPU [s]':>8}",
            flush=True,
        )
        for objective in args.objectives:
            for seed in args.seeds:
                r = run_one(
                    robot, points, objective, seed, args.budget_s, args.generations, folder, search
                )
                rows.append(r)
                best = "-" if r["fitness"] is None else f"{r['fitness']:.6g}"
                print(
                    f"{objective:<9} {seed:>4} {r['stop']:<10} {best:>12} {r['generations'] or 0:>10} "
                    f"{r['restarts'] or 0:>8} {r['fallbacks'] or 0:>8} {r['wall_s']:>8.1f} {r['cpu_s']:>8.1f}"
                    + (f"  {r['error']}" if r["error"] else ""),
                    flush=True,
                )
    failed = [r for r in rows if r["error"]]
    wall, cpu = sum(r["wall_s"] for r in rows), sum(r["cpu_s"] for r in rows)
    print(
        f"{len(failed)} of {len(rows)} runs failed; banks refilled {sum(r['fallbacks'] or 0 for r in rows)} times; "
        f"{wall:.0f} s wall, {cpu:.0f} s CPU in all",
        flush=True,
    )
    return rows


if __name__ == "__main__":
    main()
