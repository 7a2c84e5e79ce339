"""Local refinement of an exact-formulation cycle: sequential linear programming (SLP) with a trust region.

T, A and E are piecewise linear in the joint angles (maxima and absolute values of differences), so
their local optima sit on kinks (a joint that does not move in a segment, two joints that tie for the
slowest). A linear program over the joint steps finds such vertices directly: minimise the linearised
criterion (epigraph variables for |dq| and the per-segment max) subject to the linearised positioning
constraints (J_j dq_j = -r_j for a reachable point, grad D_j . dq_j <= limit_j - D_j for one out of
reach), the joint ranges and a trust region |dq| <= radius. Each step is pulled back onto the
constraint set by `kinematics.inverse.solve_ik` and kept only if the true criterion falls. scipy's HiGHS solves the LPs.
"""

from __future__ import annotations

import numpy as np

from ..kinematics.inverse import jacobian, solve_ik
from ..problems.analytic import ExactProblem

__all__ = ["refine_cycle"]


def _lp_step(problem: ExactProblem, q: np.ndarray, radius: float) -> np.ndarray | None:
    """The LP step (N, 6) [rad] for cycle q (N, 6), or None if the LP fails."""
    # here: scipy.optimize takes about 0.7 s to import, a GA run (which never refines) does without it
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix

    robot = problem.robot
    N = problem.n_points
    n = 6 * N
    wT, wA, wE = problem.segment_weights
    deg = 180.0 / np.pi
    # z = [delta (n), s (n), t (N)]; s[j, i] >= |q[k, i] + delta[k, i] - q[j, i] - delta[j, i]|, k = j + 1 mod N.
    nz = 2 * n + N
    c = np.zeros(nz)
    c[n : 2 * n] = np.tile(wA + wE * deg * robot.energy_Ws_per_deg, N)
    c[2 * n :] = wT
    rows, cols, vals, b_ub = [], [], [], []
    r = 0
    seg = np.arange(n)
    j_idx, i_idx = seg // 6, seg % 6
    k_idx = (j_idx + 1) % N
    dq = q[k_idx, i_idx] - q[j_idx, i_idx]
    for sign in (1.0, -1.0):
        rr = r + seg
        rows += [rr, rr, rr]
        cols += [k_idx * 6 + i_idx, j_idx * 6 + i_idx, n + seg]
        vals += [np.full(n, sign), np.full(n, -sign), np.full(n, -1.0)]
        b_ub.append(-sign * dq)
        r += n
    if wT:
        rr = r + seg
        rows += [rr, rr]
        cols += [n + seg, 2 * n + j_idx]
        vals += [deg / robot.velocity_deg_s[i_idx], np.full(n, -1.0)]
        b_ub.append(np.zeros(n))
        r += n
    p, J = jacobian(robot, q)
    resid = p - problem.points_m
    dist = np.linalg.norm(resid, axis=1)
    eq_rows, eq_cols, eq_vals, b_eq = [], [], [], []
    e = 0
    for j in range(N):
        if problem.reachable[j]:
            for a in range(3):
                eq_rows.append(np.full(6, e))
                eq_cols.append(6 * j + np.arange(6))
                eq_vals.append(J[j, a])
                b_eq.append([-resid[j, a]])
                e += 1
        else:
            grad = resid[j] @ J[j] / dist[j]
            rows.append(np.full(6, r))
            cols.append(6 * j + np.arange(6))
            vals.append(grad)
            b_ub.append([problem.limit_m[j] - dist[j]])
            if problem.objective == "combined":
                c[6 * j : 6 * j + 6] += grad * problem.weights.D_scale
            r += 1
    A_ub = coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r, nz)
    ).tocsr()
    A_eq = None
    if e:
        A_eq = coo_matrix(
            (np.concatenate(eq_vals), (np.concatenate(eq_rows), np.concatenate(eq_cols))),
            shape=(e, nz),
        ).tocsr()
    qf = q.reshape(-1)
    lo = np.maximum(np.tile(robot.lower_rad, N) - qf, -radius)
    hi = np.minimum(np.tile(robot.upper_rad, N) - qf, radius)
    lo, hi = np.minimum(lo, 0.0), np.maximum(hi, 0.0)
    bounds = np.concatenate([np.stack([lo, hi], 1), np.tile([0.0, np.inf], (n + N, 1))])
    res = linprog(
        c,
        A_ub=A_ub,
        b_ub=np.concatenate(b_ub),
        A_eq=A_eq,
        b_eq=None if A_eq is None else np.concatenate(b_eq),
        bounds=bounds,
        method="highs",
    )
    if res.status != 0:
        return None
    return res.x[:n].reshape(N, 6)


def _retract(problem: ExactProblem, q: np.ndarray) -> np.ndarray:
    """Pull a cycle back onto the positioning constraints (reachable points exactly, the rest within limits)."""
    q_new, _ = solve_ik(problem.robot, problem.points_m, q, iterations=20, tol_m=1e-11)
    keep = ~problem.reachable & (problem.distances_all(q) <= problem.limit_m)
    return np.where(keep[:, None], q, q_new)


def refine_cycle(
    problem: ExactProblem,
    x: np.ndarray,
    *,
    iterations: int = 40,
    radius: float = 0.05,
    min_radius: float = 1e-7,
) -> tuple[np.ndarray, float, int]:
    """SLP refinement of one feasible cycle x (N*6,) [rad]. Returns (x, value, LPs solved); never worse than x."""
    q = np.asarray(x, dtype=float).reshape(problem.n_points, 6).copy()
    f = float(problem.evaluate(q.reshape(1, -1))[0])
    lps = 0
    for _ in range(iterations):
        if radius < min_radius:
            break
        step = _lp_step(problem, q, radius)
        lps += 1
        if step is None:
            radius *= 0.3
            continue
        cand = _retract(
            problem, np.clip(q + step, problem.robot.lower_rad, problem.robot.upper_rad)
        )
        fc = float(problem.evaluate(cand.reshape(1, -1))[0])
        if np.isfinite(fc) and fc < f - 1e-12:
            q, f = cand, fc
            radius = min(radius * 1.5, 0.5)
        else:
            radius *= 0.3
    return q.reshape(-1), f, lps
