"""The simulation: energy bookkeeping, tracking, trace contents (the batch evaluator: test_batch.py)."""

import dataclasses

import mujoco
import numpy as np
import pytest
from conftest import load_script

from gaik_sim.errors import InputError, SimulationError
from gaik_sim.kinematics.forward import link_frames
from gaik_sim.model.robot import GRAVITY_M_S2
from gaik_sim.motion.jerk_limited import plan_cycle
from gaik_sim.sim.cycle import simulate_cycle
from gaik_sim.sim.plant import MAX_TIMESTEP_S, Plant, check_finite


def _slow_frictionless(robot, velocity_deg_s=4.0):
    """The arm with slow motions and no viscous friction: the motor's work is then all potential energy."""
    joints = tuple(
        dataclasses.replace(
            j,
            velocity_deg_s=velocity_deg_s,
            accel_deg_s2=velocity_deg_s,
            jerk_deg_s3=5 * velocity_deg_s,
            damping_Nms_per_rad=0.0,
        )
        for j in robot.joints
    )
    return dataclasses.replace(robot, joints=joints)


def _potential_J(robot, q):
    """m * g * z of every moving body's centre of mass (links and payload) at configurations q."""
    frames = link_frames(robot, q)
    z = 0.0
    for i, link in enumerate(robot.links):
        z = (
            z
            + link.mass_kg
            * (frames[..., i, :3, :3] @ np.asarray(link.com_m) + frames[..., i, :3, 3])[..., 2]
        )
    payload = (frames[..., 5, :3, :3] @ np.asarray(robot.payload.com_m) + frames[..., 5, :3, 3])[
        ..., 2
    ]
    return GRAVITY_M_S2 * (z + robot.payload.mass_kg * payload)


def test_slow_lift_work_matches_potential_energy(robot, points):
    """Balancing off: lifting the upper arm (psi 0.8 -> -0.2 rad) costs m*g*h of the moved links."""
    slow = _slow_frictionless(robot)
    q = np.zeros((2, 6))
    q[0, 2], q[1, 2] = 0.8, -0.2
    q[:, 1] = 0.3
    result = simulate_cycle(slow, q, points[:2], balancing=False)
    lift = result.summary["segments"][0]
    mgh = _potential_J(slow, q[1]) - _potential_J(slow, q[0])
    assert mgh > 1000  # a real lift: over 1 kJ
    for view in ("simulated", "inverse_dynamics"):
        assert lift[view]["energy_net_Ws"] == pytest.approx(mgh, rel=0.02)
        assert lift[view]["energy_drawn_Ws"] == pytest.approx(mgh, rel=0.02)
        # Lowering it back recovers the same energy: the net over the cycle is about zero.
        assert abs(result.summary["totals"][view]["energy_net_Ws"]) < 0.02 * mgh


def test_a_cycle_that_does_not_move_draws_no_energy(robot, paper_joints, points):
    q = np.repeat(np.clip(paper_joints["energy"][:1], robot.lower_rad, robot.upper_rad), 3, axis=0)
    result = simulate_cycle(robot, q, points[:3])
    tot = result.summary["totals"]
    assert tot["ruckig"]["duration_s"] == 0.0
    for view in ("simulated", "inverse_dynamics"):
        assert tot[view]["energy_drawn_Ws"] == 0.0
        assert tot[view]["energy_net_Ws"] == 0.0
    # holding the arm is torque, not work
    assert max(tot["inverse_dynamics"]["peak_torque_joint_Nm"]) > 100


def test_holding_still_for_a_second_draws_no_energy(robot, paper_joints):
    """A standing arm under gravity for 1 s: the servo holds it with (almost) zero mechanical power."""
    plant = Plant(robot, 0.001, True)
    q0 = np.clip(paper_joints["energy"][0], robot.lower_rad, robot.upper_rad)
    motion = plan_cycle(robot, np.stack([q0, q0]))
    ctrl = plant.controls(motion, 1000)[0]
    initial = plant.initial_state(q0)
    states, sensors, warnings = plant.run(initial[None], ctrl[None])
    power = sensors[0, :, :6] * np.concatenate([initial[None, 7:13], states[0, :-1, 7:13]])
    assert warnings == 0
    assert np.abs(sensors[0, :, :6]).max() > 100
    assert np.abs(power).sum() * plant.dt < 1e-3


def test_forward_tracks_the_reference_and_agrees_with_inverse_dynamics(energy_cycle):
    q, result = energy_cycle
    tot = result.summary["totals"]
    assert tot["simulated"]["tracking_error_max_rad"] < 1e-3
    assert tot["simulated"]["saturated_fraction"] == 0.0
    assert tot["simulated"]["peak_torque_ratio"] < 1.0
    assert tot["simulated"]["energy_drawn_Ws"] == pytest.approx(
        tot["inverse_dynamics"]["energy_drawn_Ws"], rel=0.01
    )
    trace = result.trace
    assert (
        np.sqrt(np.mean((trace.torque_Nm - trace.torque_id_Nm) ** 2))
        < 0.01 * trace.torque_limit_Nm.max()
    )
    # The simulated tool reaches the analytic tool point of every configuration.
    for pt in result.summary["points"]:
        assert pt["simulated_minus_analytic_m"] < 1e-3
        assert pt["D_simulated_m"] == pytest.approx(pt["D_analytic_m"], abs=1e-3)


def test_segment_figures_add_up_to_the_totals(energy_cycle):
    _, result = energy_cycle
    s = result.summary
    for view in ("simulated", "inverse_dynamics"):
        for key in ("energy_drawn_Ws", "energy_net_Ws"):
            assert sum(seg[view][key] for seg in s["segments"]) == pytest.approx(
                s["totals"][view][key], rel=1e-12
            )
        drawn = np.array([seg[view]["energy_drawn_joint_Ws"] for seg in s["segments"]])
        assert np.all(drawn >= 0)
        net = np.array([seg[view]["energy_net_joint_Ws"] for seg in s["segments"]])
        assert np.all(drawn >= net - 1e-9)
    ratio = [seg["ruckig"]["ratio_to_T_p2p"] for seg in s["segments"]]
    assert all(r > 1 for r in ratio)
    # eq. (3) of the clipped Table 7
    assert s["totals"]["analytic"]["E_Ws"] == pytest.approx(33141.5, abs=0.1)


def test_trace_is_complete_and_poses_are_mujocos(robot, energy_cycle):
    q, result = energy_cycle
    trace = result.trace
    trace.validate()
    assert trace.sample_dt_s == pytest.approx(0.01)
    np.testing.assert_allclose(np.diff(trace.time_s), 0.01, atol=1e-12)
    assert trace.arrival_s[0] == 0.0 and trace.time_s[-1] >= trace.segment_end_s[-1]
    assert trace.body_names == ("link1", "link2", "link3", "link4", "link5", "link6", "tool")
    frames = link_frames(robot, trace.q_rad)
    np.testing.assert_allclose(trace.body_pos_m, frames[..., :3, 3], atol=1e-9)
    np.testing.assert_allclose(trace.tool_pos_m, frames[:, 6, :3, 3], atol=1e-9)
    mats = np.empty(trace.body_quat_wxyz.shape[:-1] + (9,))
    for idx in np.ndindex(mats.shape[:-1]):
        mujoco.mju_quat2Mat(mats[idx], trace.body_quat_wxyz[idx])
    np.testing.assert_allclose(
        mats.reshape(frames[..., :3, :3].shape), frames[..., :3, :3], atol=1e-9
    )
    assert np.all(np.isin(trace.segment, np.arange(len(q))))
    assert trace.saturated.dtype == bool and not trace.saturated.any()


def test_balancing_spring_is_passive_not_motor_torque(robot, paper_joints):
    """Motor torque with the spring = motor torque without it - spring torque, exactly."""
    q = np.clip(paper_joints["energy"], robot.lower_rad, robot.upper_rad)
    motion = plan_cycle(robot, q)
    t = np.linspace(0, motion.duration_s, 200)
    qs, qd, qdd, _ = motion.sample(t)
    with_spring = Plant(robot, 0.001, True).inverse_dynamics(qs, qd, qdd)
    without = Plant(robot, 0.001, False).inverse_dynamics(qs, qd, qdd)
    b = robot.joint_names.index(robot.balancing_joint)
    spring = -robot.balancing_stiffness_Nm_per_rad * (qs[:, b] - robot.balancing_springref_rad)
    np.testing.assert_allclose(with_spring[:, b], without[:, b] - spring, atol=1e-6)
    np.testing.assert_allclose(np.delete(with_spring, b, 1), np.delete(without, b, 1), atol=1e-9)
    assert np.abs(with_spring[:, b]).max() < np.abs(without[:, b]).max()


def test_instability_names_the_segment(robot, paper_joints, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to ./MUJOCO_LOG.TXT
    plant = Plant(robot, 0.001, True)
    motion = plan_cycle(robot, np.clip(paper_joints["energy"], robot.lower_rad, robot.upper_rad))
    k = int(np.ceil(motion.start_s[4] / plant.dt)) + 5
    nstep = int(motion.end_s[6] / plant.dt)
    ctrl = plant.controls(motion, nstep)[0]
    initial = plant.initial_state(motion.joints_rad[0])[None]
    states, sensors, warnings = plant.run(initial, ctrl[None])
    check_finite(plant, motion, states[0], sensors[0], ctrl, warnings)  # the clean run passes
    # A NaN state (fabricated) and a real MuJoCo warning (NaN control) in segment P5->P6.
    broken = states[0].copy()
    broken[k, 3] = np.nan
    with pytest.raises(SimulationError, match=r"segment P5->P6: simulation unstable \(NaN"):
        check_finite(plant, motion, broken, sensors[0], ctrl, 0)
    ctrl[k, 3] = np.nan
    states, sensors, warnings = plant.run(initial, ctrl[None])
    assert warnings == 1
    with pytest.raises(
        SimulationError, match=r"segment P5->P6: simulation unstable \(1 MuJoCo warning"
    ):
        check_finite(plant, motion, states[0], sensors[0], ctrl, warnings)


def test_bad_settings_are_input_errors(robot, paper_joints, points):
    q = np.clip(paper_joints["energy"], robot.lower_rad, robot.upper_rad)
    with pytest.raises(InputError, match="timestep"):
        simulate_cycle(robot, q, points, timestep_s=0.01)
    with pytest.raises(InputError, match="multiple of the timestep"):
        simulate_cycle(robot, q, points, sample_rate_hz=300.0)


def test_paper_cycles_fit_the_torque_limits_only_with_balancing(robot):
    """The data file's assumptions keep every paper cycle within the drives' limits; without the
    balancing unit axis 2 cannot even hold the arm still (scripts/21_torque_budget.py prints the table)."""
    budget = load_script("21_torque_budget.py").torque_budget
    theta = robot.joint_names.index(robot.balancing_joint)
    for row in budget(robot, balancing=True):
        assert np.all(row["dynamic_ratio"] < 1.0), row
    for row in budget(robot, balancing=False):
        assert row["static_ratio"][theta] > 1.0, row


def test_largest_timestep_keeps_the_servo_stable(robot):
    """Euler integrates the servo damping explicitly: stable for timestep * max eig(M^-1 Kv) < 2."""
    rate = load_script("21_torque_budget.py").servo_stiffest_rate(robot, step_s=0.2)
    # at least a factor 2 from the edge, but not needlessly small
    assert 0.4 < MAX_TIMESTEP_S * rate < 1.0
