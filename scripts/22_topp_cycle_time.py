"""The cycle time the arm can really achieve: torque-limited time-optimal motions beside ruckig and eq. (5).

    python scripts/22_topp_cycle_time.py [--repeats 7] [--forward] [--grids 50,100,200]
        [--ranking N] [--batch N]

1. Planning speed: wall and CPU time (time.process_time) to plan the paper's energy cycle (10 segments)
   under the torque limits (`motion.torque_limited.plan_topp`, default grid), split into the inverse dynamics that give
   the path coefficients and the rest (the sweep, or the LP with solver "lp": old = milp beside new = sweep); the best
   of `--repeats` (target <= 50 ms).
2. Per cycle (the paper's four and every committed gaik-*.json): eq. (5)'s T, the ruckig time and its
   peak inverse-dynamics torque / limit, the torque-limited time, and the share of the torque-limited
   time each kind of limit (torque, velocity) and each joint sets.
3. Grid: the torque-limited time of the paper's energy cycle on finer grids (the discretisation bias).
4. With --forward: the MuJoCo forward run of each cycle following ruckig and the torque-limited motion:
   peak torque / limit, steps with a joint at its limit, largest tracking error, energy drawn.
5. With --ranking N: does eq. (5) (or ruckig's time) rank cycles as the torque-limited time does
   (`report.time_study`, the energy report's time ranking study)? N random feasible cycles (every
   reachable point reached exactly, wrists uniform, the energy report's generator; P9, out of
   reach, as in gaik-time.json) and N near gaik-time.json (wrists +-0.5 rad): Spearman's rho with
   a 95 % bootstrap interval, the fraction of pairs ordered the wrong way, and where each model's
   fastest cycle ranks by the torque-limited time.
6. With --batch N: the cost per cycle of `motion.torque_limited.plan_topp_durations` (the report's
   candidates) on N random feasible cycles, 1, 10 and 50 cycles per call, with Pinocchio's inverse
   dynamics and with mj_inverse: old = milp (solver "lp") beside new = the sweep, and the largest
   difference of their cycle times.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from gaik_sim.criteria.paper import evaluate_cycle
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.motion.jerk_limited import plan_cycle
from gaik_sim.motion.torque_limited import GRID_INTERVALS, plan_topp, plan_topp_durations
from gaik_sim.sim.batch import BatchSimulator
from gaik_sim.sim.cycle import simulate_cycle
from gaik_sim.sim.plant import Plant
from gaik_sim.solution import load_solution

SOLUTIONS = MODELS_DIR / "solutions"
PAPER = ("time", "angle", "energy", "combined")


def cycles() -> list:
    """(name, path) of the paper's four cycles and every committed gaik-*.json."""
    return [(f"paper-{n}", SOLUTIONS / f"paper-{n}.json") for n in PAPER] + [
        (p.stem, p) for p in sorted(SOLUTIONS.glob("gaik-*.json"))
    ]


def planning_time(robot, plant, q, repeats: int, solver: str = "sweep") -> dict:
    """Best wall and CPU time [s] of plan_topp with `solver` over `repeats`, and the part spent in inverse
    dynamics."""
    spent = {"wall": 0.0, "cpu": 0.0}
    inverse = plant.inverse_dynamics

    def timed(*args):
        w, c = time.perf_counter(), time.process_time()
        out = inverse(*args)
        spent["wall"] += time.perf_counter() - w
        spent["cpu"] += time.process_time() - c
        return out

    plant.inverse_dynamics = timed
    best = None
    try:
        for _ in range(repeats):
            spent.update(wall=0.0, cpu=0.0)
            w, c = time.perf_counter(), time.process_time()
            plan_topp(plant, q, solver=solver)
            run = {
                "wall_s": time.perf_counter() - w,
                "cpu_s": time.process_time() - c,
                "id_wall_s": spent["wall"],
                "id_cpu_s": spent["cpu"],
            }
            if best is None or run["cpu_s"] < best["cpu_s"]:
                best = run
    finally:
        del plant.inverse_dynamics
    return best


def limit_shares(motion, names) -> tuple[dict, dict]:
    """Share of the motion time each limit kind and each joint sets."""
    kind, joint = {"torque": 0.0, "velocity": 0.0}, dict.fromkeys(names, 0.0)
    for p in motion.phases:
        kind[p.limit] += p.end_s - p.start_s
        joint[p.joint] += p.end_s - p.start_s
    total = motion.duration_s
    return {k: v / total for k, v in kind.items()}, {k: v / total for k, v in joint.items()}


def cycle_row(robot, plant, name, path) -> dict:
    sol = load_solution(path, robot)
    q = sol.joints_clipped(robot)
    ruckig = plan_cycle(robot, q)
    _, _, _, tau = plant.reference_dynamics(ruckig, ruckig.duration_s)
    topp = plan_topp(plant, q)
    kind, joint = limit_shares(topp, robot.joint_names)
    return {
        "name": name,
        "T_eq5_s": float(evaluate_cycle(robot, q, sol.points_m).T_s),
        "ruckig_s": ruckig.duration_s,
        "ruckig_peak": float((np.abs(tau) / plant.limit_Nm).max()),
        "topp_s": topp.duration_s,
        "torque_share": kind["torque"],
        "joint_share": joint,
    }


def forward_row(robot, path) -> dict:
    """Per motion: peak torque / limit, saturated fraction, largest tracking error [rad], energy drawn [W*s]."""
    sol = load_solution(path, robot)
    out = {}
    for motion in ("ruckig", "topp"):
        s = simulate_cycle(robot, sol.joints_clipped(robot), sol.points_m, motion=motion).summary[
            "totals"
        ]["simulated"]
        out[motion] = (
            s["peak_torque_ratio"],
            s["saturated_fraction"],
            s["tracking_error_max_rad"],
            s["energy_drawn_Ws"],
        )
    return out


def ranking(robot, points_m, around_rad, n: int, seed: int, resamples: int = 1000) -> dict:
    """`report.time_study` over n random feasible cycles ("random") and n near `around_rad` ("near"): eq. (5),
    ruckig and torque-limited times [s] per group and the rank agreement of eq. (5) and of ruckig with the
    torque-limited time (`resamples` bootstrap resamples for rho's interval)."""
    from gaik_sim.report import NEAR_SPREAD_RAD, random_feasible_cycles, time_study

    rng = np.random.default_rng(seed)
    # A point out of reach (P9) keeps around_rad's configuration (gaik-time: the nearest reachable one).
    groups = {
        "random": random_feasible_cycles(robot, points_m, n, rng, fallback_rad=around_rad),
        "near": random_feasible_cycles(
            robot, points_m, n, rng, around_rad=around_rad, spread_rad=NEAR_SPREAD_RAD
        ),
    }
    return time_study(robot, points_m, groups, BatchSimulator(robot), rng, resamples=resamples)


def batch_planning(robot, points_m, n: int, seed: int, per_lp=(1, 10)) -> list[dict]:
    """Wall and CPU time [s] per cycle of `motion.torque_limited.plan_topp_durations` on n random
    feasible cycles, `per_lp` cycles per call, with Pinocchio's batched inverse dynamics (the
    report's candidates) and with mj_inverse: the sweep (wall_s, cpu_s) and the LP (lp_wall_s,
    lp_cpu_s), and the largest difference of their cycle times [s]."""
    from gaik_sim.kinematics.inverse import nearest_reachable
    from gaik_sim.report import random_feasible_cycles

    nearest, _, _ = nearest_reachable(robot, points_m, seeds=48, rng=0)
    cand = random_feasible_cycles(
        robot, points_m, n, np.random.default_rng(seed), fallback_rad=nearest
    )
    batch = BatchSimulator(robot)
    limits = {
        "velocity_rad_s": robot.velocity_rad_s,
        "torque_limit_Nm": batch.plant.limit_Nm,
        "damping_Nms_per_rad": batch.plant.model.dof_damping,
    }
    rows = []
    for name, dynamics in (
        ("pinocchio", batch.dynamics.torque),
        ("mj_inverse", batch.plant.inverse_dynamics),
    ):
        for per in per_lp:
            row, out = {"dynamics": name, "per_lp": per}, {}
            for solver, key in (("lp", "lp_"), ("sweep", "")):
                w, c = time.perf_counter(), time.process_time()
                out[solver] = plan_topp_durations(
                    cand, inverse_dynamics=dynamics, per_lp=per, solver=solver, **limits
                )
                row[f"{key}wall_s"] = (time.perf_counter() - w) / n
                row[f"{key}cpu_s"] = (time.process_time() - c) / n
            same = np.array_equal(np.isnan(out["lp"]), np.isnan(out["sweep"]))
            row["max_diff_s"] = (
                float(np.nanmax(np.abs(out["sweep"] - out["lp"]))) if same else np.inf
            )
            row["max_rel_diff"] = float(np.nanmax(np.abs(out["sweep"] / out["lp"] - 1)))
            rows.append(row)
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=7, help="planning-time repeats (best is printed)")
    p.add_argument(
        "--forward",
        action="store_true",
        help="also run the forward simulations (about 2 s per cycle)",
    )
    p.add_argument("--grids", default="50,100,200", help="pieces per segment for the grid study")
    p.add_argument(
        "--ranking",
        type=int,
        default=0,
        metavar="N",
        help="also the ranking study on N + N candidates",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the ranking study's candidates")
    p.add_argument(
        "--batch",
        type=int,
        default=0,
        metavar="N",
        help="also time plan_topp_durations on N random cycles",
    )
    args = p.parse_args(argv)
    robot = load_robot()
    plant = Plant(robot, 0.001, True)
    q_energy = load_solution(SOLUTIONS / "paper-energy.json", robot).joints_clipped(robot)

    print(
        f"planning the paper energy cycle (10 segments, {GRID_INTERVALS} pieces each), best of {args.repeats} "
        "(target <= 50 ms):"
    )
    for solver, label in (("lp", "old = milp"), ("sweep", "new = sweep")):
        t = planning_time(robot, plant, q_energy, max(1, args.repeats), solver)
        print(
            f"  {label:<12} {t['wall_s'] * 1e3:5.1f} ms wall, {t['cpu_s'] * 1e3:5.1f} ms CPU; "
            f"inverse dynamics {t['id_cpu_s'] * 1e3:.1f} ms CPU, "
            f"{solver} and the rest {(t['cpu_s'] - t['id_cpu_s']) * 1e3:.1f} ms CPU"
        )

    names = robot.joint_names
    print(
        f"\n{'cycle':<22} {'eq.(5) [s]':>10} {'ruckig [s]':>10} {'ruckig peak':>11} {'topp [s]':>9} "
        f"{'/ruckig':>7} {'/eq.(5)':>7} {'torque-ltd':>10}  time share set by joint ({', '.join(names)})"
    )
    for name, path in cycles():
        r = cycle_row(robot, plant, name, path)
        share = " ".join(f"{r['joint_share'][n]:.2f}" for n in names)
        print(
            f"{name:<22} {r['T_eq5_s']:>10.3f} {r['ruckig_s']:>10.3f} {r['ruckig_peak']:>11.3f} {r['topp_s']:>9.3f} "
            f"{r['topp_s'] / r['ruckig_s']:>7.3f} {r['topp_s'] / r['T_eq5_s']:>7.3f} "
            f"{r['torque_share']:>10.2f}  {share}"
        )

    grids = [int(g) for g in args.grids.split(",") if g]
    times = [plan_topp(plant, q_energy, intervals=k).duration_s for k in grids]
    print(
        "\npaper energy cycle, torque-limited time by pieces per segment: "
        + ", ".join(f"{k}: {t:.4f} s" for k, t in zip(grids, times, strict=False))
    )

    if args.forward:
        head = "peak/lim  saturated  tracking [rad]  drawn [W*s]"
        print(f"\nforward run (1 ms)     ruckig: {head}   topp: {head}")
        for name, path in cycles():
            f = forward_row(robot, path)
            cols = "   ".join(
                f"{pk:>16.3f} {100 * sat:>8.1f} % {tr:>14.2e} {e:>12.0f}"
                for pk, sat, tr, e in (f["ruckig"], f["topp"])
            )
            print(f"{name:<22} {cols}")

    if args.batch > 0:
        print(
            f"\nplan_topp_durations on {args.batch} random feasible cycles, per cycle "
            f"(load {os.getloadavg()[0]:.1f}):"
        )
        points = load_solution(SOLUTIONS / "paper-energy.json", robot).points_m
        for r in batch_planning(robot, points, args.batch, args.seed, per_lp=(1, 10, 50)):
            print(
                f"  {r['dynamics']:<10} {r['per_lp']:>2} per call: old = milp {r['lp_wall_s'] * 1e3:6.2f} ms wall "
                f"{r['lp_cpu_s'] * 1e3:6.2f} ms CPU, new = sweep {r['wall_s'] * 1e3:6.2f} ms wall "
                f"{r['cpu_s'] * 1e3:6.2f} ms CPU; largest difference {r['max_diff_s']:.1e} s "
                f"({r['max_rel_diff']:.1e} relative)"
            )

    if args.ranking > 0:
        best = load_solution(SOLUTIONS / "gaik-time.json", robot)
        w, c = time.perf_counter(), time.process_time()
        study = ranking(robot, best.points_m, best.joints_clipped(robot), args.ranking, args.seed)
        print(
            f"\nranking against the torque-limited time ({args.ranking} candidates per group, seed {args.seed}; "
            f"{time.perf_counter() - w:.1f} s wall, {time.process_time() - c:.1f} s CPU):"
        )
        for label, g in study["groups"].items():
            topp = np.array(g["topp_s"])
            print(
                f"{label:<7} n={len(topp)} (failed {g['failed']}); "
                f"torque-limited {topp.min():.3f} to {topp.max():.3f} s"
            )
            for model, ra in study["per_group"][label].items():
                lo, hi = ra["spearman_interval_95"]
                print(
                    f"  {model:<7} rho={ra['spearman_rho']:.2f} [{lo:.2f}, {hi:.2f}], "
                    f"{100 * ra['discordant_pair_fraction']:.0f} % of pairs "
                    f"misordered; its fastest ranks {ra['analytic_best_sim_rank']} of {len(topp)} "
                    f"(+{100 * ra['excess_over_sim_best']:.1f} % over the fastest)"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
