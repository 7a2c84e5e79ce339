"""The energy bound's polar wrist term (gaik_sim.bound.polar, ring mode 3): the fibre it rests on, and
never above the wrist energy of any two wrists whose reach directions lie in the two states."""

from __future__ import annotations

import numpy as np
import pytest

from gaik_sim.bound.direction import bound_weights
from gaik_sim.bound.ring import pair_cost
from gaik_sim.kinematics.inverse import wrap_angle, wrist_fibre, wrist_fibre_points
from gaik_sim.problems.analytic import ExactProblem
from gaik_sim.search.relaxation import cap_rad, wrist_direction


@pytest.fixture(scope="module")
def weights(robot, points):
    return bound_weights(ExactProblem(robot, points, "energy"))


def test_wrist_fibre_turns_the_reach_onto_v_and_holds_every_wrist(robot, rng):
    q = rng.uniform(robot.lower_rad, robot.upper_rad, (3000, 6))
    v = wrist_direction(robot, q)
    phi, rho = wrist_fibre(robot, v, q[:, 5])
    miss = []
    for b in range(2):
        qq = q.copy()
        qq[:, 3], qq[:, 4] = phi[:, b], rho[:, b]
        assert np.abs(wrist_direction(robot, qq) - v).max() < 1e-12
        miss.append(np.abs(wrap_angle(phi[:, b] - q[:, 3])) + np.abs(rho[:, b] - q[:, 4]))
    assert np.minimum(*miss).max() < 1e-9  # the configuration's own wrist is one of the two


def _in_cap(rng, c, R):
    """A direction within R of each unit c (M, 3)."""
    axis = np.cross(c, rng.normal(size=c.shape))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    t = R * np.sqrt(rng.random(len(c)))
    return np.cos(t)[:, None] * c + np.sin(t)[:, None] * axis


def _toward(c_a, R_a, c_b, R_b):
    """The directions of the two states nearest in azimuth: each centre turned about x towards the
    other's azimuth, as far as its radius allows (at the centre's polar angle)."""
    out = []
    for c, R, other in ((c_a, R_a, c_b), (c_b, R_b, c_a)):
        sin_t = np.hypot(c[1], c[2])
        d = wrap_angle(np.arctan2(other[2], other[1]) - np.arctan2(c[2], c[1]))
        beta = 2 * np.arcsin(min(1.0, np.sin(R / 2) / max(sin_t, 1e-300))) * (1 - 1e-9)
        turn = np.sign(d) * min(beta, abs(d))
        out.append(
            np.array(
                [
                    c[0],
                    *(
                        np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
                        @ c[1:]
                    ),
                ]
            )
        )
    return out


def _states(rng, n, robot):
    """n random states (c, R): centres over the cap (a quarter near the forearm axis), radii 1e-5 to 0.3."""
    cap = cap_rad(robot)
    theta = np.where(rng.random(n) < 0.25, rng.uniform(0, 0.4, n), rng.uniform(0, cap, n))
    alpha = rng.uniform(-np.pi, np.pi, n)
    c = np.stack([np.cos(theta), np.sin(theta) * np.cos(alpha), np.sin(theta) * np.sin(alpha)], -1)
    return c, 10 ** rng.uniform(-5, np.log10(0.3), n)


def _cost(c_a, R_a, c_b, R_b, weights):
    """The pair cost of two states with equal arm intervals: the wrist's term alone [W*s]."""
    w, ww, mode = weights
    z = np.zeros(3)
    return pair_cost((z, z, c_a, R_a), (z, z, c_b, R_b), w, ww, mode)


@pytest.mark.slow
def test_polar_cost_never_exceeds_the_energy_of_two_wrists_in_the_states(robot, rng, weights):
    """Random wrists on the fibres of directions drawn in the states (both far apart and close: the
    second state near the first), and the least energy over both fibres (epsilon every 1 deg)."""
    e = robot.energy_Ws_per_deg[3:] * (180.0 / np.pi)
    n = 400
    c_a, R_a = _states(rng, n, robot)
    c_b, R_b = _states(rng, n, robot)
    near = rng.random(n) < 0.5
    c_b[near] = _in_cap(rng, c_a[near], 10 ** rng.uniform(-4, -0.5, near.sum()))
    eps = np.radians(np.arange(-300.0, 300.0, 1.0))
    tight = 0
    for k in range(n):
        lb = _cost(c_a[k], R_a[k], c_b[k], R_b[k], weights)
        va = _in_cap(rng, np.repeat(c_a[k][None], 20, 0), R_a[k])
        vb = _in_cap(rng, np.repeat(c_b[k][None], 20, 0), R_b[k])
        for i in range(20):
            wa = wrist_fibre_points(robot, va[i], rng.uniform(-5.2, 5.2, 4))
            wb = wrist_fibre_points(robot, vb[i], rng.uniform(-5.2, 5.2, 4))
            if len(wa) and len(wb):
                true = np.abs(wa[:, None] - wb[None]) @ e
                assert lb <= true.min() + 1e-9
        for v_a, v_b in ((va[0], vb[0]), _toward(c_a[k], R_a[k], c_b[k], R_b[k])):
            A, B = (wrist_fibre_points(robot, v, eps) for v in (v_a, v_b))
            if not (len(A) and len(B)):
                continue
            least = min(
                (np.abs(A[i : i + 200, None] - B[None]) @ e).min() for i in range(0, len(A), 200)
            )
            assert lb <= least + 1e-9, (k, lb, least)
            tight += lb >= 0.9 * least > 0
    assert tight >= n // 4  # and it is close on many pairs: the test bites
