"""The largest profile on a chain of knots under two-variable rows: a reachability sweep (TOPP-RA's).

M chains of knots 0..K with y_0 = y_K = 0 and 0 <= y_i <= 1; piece i couples y_i and y_{i+1} by rows
lower <= left y_i + right y_{i+1} <= upper. Maximising sum y is an LP. The sweep (Pham & Pham 2018,
"A new approach to time-optimal path parameterization based on reachability analysis") solves it in
O(K): a backward pass gives each knot's controllable interval [lo_i, hi_i], the y_i from which some
y_{i+1} in knot i+1's interval satisfies piece i's rows (a polygon projected onto y_i, exactly:
Fourier-Motzkin over every pair of an upper and a lower bound on y_{i+1}); a forward pass takes, from
y_0 = 0, the largest y_{i+1} reachable from y_i within knot i+1's interval.

When is that the LP's optimum? Scale each row so that h = |right| >= 0 (g = left, sign flipped with
right's). Its side g y_i + h y_{i+1} >= l holds for the pointwise maximum of two profiles that satisfy
it, and so does its side <= u when g <= 0. If every side is of these kinds the feasible set has a
pointwise maximum; the forward pass reaches it (by induction: its profile is feasible, so not above
the maximum, and never below it) and it is the LP's unique optimum, and the time-optimal profile. A
side <= u with g > 0 < h (a crossing side) breaks that: (1, 0) and (0, 1) satisfy y_i + y_{i+1} <= 1,
their maximum does not. For a torque limit that needs |a| < 2 ds |b| at the knot. The sweep runs
without the crossing sides (its profile then bounds every feasible one from above); where its profile
satisfies them too (to _SLACK) it is the optimum, else that chain is solved by the LP (scipy's milp,
HiGHS). Measured on 3000 random segments per shipped arm: the LP solved none on the paper's arm and
the IRB 2400, 115 on the FANUC and 14 on the UR10e; there the forward pass with the crossing sides
kept (TOPP-RA's greedy profile) was up to 1.8e-3 slower than the LP's.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SOLVERS", "check_solver", "largest_profile"]

# "lp": every chain by the LP, the reference the sweep is checked against
SOLVERS = ("sweep", "lp")
# Rows are torques over their limit: a profile within this of a side satisfies it, and an interval
# shorter by less than this is a point.
_SLACK = 1e-12
_BLOCK_SIDES = 65536  # sides of the pieces prepared together (their arrays stay in the cache)


def check_solver(solver: str) -> None:
    """ValueError unless `solver` is one of SOLVERS."""
    if solver not in SOLVERS:
        raise ValueError(f"solver={solver!r}, expected one of {', '.join(SOLVERS)}")


def largest_profile(
    left: np.ndarray,
    right: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    solver: str = "sweep",
) -> tuple[np.ndarray, np.ndarray]:
    """The profile y (M, K+1) maximising sum y under the rows (K, m, M) (piece, row, chain), and
    which of the M chains have one (M,) (y is 0 where not)."""
    check_solver(solver)
    rows = (left, right, lower, upper)
    if solver == "lp":
        return _lp(*rows)
    with np.errstate(divide="ignore", invalid="ignore"):
        k_hi, ok = _backward(rows)
        y, crossed = _forward(rows, k_hi)
    y[~ok] = 0.0
    redo = np.flatnonzero(ok & crossed)
    if redo.size:
        y[redo], ok[redo] = _lp(*(v[..., redo] for v in rows))
    return y, ok


def _blocks(K: int, m: int, M: int) -> list[tuple[int, int]]:
    """Pieces [start, stop) taken together: about _BLOCK_SIDES sides each."""
    size = max(1, _BLOCK_SIDES // (m * M))
    return [(a, min(a + size, K)) for a in range(0, K, size)]


def _sides(rows, a: int, b: int):
    """Pieces a..b-1's rows as sides lo <= g y_i + h y_{i+1} <= up with h >= 0, (b - a, m, M) each, and
    as bounds y_{i+1} <= top - slope y_i, y_{i+1} >= bottom - slope y_i (h > 0; +-inf: none), the
    crossing sides (<= up with g > 0 < h) apart: y_{i+1} <= cross - slope y_i, not in top."""
    left, right, lower, upper = (v[a:b] for v in rows)
    sign = np.copysign(1.0, right)
    g, h = left * sign, np.abs(right)
    lo, up = lower * sign, upper * sign
    lo, up = np.minimum(lo, up), np.maximum(lo, up)
    rising = h > 0.0
    slope = np.where(rising, g / h, 0.0)
    top = np.where(rising, up / h, np.inf)
    bottom = np.where(rising, lo / h, -np.inf)
    crossing = slope > 0.0
    cross = np.where(crossing, top, np.inf)
    top[crossing] = np.inf
    return g, h, lo, up, slope, top, bottom, cross


def _backward(rows) -> tuple[np.ndarray, np.ndarray]:
    """The top of each knot's controllable interval (K+1, M), without the crossing sides, and which
    chains have a profile (M,)."""
    K, m, M = rows[0].shape
    k_lo, k_hi = np.zeros((K + 1, M)), np.zeros((K + 1, M))
    ok = np.ones(M, dtype=bool)
    for a, b in reversed(_blocks(K, m, M)):
        g, h, lo, up, slope, top, bottom, _ = _sides(rows, a, b)
        s_lo, s_hi, s_bad = _pair_bounds(slope, top, bottom)
        alone = h == 0.0
        if alone.any():
            a_lo, a_hi, a_bad = _alone_bounds(g, lo, up, alone)
            s_lo, s_hi, s_bad = np.maximum(s_lo, a_lo), np.minimum(s_hi, a_hi), s_bad | a_bad
        s_lo, s_hi = np.maximum(s_lo, 0.0), np.minimum(s_hi, 1.0)
        if a == 0:
            s_hi[0] = np.minimum(s_hi[0], 0.0)  # y_0 = 0
        # Each side against knot i+1's interval [z_lo, z_hi] (inv = 1 / slope, 0 where unused):
        # bottom, slope < 0: y <= below - inv z_hi; top, slope < 0: y >= above - inv z_lo;
        # bottom, slope > 0: y >= over - inv_up z_hi; slope = 0: z_lo <= top, bottom <= z_hi.
        inv = 1.0 / slope
        fall, rise, flat = slope < 0.0, slope > 0.0, slope == 0.0
        inv_down, inv_up = np.where(fall, inv, 0.0), np.where(rise, inv, 0.0)
        below = np.where(fall, bottom * inv, np.inf)
        above = np.where(fall, top * inv, -np.inf)
        over = np.where(rise, bottom * inv, -np.inf)
        flat_top = np.where(flat, top, np.inf).min(axis=1)
        flat_bottom = np.where(flat, bottom, -np.inf).max(axis=1)
        for i in range(b - 1, a - 1, -1):
            j, z_lo, z_hi = i - a, k_lo[i + 1], k_hi[i + 1]
            hi = np.minimum((below[j] - inv_down[j] * z_hi).min(axis=0), s_hi[j])
            lo_i = np.maximum(
                (above[j] - inv_down[j] * z_lo).max(axis=0),
                (over[j] - inv_up[j] * z_hi).max(axis=0),
            )
            lo_i = np.maximum(lo_i, s_lo[j])
            ok &= ~s_bad[j] & (lo_i <= hi + _SLACK)
            ok &= (z_lo <= flat_top[j] + _SLACK) & (z_hi >= flat_bottom[j] - _SLACK)
            k_lo[i], k_hi[i] = np.minimum(lo_i, hi), hi
    return k_hi, ok


def _forward(rows, k_hi) -> tuple[np.ndarray, np.ndarray]:
    """The largest profile y (M, K+1) within the intervals' tops k_hi, and which chains' profile
    breaks a crossing side by more than _SLACK (M,)."""
    K, m, M = rows[0].shape
    y = np.zeros((K + 1, M))
    crossed = np.zeros(M, dtype=bool)
    for a, b in _blocks(K, m, M):
        _, h, _, _, slope, top, _, cross = _sides(rows, a, b)
        crossing = np.isfinite(cross).any(axis=(1, 2))
        for i in range(a, b):
            j = i - a
            y[i + 1] = np.minimum((top[j] - slope[j] * y[i]).min(axis=0), k_hi[i + 1])
            if crossing[j]:
                over = (y[i + 1] - (cross[j] - slope[j] * y[i])) * h[j]  # the side's excess
                crossed |= (over > _SLACK).any(axis=0)
    return np.ascontiguousarray(np.clip(y, 0.0, 1.0).T), crossed


def _alone_bounds(g, lo, up, alone) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bounds lo, hi (B, M) on y_i from the sides on y_i alone (h = 0, `alone`), g y_i in [lo, up]
    (B, m, M), and whether one admits none."""
    pos, neg = alone & (g > 0.0), alone & (g < 0.0)
    r_up, r_lo = up / g, lo / g
    hi = np.where(pos, r_up, np.where(neg, r_lo, np.inf)).min(axis=1)
    lo_y = np.where(pos, r_lo, np.where(neg, r_up, -np.inf)).max(axis=1)
    bad = (alone & (g == 0.0) & ((up < 0.0) | (lo > 0.0))).any(axis=1)
    return lo_y, hi, bad


def _pair_bounds(slope, top, bottom) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The bounds lo, hi (B, M) on y_i in [0, 1] from every pair of a side y_{i+1} <= top_p - slope_p y_i
    with a side y_{i+1} >= bottom_q - slope_q y_i, (B, m, M), and whether some pair admits no y_i
    (+-inf: no bound inside [0, 1])."""
    B, m, M = slope.shape
    hi, lo = np.full((B, M), np.inf), np.full((B, M), -np.inf)
    bad = np.zeros((B, M), dtype=bool)
    # F(y) = max_q bottom_q(y) - min_p top_p(y) is convex: F <= 0 at y = 0 and 1 leaves [0, 1] whole.
    over = (bottom.max(axis=1) > top.min(axis=1)) | (
        (bottom - slope).max(axis=1) > (top - slope).min(axis=1)
    )
    at = np.nonzero(over)
    if at[0].size:
        slope, top, bottom = (v[at[0], :, at[1]].T for v in (slope, top, bottom))  # (m, pieces)
        hi_at, lo_at = hi[at], lo[at]
        bad_at = bad[at]
        for p in range(m):
            # top_p - slope_p y >= bottom_q - slope_q y:  D y <= E
            D = slope[p] - slope
            E = top[p] - bottom
            ratio = E / D
            np.minimum(hi_at, np.where(D > 0.0, ratio, np.inf).min(axis=0), out=hi_at)
            np.maximum(lo_at, np.where(D < 0.0, ratio, -np.inf).max(axis=0), out=lo_at)
            bad_at |= ((D == 0.0) & (E < 0.0)).any(axis=0)
        hi[at], lo[at], bad[at] = hi_at, lo_at, bad_at
    return lo, hi, bad


def _lp(left, right, lower, upper) -> tuple[np.ndarray, np.ndarray]:
    """The chains' profiles (M, K+1) from one LP (HiGHS, maximise sum y) over the rows (K, m, M),
    and which have one; when it fails, one LP per chain."""
    K, _, M = left.shape
    y = _lp_solve(*(v.transpose(2, 0, 1) for v in (left, right, lower, upper)))
    if y is not None:
        return y, np.ones(M, dtype=bool)
    if M == 1:
        return np.zeros((1, K + 1)), np.zeros(1, dtype=bool)
    alone = [_lp(*(v[..., j : j + 1] for v in (left, right, lower, upper))) for j in range(M)]
    return np.concatenate([a for a, _ in alone]), np.concatenate([b for _, b in alone])


def _lp_solve(left, right, lower, upper) -> np.ndarray | None:
    """The LP's profiles (M, K+1) under the rows (M, K, m), None if HiGHS finds none."""
    # here: scipy.optimize takes 0.25 to 0.5 s to import, and most arms' segments never need the LP
    from scipy import sparse
    from scipy.optimize import Bounds, LinearConstraint, milp

    M, K, m = left.shape
    K1 = K + 1
    # A row that holds everywhere in the box 0 <= y <= 1 cannot bind: leave it out.
    keep = np.flatnonzero(
        (
            (np.maximum(left, 0.0) + np.maximum(right, 0.0) > upper)
            | (np.minimum(left, 0.0) + np.minimum(right, 0.0) < lower)
        ).ravel()
    )
    var = np.broadcast_to((np.arange(M)[:, None] * K1 + np.arange(K))[:, :, None], left.shape)
    var = var.ravel()[keep]
    ids = np.arange(keep.size)
    A = sparse.csr_matrix(
        (
            np.concatenate([left.ravel()[keep], right.ravel()[keep]]),
            (np.concatenate([ids, ids]), np.concatenate([var, var + 1])),
        ),
        shape=(keep.size, M * K1),
    )
    ub = np.zeros((M, K1))
    ub[:, 1:-1] = 1.0
    res = milp(
        -np.ones(M * K1),
        constraints=LinearConstraint(A, lower.ravel()[keep], upper.ravel()[keep]),
        bounds=Bounds(0.0, ub.ravel()),
        options={"presolve": False},
    )
    return np.clip(res.x.reshape(M, K1), 0.0, 1.0) if res.status == 0 else None
