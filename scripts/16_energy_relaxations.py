"""Grid optima of relaxations of the energy objective's wrist cost, against the best known cycle.

    python scripts/16_energy_relaxations.py [--directions 2000] [--modes turn polar ends states exact]
        [--pieces 4 8 16] [--local DEG N] [--eps-step DEG] [--samples 128] [--p9-free] [--explain]

Prints the fibre's check against forward kinematics (largest direction error over 2,000 random
configurations), the polar bound's check (least true wrist energy minus the bound over 200,000 random
pairs of wrists, >= 0 where valid), then per relaxation its cheapest closed cycle on one grid (exact
min-plus DP around the ring; not a bound: the continuous optimum may lie between grid points) as E
[W*s], its distance below gaik-energy's E and the CPU time. A state is (reach direction v, arm branch)
at a reachable point (v on a Fibonacci grid over the cap), a configuration within the limit at P9
(`search.relaxation.feasible_samples`, half about the nearest configuration, half about gaik-energy's;
its exact wrist, or with --p9-free its v alone). The arm's cost is sum e_i |d q_i| always; the wrist's
(phi, rho, epsilon with v fixed: the fibre of v, `kinematics.inverse.wrist_fibre`) is charged as
  turn:       min(e_phi, e_rho, e_eps / s) x angle(v_a, v_b), the turn bound (alone before mode 3);
  polar:      the larger of turn and `bound.polar.polar_cost` (v's polar angle and azimuth about the
              forearm axis, the bound's mode 3 at zero radii; polar0: epsilon free, k = 0);
  ends K:     the larger of turn and the least weighted gap of phi, rho, epsilon between K epsilon
              pieces of the two fibres (each segment picks its own wrist at each end; phi and rho per
              piece, rho branch and turn of phi enclosed by sampling epsilon every 0.25 deg);
              polar+ends K: the largest of the three;
  states K:   the same pieces (and turn) as states of the DP (one piece per point for both its segments);
  exact:      one-configuration states, epsilon on a grid (--eps-step) with phi and rho in closed form:
              the exact energy of the grid's cycles.
--local DEG N: v only within DEG of gaik-energy's v at each point (N directions there), epsilon within
DEG of gaik-energy's (K pieces over that): an upper estimate of each relaxation's optimum (its global
one may lie elsewhere), small enough for the costly modes. --explain: per segment of each v-only
optimum, the directions, the arm's energy, the turn and polar charges and the least wrist energy over
the two fibres (epsilon every 0.5 deg).
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from gaik_sim.bound.polar import polar_columns, polar_cost, polar_weights
from gaik_sim.kinematics.inverse import (
    arm_from_reach,
    paper_lengths,
    reach_length_m,
    wrist_fibre,
)
from gaik_sim.model.points import load_points
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.problems.analytic import ExactProblem
from gaik_sim.search.relaxation import (
    cap_rad,
    feasible_samples,
    fibonacci_directions,
    lower_row,
    relaxed_weights,
    wrist_direction,
    wrist_turn_factor,
)
from gaik_sim.solution import load_solution

PIECE_STEP_RAD = np.radians(0.25)  # sampling step of epsilon inside a piece


def fibre_check(robot, n: int = 2000) -> float:
    """Largest |v(fibre) - v| over n random configurations, both rho branches (forward kinematics)."""
    q = np.random.default_rng(1).uniform(robot.lower_rad, robot.upper_rad, (n, 6))
    v = wrist_direction(robot, q)
    phi, rho = wrist_fibre(robot, v, q[:, 5])
    err = 0.0
    for k in range(2):
        qq = q.copy()
        qq[:, 3], qq[:, 4] = phi[:, k], rho[:, k]
        err = max(err, float(np.abs(wrist_direction(robot, qq) - v).max()))
    return err


@numba.njit(cache=True)
def _polar_block(A, B, pw):
    """`bound.polar.polar_cost` between every row of A and of B (their `polar_columns` from column 0)."""
    out = np.empty((A.shape[0], B.shape[0]))
    for i in range(A.shape[0]):
        for j in range(B.shape[0]):
            out[i, j] = polar_cost(A, i, B, j, 0, pw)
    return out


@numba.njit(cache=True)
def _polar_pairs(A, B, pw):
    out = np.empty(A.shape[0])
    for i in range(A.shape[0]):
        out[i] = polar_cost(A, i, B, i, 0, pw)
    return out


def polar_bound(robot, va: np.ndarray, vb: np.ndarray, trade: bool = True, pairs: bool = False):
    """`bound.polar.polar_cost` [W*s] between the directions va (M, 3) and vb (N, 3) at zero radii: (M, N),
    or with pairs (M = N) row by row (M,); trade False: epsilon free (k = 0)."""
    e = robot.energy_Ws_per_deg[3:] * (180.0 / np.pi)
    s = wrist_turn_factor(robot)
    pw = polar_weights(e, s)
    pw[2] = pw[2] if trade else 0.0
    cols = [np.ascontiguousarray(polar_columns(v, np.zeros(len(v)), s)) for v in (va, vb)]
    return (_polar_pairs if pairs else _polar_block)(cols[0], cols[1], pw)


def polar_check(robot, n: int = 200000, trade: bool = True) -> float:
    """Smallest true wrist energy minus `polar_bound` over n random pairs of wrists [W*s] (>= 0: valid);
    half the pairs close, a quarter with phi's or epsilon's change alone."""
    gen = np.random.default_rng(2)
    lo, hi = robot.lower_rad, robot.upper_rad
    qa, qb = gen.uniform(lo, hi, (n, 6)), gen.uniform(lo, hi, (n, 6))
    near = gen.random(n) < 0.5  # half of the pairs close
    qb[near] = np.clip(qa[near] + 0.05 * gen.standard_normal((near.sum(), 6)), lo, hi)
    one = gen.random(n) < 0.25
    qb[one, 4] = qa[one, 4]
    keep_phi = one & (gen.random(n) < 0.5)
    qb[keep_phi, 3] = qa[keep_phi, 3]
    e = robot.energy_Ws_per_deg[3:] * (180.0 / np.pi)
    true = np.abs(qb[:, 3:] - qa[:, 3:]) @ e
    va, vb = wrist_direction(robot, qa), wrist_direction(robot, qb)
    bound = np.concatenate(
        [
            np.diag(polar_bound(robot, va[i : i + 500], vb[i : i + 500], trade))
            for i in range(0, n, 500)
        ]
    )
    return float(np.min(true - bound))


def fibre_pieces(robot, V: np.ndarray, intervals: np.ndarray) -> list[np.ndarray]:
    """Per direction of V (M, 3), its wrist pieces (P, 6): (lo, hi) of phi, rho, epsilon [rad] over each
    epsilon interval intervals[k] (K, 2) (sampled), per rho branch and turn of phi, inside the ranges."""
    lo, hi = robot.lower_rad[3:], robot.upper_rad[3:]
    out = [[] for _ in range(len(V))]
    for e0, e1 in intervals:
        eps = np.linspace(e0, e1, max(2, int(np.ceil((e1 - e0) / PIECE_STEP_RAD)) + 1))
        phi, rho = wrist_fibre(robot, V[:, None, :], eps[None, :])  # (M, m, 2)
        phi = np.unwrap(phi, axis=1)
        for b in range(2):
            for turn in (-2, -1, 0, 1, 2):
                w = np.stack(
                    [
                        phi[..., b] + 2 * np.pi * turn,
                        rho[..., b],
                        np.broadcast_to(eps, phi.shape[:2]),
                    ],
                    -1,
                )
                ok = np.all((w >= lo) & (w <= hi), axis=-1)
                for i in np.flatnonzero(ok.any(axis=1)):
                    x = w[i, ok[i]]
                    out[i].append(np.concatenate([x.min(0), x.max(0)])[[0, 3, 1, 4, 2, 5]])
    return [np.array(p).reshape(-1, 6) for p in out]


@numba.njit(cache=True)
def _gap_cost(a, b, w):
    c = 0.0
    for k in range(3):
        g = max(a[2 * k] - b[2 * k + 1], b[2 * k] - a[2 * k + 1], 0.0)
        c += w[k] * g
    return c


@numba.njit(cache=True)
def _wrist_matrix(P, start, w):
    """W[i, j] = least weighted gap between the pieces P[start[i]:start[i+1]] and P[start[j]:start[j+1]]."""
    n = start.shape[0] - 1
    W = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(i, n):
            best = np.inf
            for p in range(start[i], start[i + 1]):
                for q in range(start[j], start[j + 1]):
                    c = _gap_cost(P[p], P[q], w)
                    if c < best:
                        best = c
            W[i, j] = best
            W[j, i] = best
    return W


@numba.njit(cache=True)
def _forward(F, fmin, limit, arm_a, x_a, arm_b, x_b, w_arm, w_wrist, w_turn, W, first):
    """out[b, s] = min_a F[a, s] + cost(a, b) (fmin: F's row minima); the wrist's cost W[x_a, x_b] (x:
    direction indices, one column) or the larger of the weighted gap of x's wrist intervals (columns
    0-5) and w_turn times the angle between its directions (columns 6-8); first: F is the identity."""
    out = np.full((arm_b.shape[0], F.shape[1]), np.inf)
    for b in range(arm_b.shape[0]):
        for a in range(arm_a.shape[0]):
            if fmin[a] > limit:
                continue
            c = 0.0
            for j in range(3):
                c += w_arm[j] * abs(arm_a[a, j] - arm_b[b, j])
            if x_a.shape[1] == 1:
                c += W[int(x_a[a, 0]), int(x_b[b, 0])]
            else:
                xa, xb = x_a[a], x_b[b]
                dot = xa[6] * xb[6] + xa[7] * xb[7] + xa[8] * xb[8]
                cx = xa[7] * xb[8] - xa[8] * xb[7]
                cy = xa[8] * xb[6] - xa[6] * xb[8]
                cz = xa[6] * xb[7] - xa[7] * xb[6]
                turn = w_turn * np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), dot)
                c += max(_gap_cost(xa, xb, w_wrist), turn)
            if fmin[a] + c <= limit:
                lower_row(out[b], F[a], c, a, first)
    return out


def ring_optimum(states, w_arm, w_wrist, w_turn, W, limit) -> tuple[float, list[int]]:
    """The cheapest closed ring over per-point states (arm (S, 3), wrist key (S, 1) or (S, 9)) and, for
    the W lookup (one key column), the state it takes at each point (else [])."""
    N = len(states)
    start = int(np.argmin([len(a) for a, _ in states]))
    order = [(start + k) % N for k in range(N)]
    Fs = [np.zeros((len(states[start][0]),) * 2)]
    for k in range(N):
        a, b = states[order[k]], states[order[(k + 1) % N]]
        F = Fs[-1]
        Fs.append(_forward(F, F.min(axis=1), limit, *a, *b, w_arm, w_wrist, w_turn, W, k == 0))
    total = np.diag(Fs[N])
    s0 = int(np.argmin(total))
    if states[0][1].shape[1] != 1 or not np.isfinite(total[s0]):
        return float(total[s0]), []
    pick = {start: s0}
    nxt = start
    for k in range(N - 1, 0, -1):  # back along the ring: the predecessor that attains F
        j = order[k]
        arm, key = states[j]
        cost = np.abs(arm - states[nxt][0][pick[nxt]]) @ w_arm
        cost = cost + W[key[:, 0].astype(int), int(states[nxt][1][pick[nxt], 0])]
        pick[j] = int(np.argmin(Fs[k][:, s0] + cost))
        nxt = j
    return float(total[s0]), [pick[j] for j in range(N)]


def p9_samples(problem: ExactProblem, best: np.ndarray, j: int, n: int) -> np.ndarray:
    """n configurations within point j's limit: half about its nearest configuration, half about the best
    cycle's (both kept exactly)."""
    near = feasible_samples(problem, j, n // 2)
    saved = problem.nearest_q_rad[j].copy()
    problem.nearest_q_rad[j] = best[j]
    try:
        around = feasible_samples(problem, j, n - len(near), rng=1)
    finally:
        problem.nearest_q_rad[j] = saved
    return np.concatenate([near, around])


def build(problem, best, args):
    """The directions V (M, 3), their exact wrists (M, 3) (NaN for grid directions: their fibre is free)
    and per point the arm joints (S, 3) and direction index (S,) of its states."""
    robot = problem.robot
    reach = paper_lengths(robot, "the reach")[2] * np.eye(3)[0]
    v_best = wrist_direction(robot, best)
    shared = fibonacci_directions(args.directions, cap_rad(robot))
    V_all, exact, arms, idx = [], [], [], []
    offset = 0
    for j in range(problem.n_points):
        if problem.reachable[j]:
            if args.local is None and offset > 0:
                V = shared
                base = 0
            else:
                V = (
                    shared
                    if args.local is None
                    else fibonacci_directions(
                        int(args.local[1]), np.radians(args.local[0]), v_best[j]
                    )
                )
                base = offset
                V_all.append(V)
                exact.append(np.full((len(V), 3), np.nan))
                offset += len(V)
            arm, excess = arm_from_reach(
                robot, problem.points_m[j], reach + reach_length_m(robot) * V
            )
            ok = (excess <= 0.0) & np.all(
                (arm >= robot.lower_rad[:3]) & (arm <= robot.upper_rad[:3]), axis=-1
            )
            arms.append(np.ascontiguousarray(arm[ok]))
            idx.append(base + np.nonzero(ok)[0])
        else:
            q = p9_samples(problem, best, j, args.samples)
            V_all.append(wrist_direction(robot, q))
            exact.append(q[:, 3:])
            arms.append(np.ascontiguousarray(q[:, :3]))
            idx.append(offset + np.arange(len(q)))
            offset += len(q)
    return np.concatenate(V_all), np.concatenate(exact), arms, idx


def eps_intervals(robot, args, best, K: int, step_deg: float = 0.0) -> np.ndarray:
    """epsilon's K pieces (K, 2) [rad] over its range (or --local DEG about the best cycle's epsilon), or
    with step_deg its grid as zero-width pieces."""
    lo, hi = robot.lower_rad[5], robot.upper_rad[5]
    if args.local is not None:
        d = np.radians(args.local[0])
        lo, hi = max(best[0, 5] - d, lo), min(best[0, 5] + d, hi)
    if step_deg:
        e = np.arange(lo, hi, np.radians(step_deg))
        return np.stack([e, e], -1)
    edges = np.linspace(lo, hi, K + 1)
    return np.stack([edges[:-1], edges[1:]], -1)


def run_mode(problem, best, args, mode, K, built, w_arm, w_wrist, limit) -> tuple[float, list[int]]:
    """The grid optimum [W*s] of one relaxation (see the module's docstring) and, for the v-only ones
    (turn, polar, ends), the state it takes at each point."""
    V, exact, arms, idx = built
    robot = problem.robot
    keys = [i[:, None].astype(float) for i in idx]
    w_turn = relaxed_weights(problem)[1]
    W = np.empty((len(V), len(V)))
    for r in range(0, len(V), 256):  # rows in blocks: (M, M, 3) temporaries would not fit
        a = V[r : r + 256, None]
        W[r : r + 256] = w_turn * np.arctan2(
            np.linalg.norm(np.cross(a, V[None]), axis=-1), np.sum(a * V[None], axis=-1)
        )
        if mode in ("polar", "polar0", "polar+ends"):
            W[r : r + 256] = np.maximum(
                W[r : r + 256], polar_bound(robot, a[:, 0], V, mode != "polar0")
            )
    if mode in ("turn", "polar", "polar0"):
        return ring_optimum(list(zip(arms, keys, strict=True)), w_arm, w_wrist, w_turn, W, limit)
    free = np.isnan(exact[:, 0]) | args.p9_free
    iv = eps_intervals(robot, args, best, K, args.eps_step if mode == "exact" else 0.0)
    grid_pieces = iter(fibre_pieces(robot, V[free], iv))
    pieces = [next(grid_pieces) if free[i] else np.repeat(exact[i], 2)[None] for i in range(len(V))]
    if mode in ("ends", "polar+ends"):
        start = np.concatenate([[0], np.cumsum([len(p) for p in pieces])])
        W = np.maximum(
            W, _wrist_matrix(np.ascontiguousarray(np.concatenate(pieces)), start, w_wrist)
        )
        return ring_optimum(list(zip(arms, keys, strict=True)), w_arm, w_wrist, w_turn, W, limit)
    states = []
    for a, i in zip(arms, idx, strict=True):
        rows = np.array([n for n, ii in enumerate(i) for _ in pieces[ii]], dtype=int)
        wr = np.concatenate(
            [np.hstack([pieces[ii], np.tile(V[ii], (len(pieces[ii]), 1))]) for ii in i]
        )
        states.append((np.ascontiguousarray(a[rows]), np.ascontiguousarray(wr)))
    return ring_optimum(states, w_arm, w_wrist, w_turn, np.zeros((1, 1)), limit)


def explain(problem, built, picks, w_arm, w_wrist) -> None:
    """Per segment of a v-only relaxation's cycle: the directions' polar angles and azimuths about x
    [deg], the arm's energy, the turn and polar charges and the least wrist energy over epsilon every
    0.5 deg (both fibres, v alone) [W*s]."""
    V, _, arms, idx = built
    robot = problem.robot
    e_turn = relaxed_weights(problem)[1]
    eps = np.radians(np.arange(-300.0, 300.0001, 0.5))
    N = problem.n_points
    for j in range(N):
        k = (j + 1) % N
        a, b = idx[j][picks[j]], idx[k][picks[k]]
        va, vb = V[a], V[b]
        pa, pb = (fibre_pieces(robot, v[None], np.stack([eps, eps], -1))[0] for v in (va, vb))
        both = np.ascontiguousarray(np.concatenate([pa, pb]))
        fine = _wrist_matrix(both, np.array([0, len(pa), len(both)]), w_wrist)[0, 1]
        th = np.degrees([np.arctan2(np.hypot(v[1], v[2]), v[0]) for v in (va, vb)])
        al = np.degrees([np.arctan2(v[2], v[1]) for v in (va, vb)])
        arm = np.abs(arms[j][picks[j]] - arms[k][picks[k]]) @ w_arm
        turn = e_turn * np.arctan2(np.linalg.norm(np.cross(va, vb)), va @ vb)
        polar = float(polar_bound(robot, va[None], vb[None])[0, 0])
        print(
            f"    P{j + 1}-P{k + 1}: theta {th[0]:6.1f} {th[1]:6.1f}, alpha {al[0]:7.1f} {al[1]:7.1f}; arm {arm:7.1f}, "
            f"turn {turn:7.1f}, polar {polar:7.1f}, least wrist {fine:7.1f}"
        )


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--directions", type=int, default=2000)
    ap.add_argument("--pieces", type=int, nargs="+", default=[4, 8, 16])
    ap.add_argument("--modes", nargs="+", default=["turn", "ends"])
    ap.add_argument("--local", type=float, nargs=2, default=None, metavar=("DEG", "N"))
    ap.add_argument("--eps-step", type=float, default=2.0, help="epsilon's grid step [deg] (exact)")
    ap.add_argument("--samples", type=int, default=128, help="configurations at P9")
    ap.add_argument("--explain", action="store_true", help="the segments of each v-only optimum")
    ap.add_argument(
        "--p9-free",
        action="store_true",
        help="P9's samples by their v alone (ends, states: its fibre)",
    )
    ap.add_argument(
        "--limit-factor", type=float, default=1.02, help="cycles above x best not followed"
    )
    args = ap.parse_args(argv)
    robot = load_robot()
    problem = ExactProblem(robot, load_points(), "energy")
    best = load_solution(MODELS_DIR / "solutions" / "gaik-energy.json", robot).joints_rad
    e_best = float(problem.evaluate(best.reshape(1, -1))[0])
    print(f"fibre against forward kinematics: largest direction error {fibre_check(robot):.1e}")
    for trade in (False, True):
        print(
            f"polar bound (trade {trade}): least true wrist energy minus the bound over random pairs "
            f"{polar_check(robot, trade=trade):.3g} W*s"
        )
    e = robot.energy_Ws_per_deg * (180.0 / np.pi)
    w_arm = np.ascontiguousarray(e[:3])
    w_wrist = np.ascontiguousarray(e[3:])
    built = build(problem, best, args)
    grid = (
        f"local {args.local[0]:g} deg, {int(args.local[1])} per point"
        if args.local
        else f"{args.directions} directions"
    )
    print(f"grid: {grid}, {args.samples} configurations at P9; best known E {e_best:.1f} W*s")
    rows = []
    for mode in args.modes:
        for K in args.pieces if mode in ("ends", "states", "polar+ends") else [0]:
            t0 = time.process_time()
            value, picks = run_mode(
                problem, best, args, mode, K, built, w_arm, w_wrist, args.limit_factor * e_best
            )
            cpu = time.process_time() - t0
            label = f"{mode} {K}" if K else mode
            rows.append({"mode": label, "E_Ws": value, "cpu_s": cpu})
            print(
                f"  {label:<10} optimum {value:10.1f} W*s, {100 * (1 - value / e_best):6.2f} % below, {cpu:.0f} s CPU",
                flush=True,
            )
            if args.explain and picks:
                explain(problem, built, picks, w_arm, w_wrist)
    return rows


if __name__ == "__main__":
    main()
