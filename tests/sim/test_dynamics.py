"""Two engines agree: Pinocchio's batched inverse dynamics against MuJoCo's mj_inverse."""

import numpy as np
import pytest

from gaik_sim.errors import DynamicsError
from gaik_sim.motion.jerk_limited import plan_cycle
from gaik_sim.sim.dynamics import AGREEMENT_REL, InverseDynamics
from gaik_sim.sim.plant import FEEDFORWARD_INTERVAL_S, Plant


@pytest.fixture(scope="module", params=[True, False], ids=["balancing", "no-balancing"])
def engines(request, robot):
    plant = Plant(robot, 0.002, request.param)
    return plant, InverseDynamics(plant.model, plant.xml, threads=2)


def _assert_agree(tau, ref):
    """Each joint's torques equal to 1e-9 of that joint's largest |torque|."""
    scale = np.abs(ref).max(axis=0)
    assert np.all(scale > 1.0)
    assert np.all(np.abs(tau - ref) <= AGREEMENT_REL * scale), np.abs(tau - ref).max(axis=0) / scale


def test_random_states_within_the_ranges_and_limits(robot, engines, rng):
    plant, dyn = engines
    n = 3000
    q = rng.uniform(robot.lower_rad, robot.upper_rad, (n, 6))
    qd = rng.uniform(-1, 1, (n, 6)) * robot.velocity_rad_s
    qdd = rng.uniform(-1, 1, (n, 6)) * robot.accel_rad_s2
    _assert_agree(dyn.torque(q, qd, qdd), plant.inverse_dynamics(q, qd, qdd))


@pytest.mark.parametrize("cycle", ["time", "angle", "energy", "combined"])
def test_along_the_paper_cycles(robot, paper_joints, engines, cycle):
    plant, dyn = engines
    motion = plan_cycle(robot, np.clip(paper_joints[cycle], robot.lower_rad, robot.upper_rad))
    t = np.arange(0.0, motion.duration_s + FEEDFORWARD_INTERVAL_S, FEEDFORWARD_INTERVAL_S)
    q, qd, qdd, _ = motion.sample(t)
    _assert_agree(dyn.torque(q, qd, qdd), plant.inverse_dynamics(q, qd, qdd))


def test_spring_is_mujocos_passive_force(robot, engines):
    """With the balancing unit the standing arm needs far less axis-2 torque, as in mj_inverse."""
    plant, dyn = engines
    b = robot.joint_names.index(robot.balancing_joint)
    assert dyn.stiffness[b] == (robot.balancing_stiffness_Nm_per_rad if plant.balancing else 0.0)
    q = np.zeros((1, 6))
    np.testing.assert_allclose(
        dyn.torque(q, q, q), plant.inverse_dynamics(q, q, q), rtol=0, atol=1e-9
    )


def test_shapes_empty_and_non_finite(engines):
    _, dyn = engines
    assert dyn.torque(np.zeros((2, 3, 6)), np.zeros((2, 3, 6)), np.zeros((2, 3, 6))).shape == (
        2,
        3,
        6,
    )
    assert dyn.torque(np.zeros((0, 6)), np.zeros((0, 6)), np.zeros((0, 6))).shape == (0, 6)
    bad = np.zeros((3, 6))
    bad[1, 2] = np.nan
    tau = dyn.torque(bad, np.zeros((3, 6)), np.zeros((3, 6)))
    assert np.isfinite(tau[[0, 2]]).all() and not np.isfinite(tau[1]).all()
    with pytest.raises(ValueError, match="expected equal"):
        dyn.torque(np.zeros((3, 6)), np.zeros((3, 5)), np.zeros((3, 6)))


def test_a_model_pinocchio_reads_differently_is_refused(robot):
    """A change the MJCF does not carry (here a heavier upper arm in the compiled model only) is caught."""
    plant = Plant(robot, 0.002, True)
    plant.model.body_mass[3] *= 1.01
    with pytest.raises(DynamicsError, match="differ from mj_inverse"):
        InverseDynamics(plant.model, plant.xml)
