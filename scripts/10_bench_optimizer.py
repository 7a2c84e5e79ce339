"""Optimiser benchmark: GA speed, GA operator choice, and the best criteria per objective x formulation
within a fixed wall-time budget over several seeds.

    python scripts/10_bench_optimizer.py [--speed-s 5] [--paper-budget-s 60] [--exact-budget-s 60]
                                         [--seeds 0 1 2] [--objectives time angle energy combined]
                                         [--operators-budget-s 0] [--ablation]

Prints:
  1. generations/s of the paper's GA (240 x 60 genes, SUS 70 %, default operators) and the time of one
     fitness evaluation of 240 cycles, numpy reference against the numba kernel;
  2. per objective and formulation, the best found within the budget for each seed: fitness, D_tr, T,
     A, E, and for the paper formulation the paper's own printed solution's FF by the same FF;
  3. with --operators-budget-s > 0: FF_time reached per crossover x mutation setting (GA defaults);
  4. with --ablation: the exact search with and without SLP refinement (polish_lps = 0).
Nothing is written to disk.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from gaik_sim.criteria.paper import OBJECTIVES, evaluate_cycle, objective_value
from gaik_sim.jobs.settings import RunSettings, build_search
from gaik_sim.kinematics.compiled import cycle_criteria, robot_constants
from gaik_sim.model.points import load_points
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.search.ga import CROSSOVERS, MUTATIONS, GASettings
from gaik_sim.solution import load_solution

PAPER_SOLUTIONS = MODELS_DIR / "solutions"


def ga_speed(robot, points, seconds: float = 5.0) -> dict:
    """Generations/s of the paper GA on FF_time and the cost of one 240-cycle fitness evaluation [ms]."""
    _, search = build_search(robot, points, RunSettings("time", "paper"))
    search.step()  # compile / warm up
    n0, t0 = search.generation, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(100):
            search.step()
    gens = search.generation - n0
    wall = time.perf_counter() - t0
    q = np.random.default_rng(0).uniform(
        robot.lower_rad, robot.upper_rad, size=(240, points.shape[0], 6)
    )
    c = robot_constants(robot)

    def per_call_ms(fn, n=200):
        fn()
        t = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - t) / n * 1e3

    return {
        "generations_per_s": gens / wall,
        "generations": gens,
        "numpy_eval_ms": per_call_ms(lambda: evaluate_cycle(robot, q, points)),
        "numba_eval_ms": per_call_ms(lambda: cycle_criteria(c, q, points)),
    }


def best_within(robot, points, run: RunSettings, budget_s: float) -> dict:
    """Run one search for budget_s seconds of wall time; its best fitness and criteria."""
    problem, search = build_search(robot, points, run)
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < budget_s:
        search.step()
    crit = problem.criteria(search.best_x)
    return {
        "fitness": float(search.best_fitness),
        "generations": search.generation,
        "D_tr_m": float(crit.D_tr_m),
        "T_s": float(crit.T_s),
        "A_rad": float(crit.A_rad),
        "E_Ws": float(crit.E_Ws),
    }


def paper_ff(robot, objective: str, points) -> float:
    """The paper's own printed solution for `objective`, by the paper-formulation FF (joints clipped by rounding)."""
    sol = load_solution(PAPER_SOLUTIONS / f"paper-{objective}.json", robot)
    return float(
        objective_value(evaluate_cycle(robot, sol.joints_clipped(robot), points), objective)
    )


def fmt(row: dict) -> str:
    return (
        f"fitness {row['fitness']:>11.4f}  D {row['D_tr_m']:.4f} m  T {row['T_s']:.3f} s  A {row['A_rad']:.3f} rad  "
        f"E {row['E_Ws']:>8.0f} W*s  ({row['generations']} gens)"
    )


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed-s", type=float, default=5.0)
    ap.add_argument("--paper-budget-s", type=float, default=60.0)
    ap.add_argument("--exact-budget-s", type=float, default=60.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--objectives", nargs="+", default=list(OBJECTIVES), choices=OBJECTIVES)
    ap.add_argument(
        "--formulations", nargs="*", default=["paper", "exact"], choices=["paper", "exact"]
    )
    ap.add_argument("--operators-budget-s", type=float, default=0.0)
    ap.add_argument("--ablation", action="store_true")
    args = ap.parse_args(argv)
    robot, points = load_robot(), load_points()
    results: dict = {}

    speed = ga_speed(robot, points, args.speed_s)
    results["speed"] = speed
    print(
        f"paper GA: {speed['generations_per_s']:.0f} generations/s ({speed['generations']} generations, "
        f"population 240 x 60 genes); 240-cycle fitness: numpy {speed['numpy_eval_ms']:.3f} ms, "
        f"numba {speed['numba_eval_ms']:.3f} ms",
        flush=True,
    )

    budgets = {"paper": args.paper_budget_s, "exact": args.exact_budget_s}
    for formulation in args.formulations:
        for objective in args.objectives:
            rows = [
                best_within(
                    robot, points, RunSettings(objective, formulation, seed=s), budgets[formulation]
                )
                for s in args.seeds
            ]
            results[(objective, formulation)] = rows
            head = f"{formulation:>5} {objective:<8} budget {budgets[formulation]:g} s"
            if formulation == "paper":
                head += f"; the paper's own solution: FF_{objective} = {paper_ff(robot, objective, points):.1f}"
            print(head, flush=True)
            for s, row in zip(args.seeds, rows, strict=False):
                print(f"   seed {s}: {fmt(row)}", flush=True)

    if args.operators_budget_s > 0:
        print(
            f"GA operators, FF_time within {args.operators_budget_s:g} s, mean over seeds {args.seeds}:"
        )
        for crossover in CROSSOVERS:
            for mutation in MUTATIONS:
                ga = replace(GASettings(), crossover=crossover, mutation=mutation)
                f = [
                    best_within(
                        robot,
                        points,
                        RunSettings("time", "paper", seed=s, ga=ga),
                        args.operators_budget_s,
                    )["fitness"]
                    for s in args.seeds
                ]
                results[("operators", crossover, mutation)] = f
                print(
                    f"   {crossover:<12} {mutation:<8} mean {np.mean(f):8.2f}  best {np.min(f):8.2f}",
                    flush=True,
                )

    if args.ablation:
        from gaik_sim.search.exact import SearchSettings

        print(
            f"exact search ablation within {args.exact_budget_s:g} s, best over seeds {args.seeds}:"
        )
        for objective in args.objectives:
            for label, search in (
                ("DP + SLP", SearchSettings()),
                ("DP only", SearchSettings(polish_lps=0)),
            ):
                f = [
                    best_within(
                        robot,
                        points,
                        RunSettings(objective, "exact", seed=s, search=search),
                        args.exact_budget_s,
                    )["fitness"]
                    for s in args.seeds
                ]
                results[("ablation", objective, label)] = f
                print(
                    f"   {objective:<8} {label:<9} best {np.min(f):.4f}  mean {np.mean(f):.4f}",
                    flush=True,
                )
    return results


if __name__ == "__main__":
    main()
