"""The cheapest closed ring through per-point states under cell-pair lower bounds, exactly (min-plus DP).

A state is an enclosure of nj joints (lo, hi (nj,) [rad]: the arm's 3 with reach-direction cells, all 6
with wrist cells, whose direction centres and radii are 0) and a set of reach directions (centre c (3,),
angular radius R [rad]); nj is the length of w (half of it in mode 2). The segment cost of two states
is a lower bound of the relaxed segment cost of any two configurations they hold (`pair_cost`):
  mode 0 (A, E):  sum_i w_i gap_i + w_wrist * max(0, |c_a - c_b| - R_a - R_b)
  mode 1 (T):     max(max_i w_i gap_i, w_wrist * max(0, |c_a - c_b| - R_a - R_b))
  mode 2 (FF_combined): (n_a + n_b) / 2 + the sum of mode 0 (w[:nj], ww[0]) + the max of mode 1 (w[nj:], ww[1])
  mode 3 (E):     sum_i w_i gap_i + max(ww[0] * max(0, |c_a - c_b| - R_a - R_b), `polar.polar_cost`
                  (ww[1:5])): the wrist's turn or its polar bound, whichever is larger
with gap_i = max(0, lo_b,i - hi_a,i, lo_a,i - hi_b,i) the least |d q_i| between the two intervals,
the angle bounded below by the chord |c_a - c_b| (cheaper than atan2, short of it by angle^3 / 24), and
w the objective's weights per rad (for T: 1 / velocity) and n a state's node cost (a lower bound of its
weighted D; half on each segment, so a ring counts each point's once). `ring_bounds` returns the cheapest ring and,
per state, the cheapest ring through it (forward and backward passes from every state of the point
with the fewest states). Partial costs whose ring would reach cut = limit (1 + 1e-12) + 1e-12 are
dropped (treated as inf): a ring through them costs more than `limit` (the margin covers the rounding of
the comparisons), so `min(ring, limit)` is unchanged. Each step is out[b, s] = min_a F[a, s] + cost(a, b),
computed exactly, visiting only the a that might improve an entry: the open chain and T's exact passes
sweep the a in increasing value of a linear lower bound of F + cost (`_step`: the move along the
joints from one point's states to the next dominates: 4 to 5 x faster on T's iteration-10 state), the exact
passes of the sums (A, E, FF_combined), whose states spread wider than their move, in increasing
partial cost (`_scan`); both stop once no later a can improve (pair costs are >= 0, or >= a step's floor).

Shifted costs (the sums, `lam`): any function g of a point's configuration may be added to the segment out
of it and subtracted from the segment into it; around a ring the shifts cancel, so every ring of
configurations keeps its cost, while the least over two states is taken of a flatter function. With
g = sum_i lam_i (q_i - m_i) per state (m its intervals' midpoints, |lam_i| <= w_i), joint i's term of
a segment from a to b is min over the intervals of w_i |y - x| + lam_a,i (x - m_a,i) - lam_b,i (y - m_b,i)
(`_shifted`) in place of w_i gap_i: a joint that passes the point one way, lam_i = w_i times its sign,
loses none of its interval's width there (to first order). The backward pass flips the shifts' sign; a
shifted cost is at least -sum_i |lam_i| h_i of each state (h the half-widths: the step's floor).
Single-threaded: on the shared 2 cores two numba threads ran 10 x slower in wall time than one
(3-point instance, load average 8).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .. import kernel_cache  # noqa: F401 (stamps this module's cached kernels)
from .polar import polar_columns, polar_cost

__all__ = ["pair_cost", "ring_bounds"]


@numba.njit(cache=True, inline="always")
def _cost(X, a, Y, b, w, ww, mode, budget, L0, sg):
    """The segment cost (the module docstring's) of packed states X[a] and Y[b] (`_pack`), or any value >= budget
    once it is known to reach it (the arm's gaps first: the chord's square root only where they leave room)."""
    if mode == 2:
        return _cost_combined(X, a, Y, b, w, ww, budget, L0, sg)
    nj = w.shape[0]
    c = 2 * nj
    out = 0.0
    for i in range(nj):
        if L0 >= 0:
            out += _shifted(X, a, Y, b, i, nj, w[i], sg * X[a, L0 + i], sg * Y[b, L0 + i])
            continue
        g = max(Y[b, i] - X[a, nj + i], X[a, i] - Y[b, nj + i])
        if g > 0.0:
            out = max(out, w[i] * g) if mode == 1 else out + w[i] * g
    if out >= budget:
        return out
    dx, dy, dz = X[a, c] - Y[b, c], X[a, c + 1] - Y[b, c + 1], X[a, c + 2] - Y[b, c + 2]
    ang = np.sqrt(dx * dx + dy * dy + dz * dz) - X[a, c + 3] - Y[b, c + 3]
    turn = ww[0] * ang if ang > 0.0 else 0.0
    if mode == 3:
        if out + turn >= budget:
            return out + turn
        return out + max(turn, polar_cost(X, a, Y, b, c + 4, ww[1:5]))
    if ang > 0.0:
        out = max(out, turn) if mode == 1 else out + turn
    return out


@numba.njit(cache=True, inline="always")
def _shifted(X, a, Y, b, i, nj, w, al, be):
    """min over x in [lo_a,i, hi_a,i], y in [lo_b,i, hi_b,i] of w |y - x| + al (x - m_a) - be (y - m_b), m the
    intervals' midpoints, for |al|, |be| <= w: at the facing ends of disjoint intervals, else where the
    diagonal x = y leaves their overlap (the function falls towards the diagonal from either side)."""
    lo_a, hi_a, lo_b, hi_b = X[a, i], X[a, nj + i], Y[b, i], Y[b, nj + i]
    if hi_a < lo_b:
        x, y = hi_a, lo_b
    elif hi_b < lo_a:
        x, y = lo_a, hi_b
    else:
        x = max(lo_a, lo_b) if al >= be else min(hi_a, hi_b)
        y = x
    return w * abs(y - x) + al * (x - 0.5 * (lo_a + hi_a)) - be * (y - 0.5 * (lo_b + hi_b))


@numba.njit(cache=True, inline="always")
def _cost_combined(X, a, Y, b, w, ww, budget, L0, sg):
    """Mode 2: half of each state's node cost (the column after R), the sum part (w[:nj], ww[0]) and the max
    part (w[nj:], ww[1]); stops early as `_cost`, the partial sum never above the full one."""
    nj = w.shape[0] // 2
    c = 2 * nj
    total = 0.5 * X[a, c + 4] + 0.5 * Y[b, c + 4]
    t = 0.0
    for i in range(nj):
        g = max(Y[b, i] - X[a, nj + i], X[a, i] - Y[b, nj + i])
        if L0 >= 0:
            total += _shifted(X, a, Y, b, i, nj, w[i], sg * X[a, L0 + i], sg * Y[b, L0 + i])
        elif g > 0.0:
            total += w[i] * g
        if g > 0.0:
            t = max(t, w[nj + i] * g)
    if total + t >= budget:
        return total + t
    dx, dy, dz = X[a, c] - Y[b, c], X[a, c + 1] - Y[b, c + 1], X[a, c + 2] - Y[b, c + 2]
    ang = np.sqrt(dx * dx + dy * dy + dz * dz) - X[a, c + 3] - Y[b, c + 3]
    if ang > 0.0:
        total += ww[0] * ang
        t = max(t, ww[1] * ang)
    return total + t


def _pack(st, mode, ww, lam=None):
    """A point's states (lo, hi (K, nj), c, R[, node cost: mode 2]) as one contiguous (K, 2 nj + 4 or 5) array,
    in mode 3 with their `polar.polar_columns` (s = ww[4]) after R, and their multipliers lam (K, nj) last:
    the kernels read a state's row at once."""
    X = np.ascontiguousarray(np.column_stack(st), dtype=float)
    nj = np.shape(st[0])[1]
    if X.shape[1] != 2 * nj + (5 if mode == 2 else 4):
        raise ValueError(
            f"states with {X.shape[1]} columns for mode {mode}: node costs are mode 2's"
        )
    if mode == 3:
        X = np.ascontiguousarray(
            np.column_stack([X, polar_columns(X[:, 2 * nj : 2 * nj + 3], X[:, 2 * nj + 3], ww[4])])
        )
    if lam is not None:
        X = np.ascontiguousarray(np.column_stack([X, lam]), dtype=float)
    return X


def _weights(w, ww):
    as_array = np.ascontiguousarray
    return as_array(w, dtype=float), as_array(np.atleast_1d(ww), dtype=float)


def pair_cost(a, b, w, ww, mode, lam_a=None, lam_b=None):
    """The lower bound of one segment between two states a and b, each (lo (nj,), hi (nj,), c (3,), R[, node
    cost]) (node cost: mode 2 only), with multipliers lam_a, lam_b (nj,) or none, see the module docstring."""
    w, ww = _weights(w, ww)
    lams = (lam_a, lam_b)
    if (lam_a is None) != (lam_b is None):
        raise ValueError("multipliers for both states or neither")
    X, Y = (
        _pack(
            [np.atleast_1d(x)[None] for x in st], mode, ww, None if m is None else np.atleast_2d(m)
        )
        for st, m in zip((a, b), lams, strict=True)
    )
    L0 = -1 if lam_a is None else X.shape[1] - np.size(lam_a)
    return float(_cost_of(X, Y, w, ww, int(mode), L0, 1.0))


@numba.njit(cache=True)
def _cost_of(X, Y, w, ww, mode, L0, sg):
    return _cost(X, 0, Y, 0, w, ww, mode, np.inf, L0, sg)


@numba.njit(cache=True)
def _step(F, X, Y, w, ww, mode, cut, rest_b, mu, L0, sg, lowest):
    """One step of the DP: out[b, s] = min_a F[a, s] + cost(X[a], Y[b]) (F: inf where no partial ring), inf
    where that reaches thr_b = cut - rest_b[b] (rest_b: a lower bound of the rest of the ring from b), so a
    ring through it costs at least cut. The slope mu (nj + 4,) (`_slope`) gives a linear lower bound of the cost,
    sum_i mu_i (q_b,i - q_a,i) + mu_nj+3 (u . (c_b - c_a) - R_a - R_b), u = mu[nj:nj+3], with q = (lo_b, hi_a)
    where mu_i > 0 and (hi_b, lo_a) where mu_i < 0; it splits into a part of a and one of b, so
    F[a, s] + cost >= key[a, s] + off[b] with key = F - (a's part). Per s the a are visited in increasing
    key and the scan stops once key + off reaches the entry plus 1e-12 of the terms' size (far above the
    rounding of those few sums). Each pair's cost is computed once per b, in full. The unshifted cost is
    symmetric, so the backward pass swaps X and Y; shifted costs (multipliers from column L0) flip the shifts'
    sign with it (sg = -1). A b whose threshold is at most `lowest` (a lower bound of every entry) is skipped."""
    na, S = F.shape
    nb = Y.shape[0]
    out = np.full((nb, S), np.inf)
    if na == 0:
        return out
    nj = mu.shape[0] - 4
    c = 2 * nj
    qa = np.zeros(na)  # a's part of the linear bound (subtracted)
    qb = np.zeros(nb)  # b's part (added)
    size = 0.0
    for i in range(nj):
        if L0 >= 0:
            # w |y - x| + al (x - m_a) - be (y - m_b) >= (mu - be) y + be m_b - ((mu - al) x + al m_a)
            for r in range(na):
                al = sg * X[r, L0 + i]
                k = mu[i] - al
                qa[r] += k * (X[r, nj + i] if k > 0 else X[r, i]) + al * 0.5 * (
                    X[r, i] + X[r, nj + i]
                )
            for r in range(nb):
                be = sg * Y[r, L0 + i]
                k = mu[i] - be
                qb[r] += k * (Y[r, i] if k > 0 else Y[r, nj + i]) + be * 0.5 * (
                    Y[r, i] + Y[r, nj + i]
                )
            size += (abs(mu[i]) + w[i]) * max(
                np.abs(X[:, i : i + nj + 1 : nj]).max(), np.abs(Y[:, i : i + nj + 1 : nj]).max()
            )
        elif mu[i] != 0.0:
            qa += mu[i] * (X[:, nj + i] if mu[i] > 0 else X[:, i])
            qb += mu[i] * (Y[:, i] if mu[i] > 0 else Y[:, nj + i])
            size += abs(mu[i]) * max(
                np.abs(X[:, i : i + nj + 1 : nj]).max(), np.abs(Y[:, i : i + nj + 1 : nj]).max()
            )
    m = mu[nj + 3]
    if m != 0.0:
        u0, u1, u2 = mu[nj], mu[nj + 1], mu[nj + 2]
        qa += m * (X[:, c] * u0 + X[:, c + 1] * u1 + X[:, c + 2] * u2 + X[:, c + 3])
        qb += m * (Y[:, c] * u0 + Y[:, c + 1] * u1 + Y[:, c + 2] * u2 - Y[:, c + 3])
        size += m * (2.0 + max(X[:, c + 3].max(), Y[:, c + 3].max()))
    order = np.empty((S, na), dtype=np.int64)
    keys = np.empty((S, na))
    Fo = np.empty((S, na))
    for s in range(S):
        key = F[:, s] - qa
        order[s] = np.argsort(key)
        keys[s] = key[order[s]]
        Fo[s] = F[order[s], s]
        for a in range(na):
            if Fo[s, a] < np.inf:
                size = max(size, Fo[s, a])
    cost = np.empty(na)
    seen = np.full(na, -1, dtype=np.int64)
    row = np.empty(S)
    for b in range(nb):
        thr = cut - rest_b[b]
        if not thr > lowest:
            continue
        row[:] = thr
        for s in range(S):
            stop = row[s] + 1e-12 * max(size, abs(row[s])) - qb[b]
            for r in range(na):
                if keys[s, r] >= stop:
                    break
                a = order[s, r]
                if seen[a] != b:
                    cost[a] = _cost(X, a, Y, b, w, ww, mode, np.inf, L0, sg)
                    seen[a] = b
                x = Fo[s, r] + cost[a]
                if x < row[s]:
                    row[s] = x
                    stop = row[s] + 1e-12 * max(size, abs(row[s])) - qb[b]
        for s in range(S):
            if row[s] < thr:
                out[b, s] = row[s]
    return out


@numba.njit(cache=True)
def _scan(F, X, Y, w, ww, mode, cut, rest_b, L0, sg, floor, lowest):
    """The same step as `_step`, with the a visited in increasing min_s F[a, s] and one row for all s: once
    that plus floor (a lower bound of every pair cost: 0 unshifted) reaches the row's largest entry no later
    a improves it. Where the states of a
    point spread wide (A, E, FF_combined), the sweep's linear bound is loose and this order prunes more."""
    na, S = F.shape
    nb = Y.shape[0]
    out = np.full((nb, S), np.inf)
    fmin = np.empty(na)
    for a in range(na):
        fmin[a] = F[a].min()
    order = np.argsort(fmin)
    Xs, Fs, fs = X[order], F[order], fmin[order]
    row = np.empty(S)
    for b in range(nb):
        thr = cut - rest_b[b]
        if not thr > lowest:
            continue
        row[:] = thr
        top = thr  # max(row)
        for a in range(na):
            if fs[a] + floor >= top:
                break
            c = _cost(Xs, a, Y, b, w, ww, mode, top - fs[a], L0, sg)
            if fs[a] + c >= top:
                continue
            top = 0.0
            for s in range(S):
                row[s] = min(row[s], Fs[a, s] + c)
                top = max(top, row[s])
        for s in range(S):
            if row[s] < thr:
                out[b, s] = row[s]
    return out


def _slope(X, Y, w, ww, mode):
    """The slope mu (nj + 4,) of `_step`'s bound, from the median move of X's states to Y's (speed only: any
    valid slope gives the same result). T (a max): the joint of the largest weighted move, its weight
    signed by the move. A sum: every joint's weight signed by its move, and the wrist's along the unit
    u of the move of the direction centres; FF_combined adds its max part's weight to the largest joint."""
    nj = len(w) // 2 if mode == 2 else len(w)
    c = 2 * nj
    mu = np.zeros(nj + 4)
    if len(X) == 0 or len(Y) == 0:
        return mu
    move = np.median(Y[:, :nj] + Y[:, nj:c], axis=0) - np.median(X[:, :nj] + X[:, nj:c], axis=0)
    sign = np.where(move >= 0, 1.0, -1.0)
    lw = w[:nj] + w[nj:] if mode == 2 else w
    j = int(np.argmax(lw * np.abs(move)))
    if mode == 1:
        mu[j] = sign[j] * w[j]
        return mu
    mu[:nj] = sign * w[:nj]
    if mode == 2:
        mu[j] += sign[j] * w[nj + j]
    u = np.median(Y[:, c : c + 3], axis=0) - np.median(X[:, c : c + 3], axis=0)
    if np.linalg.norm(u) > 0:
        mu[nj : nj + 3], mu[nj + 3] = u / np.linalg.norm(u), ww[0]
    return mu


@dataclass(frozen=True)
class _Shift:
    """The multipliers' place in the packed rows (L0, -1: none), the direction of a pass (sg: +1 from a point to
    the next, -1 back) and floor, a lower bound of every pair cost of the step (0 without multipliers)."""

    L0: int = -1
    sg: float = 1.0
    floor: float = 0.0

    def lowest(self, F) -> float:
        """A lower bound of every entry of the step from partial rings F (0 without multipliers: costs >= 0)."""
        if self.L0 < 0:
            return 0.0
        return float(np.min(F, initial=np.inf)) + self.floor


def _shift(X, Y, nj, L0, sg):
    """The `_Shift` of a step from X's states to Y's: floor = -(max_a sum_i |lam_a,i| h_a,i + the same of b),
    h the intervals' half-widths (the shifted terms' least), widened for rounding."""
    if L0 < 0:
        return _Shift()

    def most(Z):
        half = 0.5 * (Z[:, nj : 2 * nj] - Z[:, :nj])
        return float(np.max(np.sum(np.abs(Z[:, L0 : L0 + nj]) * half, axis=1), initial=0.0))

    return _Shift(L0, sg, -(most(X) + most(Y)) * (1 + 1e-9) - 1e-9)


def _chain(f, X, Y, w, ww, mode, cut, sh):
    """One step of the open chain (the ring without its closure): out[b] = min_a f[a] + cost(X[a], Y[b]), inf
    where that is at least cut."""
    out = _step(
        f[:, None],
        X,
        Y,
        w,
        ww,
        mode,
        cut,
        np.zeros(len(Y)),
        _slope(X, Y, w, ww, mode),
        sh.L0,
        sh.sg,
        sh.lowest(f),
    )
    return out[:, 0]


def _exact_step(F, X, Y, w, ww, mode, cut, rest_b, sh):
    """A step of the exact passes: the sweep for T (mode 1: a move along one joint dominates, its bound is
    tight), the shared scan for the sums (measured, see docs/bounds.md)."""
    if mode == 1:
        return _step(
            F, X, Y, w, ww, mode, cut, rest_b, _slope(X, Y, w, ww, mode), sh.L0, sh.sg, sh.lowest(F)
        )
    return _scan(F, X, Y, w, ww, mode, cut, rest_b, sh.L0, sh.sg, sh.floor, sh.lowest(F))


def _subset(st, keep):
    return tuple(np.ascontiguousarray(x[keep]) for x in st)


def ring_bounds(states, w, w_wrist, mode, limit=np.inf, max_starts=64, lam=None):
    """(cheapest ring, [per point: cheapest ring through each state (K_j,)]) for states per point
    (lists of (lo (K,3), hi (K,3), c (K,3), R (K,)[, node cost (K,): mode 2])); w_wrist a number, or
    (2,) in mode 2, (5,) in mode 3; inf where no ring is at most `limit`.

    First the open chain (closure dropped: a lower bound of every ring) gives, per state, a lower bound of
    the rings through it; states above the limit are dropped and the bound of the rest of the ring prunes
    the exact passes. The ring closes exactly when the start point (the one with the fewest states) has
    at most max_starts states; with more, it closes within a group of them (`start_groups`): a
    relaxation, as if that point's cells were the groups' hulls."""
    N = len(states)
    if min(len(s[0]) for s in states) == 0:
        return np.inf, [np.full(len(s[0]), np.inf) for s in states]
    start = int(np.argmin([len(s[0]) for s in states]))
    order = [(start + k) % N for k in range(N)]
    w, ww = _weights(w, w_wrist)
    limit = float(limit)
    # pruning at cut (not limit) keeps every ring below limit despite rounding
    cut = limit * (1 + 1e-12) + 1e-12
    st = [states[order[k]] for k in range(N)] + [states[start]]
    nj = np.shape(states[0][0])[1]
    if lam is not None and mode == 1:
        raise ValueError("multipliers shift the sums' segment costs (modes 0, 2, 3), not T's max")
    lm = [None] * (N + 1) if lam is None else [lam[order[k]] for k in range(N)] + [lam[start]]
    P = [_pack(x, mode, ww, m) for x, m in zip(st, lm, strict=True)]
    L0 = -1 if lam is None else P[0].shape[1] - nj
    # Open chain: f[k] from any start state to k, g[k] from k to any end state.
    f = [np.zeros(len(st[0][0]))]
    for k in range(N):
        f.append(
            _chain(f[-1], P[k], P[k + 1], w, ww, mode, cut, _shift(P[k], P[k + 1], nj, L0, 1.0))
        )
    g = [None] * (N + 1)
    g[N] = np.zeros(len(st[N][0]))
    for k in range(N - 1, -1, -1):
        g[k] = _chain(
            g[k + 1], P[k + 1], P[k], w, ww, mode, cut, _shift(P[k + 1], P[k], nj, L0, -1.0)
        )
    chain = [f[k] + g[k] for k in range(N + 1)]
    chain[0] = np.maximum(chain[0], chain[N])
    keep = [chain[k] <= limit for k in range(N)]
    keep.append(keep[0])
    idx = [np.flatnonzero(kp) for kp in keep]
    Q = [np.ascontiguousarray(P[k][keep[k]]) for k in range(N + 1)]
    through = [np.full(len(s[0]), np.inf) for s in states]
    if min(len(i) for i in idx) == 0:
        return np.inf, through
    group, S = start_groups(_subset(st[0], keep[0]), max_starts)
    # F[a, s]: the cheapest partial ring from start group s to state a (0 at the start states of group s).
    F = [np.where(group[:, None] == np.arange(S)[None], 0.0, np.inf)]
    for k in range(N):
        sh = _shift(Q[k], Q[k + 1], nj, L0, 1.0)
        F.append(_exact_step(F[-1], Q[k], Q[k + 1], w, ww, mode, cut, g[k + 1][idx[k + 1]], sh))
    closing = F[N][np.arange(len(group)), group]
    ring = float(np.min(closing))
    B = [None] * (N + 1)
    B[N] = F[0]
    for k in range(N - 1, -1, -1):
        # The backward step is the forward one with the sides swapped (symmetric costs; the shifts' sign flips).
        sh = _shift(Q[k + 1], Q[k], nj, L0, -1.0)
        B[k] = _exact_step(B[k + 1], Q[k + 1], Q[k], w, ww, mode, cut, f[k][idx[k]], sh)
    through[start][idx[0]] = B[0][np.arange(len(group)), group]
    for k in range(1, N):
        through[order[k]][idx[k]] = np.min(F[k] + B[k], axis=1)
    return ring, through


def start_groups(st, max_starts):
    """Groups (K,) of the start point's states, at most max_starts of them: states whose arm-interval
    centres and direction centres fall in one box of a grid, the grid coarsened until few enough."""
    key = np.column_stack([0.5 * (st[0] + st[1]), st[2]])
    step = 1e-3
    while True:
        _, group = np.unique(np.floor(key / step), axis=0, return_inverse=True)
        group = group.ravel()
        if group.max(initial=-1) + 1 <= max_starts:
            return np.ascontiguousarray(group, dtype=np.int64), int(group.max(initial=-1) + 1)
        step *= 2.0
