"""The wrist-direction relaxation on the paper's points: its grid optimum, and what seeding the search with it buys.

    python scripts/11_rotation_relaxation.py [--directions 2000 6000 20000] [--budget-s 60] [--seeds 0 1]
        [--local DEG N SAMPLES]

1. `search.relaxation.relaxed_search` on grids of increasing size: the cheapest closed cycle of a superset of the exact
   formulation (a wrist motion charged only the angle v turns, never more than its rotation), exact on the
   grid, with the direction spacing [deg] and the wall time.
2. The exact search (`search.exact.CycleSearch`, default settings) for the angle objective with and without the
   relaxed seed, --budget-s each, per seed: the best A [rad] reached (the target: <= 21.0 rad).
3. With --local: the relaxation on N directions within DEG of the best cycle's wrist direction
   (models/solutions/gaik-angle.json), P9 at SAMPLES configurations: how far the basin goes down.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from gaik_sim.model.points import load_points
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.problems.analytic import ExactProblem
from gaik_sim.search.exact import CycleSearch, SearchSettings
from gaik_sim.search.relaxation import (
    cap_rad,
    fibonacci_directions,
    relaxed_search,
    wrist_direction,
)
from gaik_sim.solution import load_solution

TARGET_A_RAD = 21.0


def spacing_deg(cap: float, n: int) -> float:
    """Square root of the area per direction [deg] of n directions spread over a cap of angle `cap` [rad]."""
    return float(np.degrees(np.sqrt(2 * np.pi * (1 - np.cos(cap)) / n)))


def grid_study(problem: ExactProblem, directions: list[int]) -> list[dict]:
    rows = []
    for n in directions:
        started = time.perf_counter()
        value, _ = relaxed_search(problem, n)
        rows.append(
            {
                "directions": n,
                "spacing_deg": spacing_deg(cap_rad(problem.robot), n),
                "relaxed_A_rad": value,
                "wall_s": time.perf_counter() - started,
            }
        )
        r = rows[-1]
        print(
            f"  {n:>7} directions (spacing {r['spacing_deg']:.2f} deg): relaxed optimum {value:.4f} rad "
            f"in {r['wall_s']:.1f} s",
            flush=True,
        )
    return rows


def search_study(
    problem: ExactProblem, budget_s: float, seeds: list[int], relaxed_directions: int
) -> dict:
    out = {}
    for label, settings in (
        ("relaxed seed", SearchSettings(relaxed_directions=relaxed_directions)),
        ("IK branches only", dataclasses.replace(SearchSettings(), relaxed_directions=0)),
    ):
        for seed in seeds:
            search = CycleSearch(problem, settings, seed=seed)
            started = time.perf_counter()
            while time.perf_counter() - started < budget_s:
                search.step()
            out[(label, seed)] = search.best_fitness
            print(
                f"  {label:<17} seed {seed}: A = {search.best_fitness:.4f} rad after {budget_s:.0f} s "
                f"({search.generation} iterations, {search.restarts} restarts)",
                flush=True,
            )
    return out


def local_study(problem: ExactProblem, radius_deg: float, n: int, samples: int) -> dict:
    best = load_solution(MODELS_DIR / "solutions" / "gaik-angle.json", problem.robot)
    centre = wrist_direction(problem.robot, best.joints_rad[0])
    V = fibonacci_directions(n, np.radians(radius_deg), around=centre)
    started = time.perf_counter()
    value, _ = relaxed_search(problem, V, out_of_reach_samples=samples)
    spacing = spacing_deg(np.radians(radius_deg), len(V))
    row = {
        "radius_deg": radius_deg,
        "directions": len(V),
        "spacing_deg": spacing,
        "samples": samples,
        "relaxed_A_rad": value,
        "wall_s": time.perf_counter() - started,
    }
    print(
        f"3. relaxation on {len(V)} directions within {radius_deg:g} deg of gaik-angle's (spacing {spacing:.3f} deg), "
        f"P9 at {samples} configurations: optimum {value:.4f} rad in {row['wall_s']:.0f} s (gaik-angle: "
        f"{problem.evaluate(best.joints_rad.reshape(1, -1))[0]:.4f} rad)",
        flush=True,
    )
    return row


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--directions", type=int, nargs="+", default=[2000, 6000, 20000])
    ap.add_argument(
        "--budget-s", type=float, default=60.0, help="wall time per search run [s] (0: skip part 2)"
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument(
        "--search-directions",
        type=int,
        default=SearchSettings().relaxed_directions,
        help="directions of the relaxation that seeds the search in part 2 (default: the search's own)",
    )
    ap.add_argument("--local", type=float, nargs=3, default=None, metavar=("DEG", "N", "SAMPLES"))
    args = ap.parse_args(argv)
    problem = ExactProblem(load_robot(), load_points(), "angle")
    print("1. relaxation (a superset of the exact formulation), exact on its grid:")
    grid = grid_study(problem, args.directions)
    result = {"grid": grid}
    if args.budget_s > 0:
        print(f"2. exact search, angle objective, {args.budget_s:.0f} s per run:")
        result["search"] = search_study(problem, args.budget_s, args.seeds, args.search_directions)
        best = min(result["search"].values())
        print(
            f"best A {best:.4f} rad; target <= {TARGET_A_RAD} rad: {'met' if best <= TARGET_A_RAD else 'not met'}"
        )
    if args.local is not None:
        result["local"] = local_study(
            problem, args.local[0], int(args.local[1]), int(args.local[2])
        )
    return result


if __name__ == "__main__":
    main()
