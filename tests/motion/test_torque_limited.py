"""Torque-limited time-optimal motions: the analytic optimum of one joint, the limits between the knots
on the paper's and our cycles, never slower than a ruckig motion that stays within the torque limits."""

import mujoco
import numpy as np
import pytest

from gaik_sim.errors import MotionError
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.motion.jerk_limited import plan_cycle
from gaik_sim.motion.torque_limited import (
    GRID_INTERVALS,
    TORQUE_TOLERANCE,
    plan_topp,
    plan_topp_cycle,
    plan_topp_durations,
)
from gaik_sim.sim.plant import Plant
from gaik_sim.solution import load_solution

SOLUTIONS = sorted((MODELS_DIR / "solutions").glob("*.json"))
FINER = 10  # samples per planner piece in the checks

ONE_JOINT = """<mujoco><option gravity="0 0 0"/><worldbody><body>
<joint name="j" type="hinge" axis="0 0 1" armature="2"/><geom type="box" size=".1 .1 .1" mass="1"/>
</body></worldbody></mujoco>"""


def _mj_inverse(model: mujoco.MjModel):
    data = mujoco.MjData(model)

    def inverse_dynamics(q, qd, qdd):
        out = np.empty_like(q)
        for k in range(q.shape[0]):
            data.qpos[:], data.qvel[:], data.qacc[:] = q[k], qd[k], qdd[k]
            mujoco.mj_inverse(model, data)
            out[k] = data.qfrc_inverse
        return out

    return inverse_dynamics


def _finer_times(motion) -> np.ndarray:
    """FINER samples per piece of every segment, cycle times [s]."""
    frac = np.arange(FINER) / FINER
    local = motion.knot_t_s[:, :-1, None] + np.diff(motion.knot_t_s, axis=1)[:, :, None] * frac
    return np.append((motion.start_s[:, None, None] + local).ravel(), motion.duration_s)


@pytest.fixture(scope="module")
def plant(robot):
    return Plant(robot, 0.001, True)


# bang-bang (peak speed below the limit), trapezoid
@pytest.mark.parametrize("distance_rad", [0.1, 0.15, 0.5, 2.0, 3.7])
def test_one_joint_constant_inertia_gets_the_analytic_time(distance_rad):
    """To 1e-3 of the time on a grid of 100 pieces (the default 50 gives 2e-3 at worst: the piece where the
    acceleration ends cannot switch inside; the error falls about as 1 / pieces^2)."""
    model = mujoco.MjModel.from_xml_string(ONE_JOINT)
    inverse_dynamics = _mj_inverse(model)
    # armature included
    inertia = inverse_dynamics(np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1)))[0, 0]
    v_max, tau_max = 1.0, 10.0
    accel = tau_max / inertia
    if distance_rad < v_max**2 / accel:
        expected, limits = 2 * np.sqrt(distance_rad / accel), ["+torque j", "-torque j"]
    else:
        expected, limits = (
            distance_rad / v_max + v_max / accel,
            ["+torque j", "+velocity j", "-torque j"],
        )
    motion = plan_topp_cycle(
        np.array([[0.3], [0.3 + distance_rad]]),
        inverse_dynamics=inverse_dynamics,
        velocity_rad_s=[v_max],
        torque_limit_Nm=[tau_max],
        damping_Nms_per_rad=[0.0],
        joint_names=["j"],
        intervals=100,
    )
    np.testing.assert_allclose(motion.duration_seg_s, expected, rtol=1e-3)
    assert np.all(motion.duration_seg_s >= expected * (1 - 1e-9))  # never faster than the optimum
    assert [p.label for p in motion.phases if p.segment == 0] == limits
    # At rest on the targets at both ends.
    q, qd, _, _ = motion.sample(np.array([0.0, motion.end_s[0], motion.duration_s]))
    np.testing.assert_allclose(q[:, 0], [0.3, 0.3 + distance_rad, 0.3], atol=1e-12)
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("path", SOLUTIONS, ids=lambda p: p.stem)
def test_within_the_limits_between_the_knots(robot, plant, path):
    """mj_inverse along the planned motion, FINER x the planner's grid, against the torque limits."""
    q_cycle = load_solution(path, robot).joints_clipped(robot)
    motion = plan_topp(plant, q_cycle)
    assert motion.sdd_1_s2.shape == (10, GRID_INTERVALS)
    q, qd, qdd, _ = motion.sample(_finer_times(motion))
    tau = plant.inverse_dynamics(q, qd, qdd)
    assert np.isfinite(tau).all()
    assert np.all(np.abs(tau) <= plant.limit_Nm * (1 + TORQUE_TOLERANCE))
    assert np.all(np.abs(qd) <= robot.velocity_rad_s * (1 + 1e-9))
    # On the straight line: every sample lies between its segment's two configurations.
    seg = motion.segment_of(_finer_times(motion))
    ends = np.stack([q_cycle[seg], np.roll(q_cycle, -1, axis=0)[seg]])
    assert np.all((q >= ends.min(0) - 1e-9) & (q <= ends.max(0) + 1e-9))
    # Some limit binds in every phase (the motion is as fast as the limits allow).
    assert min(p.ratio for p in motion.phases) > 0.99


@pytest.mark.parametrize("name", ["paper-time", "paper-energy", "gaik-energy"])
def test_not_slower_than_a_ruckig_motion_within_the_torque_limits(robot, plant, name):
    """Where ruckig's motion needs no more than the torque limits, the torque-limited optimum (velocity and
    torque limits only, no acceleration or jerk limit) is at least as fast, segment by segment (a measured
    comparison: ruckig's joints leave the straight line, so the paths differ slightly)."""
    q_cycle = load_solution(MODELS_DIR / "solutions" / f"{name}.json", robot).joints_clipped(robot)
    ruckig = plan_cycle(robot, q_cycle)
    t, _, _, tau = plant.reference_dynamics(ruckig, ruckig.duration_s)
    seg = ruckig.segment_of(t)
    within = np.array(
        [np.all(np.abs(tau[seg == j]) <= plant.limit_Nm) for j in range(ruckig.n_segments)]
    )
    assert within.sum() >= 5
    topp = plan_topp(plant, q_cycle)
    assert np.all(topp.duration_seg_s[within] <= ruckig.duration_seg_s[within])


def test_a_pose_the_drives_cannot_hold_names_the_segment(robot, plant):
    q_cycle = load_solution(MODELS_DIR / "solutions" / "paper-energy.json", robot).joints_clipped(
        robot
    )
    with pytest.raises(
        MotionError,
        match=r"^segment P\d+->P\d+: \w+ needs \d+ N\*m at rest at s = [\d.]+ of the path, above its limit \d+ N\*m$",
    ):
        plan_topp_cycle(
            q_cycle,
            inverse_dynamics=plant.inverse_dynamics,
            velocity_rad_s=robot.velocity_rad_s,
            torque_limit_Nm=plant.limit_Nm * 0.5,
            damping_Nms_per_rad=plant.model.dof_damping,
            joint_names=robot.joint_names,
        )
    bad = q_cycle.copy()
    bad[3, 2] = np.nan
    with pytest.raises(MotionError, match="segment P3->P4: a configuration is not finite"):
        plan_topp(plant, bad)


def test_a_segment_that_does_not_move_takes_no_time(robot, plant):
    q_cycle = load_solution(MODELS_DIR / "solutions" / "paper-energy.json", robot).joints_clipped(
        robot
    )
    q = np.insert(q_cycle, 1, q_cycle[1], axis=0)  # P2 twice
    motion = plan_topp(plant, q)
    assert motion.duration_seg_s[1] == 0.0 and not [p for p in motion.phases if p.segment == 1]
    np.testing.assert_allclose(
        np.delete(motion.duration_seg_s, 1), plan_topp(plant, q_cycle).duration_seg_s, rtol=1e-9
    )


def test_batch_durations_equal_each_cycle_planned_alone(robot, plant):
    """Cycles sharing one LP get the times they get alone; a cycle without a motion is NaN, its group still solved."""
    qs = np.stack([load_solution(p, robot).joints_clipped(robot) for p in SOLUTIONS[:5]])
    bad = qs[0].copy()
    bad[3, 2] = np.nan
    q = np.concatenate([qs, bad[None], qs[:1]])
    kw = {
        "inverse_dynamics": plant.inverse_dynamics,
        "velocity_rad_s": robot.velocity_rad_s,
        "torque_limit_Nm": plant.limit_Nm,
        "damping_Nms_per_rad": plant.model.dof_damping,
    }
    alone = np.array([plan_topp(plant, c).duration_s for c in qs])
    got = plan_topp_durations(q, per_lp=3, **kw)
    np.testing.assert_allclose(got[:5], alone, rtol=1e-9)
    assert np.isnan(got[5]) and got[6] == pytest.approx(alone[0], rel=1e-9)
    # A cycle whose poses the drives cannot hold fails its group's LP: the others are solved alone.
    heavy = qs[1].copy()
    heavy[:, 5] = 0.123456  # marks its states for the inverse dynamics below

    def loaded(q, qd, qdd):
        return plant.inverse_dynamics(q, qd, qdd) + 1e7 * (q[:, 5:6] == 0.123456)

    got = plan_topp_durations(
        np.stack([qs[0], heavy, qs[2]]), per_lp=3, **{**kw, "inverse_dynamics": loaded}
    )
    assert np.isnan(got[1])
    np.testing.assert_allclose(got[[0, 2]], alone[[0, 2]], rtol=1e-9)


@pytest.mark.slow
def test_benchmark_script_runs(robot, plant):
    from conftest import load_script

    bench = load_script("22_topp_cycle_time.py")
    q = load_solution(MODELS_DIR / "solutions" / "paper-energy.json", robot).joints_clipped(robot)
    t = bench.planning_time(robot, plant, q, repeats=1)
    assert 0 < t["id_cpu_s"] <= t["cpu_s"]
    # the timing wrapper is gone again
    assert plant.inverse_dynamics.__func__ is Plant.inverse_dynamics
    row = bench.cycle_row(
        robot, plant, "paper-energy", MODELS_DIR / "solutions" / "paper-energy.json"
    )
    assert row["T_eq5_s"] < row["topp_s"] < row["ruckig_s"] and sum(
        row["joint_share"].values()
    ) == pytest.approx(1.0)
    sol = load_solution(MODELS_DIR / "solutions" / "gaik-time.json", robot)
    study = bench.ranking(robot, sol.points_m, sol.joints_clipped(robot), n=4, seed=0, resamples=20)
    for label, g in study["groups"].items():
        assert (
            g["n"] == 4
            and len(g["topp_s"]) + g["failed"] == 4
            and np.all(np.array(g["eq5_s"]) < g["topp_s"])
        )
        eq5 = study["per_group"][label]["eq5"]
        assert -1 <= eq5["spearman_rho"] <= 1 and 1 <= eq5["analytic_best_sim_rank"] <= len(
            g["topp_s"]
        )
    rows = bench.batch_planning(robot, sol.points_m, 3, seed=0)
    assert [(r["dynamics"], r["per_lp"]) for r in rows] == [
        ("pinocchio", 1),
        ("pinocchio", 10),
        ("mj_inverse", 1),
        ("mj_inverse", 10),
    ]
    assert all(r["cpu_s"] > 0 and r["max_diff_s"] < 1e-9 for r in rows)
