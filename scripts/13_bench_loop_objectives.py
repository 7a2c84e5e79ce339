"""What one cycle costs under each in-the-loop objective of `optimize-cycle` (gaik_sim.problems.in_loop).

    python scripts/13_bench_loop_objectives.py [--cycles 240] [--topp-cycles 40] [--seed 0]

Evaluates random cycles inside the joint ranges (paper formulation, every cycle measured) under each model:
simulated and electrical energy, ruckig and topp time, after a warm-up of 4 cycles (JIT, first calls), and
prints CPU (time.process_time) and wall time per cycle and the failures (NaN). On a shared machine the wall
time is the CPU time stretched by the load; the CPU time says what a free core would take.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gaik_sim.model.points import load_points
from gaik_sim.model.robot_file import load_robot
from gaik_sim.problems.analytic import PaperProblem
from gaik_sim.problems.in_loop import loop_problem

MODELS = (
    ("energy", "simulated", "analytic"),
    ("energy", "electrical", "analytic"),
    ("time", "analytic", "ruckig"),
    ("time", "analytic", "topp"),
)


def measure(cycles: int = 240, topp_cycles: int = 40, seed: int = 0) -> list[dict]:
    """Per model: cycles, cpu_ms and wall_ms per cycle, failed (NaN) count."""
    robot, points = load_robot(), load_points()
    rng = np.random.default_rng(seed)
    rows = []
    for objective, energy_model, time_model in MODELS:
        problem = loop_problem(PaperProblem(robot, points, objective), energy_model, time_model)
        problem.evaluate(rng.uniform(problem.lower, problem.upper, size=(4, problem.lower.size)))
        n = topp_cycles if time_model == "topp" else cycles
        x = rng.uniform(problem.lower, problem.upper, size=(n, problem.lower.size))
        wall0, cpu0 = time.perf_counter(), time.process_time()
        fitness = problem.evaluate(x)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        rows.append(
            {
                "model": problem.model,
                "cycles": n,
                "cpu_ms": 1e3 * cpu / n,
                "wall_ms": 1e3 * wall / n,
                "failed": int(np.isnan(fitness).sum()),
            }
        )
    return rows


def format_table(rows: list[dict]) -> str:
    lines = [
        f"{'model':<12} {'cycles':>6} {'CPU [ms/cycle]':>15} {'wall [ms/cycle]':>16} {'failed':>6}"
    ]
    lines += [
        f"{r['model']:<12} {r['cycles']:>6} {r['cpu_ms']:>15.2f} {r['wall_ms']:>16.2f} {r['failed']:>6}"
        for r in rows
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--cycles",
        type=int,
        default=240,
        help="cycles per energy / ruckig model (default 240, a GA population)",
    )
    p.add_argument(
        "--topp-cycles", type=int, default=40, help="cycles for the topp model (default 40)"
    )
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    rows = measure(args.cycles, args.topp_cycles, args.seed)
    print(format_table(rows))
    return rows


if __name__ == "__main__":
    main()
