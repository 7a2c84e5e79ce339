"""The cheapest closed ring through per-point states under cell-pair lower bounds, exactly (min-plus DP).

A state is an enclosure of the arm joints (lo, hi (3,) [rad]) and a set of reach directions (centre c
(3,), angular radius R [rad]). The segment cost of two states is a lower bound of the relaxed segment
cost of any two configurations they hold (`pair_cost`):
  mode 0 (A, E):  sum_i w_i gap_i + w_wrist * max(0, |c_a - c_b| - R_a - R_b)
  mode 1 (T):     max(max_i w_i gap_i, w_wrist * max(0, |c_a - c_b| - R_a - R_b))
with gap_i = max(0, lo_b,i - hi_a,i, lo_a,i - hi_b,i) the least |d q_i| between the two intervals,
the angle bounded below by the chord |c_a - c_b| (cheaper than atan2, short of it by angle^3 / 24), and
w the objective's weights per rad (for T: 1 / velocity). `ring_bounds` returns the cheapest ring and,
per state, the cheapest ring through it (forward and backward passes from every state of the point
with the fewest states). Partial costs above `limit` are dropped (treated as inf): a ring through them
costs more than `limit`, so `min(ring, limit)` is unchanged. Single-threaded: on the shared 2 cores
two numba threads ran 10 x slower in wall time than one (3-point instance, load average 8).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["pair_cost", "ring_bounds"]


@numba.njit(cache=True, nogil=True)
def _pair(la, ha, ca, Ra, lb, hb, cb, Rb, w, ww, mode):
    dx, dy, dz = ca[0] - cb[0], ca[1] - cb[1], ca[2] - cb[2]
    ang = np.sqrt(dx * dx + dy * dy + dz * dz) - Ra - Rb  # the chord: never above the angle
    wrist = ww * ang if ang > 0.0 else 0.0
    out = wrist if mode == 1 else 0.0
    for i in range(3):
        g = max(lb[i] - ha[i], la[i] - hb[i])
        if g > 0.0:
            if mode == 1:
                out = max(out, w[i] * g)
            else:
                out += w[i] * g
    if mode == 0:
        out += wrist
    return out


@numba.njit(cache=True, nogil=True)
def pair_cost(la, ha, ca, Ra, lb, hb, cb, Rb, w, ww, mode):
    """The lower bound of one segment between two states (see the module docstring)."""
    return _pair(la, ha, ca, Ra, lb, hb, cb, Rb, w, ww, mode)


@numba.njit(cache=True)
def _chain(f, la, ha, ca, Ra, lb, hb, cb, Rb, w, ww, mode, backward):
    """One step of the open chain (the ring without its closure): forward out[b] = min_a f[a] + cost(a, b),
    backward (f on the b side) out[a] = min_b cost(a, b) + f[b]."""
    n_out = la.shape[0] if backward else lb.shape[0]
    n_in = lb.shape[0] if backward else la.shape[0]
    out = np.full(n_out, np.inf)
    for o in range(n_out):
        best = np.inf
        for i in range(n_in):
            if f[i] >= best:
                continue
            if backward:
                c = _pair(la[o], ha[o], ca[o], Ra[o], lb[i], hb[i], cb[i], Rb[i], w, ww, mode)
            else:
                c = _pair(la[i], ha[i], ca[i], Ra[i], lb[o], hb[o], cb[o], Rb[o], w, ww, mode)
            best = min(best, f[i] + c)
        out[o] = best
    return out


@numba.njit(cache=True)
def _forward(F, la, ha, ca, Ra, lb, hb, cb, Rb, w, ww, mode, limit, first, rest_b, group):
    """out[b, s] = min_a F[a, s] + cost(a, b); first: F[a, s] = 0 iff group[a] == s, else inf.
    Pairs whose cheapest completion (rest_b: a lower bound of the rest of the ring from b) exceeds limit
    are skipped."""
    na, S = F.shape
    nb = lb.shape[0]
    out = np.full((nb, S), np.inf)
    fmin = np.empty(na)
    for a in range(na):
        fmin[a] = F[a].min()
    for b in range(nb):
        row = out[b]
        for a in range(na):
            if fmin[a] + rest_b[b] > limit:
                continue
            c = _pair(la[a], ha[a], ca[a], Ra[a], lb[b], hb[b], cb[b], Rb[b], w, ww, mode)
            if fmin[a] + c + rest_b[b] > limit:
                continue
            if first:
                row[group[a]] = min(row[group[a]], c)
            else:
                fa = F[a]
                for s in range(S):
                    row[s] = min(row[s], fa[s] + c)
    return out


def _subset(st, keep):
    return tuple(np.ascontiguousarray(x[keep]) for x in st)


def ring_bounds(states, w, w_wrist, mode, limit=np.inf, max_starts=64):
    """(cheapest ring, [per point: cheapest ring through each state (K_j,)]) for states per point
    (lists of (lo (K,3), hi (K,3), c (K,3), R (K,))); inf where no ring is at most `limit`.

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
    w = np.ascontiguousarray(w, dtype=float)
    ww, limit = float(w_wrist), float(limit)
    st = [states[order[k]] for k in range(N)] + [states[start]]
    # Open chain: f[k] from any start state to k, g[k] from k to any end state.
    f = [np.zeros(len(st[0][0]))]
    for k in range(N):
        f.append(_chain(f[-1], *st[k], *st[k + 1], w, ww, mode, False))
    g = [None] * (N + 1)
    g[N] = np.zeros(len(st[N][0]))
    for k in range(N - 1, -1, -1):
        g[k] = _chain(g[k + 1], *st[k], *st[k + 1], w, ww, mode, True)
    chain = [f[k] + g[k] for k in range(N + 1)]
    chain[0] = np.maximum(chain[0], chain[N])
    keep = [chain[k] <= limit for k in range(N)]
    keep.append(keep[0])
    idx = [np.flatnonzero(kp) for kp in keep]
    sub = [_subset(st[k], keep[k]) for k in range(N + 1)]
    through = [np.full(len(s[0]), np.inf) for s in states]
    if min(len(i) for i in idx) == 0:
        return np.inf, through
    group, S = start_groups(sub[0], max_starts)
    F = [np.zeros((len(group), S))]
    for k in range(N):
        F.append(_forward(F[-1], *sub[k], *sub[k + 1], w, ww, mode, limit, k == 0, g[k + 1][idx[k + 1]], group))
    closing = F[N][np.arange(len(group)), group]
    ring = float(np.min(closing))
    B = [None] * (N + 1)
    B[N] = np.zeros((len(group), S))
    for k in range(N - 1, -1, -1):
        # The backward step is the forward one with the sides swapped: the pair cost is symmetric.
        B[k] = _forward(B[k + 1], *sub[k + 1], *sub[k], w, ww, mode, limit, k == N - 1, f[k][idx[k]], group)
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
