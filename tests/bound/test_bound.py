"""Certified lower bounds (gaik_sim.bound): every inequality they rest on, the exact ring, and the bound
against feasible cycles, exhaustive optima of reduced instances and the committed solutions."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from gaik_sim.bound.direction import bound_weights, initial_cells, point_states, split_cells
from gaik_sim.bound.enclose import arm_enclosure, cell_directions, omega_pieces
from gaik_sim.bound.interval import down, up
from gaik_sim.bound.polar import polar_columns
from gaik_sim.bound.ring import _cost_of, _scan, _slope, _step, pair_cost, ring_bounds
from gaik_sim.bound.search import BoundSearch, cell_slack
from gaik_sim.bound.settings import BOUND_OBJECTIVES, BoundSettings, default_settings
from gaik_sim.cli.bound import main as bound_main
from gaik_sim.kinematics.inverse import arm_from_reach, arm_ik, reach_length_m, wrist_fibre_points
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.problems.analytic import ExactProblem
from gaik_sim.report import random_feasible_cycles
from gaik_sim.search.exact import CycleSearch, SearchSettings
from gaik_sim.search.relaxation import feasible_samples, wrist_direction, wrist_turn_factor
from gaik_sim.solution import load_solution

OBJECTIVES = ("time", "angle", "energy")
KEYS = {"time": "T_s", "angle": "A_rad", "energy": "E_Ws"}
MODE3_WW = np.array([0.7, 1.6, 1.0, 0.3, 0.196])  # E's turn weight, then (e_phi, e_rho, k, s)


def _random_cells(rng, n, max_width):
    lat0 = rng.uniform(-np.pi / 2, np.pi / 2 - max_width, n)
    lon0 = rng.uniform(-np.pi, np.pi - max_width, n)
    lat1 = lat0 + 10 ** rng.uniform(-5, np.log10(max_width), n)
    lon1 = lon0 + 10 ** rng.uniform(-5, np.log10(max_width), n)
    return (lat0, lat1), (lon0, lon1)


def _directions(lat, lon):
    return np.stack([np.cos(lat) * np.cos(lon), np.sin(lat), np.cos(lat) * np.sin(lon)], -1)


def _inside(robot, lo, hi, ok, arm):
    """Whether joints arm (M, 3) lie in the enclosure rows (lo, hi (M, 3), ok (M,)), omega wrapped into pieces."""
    om = np.zeros(len(arm), dtype=bool)
    for plo, phi, pok in omega_pieces((lo[:, 0], hi[:, 0]), robot.lower_rad[0], robot.upper_rad[0]):
        om |= pok & (arm[:, 0] >= plo) & (arm[:, 0] <= phi)
    return ok & om & np.all((arm[:, 1:] >= lo[:, 1:]) & (arm[:, 1:] <= hi[:, 1:]), axis=1)


def test_enclosures_contain_every_configuration_of_the_cell(robot, points, rng):
    """The core of the rigour: for random cells (1e-5 to 0.3 rad wide) and tool-point boxes (1e-6 m to 1 cm),
    every configuration `kinematics.inverse.arm_from_reach` gives inside the joint ranges lies in its
    branch's intervals."""
    M = 3000
    lat, lon = _random_cells(rng, M, 0.3)
    P = points[rng.integers(0, len(points), M)]
    half = 10 ** rng.uniform(-6, -2, M)[:, None]
    lo, hi, ok = arm_enclosure(robot, lat, lon, P - half, P + half)
    L = reach_length_m(robot)
    checked = 0
    for _ in range(20):
        v = _directions(rng.uniform(*lat), rng.uniform(*lon))
        p = P + rng.uniform(-1, 1, (M, 3)) * half
        arm, excess = arm_from_reach(robot, p, np.array([robot.paper_lengths_m[2], 0, 0]) + L * v)
        valid = (excess <= 0) & np.all(
            (arm >= robot.lower_rad[:3]) & (arm <= robot.upper_rad[:3]), axis=-1
        )
        for b in range(4):
            sel = valid[:, b]
            checked += sel.sum()
            assert np.all(_inside(robot, lo[sel, b], hi[sel, b], ok[sel, b], arm[sel, b]))
    assert checked > 15000
    # And tight: on cells 1e-7 rad wide about a configuration the intervals are narrower than 1e-5 rad.
    q = rng.uniform(robot.lower_rad, robot.upper_rad, (200, 6))
    v = wrist_direction(robot, q)
    la, lo_ = np.arcsin(v[:, 1]), np.arctan2(v[:, 2], v[:, 0])
    from gaik_sim.kinematics.forward import tool_points

    p = tool_points(robot, q)
    e_lo, e_hi, e_ok = arm_enclosure(
        robot, (la - 1e-7, la + 1e-7), (lo_ - 1e-7, lo_ + 1e-7), p - 1e-9, p + 1e-9
    )
    sol, valid = arm_ik(robot, p, q[:, 3:])
    hit = np.argmin(
        np.nan_to_num(np.abs(sol[..., :3] - q[:, None, :3]).sum(-1), nan=np.inf), axis=1
    )
    rows = np.arange(200)
    assert np.all(_inside(robot, e_lo[rows, hit], e_hi[rows, hit], e_ok[rows, hit], q[:, :3]))
    width = (e_hi - e_lo)[rows, hit]
    assert np.median(width) < 1e-5


def test_enclosures_hold_configurations_whose_box_reaches_joint_1s_axis(robot, rng):
    """A tool-point box that holds joint 1's axis (a user's point near the base's axis) is not dropped: the
    configurations of every tool point in it stay inside their branch's intervals."""
    q = rng.uniform(robot.lower_rad, robot.upper_rad, (3000, 6))
    from gaik_sim.kinematics.forward import tool_points

    p = tool_points(robot, q)
    v = wrist_direction(robot, q)
    la, lo_ = np.arcsin(np.clip(v[:, 1], -1, 1)), np.arctan2(v[:, 2], v[:, 0])
    box_lo, box_hi = p.copy(), p.copy()
    box_lo[:, :2], box_hi[:, :2] = np.minimum(p[:, :2], 0) - 1e-3, np.maximum(p[:, :2], 0) + 1e-3
    lo, hi, ok = arm_enclosure(
        robot, (la - 1e-6, la + 1e-6), (lo_ - 1e-6, lo_ + 1e-6), box_lo, box_hi
    )
    sol, valid = arm_ik(robot, p, q[:, 3:])
    d = np.nan_to_num(np.abs(sol[..., :3] - q[:, None, :3]).sum(-1), nan=np.inf)
    rows = np.flatnonzero(d.min(axis=1) < 1e-9)
    hit = np.argmin(d[rows], axis=1)
    assert len(rows) > 2000
    assert np.all(_inside(robot, lo[rows, hit], hi[rows, hit], ok[rows, hit], q[rows, :3]))


def test_outward_rounding_moves_by_at_least_k_ulp(rng):
    """down/up move every double, subnormals, zero and powers of two included, by at least k units in the last place."""
    x = np.concatenate(
        [
            rng.standard_normal(20000) * 10.0 ** rng.integers(-300, 300, 20000),
            [0.0, 5e-324, -5e-324],
            2.0 ** np.arange(-1074, 1000.0),
            -(2.0 ** np.arange(-1074, 1000.0)),
        ]
    )
    for k in (1, 4):
        lo, hi = x.copy(), x.copy()
        for _ in range(k):
            lo, hi = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
        assert np.all(down(x, k) <= lo) and np.all(up(x, k) >= hi)


def test_cell_radius_holds_every_direction_of_the_cell(rng):
    lat, lon = _random_cells(rng, 2000, 0.5)
    c, R = cell_directions(lat, lon)
    for _ in range(10):
        v = _directions(rng.uniform(*lat), rng.uniform(*lon))
        assert np.all(np.arccos(np.clip(np.sum(v * c, -1), -1, 1)) <= R + 1e-12)


def test_split_cells_cover_their_parent(rng):
    cells = initial_cells(BoundSettings(lat_cells=3, lon_cells=5))
    assert (
        cells[:, 0].min() == -np.pi / 2
        and cells[:, 1].max() == np.pi / 2
        and cells[:, 3].max() == np.pi
    )
    kids = split_cells(cells)

    def area(c):
        return np.sum((np.sin(c[:, 1]) - np.sin(c[:, 0])) * (c[:, 3] - c[:, 2]))

    assert area(kids) == pytest.approx(area(cells)) == pytest.approx(4 * np.pi)


def test_a_wrist_motion_turns_v_by_at_most_phi_rho_and_s_epsilon(robot, rng):
    """angle(v_a, v_b) <= |d phi| + |d rho| + s |d epsilon|, s = 0.196, and s cannot be smaller (epsilon alone)."""
    s = wrist_turn_factor(robot)
    assert s == pytest.approx(0.1 / np.hypot(0.5, 0.1))
    a = rng.uniform(robot.lower_rad[3:], robot.upper_rad[3:], (20000, 3))
    b = rng.uniform(robot.lower_rad[3:], robot.upper_rad[3:], (20000, 3))
    b[:5000] = a[:5000] + rng.normal(0, 0.01, (5000, 3))
    q = np.zeros((2, 20000, 6))
    q[0, :, 3:], q[1, :, 3:] = a, b
    va, vb = wrist_direction(robot, q[0]), wrist_direction(robot, q[1])
    angle = np.arccos(np.clip(np.sum(va * vb, 1), -1, 1))
    d = np.abs(a - b)
    assert np.all(angle <= d[:, 0] + d[:, 1] + s * d[:, 2] + 1e-12)
    eps_only = np.zeros((2, 6))
    eps_only[1, 5] = 1e-4
    v = wrist_direction(robot, eps_only)
    assert np.arccos(np.clip(v[0] @ v[1], -1, 1)) == pytest.approx(s * 1e-4, rel=1e-6)


def _states(robot, prob, j, cells):
    return point_states(robot, cells, prob.points_m[j], prob.limit_m[j] + 1e-9, BoundSettings())


@pytest.mark.slow
def test_states_at_the_point_out_of_reach_hold_its_configurations_with_ball_subcells(
    robot, points, rng
):
    """P9 (its ball cut into boxes) with time's settings (ball_subcells 2, boxes 2 x finer): the states of a
    small cell about a feasible configuration's reach direction hold its arm joints; their slack
    (`cell_slack`) bounds the widths."""
    prob = ExactProblem(robot, points, "time")
    settings = default_settings("time")
    assert settings.ball_subcells != settings.subcells
    q = feasible_samples(prob, 8, 40, sigma_rad=0.01, rng=int(rng.integers(1 << 30)))
    assert np.all(prob.distances(8, q) <= prob.limit_m[8])
    v = wrist_direction(robot, q)
    lat, lon = np.arcsin(v[:, 1]), np.arctan2(v[:, 2], v[:, 0])
    w, ww, mode = bound_weights(prob)
    for k in range(len(q)):
        size = 10 ** rng.uniform(-3, -2)
        la0, lo0 = lat[k] - rng.uniform(0, size), lon[k] - rng.uniform(0, size)
        cell = np.array([[max(la0, -np.pi / 2), la0 + size, lo0, lo0 + size]])
        lo, hi, _, r, _, _ = point_states(
            robot, cell, prob.points_m[8], prob.limit_m[8] + 1e-9, settings
        )
        assert np.any(np.all((lo <= q[k, :3]) & (q[k, :3] <= hi), axis=1)), k
        assert np.all(cell_slack(lo, hi, r, w, ww, mode) >= ((hi - lo) * w).max(axis=1))


@pytest.mark.slow
@pytest.mark.parametrize("objective", OBJECTIVES)
def test_pair_cost_never_exceeds_a_segment_of_two_configurations_it_holds(
    robot, points, rng, objective
):
    prob = ExactProblem(robot, points, objective)
    w, ww, mode = bound_weights(prob)
    cells = split_cells(split_cells(initial_cells(BoundSettings(lat_cells=24, lon_cells=48))))
    st = [_states(robot, prob, j, cells) for j in (0, 1)]
    L = reach_length_m(robot)
    for _ in range(300):
        pick = []
        for j in (0, 1):
            lo, hi, _, _, cell, _ = st[j]
            k = rng.integers(len(lo))
            # A configuration in state k: a direction of its cell, then its wrist and the arm branch it fits.
            for _ in range(50):
                la = rng.uniform(cells[cell[k], 0], cells[cell[k], 1])
                lo_ = rng.uniform(cells[cell[k], 2], cells[cell[k], 3])
                v = _directions(la, lo_)
                arm, excess = arm_from_reach(
                    robot, points[j], np.array([robot.paper_lengths_m[2], 0, 0]) + L * v
                )
                fits = [
                    b
                    for b in range(4)
                    if excess[b] <= 0
                    and _inside(
                        robot, lo[k : k + 1], hi[k : k + 1], np.array([True]), arm[b : b + 1]
                    )[0]
                    and np.all((arm[b] >= robot.lower_rad[:3]) & (arm[b] <= robot.upper_rad[:3]))
                ]
                if fits:
                    break
            if not fits:
                break
            pick.append((k, arm[fits[0]], v))
        if len(pick) < 2:
            continue
        (ka, arm_a, va), (kb, arm_b, vb) = pick
        lb = pair_cost([x[ka] for x in st[0][:4]], [x[kb] for x in st[1][:4]], w, ww, mode)
        ang = np.arccos(np.clip(va @ vb, -1, 1))
        d = np.abs(arm_a - arm_b)
        if mode == 3:
            # E: the arm's plus the least wrist energy over both fibres (epsilon every 1 deg)
            eps = np.radians(np.arange(-300.0, 300.0, 1.0))
            wa, wb = (wrist_fibre_points(robot, v, eps) for v in (va, vb))
            if not (len(wa) and len(wb)):  # v at the cap's rim: no wrist on this epsilon grid
                continue
            e = robot.energy_Ws_per_deg[3:] * (180.0 / np.pi)
            relaxed = d @ w + (np.abs(wa[:, None] - wb[None]) @ e).min()
        else:
            relaxed = max((d * w).max(), ang * ww) if mode == 1 else d @ w + ww * ang
        assert lb <= relaxed + 1e-9


def _brute_ring(states, w, ww, mode, lam=None):
    """Every ring: its segments' pair costs (node costs zeroed; shifted by the multipliers lam, if any, in the
    ring's direction) plus each chosen state's node cost once."""
    N = len(states)
    best, through = np.inf, [np.full(len(s[0]), np.inf) for s in states]
    for combo in itertools.product(*[range(len(s[0])) for s in states]):
        pick = [[x[combo[j]] for x in states[j][:4]] + [0.0] * (mode == 2) for j in range(N)]
        m = [None] * N if lam is None else [lam[j][combo[j]] for j in range(N)]
        cost = sum(
            pair_cost(pick[j], pick[(j + 1) % N], w, ww, mode, m[j], m[(j + 1) % N])
            for j in range(N)
        )
        if mode == 2:
            cost += sum(states[j][4][combo[j]] for j in range(N))
        best = min(best, cost)
        for j in range(N):
            through[j][combo[j]] = min(through[j][combo[j]], cost)
    return best, through


@pytest.mark.slow
@pytest.mark.parametrize(
    "mode,shifted",
    [(0, False), (1, False), (2, False), (3, False), (0, True), (2, True), (3, True)],
)
def test_ring_bounds_are_exact_against_brute_force(rng, mode, shifted):
    """Mode 2 (FF_combined) with node costs: the ring counts each point's once, also closed by groups; the sums
    also with multipliers (|lam_i| <= w_i, the shift's sign flipping with the pass's direction)."""

    def random_states(k):
        lo = rng.uniform(-1, 1, (k, 3))
        c = rng.normal(size=(k, 3))
        st = (
            lo,
            lo + rng.uniform(0, 0.3, (k, 3)),
            c / np.linalg.norm(c, axis=1, keepdims=True),
            rng.uniform(0, 0.2, k),
        )
        return (*st, rng.uniform(0, 1, k)) if mode == 2 else st

    w, ww = np.array([1.0, 2.0, 0.5]), 0.7
    if mode == 2:
        w, ww = np.array([1.0, 2.0, 0.5, 0.3, 1.5, 0.2]), np.array([0.7, 0.4])
    if mode == 3:
        ww = MODE3_WW
    for sizes in ((3, 4, 2), (4, 3, 5, 2)):
        states = [random_states(k) for k in sizes]
        lam = [rng.uniform(-1, 1, (k, 3)) * w[:3] for k in sizes] if shifted else None
        best, through = _brute_ring(states, w, ww, mode, lam)
        ring, got = ring_bounds(states, w, ww, mode, lam=lam)
        assert ring == pytest.approx(best, abs=1e-12)
        for j in range(len(sizes)):
            np.testing.assert_allclose(got[j], through[j], atol=1e-12)
        # pruning keeps what is below
        limited, got_lim = ring_bounds(states, w, ww, mode, limit=best + 0.05, lam=lam)
        assert limited == pytest.approx(best, abs=1e-12)
        for j in range(len(sizes)):
            below = through[j] <= best + 0.05
            np.testing.assert_allclose(got_lim[j][below], through[j][below], atol=1e-12)
        # closure relaxed: never above
        grouped, got_grp = ring_bounds(states, w, ww, mode, max_starts=1, lam=lam)
        assert grouped <= best + 1e-12 and all(
            np.all(g <= t + 1e-12) for g, t in zip(got_grp, through, strict=False)
        )


@pytest.mark.parametrize("mode", [0, 1, 2, 3])
def test_dp_step_equals_the_dense_min_plus_bit_for_bit(rng, mode):
    """`_step` (sorted sweeps with early stops, any valid slope) and `_scan` against the dense min-plus of the same pair
    costs: out[b, s] = min_a F[a, s] + cost(a, b), inf where that reaches cut - rest_b[b]; F with inf
    entries (unreachable start groups), limits that prune, clustered and wide intervals."""
    w, ww = np.array([1.0, 2.0, 0.5]), np.array([0.7])
    if mode == 2:
        w, ww = np.array([1.0, 2.0, 0.5, 0.3, 1.5, 0.2]), np.array([0.7, 0.4])
    if mode == 3:
        ww = MODE3_WW

    def packed(k, shift):
        lo = rng.uniform(-1, 1, (k, 3)) * rng.choice([0.05, 1.0], (k, 1)) + shift
        c = rng.normal(size=(k, 3))
        cols = [
            lo,
            lo + rng.uniform(0, 0.3, (k, 3)) ** 2,
            c / np.linalg.norm(c, axis=1, keepdims=True),
        ]
        cols += [rng.uniform(0, 0.2, (k, 1))] + [rng.uniform(0, 1, (k, 1))] * (mode == 2)
        if mode == 3:
            cols.append(polar_columns(cols[2], cols[3][:, 0], ww[4]))
        return np.ascontiguousarray(np.column_stack(cols))

    # valid slopes (arm part, u, wrist weight): a sum bounds by each joint's weight and the wrist's,
    # a max by one joint's only, FF_combined by its sum's and one joint's max weight
    signs = [np.array(x, dtype=float) for x in itertools.product((-1, 0, 1), repeat=3)]
    one = [x for x in signs if np.abs(x).sum() == 1]
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    if mode == 1:
        arms = [x * w for x in one]
    else:
        arms = (
            [x * w[:3] + np.abs(e) * x * w[3:] for x in signs for e in one]
            if mode == 2
            else [x * w for x in signs]
        )
    slopes = [
        np.concatenate([m, u, [ww[0] * k]]) for m in arms for k in (0, 1) if mode != 1 or k == 0
    ]
    slopes.append(_slope(*(packed(50, 0.0) for _ in range(2)), w, ww, mode))
    for na, nb, S in ((1, 1, 1), (40, 30, 1), (120, 90, 5), (60, 200, 3)):
        X, Y = packed(na, 0.0), packed(nb, rng.uniform(-0.5, 0.5, 3))
        F = rng.uniform(0, 2, (na, S))
        F[rng.random((na, S)) < 0.3] = np.inf
        cost = np.array(
            [
                [_cost_of(X[a : a + 1], Y[b : b + 1], w, ww, mode, -1, 1.0) for b in range(nb)]
                for a in range(na)
            ]
        )
        for cut, rest in (
            (np.inf, np.zeros(nb)),
            (2.5, rng.uniform(0, 1.5, nb)),
            (1.0, np.zeros(nb)),
        ):
            dense = np.min(F[:, None, :] + cost[:, :, None], axis=0)  # (nb, S)
            dense[dense >= (cut - rest)[:, None]] = np.inf
            for mu in slopes:
                got = _step(F, X, Y, w, ww, mode, cut, rest, mu, -1, 1.0, 0.0)
                assert np.array_equal(got, dense), (na, nb, S, cut, mu)
            # the partial-cost scan of the sums' exact passes: equal here (a partial sum it keeps at a
            # rounding tie could only be lower)
            assert np.array_equal(
                _scan(F, X, Y, w, ww, mode, cut, rest, -1, 1.0, 0.0, 0.0), dense
            ), (na, nb, S, cut)


def _exhaustive_grid_optimum(robot, prob, wrists):
    """The best closed cycle through prob's (reachable) points with every wrist of the grid and every valid
    arm branch at each point: exhaustive over the (small) grid, an upper bound of the true optimum."""
    sol, valid = arm_ik(robot, prob.points_m[:, None, :], wrists[None])
    banks = [sol[j][valid[j]] for j in range(prob.n_points)]
    crit = {"time": 0, "angle": 1, "energy": 2}[prob.objective]

    def seg(a, b):
        d = np.abs(a[:, None] - b[None])
        return [
            (np.degrees(d) / robot.velocity_deg_s).max(-1),
            d.sum(-1),
            (np.degrees(d) * robot.energy_Ws_per_deg).sum(-1),
        ][crit]

    N = len(banks)
    acc = seg(banks[0], banks[1])  # (a0, a1) -> best over the path from a0
    for j in range(1, N - 1):
        acc = np.min(acc[:, :, None] + seg(banks[j], banks[j + 1])[None], axis=1)
    ring = acc + seg(banks[N - 1], banks[0]).T
    return float(np.min(ring))


@pytest.mark.slow
@pytest.mark.parametrize("objective,gap", [("angle", 0.045), ("energy", 0.16), ("time", 0.08)])
def test_bound_on_a_reduced_instance_is_below_its_optima_and_close(robot, points, objective, gap):
    """Three reachable points (P1-P3): the exhaustive optimum over a coarse wrist grid (every arm branch) and
    a short exact search are feasible cycles, so the bound must stay below both at every iteration, and
    after six iterations within the stated gap of the better (the gaps as measured: the relaxation of
    the wrist is weakest for energy, see the README)."""
    prob = ExactProblem(robot, points[:3], objective)
    g = np.linspace(-np.pi, np.pi, 13)[:-1]
    wrists = np.array(list(itertools.product(g, np.linspace(-2.0, 2.0, 9), [0.0])))
    search = CycleSearch(prob, SearchSettings(relaxed_directions=0), seed=0)
    for _ in range(10):
        search.step()
    best = min(_exhaustive_grid_optimum(robot, prob, wrists), search.best_fitness)
    bound = BoundSearch(
        prob, best, default_settings(objective), reference=search.best_x.reshape(3, 6)
    )
    for _ in range(6):
        bound.step()
        assert bound.bound <= best
    assert (best - bound.bound) / best <= gap


@pytest.fixture(scope="module")
def bounds(robot, points):
    """A few iterations of the bound on the paper's points, per objective."""
    out = {}
    for objective in BOUND_OBJECTIVES:
        prob = ExactProblem(robot, points, objective)
        q = load_solution(MODELS_DIR / "solutions" / f"gaik-{objective}.json", robot).joints_rad
        best = float(prob.evaluate(q.reshape(1, -1))[0])
        search = BoundSearch(prob, best, default_settings(objective), reference=q)
        for _ in range(2):
            search.step()
        out[objective] = (prob, search)
    return out


@pytest.mark.slow
def test_bound_never_exceeds_a_feasible_cycle(robot, points, bounds, rng):
    prob = bounds["angle"][0]
    cycles = random_feasible_cycles(robot, points, 200, rng, fallback_rad=prob.nearest_q_rad)
    near = random_feasible_cycles(
        robot,
        points,
        200,
        rng,
        around_rad=load_solution(MODELS_DIR / "solutions" / "gaik-angle.json", robot).joints_rad,
        spread_rad=0.05,
        fallback_rad=prob.nearest_q_rad,
    )
    committed = [
        load_solution(MODELS_DIR / "solutions" / f"gaik-{o}.json", robot).joints_rad
        for o in ("time", "angle", "energy", "combined")
    ]
    allq = np.concatenate([cycles, near, np.array(committed)])
    for p, search in bounds.values():
        values = p.evaluate(allq.reshape(len(allq), -1))
        feasible = np.isfinite(values)
        assert feasible.sum() >= 300
        assert np.isfinite(search.bound) and search.bound > 0
        assert np.all(values[feasible] >= search.bound)


def _exit_code(argv):
    try:
        return bound_main(argv)
    except SystemExit as exc:  # argparse's usage errors
        return exc.code


@pytest.mark.slow
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    out = tmp_path / "b.json"
    cases = [
        ["--objective", "distance", "--out", str(out)],
        ["--objective", "angle", "--time-limit", "-1", "--out", str(out)],
        ["--objective", "angle", "--solution", str(tmp_path / "missing.json"), "--out", str(out)],
        [
            "--objective",
            "angle",
            "--solution",
            str(MODELS_DIR / "solutions" / "paper-angle.json"),
            "--out",
            str(out),
        ],
        ["--objective", "angle", "--resume", "--out", str(out)],
    ]
    for argv in cases:
        assert _exit_code(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and err.startswith("bound-cycle: error"), err
        assert not out.exists()


@pytest.mark.slow
def test_cli_resume_equals_a_straight_run_and_refuses_other_settings(tmp_path, capsys):
    straight, split = tmp_path / "straight.json", tmp_path / "split.json"
    assert (
        bound_main(["--objective", "angle", "--iterations", "3", "--out", str(straight), "--quiet"])
        == 0
    )
    assert (
        bound_main(["--objective", "angle", "--iterations", "1", "--out", str(split), "--quiet"])
        == 0
    )
    # exists
    assert (
        bound_main(["--objective", "angle", "--iterations", "1", "--out", str(split), "--quiet"])
        == 2
    )
    assert (
        bound_main(["--objective", "angle", "--iterations", "2", "--out", str(split), "--resume"])
        == 0
    )
    captured = capsys.readouterr()
    assert "iteration 3: bound" in captured.err and "gap" in captured.out
    a, b = json.loads(straight.read_text()), json.loads(split.read_text())
    assert a["format"] == "gaik-sim/bound@1" and a["iterations"] == b["iterations"] == 3
    for key in ("bound", "cells", "open_cells", "closed_cells", "gap", "best_known", "settings"):
        assert a[key] == b[key], key
    assert 0 < a["gap"] < 1 and a["bound"] < a["best_known"]["value"]
    assert (
        bound_main(["--objective", "energy", "--iterations", "1", "--out", str(split), "--resume"])
        == 2
    )
    assert "another objective" in capsys.readouterr().err


@pytest.mark.slow
def test_a_bound_file_past_the_input_limit_still_resumes(tmp_path):
    """Other inputs stop at 32 MiB; a long run's own bound file may outgrow that and must resume."""
    from gaik_sim.fileio import MAX_INPUT_BYTES

    out = tmp_path / "b.json"
    argv = ["--objective", "angle", "--iterations", "1", "--out", str(out), "--quiet"]
    assert bound_main(argv) == 0
    with out.open("a") as f:  # trailing whitespace: the same JSON document, past the limit
        f.write(" " * (MAX_INPUT_BYTES + 1))
    assert out.stat().st_size > MAX_INPUT_BYTES
    assert bound_main(argv + ["--resume"]) == 0
    assert json.loads(out.read_text())["iterations"] == 2
