"""Benchmark the evaluation backends: candidate cycles per second for serial, threads and Ray, and
the time Ray adds to every generation.

    python scripts/50_bench_executors.py [--workers 2] [--candidates 96] [--repeats 3]

Simulated fitness: `sim.batch.BatchSimulator` (ruckig motion + MuJoCo rollout, 5 ms step, one MjData
per worker) on cycles near the paper's four printed solutions (joints + N(0, 0.05 rad)).
Analytic fitness: `problems.analytic.PaperProblem` (FF_combined) on one generation of 240 random cycles.
Ray overhead per generation: one 240 x 60 population through Ray actors whose evaluator returns
zeros at once, i.e. the round trip of splitting, sending, and collecting the chunks.
Ray's start-up (local instance, actors building their evaluators) is timed separately.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time

import numpy as np

from gaik_sim.model.points import load_points
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.parallel.executors import connect_ray, make_executor
from gaik_sim.problems.analytic import PaperProblem
from gaik_sim.sim.batch import BatchSimulator
from gaik_sim.solution import load_solution

KINDS = ("serial", "threads", "ray")


class NullEvaluator:
    """Returns zeros at once: what is left is the executor's own cost."""

    def evaluate(self, chunk: np.ndarray) -> np.ndarray:
        return np.zeros(len(chunk))


def near_paper_cycles(robot, n: int, seed: int = 0) -> np.ndarray:
    """(n, 10, 6) [rad]: the paper's printed cycles plus N(0, 0.05 rad) noise, inside the ranges."""
    printed = np.stack(
        [
            load_solution(MODELS_DIR / "solutions" / f"paper-{k}.json", robot).joints_clipped(robot)
            for k in ("time", "angle", "energy", "combined")
        ]
    )
    rng = np.random.default_rng(seed)
    q = printed[rng.integers(0, len(printed), n)] + rng.normal(0.0, 0.05, (n,) + printed.shape[1:])
    return np.clip(q, robot.lower_rad, robot.upper_rad)


def time_per_call(executor, population: np.ndarray, repeats: int) -> float:
    """Best wall time [s] of `repeats` evaluations of `population` (after one warm-up call)."""
    executor.evaluate(population)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        executor.evaluate(population)
        best = min(best, time.perf_counter() - t0)
    return best


def measure(workers: int = 2, candidates: int = 96, repeats: int = 3, kinds=KINDS) -> dict:
    """All figures as a dict: {"simulated"|"analytic": {kind: candidates_per_s}, "ray": {...}}."""
    robot, points = load_robot(), load_points()
    out: dict = {"workers": workers, "simulated": {}, "analytic": {}, "ray": {}}
    # Ray's workers cannot import this script by name: ship NullEvaluator by value
    if "ray" in kinds:
        import ray.cloudpickle

        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    t0 = time.perf_counter()
    owns_ray = "ray" in kinds and connect_ray(None, num_cpus=workers)
    if owns_ray:
        out["ray"]["init_s"] = time.perf_counter() - t0
    try:
        cases = {
            "simulated": (
                functools.partial(BatchSimulator, robot, threads=1),
                near_paper_cycles(robot, candidates),
            ),
            "analytic": (
                functools.partial(PaperProblem, robot, points, "combined"),
                np.random.default_rng(1).uniform(
                    np.tile(robot.lower_rad, 10), np.tile(robot.upper_rad, 10), (240, 60)
                ),
            ),
        }
        for case, (factory, population) in cases.items():
            for kind in kinds:
                t0 = time.perf_counter()
                with make_executor(kind, factory, workers=workers) as ex:
                    if kind == "ray" and case == "simulated":
                        out["ray"]["actors_start_s"] = time.perf_counter() - t0
                    out[case][kind] = len(population) / time_per_call(ex, population, repeats)
        if "ray" in kinds:
            population = cases["analytic"][1]
            with make_executor("ray", NullEvaluator, workers=workers) as ex:
                out["ray"]["overhead_per_generation_s"] = time_per_call(
                    ex, population, max(repeats, 20)
                )
    finally:
        if owns_ray:
            import ray

            ray.shutdown()
    return out


def format_report(fig: dict) -> str:
    w = fig["workers"]
    lines = [
        f"candidate cycles per second ({w} workers for threads and ray; 2 cores)",
        f"{'fitness':<12}" + "".join(f"{k:>12}" for k in fig["simulated"]),
    ]
    for case in ("simulated", "analytic"):
        lines.append(f"{case:<12}" + "".join(f"{v:>12,.0f}" for v in fig[case].values()))
    if fig["ray"]:
        ray_fig = fig["ray"]
        lines.append(
            f"Ray overhead per generation (240 x 60 population, {w} chunks): "
            f"{ray_fig['overhead_per_generation_s'] * 1e3:.2f} ms; "
            f"start-up: ray.init {ray_fig.get('init_s', 0.0):.1f} s, {w} actors building "
            f"their simulators {ray_fig['actors_start_s']:.1f} s"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--candidates", type=int, default=96, help="simulated candidates per call")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    print(format_report(measure(args.workers, args.candidates, args.repeats)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
