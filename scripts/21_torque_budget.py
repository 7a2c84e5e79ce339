"""Torque budget of the paper's cycles: how much of each joint's torque limit the motions need.

    python scripts/21_torque_budget.py [--robot models/irb6400fhd.toml]

For the four paper cycles (clipped into range), with and without the balancing unit: the ruckig cycle
time and, per joint, the peak inverse-dynamics torque along the reference and the peak static
(gravity and spring only) torque along the same path, both as a fraction of the torque limit. This is
the check behind the data file's revised assumptions (accelerations, axis-2 peak factor, upper-arm
centre of mass, balancing preload): run it with `--robot` on a modified copy to see the alternatives.
Last line: the servo's stiffest rate, behind simulate.MAX_TIMESTEP_S.
"""

from __future__ import annotations

import argparse
import sys

import mujoco
import numpy as np

from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.motion.jerk_limited import plan_cycle
from gaik_sim.sim.plant import FEEDFORWARD_INTERVAL_S, Plant
from gaik_sim.solution import load_solution

PAPER = ("time", "angle", "energy", "combined")


def torque_budget(robot, balancing: bool) -> list[dict]:
    """Per paper cycle: ruckig time [s], peak dynamic and static torque / limit per joint."""
    plant = Plant(robot, 0.001, balancing)
    rows = []
    for name in PAPER:
        q = load_solution(MODELS_DIR / "solutions" / f"paper-{name}.json", robot).joints_clipped(
            robot
        )
        motion = plan_cycle(robot, q)
        t, qs, qd, tau = plant.reference_dynamics(motion, motion.duration_s)
        static = plant.inverse_dynamics(qs, np.zeros_like(qd), np.zeros_like(qd))
        rows.append(
            {
                "cycle": name,
                "balancing": balancing,
                "ruckig_s": motion.duration_s,
                "dynamic_ratio": np.abs(tau).max(axis=0) / plant.limit_Nm,
                "static_ratio": np.abs(static).max(axis=0) / plant.limit_Nm,
            }
        )
    return rows


def servo_stiffest_rate(robot, step_s: float = 0.05) -> float:
    """Largest eigenvalue [1/s] of M(q)^-1 Kv (servo damping over joint inertia) along the paper cycles:
    the explicit (Euler) servo is stable for timestep * this < 2."""
    plant = Plant(robot, 0.001, True)
    model, data = plant.model, mujoco.MjData(plant.model)
    kv = np.diag(-model.actuator_biasprm[len(robot.joints) :, 2])
    M = np.zeros((model.nv, model.nv))
    worst = 0.0
    for name in PAPER:
        q = load_solution(MODELS_DIR / "solutions" / f"paper-{name}.json", robot).joints_clipped(
            robot
        )
        motion = plan_cycle(robot, q)
        for qk in motion.sample(np.arange(0.0, motion.duration_s, step_s))[0]:
            data.qpos[:] = qk
            mujoco.mj_forward(model, data)
            mujoco.mj_fullM(model, data, M)
            worst = max(worst, float(np.abs(np.linalg.eigvals(np.linalg.solve(M, kv))).max()))
    return worst


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--robot", default=None, help="robot data file (default: models/irb6400fhd.toml)"
    )
    args = p.parse_args(argv)
    robot = load_robot(args.robot)
    names = " ".join(f"{n:>7}" for n in robot.joint_names)
    print(
        "peak |torque| / limit along the ruckig reference "
        f"(inverse dynamics every {FEEDFORWARD_INTERVAL_S * 1000:g} ms)"
    )
    print(f"{'cycle':<9} {'balancing':<9} {'ruckig [s]':>10}  {'':<7} {names}")
    for balancing in (True, False):
        for r in torque_budget(robot, balancing):
            for kind in ("dynamic", "static"):
                ratios = " ".join(f"{x:>7.2f}" for x in r[f"{kind}_ratio"])
                lead = (
                    f"{r['cycle']:<9} {'on' if balancing else 'off':<9} {r['ruckig_s']:>10.2f}"
                    if kind == "dynamic"
                    else " " * 30
                )
                print(f"{lead}  {kind:<7} {ratios}")
    rate = servo_stiffest_rate(robot)
    print(
        f"servo: largest eigenvalue of M^-1 Kv along the cycles {rate:.0f} 1/s "
        f"-> Euler stable below {2000 / rate:.1f} ms"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
