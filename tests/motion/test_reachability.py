"""The reachability sweep gives the LP's profile (`motion.reachability`): on every committed cycle, random
feasible cycles of all four shipped arms (rows whose signs agree included) and small chains built to break the
sweep's pointwise maximum, the sweep's profile equals HiGHS's optimum and satisfies every row."""

import numpy as np
import pytest

from gaik_sim.errors import MotionError
from gaik_sim.kinematics.inverse import nearest_reachable
from gaik_sim.model.points import load_points, points_path_for
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.motion.reachability import largest_profile
from gaik_sim.motion.torque_limited import (
    GRID_INTERVALS,
    path_coefficients,
    plan_topp_cycle,
    plan_topp_durations,
    speed_rows,
)
from gaik_sim.report import random_feasible_cycles
from gaik_sim.sim.batch import BatchSimulator
from gaik_sim.sim.plant import Plant
from gaik_sim.solution import load_solution

ROBOTS = ("irb6400fhd", "fanuc-r2000ic-165f", "ur10e", "irb2400-10")
SOLUTIONS = sorted((MODELS_DIR / "solutions").glob("*.json"))
DURATION_RTOL = 1e-9  # sweep against LP, per segment and per cycle
ROW_ATOL = 1e-12  # rows are torques over their limit


def _segment_check(q, dynamics, vmax, tmax, damping) -> dict:
    """Sweep against LP on every moving segment of the cycles q (P, N, n) [rad] whose poses the drives hold:
    the largest relative difference of their durations, of y, and the sweep's largest row violation."""
    n = q.shape[2]
    dq = (np.roll(q, -1, axis=1) - q).reshape(-1, n)
    moving = np.abs(dq).max(axis=1) > 1e-9
    q0, dq = q.reshape(-1, n)[moving], dq[moving]
    s = np.linspace(0.0, 1.0, GRID_INTERVALS + 1)
    a, b, c, d = path_coefficients(dynamics, q0, dq, s, damping)
    held = ~(np.abs(c) > tmax).any(axis=(1, 2))
    r = np.min(vmax / np.maximum(np.abs(dq[held]), 1e-300), axis=1)
    rows = speed_rows(a[held], b[held], c[held], d[held], r, tmax)
    y, ok = largest_profile(*rows)
    y_lp, ok_lp = largest_profile(*rows, solver="lp")
    assert np.array_equal(ok, ok_lp) and ok.mean() > 0.9
    left, right, lower, upper = rows
    row = left * y.T[:-1, None, :] + right * y.T[1:, None, :]
    t, t_lp = (
        np.sum(2 / GRID_INTERVALS / (np.sqrt(v[:, 1:]) + np.sqrt(v[:, :-1])), axis=1) / r
        for v in (y, y_lp)
    )
    return {
        "duration": float(np.max(np.abs(t[ok] / t_lp[ok] - 1))),
        "y": float(np.max(np.abs(y - y_lp))),
        "row": float(np.max(np.maximum(row - upper, lower - row)[..., ok])),
    }


def _cycles_check(q, dynamics, vmax, tmax, damping) -> None:
    """The same through `plan_topp_durations`: equal NaN, cycle times within DURATION_RTOL."""
    kw = {
        "inverse_dynamics": dynamics,
        "velocity_rad_s": vmax,
        "torque_limit_Nm": tmax,
        "damping_Nms_per_rad": damping,
    }
    new, ref = plan_topp_durations(q, **kw), plan_topp_durations(q, solver="lp", **kw)
    assert np.array_equal(np.isnan(new), np.isnan(ref))
    np.testing.assert_allclose(new, ref, rtol=DURATION_RTOL)


def _random_cycles(stem: str, n: int):
    path = MODELS_DIR / f"{stem}.toml"
    robot = load_robot(path)
    points = load_points(points_path_for(path))
    nearest, _, _ = nearest_reachable(robot, points, seeds=48, rng=0)
    cand = random_feasible_cycles(robot, points, n, np.random.default_rng(0), fallback_rad=nearest)
    batch = BatchSimulator(robot)
    return (
        cand,
        batch.dynamics.torque,
        robot.velocity_rad_s,
        batch.plant.limit_Nm,
        batch.plant.model.dof_damping,
    )


def test_committed_cycles_get_the_lp_profile(robot):
    """Every committed solution (the paper's four included), planned with mj_inverse as plan_topp plans them."""
    plant = Plant(robot, 0.001, True)
    q = np.stack([load_solution(p, robot).joints_clipped(robot) for p in SOLUTIONS])
    args = (plant.inverse_dynamics, robot.velocity_rad_s, plant.limit_Nm, plant.model.dof_damping)
    got = _segment_check(q, *args)
    assert got["duration"] <= DURATION_RTOL and got["row"] <= ROW_ATOL, got
    _cycles_check(q, *args)


@pytest.mark.parametrize("stem", ROBOTS)
def test_random_cycles_get_the_lp_profile(stem):
    args = _random_cycles(stem, 12)
    got = _segment_check(*args)
    assert got["duration"] <= DURATION_RTOL and got["row"] <= ROW_ATOL, got


@pytest.mark.slow
@pytest.mark.parametrize("stem", ROBOTS)
def test_a_few_hundred_random_cycles_get_the_lp_profile(stem):
    """300 random feasible cycles per arm (3,000 segments; on the FANUC and the UR10e rows whose signs agree
    bind in some, which the LP then solves)."""
    args = _random_cycles(stem, 300)
    got = _segment_check(*args)
    assert got["duration"] <= DURATION_RTOL and got["row"] <= ROW_ATOL, got
    _cycles_check(*args)


def _chain(*pieces):
    """Rows (K, 1, 1) of one chain from (left, right, lower, upper) per piece."""
    return [np.array(v, dtype=float).reshape(-1, 1, 1) for v in zip(*pieces, strict=True)]


FREE = (0.0, 0.0, -1.0, 1.0)


def test_a_row_whose_signs_agree_gets_the_lp_optimum():
    """y_1 + y_2 / 2 <= 1 has no pointwise maximum ((1, 0) and (0.5, 1) both reach it): the greedy pass alone
    would take y_1 = 1, y_2 = 0; the LP's optimum is y_1 = 0.5, y_2 = 1."""
    rows = _chain(FREE, (1.0, 0.5, -1.0, 1.0), FREE)
    for solver in ("sweep", "lp"):
        y, ok = largest_profile(*rows, solver=solver)
        assert ok.all()
        np.testing.assert_allclose(y[0], [0.0, 0.5, 1.0, 0.0], atol=1e-12)


def test_no_profile_is_reported_per_chain():
    """A chain whose first knot must be above 0.5 (it is 0) has none; the chain beside it is solved."""
    left, right, lower, upper = _chain((-1.0, 0.0, -1.0, -0.5), FREE, FREE)
    rows = [
        np.concatenate([v, np.array(FREE[k]).reshape(1, 1, 1).repeat(3, 0)], axis=2)
        for k, v in enumerate((left, right, lower, upper))
    ]
    for solver in ("sweep", "lp"):
        y, ok = largest_profile(*rows, solver=solver)
        assert ok.tolist() == [False, True]
        np.testing.assert_allclose(y, [[0, 0, 0, 0], [0, 1, 1, 0]], atol=1e-12)


def test_no_motion_within_the_limits_names_the_segment(robot):
    """Damping so strong that the viscous margin at the velocity limit leaves no torque to hold a pose."""
    plant = Plant(robot, 0.001, True)
    q = load_solution(MODELS_DIR / "solutions" / "paper-energy.json", robot).joints_clipped(robot)
    for solver in ("sweep", "lp"):
        with pytest.raises(
            MotionError,
            match=r"^segment P1->P2: no speed profile keeps every torque within its limit$",
        ):
            plan_topp_cycle(
                q,
                inverse_dynamics=plant.inverse_dynamics,
                velocity_rad_s=robot.velocity_rad_s,
                torque_limit_Nm=plant.limit_Nm,
                damping_Nms_per_rad=np.full(6, 1e6),
                joint_names=robot.joint_names,
                solver=solver,
            )
