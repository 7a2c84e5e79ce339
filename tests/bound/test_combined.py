"""The FF_combined bound: its pair and node costs against true configurations of their states, and
`bound-cycle --objective combined` end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gaik_sim.bound.direction import bound_weights, point_states
from gaik_sim.bound.ring import pair_cost
from gaik_sim.bound.search import BoundSearch, node_costs
from gaik_sim.bound.settings import BoundSettings, default_settings
from gaik_sim.cli.bound import main as bound_main
from gaik_sim.criteria.paper import evaluate_cycle, objective_value
from gaik_sim.kinematics.inverse import arm_ik
from gaik_sim.problems.analytic import ExactProblem
from gaik_sim.search.exact import CycleSearch, SearchSettings
from gaik_sim.search.relaxation import feasible_samples, wrist_direction, wrist_turn_factor


def _configurations(prob, j, n, rng):
    """Configurations (M, 6) within point j's limit: random wrists with their IK at a reachable point, each
    followed by the same wrist with rho turned by up to 0.02 rad (the cheapest turn of v: the pair cost's
    wrist term is tight there); perturbations of the nearest configuration at a point out of reach."""
    robot = prob.robot
    if not prob.reachable[j]:
        return feasible_samples(prob, j, n, sigma_rad=0.01, rng=int(rng.integers(1 << 30)))
    wrist = rng.uniform(robot.lower_rad[3:], robot.upper_rad[3:], (n // 2, 3)) * 0.8
    turned = wrist + np.outer(rng.uniform(-0.02, 0.02, n // 2), [0.0, 1.0, 0.0])
    sol, valid = arm_ik(robot, prob.points_m[j], np.stack([wrist, turned], 1))
    both = valid[:, 0] & valid[:, 1]  # the same branch at both wrists
    pick = np.argmax(both, axis=-1)
    keep = both.any(-1)
    rows = np.flatnonzero(keep)
    return sol[rows, :, pick[rows]].reshape(-1, 6)


def _state_of(search, j, q, rng):
    """The states (lo, hi, c, R, node) of a tiny random cell about q's reach direction that hold q (at least
    one must: the enclosures are rigorous)."""
    v = wrist_direction(search.problem.robot, q)
    lat, lon = np.arcsin(v[1]), np.arctan2(v[2], v[0])
    # wider at the point out of reach: its ball is cut into boxes as small as the cell's
    w = 10 ** rng.uniform(-4, -2.5) if search.problem.reachable[j] else 10 ** rng.uniform(-2.5, -2)
    la0, lo0 = lat - rng.uniform(0, w), lon - rng.uniform(0, w)
    cell = np.array([[max(la0, -np.pi / 2), la0 + w, lo0, lo0 + w]])
    lo, hi, c, R, _, dist = point_states(
        search.problem.robot, cell, search.centre_m[j], search.radius_m[j], search.settings
    )
    holds = np.all((lo <= q[:3]) & (q[:3] <= hi), axis=1)
    assert holds.any(), (j, q)
    node = node_costs(search.problem, dist)
    return [(lo[k], hi[k], c[k], R[k], node[k]) for k in np.flatnonzero(holds)]


def test_combined_weights_never_exceed_a_segment_and_charge_rho_fully(robot, points, rng):
    """The pair cost of two one-configuration states (exact arm joints, exact v, R = 0, no node cost) is the
    relaxed segment cost: never above the true w_E E + w_T T + w_A A; for a turn of rho alone with v
    square to rho's axis its sum part is exact (rho is the cheapest turn of v)."""
    prob = ExactProblem(robot, points, "combined")
    w, ww, mode = bound_weights(prob)
    n = 3000
    qa = rng.uniform(robot.lower_rad, robot.upper_rad, (n, 6))
    qb = np.where(rng.random((n, 1)) < 0.5, qa + rng.normal(0, 0.05, (n, 6)), qa)
    qb[n // 2 :] = rng.uniform(robot.lower_rad, robot.upper_rad, (n - n // 2, 6))
    qa[:500], qb[:500] = 0.0, 0.0  # rho alone, v at its square to rho's axis
    qa[:500, 4] = -np.arctan2(robot.tool_m[2], robot.paper_lengths_m[3] + robot.tool_m[0])
    qb[:500, 4] = qa[:500, 4] + rng.uniform(-0.05, 0.05, 500)
    crit = evaluate_cycle(robot, np.stack([qa, qb], 1), np.zeros((2, 3)))
    true = objective_value(
        type(crit)(np.zeros((n, 2)), crit.T_seg_s, crit.A_seg_rad, crit.E_seg_Ws),
        "combined",
        prob.weights,
    ) - objective_value(
        type(crit)(
            np.zeros((n, 2)), crit.T_seg_s[:, 1:], crit.A_seg_rad[:, 1:], crit.E_seg_Ws[:, 1:]
        ),
        "combined",
        prob.weights,
    )
    va, vb = wrist_direction(robot, qa), wrist_direction(robot, qb)
    lb = np.array(
        [
            pair_cost(
                (qa[k, :3], qa[k, :3], va[k], 0.0, 0.0),
                (qb[k, :3], qb[k, :3], vb[k], 0.0, 0.0),
                w,
                ww,
                mode,
            )
            for k in range(n)
        ]
    )
    assert np.all(lb <= true * (1 + 1e-12) + 1e-12)
    # the sum part is tight there, the max part charges the turn at the wrist's fastest (phi + rho + s eps)
    vel = np.radians(robot.velocity_deg_s)
    v_wrist = vel[3] + vel[4] + wrist_turn_factor(robot) * vel[5]
    w_T, rho_sum = prob.weights.combined_T, ww[0]
    expected = (rho_sum + w_T / v_wrist) / (rho_sum + w_T / vel[4])
    moved = true[:500] > 0
    np.testing.assert_allclose(lb[:500][moved] / true[:500][moved], expected, rtol=1e-3)


@pytest.mark.slow
def test_pair_and_node_costs_never_exceed_the_true_costs_of_configurations_they_hold(
    robot, points, rng
):
    """For configurations at P8, P9 (out of reach), P10: the node cost <= D_scale D, and the pair cost of
    two states holding a and b <= the true w_E E + w_T T + w_A A of the segment a -> b plus half of each
    true weighted D (the pair cost carries half of each node cost)."""
    prob = ExactProblem(robot, points, "combined")
    w, ww, mode = bound_weights(prob)
    # P9's boxes 2 x coarser than bound-cycle's: 6 x cheaper, and just as valid
    search = BoundSearch(prob, np.inf, BoundSettings(p_side_factor=0.2))
    confs = []
    for j, n in ((7, 48), (8, 16), (9, 48)):
        q = _configurations(prob, j, n, rng)
        assert np.all(prob.distances(j, q) <= prob.limit_m[j])
        D = prob.node_cost(j, q)
        for k in range(len(q)):
            states = _state_of(search, j, q[k], rng)
            assert all(st[4] <= D[k] for st in states)
            confs.append((q[k], D[k], states))
    assert len(confs) >= 50
    slack, checked = [], 0
    for ia, (qa, Da, sa) in enumerate(confs):
        for ib, (qb, Db, sb) in enumerate(confs):
            cyc = np.stack([qa, qb])  # segment 0 is a -> b
            crit = evaluate_cycle(robot, cyc, points[:2])
            seg = objective_value(
                type(crit)(
                    D_m=np.zeros(2),
                    T_seg_s=crit.T_seg_s[:1],
                    A_seg_rad=crit.A_seg_rad[:1],
                    E_seg_Ws=crit.E_seg_Ws[:1],
                ),
                "combined",
                prob.weights,
            )
            true = float(seg) + 0.5 * (Da + Db)
            for a in sa:
                for b in sb:
                    lb = pair_cost(a, b, w, ww, mode)
                    assert lb <= true * (1 + 1e-12) + 1e-9, (lb, true)
                    if ia != ib:
                        slack.append((true - lb) / true)
                    checked += 1
    assert checked >= 2500
    # sharp somewhere: P9's node bound leaves little room (about 2 % of the smallest true costs)
    assert np.min(slack) < 0.03


@pytest.mark.slow
def test_bound_on_a_reduced_instance_with_p9_is_below_its_optima(robot, points):
    """P8, P9 (out of reach), P10: the exhaustive optimum of FF_combined over a wrist grid at P8 and P10 (every
    arm branch) and 64 configurations within P9's limit, and a short exact search, are feasible cycles:
    the bound stays below both at every iteration, and within 8 % of the better after six (7.1 %
    measured: 98.84 against 106.39)."""
    prob = ExactProblem(robot, points[7:], "combined")
    g = np.linspace(-np.pi, np.pi, 13)[:-1]
    wrists = np.array([(a, b, 0.0) for a in g for b in np.linspace(-2.0, 2.0, 9)])
    banks = []
    for j in range(3):
        if prob.reachable[j]:
            sol, valid = arm_ik(robot, prob.points_m[j], wrists)
            banks.append(sol[valid])
        else:
            banks.append(feasible_samples(prob, j, 64))
    wt = prob.weights

    def seg(a, b):
        d = np.degrees(np.abs(a[:, None] - b[None]))
        T, A = (d / robot.velocity_deg_s).max(-1), np.radians(d).sum(-1)
        return (
            wt.combined_E * wt.E_scale * (d * robot.energy_Ws_per_deg).sum(-1)
            + wt.combined_T * T
            + wt.combined_A * A
        )

    node = [prob.node_cost(j, banks[j]) for j in range(3)]
    ring = (
        node[0][:, None, None]
        + seg(banks[0], banks[1])[:, :, None]
        + node[1][None, :, None]
        + seg(banks[1], banks[2])[None]
        + node[2][None, None, :]
        + seg(banks[2], banks[0]).T[:, None, :]
    )
    search = CycleSearch(prob, SearchSettings(relaxed_directions=0), seed=0)
    for _ in range(10):
        search.step()
    best = min(float(ring.min()), search.best_fitness)
    bound = BoundSearch(
        prob, best, default_settings("combined"), reference=search.best_x.reshape(3, 6)
    )
    for _ in range(6):
        bound.step()
        assert bound.bound <= best
    assert (best - bound.bound) / best <= 0.08


@pytest.mark.slow
def test_cli_combined_runs_resumes_and_writes_ff_combined(tmp_path, capsys):
    out = tmp_path / "b.json"
    argv = ["--objective", "combined", "--iterations", "1", "--out", str(out), "--quiet"]
    assert bound_main(argv) == 0
    assert bound_main(argv + ["--resume"]) == 0
    doc = json.loads(out.read_text())
    assert doc["criterion"] == "FF_combined" and doc["iterations"] == 2
    assert 0 < doc["bound"] < doc["best_known"]["value"] == pytest.approx(282.9512784)
    assert doc["settings"]["bound"]["p_side_factor"] == 0.1
    assert "(paper units)" in capsys.readouterr().out
