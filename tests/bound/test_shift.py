"""Shifted pair costs (`ring.ring_bounds(..., lam=...)`, `search.shift_multipliers`): each is a lower bound of its
segment's shifted cost, the shifts of a ring sum to zero, and the DP stays exact with them."""

from __future__ import annotations

import numpy as np
import pytest

from gaik_sim.bound.ring import (
    _cost_of,
    _pack,
    _scan,
    _shift,
    _slope,
    _step,
    pair_cost,
    ring_bounds,
)
from gaik_sim.bound.search import shift_multipliers

MODE3_WW = np.array([0.7, 1.6, 1.0, 0.3, 0.196])
MODES = (0, 2, 3)


def _weights(mode):
    if mode == 2:
        return np.array([1.0, 2.0, 0.5, 0.3, 1.5, 0.2]), np.array([0.7, 0.4])
    return np.array([1.0, 2.0, 0.5]), (MODE3_WW if mode == 3 else np.array([0.7]))


def _states(rng, k, mode, spread=1.0):
    lo = rng.uniform(-1, 1, (k, 3)) * spread
    c = rng.normal(size=(k, 3))
    st = (
        lo,
        lo + rng.uniform(0, 0.3, (k, 3)) ** 2,
        c / np.linalg.norm(c, axis=1, keepdims=True),
        rng.uniform(0, 0.2, k),
    )
    return (*st, rng.uniform(0, 1, k)) if mode == 2 else st


def _multipliers(rng, k, mode):
    """Random multipliers within their limits, |lam_i| <= w_i (the sum's weights), some 0 and some at a limit."""
    w = _weights(mode)[0][:3]
    lam = rng.uniform(-1, 1, (k, 3)) * w * rng.choice([0.0, 1.0], (k, 3), p=[0.2, 0.8])
    at_limit = rng.random((k, 3)) < 0.2
    return np.where(at_limit, np.sign(lam) * w, lam)


def _inside(rng, st, k):
    """A configuration of state k: joints in its intervals, a unit direction within R (chord) of its centre."""
    lo, hi, c, R = (x[k] for x in st[:4])
    q = rng.uniform(lo, hi)
    ends = rng.random(3) < 0.2  # some joints at an end of their interval
    q[ends] = np.where(rng.random(3) < 0.5, lo, hi)[ends]
    for _ in range(100):
        v = c + rng.normal(size=3) * R
        v /= np.linalg.norm(v)
        if np.linalg.norm(v - c) <= R:
            return q, v
    return q, c


def _true_shifted(st_a, ka, st_b, kb, xa, xb, la, lb, w, ww, mode):
    """The relaxed segment cost of configurations xa, xb (the angle bounded by its chord, E's wrist by the states'
    polar bound: both at most the true terms) plus the shift la . (qa - mid_a) - lb . (qb - mid_b)."""
    (qa, va), (qb, vb) = xa, xb
    d, chord = np.abs(qb - qa), np.linalg.norm(vb - va)
    if mode == 2:
        cost = 0.5 * (st_a[4][ka] + st_b[4][kb]) + d @ w[:3] + ww[0] * chord
        cost += max((d * w[3:]).max(), ww[1] * chord)
    elif mode == 3:
        # the unshifted pair cost: the arm's gaps plus the larger of the states' turn and polar bounds
        unshifted = pair_cost([x[ka] for x in st_a[:4]], [x[kb] for x in st_b[:4]], w, ww, 3)
        gaps = np.maximum(0, np.maximum(st_b[0][kb] - st_a[1][ka], st_a[0][ka] - st_b[1][kb])) @ w
        cost = d @ w + max(ww[0] * chord, unshifted - gaps)
    else:
        cost = d @ w + ww[0] * chord
    ma, mb = 0.5 * (st_a[0][ka] + st_a[1][ka]), 0.5 * (st_b[0][kb] + st_b[1][kb])
    return cost + la @ (qa - ma) - lb @ (qb - mb)


def _grid(lo, hi, ends):
    return np.unique(np.r_[np.linspace(lo, hi, 201), ends].clip(lo, hi))


def test_shifted_joint_term_is_the_least_over_the_two_intervals(rng):
    """One joint (the others' intervals equal points, no wrist): the closed form equals the least of
    w |y - x| + al (x - m_a) - be (y - m_b) over a grid of the two intervals that holds its candidates, for
    disjoint, overlapping and nested intervals."""
    w = np.array([1.3, 0.0, 0.0])
    for _ in range(500):
        ends = np.sort(rng.uniform(-1, 1, 4))
        (a0, a1), (b0, b1) = rng.permutation([ends[:2], ends[2:], ends[[0, 3]], ends[1:3]])[:2]
        al, be = rng.uniform(-1.3, 1.3, 2)
        st = [
            (np.array([a0, 0, 0]), np.array([a1, 0, 0]), np.array([1.0, 0, 0]), 0.0),
            (np.array([b0, 0, 0]), np.array([b1, 0, 0]), np.array([1.0, 0, 0]), 0.0),
        ]
        got = pair_cost(*st, w, 0.0, 0, np.array([al, 0, 0]), np.array([be, 0, 0]))
        ends = [a0, a1, b0, b1]  # the candidates lie among the ends
        x, y = np.meshgrid(_grid(a0, a1, ends), _grid(b0, b1, ends), indexing="ij")
        f = w[0] * np.abs(y - x) + al * (x - 0.5 * (a0 + a1)) - be * (y - 0.5 * (b0 + b1))
        assert got == pytest.approx(f.min(), abs=1e-12)


@pytest.mark.parametrize("mode", MODES)
def test_shifted_pair_cost_never_exceeds_the_shifted_cost_of_configurations_it_holds(rng, mode):
    w, ww = _weights(mode)
    checked = 0
    for _ in range(400):
        sa, sb = _states(rng, 1, mode, 0.3), _states(rng, 1, mode, 0.3)
        la, lb = _multipliers(rng, 1, mode)[0], _multipliers(rng, 1, mode)[0]
        lbound = pair_cost([x[0] for x in sa], [x[0] for x in sb], w, ww, mode, la, lb)
        for _ in range(20):
            xa, xb = _inside(rng, sa, 0), _inside(rng, sb, 0)
            assert lbound <= _true_shifted(sa, 0, sb, 0, xa, xb, la, lb, w, ww, mode) + 1e-12
            checked += 1
    assert checked == 8000


@pytest.mark.parametrize("mode", MODES)
def test_the_shifted_ring_is_below_every_ring_of_configurations_the_states_hold(rng, mode):
    """The shifts of consecutive segments cancel at each point, so the ring over shifted costs (any multipliers
    within their limits) lies below the unshifted relaxed cost of every ring of configurations in the states."""
    w, ww = _weights(mode)
    for sizes in ((3, 4, 2), (4, 3, 5, 2), (2, 2, 2, 2, 2)):
        states = [_states(rng, k, mode, 0.3) for k in sizes]
        lam = [_multipliers(rng, k, mode) for k in sizes]
        ring, _ = ring_bounds(states, w, ww, mode, lam=lam)
        zero = [np.zeros((k, 3)) for k in sizes]
        for _ in range(200):
            pick = [rng.integers(k) for k in sizes]
            x = [_inside(rng, st, k) for st, k in zip(states, pick, strict=True)]
            N = len(sizes)
            total = sum(
                _true_shifted(
                    states[j], pick[j], states[(j + 1) % N], pick[(j + 1) % N], x[j],
                    x[(j + 1) % N], zero[j][pick[j]], zero[(j + 1) % N][pick[(j + 1) % N]], w, ww, mode,
                )
                for j in range(N)
            )  # fmt: skip
            assert ring <= total + 1e-12


@pytest.mark.parametrize("mode", MODES)
def test_shifted_dp_step_equals_the_dense_min_plus_bit_for_bit(rng, mode):
    """`_step` (any valid slope) and `_scan` with multipliers, both directions, against the dense min-plus."""
    w, ww = _weights(mode)

    def packed(k, shift):
        lo, hi, *rest = _states(rng, k, mode)
        moved = lo * rng.choice([0.05, 1.0], (k, 1)) + shift  # clustered and wide, moved along
        return _pack((moved, moved + hi - lo, *rest), mode, ww, _multipliers(rng, k, mode))

    for na, nb, S in ((1, 1, 1), (40, 30, 1), (120, 90, 5)):
        X, Y = packed(na, 0.0), packed(nb, rng.uniform(-0.5, 0.5, 3))
        L0 = X.shape[1] - 3
        F = rng.uniform(0, 2, (na, S))
        F[rng.random((na, S)) < 0.3] = np.inf
        for sg in (1.0, -1.0):
            sh = _shift(X, Y, 3, L0, sg)
            cost = np.array(
                [
                    [_cost_of(X[a : a + 1], Y[b : b + 1], w, ww, mode, L0, sg) for b in range(nb)]
                    for a in range(na)
                ]
            )
            assert np.all(cost >= sh.floor)
            for cut, rest in (
                (np.inf, np.zeros(nb)),
                (2.5, rng.uniform(0, 1.5, nb)),
                (1.0, np.zeros(nb)),
            ):
                dense = np.min(F[:, None, :] + cost[:, :, None], axis=0)
                dense[dense >= (cut - rest)[:, None]] = np.inf
                mu = _slope(X, Y, w, ww, mode)
                got = _step(F, X, Y, w, ww, mode, cut, rest, mu, L0, sg, sh.lowest(F))
                assert np.array_equal(got, dense), (na, nb, S, cut, sg)
                got = _scan(F, X, Y, w, ww, mode, cut, rest, L0, sg, sh.floor, sh.lowest(F))
                assert np.array_equal(got, dense), (na, nb, S, cut, sg)


def test_multipliers_follow_the_reference_and_stay_within_the_weights(rng):
    """A joint the reference moves one way through the point gets its full weight in that direction, one that
    turns back 0, one whose neighbour lies in the interval half of it, one whose neighbour lies 1.5 half-widths
    away a quarter; a joint of more than a turn compares with the neighbour's nearest turn in its range; none
    exceeds its weight."""
    w = np.array([2.0, 1.0, 0.5, 0.8, 1.0])
    lo, hi = np.zeros((1, 5)), np.full((1, 5), 0.1)
    lower, upper = np.full(5, -np.pi), np.array([np.pi] * 4 + [4 * np.pi])
    prev = np.array(
        [-1.0, -1.0, 0.05, -0.025, 2 * np.pi + 0.5]
    )  # joint 5: its turn below is nearer
    nxt = np.array([1.0, -1.0, 1.0, 1.0, 2 * np.pi - 0.5])
    lam = shift_multipliers(lo, hi, prev, nxt, w, lower, upper)
    np.testing.assert_allclose(lam[0], [2.0, 0.0, 0.25, 0.8 * 0.5 * 1.5, -1.0])
    many = shift_multipliers(
        rng.uniform(-1, 0, (500, 5)), rng.uniform(0, 1, (500, 5)), rng.normal(size=5),
        rng.normal(size=5), w, lower, upper,
    )  # fmt: skip
    assert np.all(np.abs(many) <= w) and len(np.unique(many)) > 10


@pytest.mark.parametrize("mode", MODES)
def test_the_step_floor_is_attained_where_the_shifts_meet(mode):
    """The scan stops on F + floor >= its row's top, so the floor must hold every pair cost: it does, and equals the
    cost of two equal states whose multipliers (w and -w) both pull to one end (the shifts' least, no gap)."""
    w, ww = _weights(mode)
    st = (
        np.zeros((1, 3)),
        np.array([[1.0, 0.5, 0.2]]),
        np.array([[1.0, 0.0, 0.0]]),
        np.zeros(1),
        *([np.zeros(1)] if mode == 2 else []),
    )
    X, Y = _pack(st, mode, ww, w[None, :3]), _pack(st, mode, ww, -w[None, :3])
    L0 = X.shape[1] - 3
    sh = _shift(X, Y, 3, L0, 1.0)
    cost = _cost_of(X, Y, w, ww, mode, L0, 1.0)
    assert cost == pytest.approx(-w[:3] @ [1.0, 0.5, 0.2], abs=1e-12)
    assert sh.floor <= cost <= sh.floor + 1e-8


def test_multipliers_are_refused_for_the_max_of_t(rng):
    """T's max is not shifted (measured: its sweep pruned less, docs/bounds.md): one clear refusal."""
    states = [_states(rng, 2, 1) for _ in range(3)]
    with pytest.raises(ValueError, match="not T's max"):
        ring_bounds(states, np.ones(3), 0.7, 1, lam=[np.zeros((2, 3))] * 3)
