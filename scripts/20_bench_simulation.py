"""Benchmark the simulation: the batch inverse path against a per-sample mj_inverse loop, the
simulated-energy GA, real-time factor of one cycle, the `simulate-cycle` command, the batch modes.

    python scripts/20_bench_simulation.py [--candidates 240] [--repeats 3] [--ga-generations 5] [--skip-cycles]
        [--intervals 0.01 0.02 0.03 0.04 0.05] [--convergence-candidates 240]

Prints:
- candidate cycles per second of `BatchSimulator(mode="inverse")` (Pinocchio; its default worker
  processes, one per usable CPU, and for comparison one process on 2 OpenMP threads) on `--candidates`
  perturbed paper-energy cycles (10 points, N(0, 0.05 rad), 10 ms grid), beside a bare Python loop
  calling `mj_inverse` once per sample of the same references (`Plant.inverse_dynamics`, references
  sampled beforehand, not timed), and the ratio; then the batch path's parts by CPU time in one
  process: ruckig planning, sampling, dynamics on 1 and 2 threads, energy reductions;
- the simulated-energy GA's generations per second (`optimize-cycle --objective energy --energy-model
  simulated`, 240 cycles per generation, the survivors memoised);
- for the four paper cycles (Tables 3, 5, 7, 9, clipped into range) simulated seconds per wall second
  at 1 ms: the MuJoCo forward run alone (`mujoco.rollout`) and the whole `simulate_cycle` (ruckig,
  inverse dynamics, forward run, bookkeeping, trace); the wall time of the `simulate-cycle` command in
  a fresh process (MCAP included) [skipped with --skip-cycles];
- candidate cycles per second of each batch mode ("inverse", "forward" at 2 ms and 1 ms) on perturbed
  paper cycles, and how far each agrees with the 1 ms forward simulation's energy drawn;
- per energy grid interval of the inverse path (`--intervals`): candidates per second and the worst
  error of the energy drawn against the reference integral (1 ms grid), the 1 ms forward simulation and
  the forward simulation's limit (Richardson over 1 and 0.5 ms, `--convergence-candidates` cycles);
- a summary of the headline figures.
Best of `--repeats` runs; other processes on the machine slow every wall-clock figure down (the load
average is printed), the CPU-time figures (this process and its worker processes) are what the
simulation itself costs.
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from gaik_sim.jobs.settings import RunSettings, build_search
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.motion.jerk_limited import plan_cycle, plan_cycles
from gaik_sim.sim.batch import BatchSimulator
from gaik_sim.sim.cycle import simulate_cycle
from gaik_sim.sim.plant import FEEDFORWARD_INTERVAL_S, Plant
from gaik_sim.solution import load_solution

PAPER = ("time", "angle", "energy", "combined")


def paper_cycles(robot) -> tuple[np.ndarray, np.ndarray]:
    """The four paper cycles, (4, 10, 6) [rad], and their points (10, 3) [m]."""
    sols = [load_solution(MODELS_DIR / "solutions" / f"paper-{k}.json", robot) for k in PAPER]
    return np.stack([s.joints_clipped(robot) for s in sols]), sols[0].points_m


def best_of(fn, repeats: int, cpu: bool = False) -> float:
    """Smallest wall time [s] of `repeats` calls (or CPU time of this process, which other jobs on the
    machine do not inflate)."""
    clock = time.process_time if cpu else time.perf_counter
    best = np.inf
    for _ in range(repeats):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def cpu_time_s() -> float:
    """CPU time [s] of this process (all its threads) and of its live child processes (the batch workers;
    Linux /proc)."""
    total = time.process_time()
    for child in multiprocessing.active_children():
        try:
            with open(f"/proc/{child.pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:  # exited meanwhile
            continue
        total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime
    return total


def best_of_both(fn, repeats: int) -> tuple[float, float]:
    """Smallest wall time and smallest CPU time (`cpu_time_s`) [s] of `repeats` calls."""
    wall = cpu = np.inf
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), cpu_time_s()
        fn()
        wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, cpu_time_s() - c0)
    return wall, cpu


def perturbed(
    robot, cycles: np.ndarray, n: int, seed: int = 1, sigma_rad: float = 0.05
) -> np.ndarray:
    """(n, N, 6) [rad]: cycles drawn from `cycles` (K, N, 6) plus N(0, sigma) noise, inside the joint ranges."""
    rng = np.random.default_rng(seed)
    return np.clip(
        cycles[rng.integers(0, len(cycles), n)] + rng.normal(0, sigma_rad, (n,) + cycles.shape[1:]),
        robot.lower_rad,
        robot.upper_rad,
    )


def inverse_speed(robot, candidates: np.ndarray, repeats: int, loop_candidates: int = 48) -> dict:
    """Candidates per second of the batch inverse path and of a per-sample mj_inverse loop on the same
    references (its first `loop_candidates`), wall and CPU, their ratio, and the batch path's parts in
    CPU milliseconds per candidate."""
    P = len(candidates)
    with BatchSimulator(robot, threads=2) as workers:
        workers.start_workers()
        workers.evaluate(candidates)  # the workers' simulators built, their compiled kernels loaded
        wall, cpu = best_of_both(lambda: workers.evaluate(candidates), repeats)
    batch = BatchSimulator(robot, threads=2, processes=1)
    batch.evaluate(candidates[:2])
    one_wall, one_cpu = best_of_both(lambda: batch.evaluate(candidates), repeats)
    motions = plan_cycles(robot, candidates)
    cand, t, _ = motions.grid(FEEDFORWARD_INTERVAL_S, np.arange(P))
    q, qd, qdd, _ = motions.sample(cand, t)
    n_loop = min(P, loop_candidates)
    m = int(np.searchsorted(cand, n_loop))
    plant = Plant(robot, 0.002, True)
    loop_wall, loop_cpu = best_of_both(
        lambda: plant.inverse_dynamics(q[:m], qd[:m], qdd[:m]), repeats
    )
    ref = batch.reference_samples(candidates)
    dyn = {
        th: best_of_both(
            lambda th=th: BatchSimulator(robot, threads=th).dynamics.torque(q, qd, qdd), repeats
        )
        for th in (1, 2)
    }
    ms = 1e3 / P
    return {
        "candidates": P,
        "samples": len(t),
        "processes": workers.processes,
        "batch_per_s": P / wall,
        "batch_cpu_ms": cpu * ms,
        "one_process_per_s": P / one_wall,
        "one_process_cpu_ms": one_cpu * ms,
        "loop_per_s": n_loop / loop_wall,
        "loop_cpu_ms": 1e3 * loop_cpu / n_loop,
        "ratio": (P / wall) / (n_loop / loop_wall),
        "ratio_cpu": (1e3 * loop_cpu / n_loop) / (cpu * ms),
        "mj_inverse_us": 1e6 * loop_wall / m,
        "pinocchio_us": {th: 1e6 * dyn[th][0] / len(t) for th in dyn},
        "parts_cpu_ms": {
            "plan (ruckig)": best_of_both(lambda: plan_cycles(robot, candidates), repeats)[1] * ms,
            "sample": best_of_both(lambda: motions.sample(cand, t), repeats)[1] * ms,
            "dynamics, 1 thread": dyn[1][1] * ms,
            "dynamics, 2 threads": dyn[2][1] * ms,
            "reductions": best_of_both(lambda: batch._reduce(ref), repeats)[1] * ms,
        },
    }


def ga_speed(robot, points: np.ndarray, generations: int) -> dict:
    """Generations per second of the simulated-energy GA (paper formulation), after its first generation."""
    _, search = build_search(
        robot,
        points,
        RunSettings(objective="energy", formulation="paper", energy_model="simulated", seed=0),
    )
    with BatchSimulator(robot) as batch:
        batch.start_workers()  # this process's workers, which the GA's simulators share
        search.step()
        t0, c0 = time.perf_counter(), cpu_time_s()
        for _ in range(generations):
            search.step()
        wall, cpu = time.perf_counter() - t0, cpu_time_s() - c0
    return {
        "generations": generations,
        "per_s": generations / wall,
        "cpu_s_per_generation": cpu / generations,
    }


def realtime_factors(robot, q: np.ndarray, points: np.ndarray, repeats: int) -> list[dict]:
    """Per cycle: motion time [s], rollout-only and whole simulate_cycle real-time factors at 1 ms."""
    out = []
    plant = Plant(robot, 0.001, True)
    for name, cycle in zip(PAPER, q, strict=False):
        motion = plan_cycle(robot, cycle)
        nstep = plant.n_steps(motion.duration_s)
        ctrl = plant.controls(motion, nstep)[0][None]
        initial = plant.initial_state(cycle[0])[None]
        physics = best_of(lambda initial=initial, ctrl=ctrl: plant.run(initial, ctrl), repeats)
        whole = best_of(lambda cycle=cycle: simulate_cycle(robot, cycle, points), repeats)
        whole_cpu = best_of(
            lambda cycle=cycle: simulate_cycle(robot, cycle, points), repeats, cpu=True
        )
        out.append(
            {
                "cycle": name,
                "motion_s": motion.duration_s,
                "rollout_x": motion.duration_s / physics,
                "simulate_cycle_x": motion.duration_s / whole,
                "simulate_cycle_s": whole,
                "simulate_cycle_cpu_x": motion.duration_s / whole_cpu,
            }
        )
    return out


def command_wall_s(repeats: int) -> float:
    """Wall time [s] of `simulate-cycle --solution models/solutions/paper-energy.json` in a new process."""
    solution = MODELS_DIR / "solutions" / "paper-energy.json"
    with tempfile.TemporaryDirectory() as tmp:
        runs = itertools.count(1)

        def once():
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "gaik_sim.cli.simulate",
                    "--solution",
                    str(solution),
                    "--out",
                    os.path.join(tmp, f"run{next(runs)}"),
                ],
                check=True,
                stdout=subprocess.DEVNULL,
            )

        return best_of(once, repeats)


def batch_figures(
    robot, q: np.ndarray, points: np.ndarray, n_candidates: int, repeats: int, seed: int = 1
) -> list[dict]:
    """Candidates per second of each batch mode, and the largest relative difference of its energy drawn
    from the 1 ms forward simulation over the four paper cycles."""
    candidates = perturbed(robot, q, n_candidates, seed)
    reference = np.array(
        [
            simulate_cycle(robot, c, points).summary["totals"]["simulated"]["energy_drawn_Ws"]
            for c in q
        ]
    )
    out = []
    for mode, dt in (("inverse", 0.002), ("forward", 0.002), ("forward", 0.001)):
        with BatchSimulator(robot, mode=mode, timestep_s=dt, threads=2) as batch:
            batch.start_workers()  # inverse mode's worker processes (used for at least PARALLEL_MIN candidates)
            batch.evaluate(candidates)
            wall, cpu = best_of_both(lambda: batch.evaluate(candidates), repeats)
            energy = batch.evaluate(q)["energy_drawn_Ws"]
        out.append(
            {
                "mode": mode,
                "timestep_s": dt,
                "candidates_per_s": n_candidates / wall,
                "cpu_ms": 1e3 * cpu / n_candidates,
                "max_rel_diff_vs_1ms": float(np.max(np.abs(energy / reference - 1))),
            }
        )
    return out


def energy_grids(
    robot, candidates: np.ndarray, intervals, repeats: int, forward_candidates: int
) -> dict:
    """Per energy grid interval [s] of the inverse batch path: candidates per second on the worker
    processes (wall) and CPU ms each, and its worst relative error in energy drawn over `candidates`
    against the reference integral (the 1 ms grid, itself within 1e-6 of a 0.2 ms one), and over the first
    `forward_candidates` against the 1 ms forward simulation and against the forward simulation's limit
    (Richardson: 2 E(0.5 ms) - E(1 ms), the forward run's error being first order in its step)."""
    P = len(candidates)
    exact = BatchSimulator(robot, processes=1, energy_interval_s=0.001).evaluate(candidates)
    ok = exact["ok"]
    k = min(P, forward_candidates)
    fwd = {
        dt: BatchSimulator(robot, mode="forward", timestep_s=dt, threads=2).evaluate(
            candidates[:k]
        )["energy_drawn_Ws"]
        for dt in (0.001, 0.0005)
    }
    limit = 2 * fwd[0.0005] - fwd[0.001]
    rows = []
    for h in intervals:
        with BatchSimulator(robot, threads=2, energy_interval_s=h) as batch:
            batch.start_workers()
            batch.evaluate(candidates)
            wall, cpu = best_of_both(lambda batch=batch: batch.evaluate(candidates), repeats)
            drawn = batch.evaluate(candidates)["energy_drawn_Ws"]
        rows.append(
            {
                "interval_s": h,
                "per_s": P / wall,
                "cpu_ms": 1e3 * cpu / P,
                "vs_reference": float(np.max(np.abs(drawn[ok] / exact["energy_drawn_Ws"][ok] - 1))),
                "vs_forward_1ms": float(np.max(np.abs(drawn[:k] / fwd[0.001] - 1))),
                "vs_forward_limit": float(np.max(np.abs(drawn[:k] / limit - 1))),
            }
        )
    return {
        "candidates": P,
        "forward_candidates": k,
        "reference_vs_forward_1ms": float(
            np.max(np.abs(exact["energy_drawn_Ws"][:k] / fwd[0.001] - 1))
        ),
        "reference_vs_forward_limit": float(
            np.max(np.abs(exact["energy_drawn_Ws"][:k] / limit - 1))
        ),
        "rows": rows,
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--candidates", type=int, default=240)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--ga-generations", type=int, default=5)
    p.add_argument(
        "--forward-candidates", type=int, default=32, help="candidates of the batch modes table"
    )
    p.add_argument(
        "--intervals",
        type=float,
        nargs="+",
        default=[0.01, 0.02, 0.03, 0.04, 0.05],
        help="energy grid intervals [s] of the grid table",
    )
    p.add_argument(
        "--convergence-candidates",
        type=int,
        default=240,
        help="candidates simulated forward at 1 and 0.5 ms for the grid table",
    )
    p.add_argument(
        "--skip-cycles",
        action="store_true",
        help="skip the per-cycle real-time factors and the command",
    )
    args = p.parse_args(argv)
    robot = load_robot()
    q, points = paper_cycles(robot)
    load_start = os.getloadavg()[0]
    print(f"cores: {os.cpu_count()}, load average: {load_start:.2f}")
    r = inverse_speed(robot, perturbed(robot, q[2:3], args.candidates), args.repeats)
    print(
        f"inverse dynamics, {r['candidates']} perturbed paper-energy cycles ({r['samples']:,} samples at 10 ms):"
    )
    print(
        f"  batch path ({r['processes']} worker processes): {r['batch_per_s']:8.1f} candidates/s wall, "
        f"{r['batch_cpu_ms']:.3f} ms CPU each"
    )
    print(
        f"  batch path in one process:      {r['one_process_per_s']:8.1f} candidates/s wall, "
        f"{r['one_process_cpu_ms']:.3f} ms CPU each (Pinocchio on 2 OpenMP threads)"
    )
    print(
        f"  per-sample mj_inverse loop:     {r['loop_per_s']:8.1f} candidates/s wall, "
        f"{r['loop_cpu_ms']:.3f} ms CPU each ({r['mj_inverse_us']:.2f} us per call)"
    )
    print(
        f"  ratio: {r['ratio']:.1f} x by wall time, {r['ratio_cpu']:.1f} x by CPU time; Pinocchio "
        f"{r['pinocchio_us'][1]:.2f} us per sample on 1 thread, {r['pinocchio_us'][2]:.2f} on 2 (wall)"
    )
    print(
        "  parts of the batch path [ms CPU per candidate]: "
        + ", ".join(f"{k} {v:.3f}" for k, v in r["parts_cpu_ms"].items())
    )
    load = os.getloadavg()[0]
    g = ga_speed(robot, points, args.ga_generations)
    print(
        f"simulated-energy GA (240 per generation): {g['per_s']:.2f} generations/s wall, "
        f"{g['cpu_s_per_generation']:.3f} s CPU per generation; load average {load:.2f}"
    )
    if not args.skip_cycles:
        print(
            f"{'cycle':<10} {'motion [s]':>10} {'rollout [x RT]':>15} {'simulate_cycle [x RT]':>22} {'[ms]':>7} "
            f"{'by CPU time [x RT]':>19}"
        )
        for r in realtime_factors(robot, q, points, args.repeats):
            print(
                f"{r['cycle']:<10} {r['motion_s']:>10.2f} {r['rollout_x']:>15.0f} {r['simulate_cycle_x']:>22.0f} "
                f"{1000 * r['simulate_cycle_s']:>7.1f} {r['simulate_cycle_cpu_x']:>19.0f}"
            )
        print(
            f"simulate-cycle --solution models/solutions/paper-energy.json: {command_wall_s(args.repeats):.2f} s wall "
            f"(new process, MCAP included)"
        )
    print(
        f"{'batch mode':<10} {'timestep [s]':>12} {'candidates/s':>13} {'ms CPU each':>12} "
        f"{'energy vs 1 ms forward':>23}"
    )
    modes = batch_figures(robot, q, points, args.forward_candidates, args.repeats)
    for m in modes:
        print(
            f"{m['mode']:<10} {m['timestep_s']:>12.3f} {m['candidates_per_s']:>13.1f} {m['cpu_ms']:>12.2f} "
            f"{100 * m['max_rel_diff_vs_1ms']:>22.3f}%"
        )
    grids = energy_grids(
        robot,
        perturbed(robot, q[2:3], args.candidates),
        args.intervals,
        args.repeats,
        args.convergence_candidates,
    )
    print(
        f"energy grid of the inverse path, {grids['candidates']} perturbed paper-energy cycles; worst error of "
        f"the energy drawn against the reference integral (1 ms grid) and, over {grids['forward_candidates']}, "
        "against the 1 ms forward simulation and its limit (2 E(0.5 ms) - E(1 ms)):"
    )
    print(
        f"  the reference integral itself: {100 * grids['reference_vs_forward_1ms']:.3f} % from the 1 ms forward "
        f"run, {100 * grids['reference_vs_forward_limit']:.4f} % from its limit"
    )
    print(
        f"  {'interval [s]':>12} {'candidates/s':>13} {'ms CPU each':>12} {'vs reference':>13} "
        f"{'vs 1 ms forward':>16} {'vs forward limit':>17}"
    )
    for row in grids["rows"]:
        print(
            f"  {row['interval_s']:>12.3f} {row['per_s']:>13.1f} {row['cpu_ms']:>12.3f} "
            f"{100 * row['vs_reference']:>12.4f}% {100 * row['vs_forward_1ms']:>15.3f}% "
            f"{100 * row['vs_forward_limit']:>16.4f}%"
        )
    forward = next(m for m in modes if m["mode"] == "forward")
    print(
        f"summary (load average {load_start:.2f} at the start, {os.getloadavg()[0]:.2f} at the end; CPU time counts "
        f"the worker processes):"
    )
    print(
        f"  inverse batch path:          {r['batch_per_s']:8.1f} candidates/s wall, {r['batch_cpu_ms']:.3f} ms CPU each"
    )
    print(
        f"  per-sample mj_inverse loop:  {r['loop_per_s']:8.1f} candidates/s wall, {r['loop_cpu_ms']:.3f} ms CPU each"
    )
    print(
        f"  ratio:                       {r['ratio']:8.1f} x by wall time (target: >= 12 x), "
        f"{r['ratio_cpu']:.1f} x by CPU time"
    )
    for row in grids["rows"]:
        print(
            f"  inverse, {1e3 * row['interval_s']:g} ms energy grid:  {row['per_s']:8.1f} candidates/s wall "
            f"({row['per_s'] / r['loop_per_s']:.1f} x the loop), {100 * row['vs_forward_limit']:.3f} % from the "
            "forward limit"
        )
    print(
        f"  forward mode (2 ms):         {forward['candidates_per_s']:8.1f} candidates/s wall, "
        f"{forward['cpu_ms']:.2f} ms CPU each"
    )
    print(
        f"  simulated-energy GA:         {g['per_s']:8.2f} generations/s wall, "
        f"{g['cpu_s_per_generation']:.3f} s CPU each"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
