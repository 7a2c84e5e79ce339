"""IK: box-constrained DLS, nearest reachable point, closed-form arm branches (paper's points)."""

import numpy as np
import pytest

from gaik_sim.kinematics.forward import tool_points
from gaik_sim.kinematics.inverse import (
    arm_ik,
    jacobian,
    nearest_reachable,
    solve_ik,
    wrap_angle,
    wrist_family,
)
from gaik_sim.model.points import load_points


@pytest.fixture(scope="module")
def nearest(robot):
    return nearest_reachable(robot, load_points(), seeds=48, rng=0)


def test_nearest_reachable_paper_points(robot, nearest):
    q, reached, dist = nearest
    assert q.shape == (10, 6) and reached.shape == (10, 3) and dist.shape == (10,)
    assert np.all(q >= robot.lower_rad) and np.all(q <= robot.upper_rad)
    np.testing.assert_allclose(tool_points(robot, q), reached, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(reached - load_points(), axis=1), dist, atol=1e-12)
    others = np.delete(dist, 8)
    assert others.max() < 1e-9
    assert 0.0510 < dist[8] < 0.0517  # P9 out of reach
    assert q[8, 2] == pytest.approx(robot.lower_rad[2], abs=1e-9)  # psi at its -28 deg limit


def test_no_random_configuration_beats_nearest_for_p9(robot, nearest):
    rng = np.random.default_rng(5)
    q = rng.uniform(robot.lower_rad, robot.upper_rad, size=(200_000, 6))
    d = np.linalg.norm(tool_points(robot, q) - load_points()[8], axis=1)
    assert d.min() >= nearest[2][8] - 1e-12


def test_nearest_reachable_deterministic(robot):
    pts = load_points()[:3]
    a = nearest_reachable(robot, pts, seeds=8, rng=3)
    b = nearest_reachable(robot, pts, seeds=8, rng=3)
    for x, y in zip(a, b, strict=False):
        np.testing.assert_array_equal(x, y)


def test_jacobian_matches_finite_differences(robot):
    q = np.random.default_rng(1).uniform(robot.lower_rad, robot.upper_rad, size=(5, 6))
    _, J = jacobian(robot, q)
    h = 1e-6
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        fd = (tool_points(robot, q + dq) - tool_points(robot, q - dq)) / (2 * h)
        np.testing.assert_allclose(J[..., i], fd, atol=1e-8)


def test_solve_ik_batched_repairs_perturbed_configurations(robot):
    rng = np.random.default_rng(2)
    q_true = rng.uniform(0.8 * robot.lower_rad, 0.8 * robot.upper_rad, size=(4, 10, 6))
    targets = tool_points(robot, q_true)
    q0 = np.clip(q_true + rng.normal(0, 0.15, q_true.shape), robot.lower_rad, robot.upper_rad)
    d0 = np.linalg.norm(tool_points(robot, q0) - targets, axis=-1)
    q, d = solve_ik(robot, targets, q0, iterations=40)
    assert q.shape == (4, 10, 6) and d.shape == (4, 10)
    assert np.all(q >= robot.lower_rad) and np.all(q <= robot.upper_rad)
    assert d0.min() > 1e-3 and d.max() < 1e-8
    np.testing.assert_allclose(
        np.linalg.norm(tool_points(robot, q) - targets, axis=-1), d, atol=1e-12
    )


def test_arm_ik_recovers_random_configurations(robot):
    rng = np.random.default_rng(4)
    q = rng.uniform(robot.lower_rad, robot.upper_rad, size=(2000, 6))
    pts = tool_points(robot, q)
    sol, valid = arm_ik(robot, pts, q[:, 3:])
    assert sol.shape == (2000, 4, 6) and valid.shape == (2000, 4)
    err = np.linalg.norm(tool_points(robot, np.nan_to_num(sol)) - pts[:, None], axis=-1)
    assert np.all(err[valid] < 1e-9)
    gap = np.nan_to_num(np.abs(wrap_angle(sol - q[:, None])).max(axis=-1), nan=9.0)
    assert gap.min(axis=1).max() < 1e-9  # the original is always one of the branches
    assert np.all(sol[valid] >= robot.lower_rad) and np.all(sol[valid] <= robot.upper_rad)


def test_arm_ik_flags_unreachable(robot):
    wrist = np.random.default_rng(6).uniform(
        robot.lower_rad[3:], robot.upper_rad[3:], size=(500, 3)
    )
    _, valid_p9 = arm_ik(robot, load_points()[8], wrist)
    _, valid_p1 = arm_ik(robot, load_points()[0], wrist)
    assert not valid_p9.any() and valid_p1.any()


def test_wrist_family_keeps_the_tool_point(robot, nearest):
    q, reached, _ = nearest
    phi = np.linspace(robot.lower_rad[3], robot.upper_rad[3], 400)
    fam, valid = wrist_family(robot, q[8], phi)
    assert valid.sum() > 50  # P9's nearest point is reached by a one-parameter family
    np.testing.assert_allclose(
        tool_points(robot, fam[valid]), np.broadcast_to(reached[8], (valid.sum(), 3)), atol=1e-12
    )
    assert np.all(fam[valid][:, :3] == q[8, :3])
    q_rand = np.random.default_rng(8).uniform(robot.lower_rad, robot.upper_rad, size=6)
    fam, valid = wrist_family(robot, q_rand, np.array([q_rand[3]]))
    gap = np.abs(wrap_angle(fam[0] - q_rand)).max(axis=-1)
    assert gap.min() < 1e-9  # q itself is one of the two solutions at its own phi
