"""The energy bound's wrist term from v's polar angle and azimuth about the forearm axis (`ring` mode 3).

theta, alpha: the reach direction v's polar angle from x and azimuth about it (psi frame); y' =
Rx(phi) y, z' = Rx(phi) z, u = epsilon + atan2(t_z, t_y), n(u) = (R4 x + Rx(epsilon) t) / |R4 x + t|
= (c0, s cos u, s sin u), v = Rx(phi) Ry(rho) n(u). Then
- v . y' = n . y = s cos u (Ry keeps y): so cos(alpha - phi) sin theta = s cos u, i.e. phi = alpha -
  sigma pi / 2 + e with sigma = +-1 (the side) and sin theta sin e = sigma s cos u, |e| <= delta =
  asin(min(1, s / sin theta)), e = sigma asin(s cos w / sin theta) with w = acos(cos u) in [0, pi]
  (|d w| <= |d u|: acos o cos is 1-Lipschitz).
- (v . x, v . z') is (c0, s sin u) turned by -rho: rho = zeta0(u) - zeta, zeta0 = atan2(s sin u, c0)
  (|d zeta0| <= tan(asin s) |d u|), zeta = atan2(v . z', v_x) = sigma atan2(sin theta cos e, cos
  theta), so |zeta| lies between theta and zd(theta) = atan2(sqrt(sin^2 theta - s^2), cos theta)
  (both increase with theta). rho = zeta0 - zeta on the real line (no turn) while max |rho| + asin s
  < pi (120 + 11.3 deg here; `direction.bound_weights` keeps the turn bound alone otherwise).
- The wrist's energy e_phi |d phi| + e_rho |d rho| + e_eps |d eps| >= e_phi |d phi| + e_rho |d zeta|
  + k |d w|, k = e_eps - e_rho tan(asin s) >= 0 (e_rho tan(asin s) |d u| pays for zeta0's change).
- Same side: |d phi| >= C - |d e| (C = |d alpha| on the circle; phi's turns are free), with |d e| <=
  delta_a + delta_b and |d e| <= eta + 2 asin(a sin(|d w| / 2)), a = s / S (S the smaller sin theta,
  eta = |delta_a - delta_b|: asin(s cos w / S_b) - asin(s cos w / S_a) is largest at |cos w| = 1; a
  stretch of length t of asin(s cos w / S) rises by at most 2 asin(a sin(t / 2)), about w = pi / 2
  where it is steepest). So that part is >= min over t in [0, pi] of e_phi (C - psi(t))+ + k t, psi(t)
  = min(delta_a + delta_b, eta + 2 asin(a sin(t / 2))): for a <= 1 psi is concave, the function convex,
  its least at t = 0, pi, its stationary point (sin^2(t / 2) = (a^2 - r^2) / (a^2 (1 - r^2)), r = k /
  e_phi) or a kink (psi reaching delta_a + delta_b or C) (`_trade`); for a > 1, with epsilon free:
  e_phi (C - delta_a - delta_b)+. Plus e_rho gap(|zeta_a|, |zeta_b|).
- Across (sigma_a != sigma_b): e_phi (|d alpha - pi| - delta_a - delta_b)+ + e_rho (|zeta_a| +
  |zeta_b|) (zeta changes sign).
The least of the two is a lower bound for every pair of wrists. Over a state (directions within R of
the centre c): theta within R of c's, alpha within asin(sin R / sin theta_c) of c's where neither pole
is within R (else any), and each term above is monotone in theta's ends, S, delta, eta, C, a, so
`polar_columns` widens them outward and `polar_cost` uses the worst ends. Rounding: libm's atan2,
asin, sin, sqrt are within a few ulp, asin and sqrt 1/2-Hoelder near their ends (an argument off by
1e-15 moves them by < 1e-7), so every angle is widened by MARGIN_RAD = 1e-7; `_trade`'s candidates
are computed within 1e-6 of the exact ones (the same argument), so each is charged the least of the
function over +-TAU_RAD = 1e-6 about it (psi at the right end, k t at the left); the result is rounded
down by 1e-12 relative (a few roundings of non-negative terms).
`ring`'s cached kernels hold `polar_cost` compiled in; `gaik_sim.kernel_cache` stamps them with the
whole package's source, so an edit here recompiles them too.
"""

from __future__ import annotations

import numba
import numpy as np

from .. import kernel_cache  # noqa: F401 (stamps this module's cached kernels)

__all__ = ["MARGIN_RAD", "polar_columns", "polar_cost", "polar_weights"]

MARGIN_RAD = 1e-7  # every computed angle lies within this of its exact value
TAU_RAD = 1e-6  # every computed candidate of `_trade` lies within this of its exact value


def polar_weights(e_wrist: np.ndarray, s: float) -> np.ndarray:
    """(e_phi, e_rho, k, s) of `polar_cost`: e_wrist (3,) [W*s per rad of phi, rho, epsilon] rounded
    down by 1e-12 relative, k = e_eps - e_rho tan(asin s) rounded down, s (an upper bound) as given."""
    e = np.asarray(e_wrist, dtype=float)
    k = (e[2] - e[1] * s / np.sqrt(1.0 - s * s) * (1 + 1e-12)) * (1 - 1e-12)
    if not k >= 0.0:
        raise ValueError("e_eps < e_rho tan(asin s): epsilon cannot pay for zeta0's change")
    return np.array([e[0] * (1 - 1e-12), e[1] * (1 - 1e-12), k, s])


def _zd(theta, s):
    return np.arctan2(np.sqrt(np.maximum(0.0, np.sin(theta) ** 2 - s * s)), np.cos(theta))


def polar_columns(c: np.ndarray, R: np.ndarray, s: float) -> np.ndarray:
    """(K, 7) per state of direction centre c (K, 3) and angular radius R (K,) [rad]: alpha's
    centre and half-width, delta's least and largest, sin theta's least, |zeta|'s least and largest."""
    c = np.asarray(c, dtype=float).reshape(-1, 3)
    R = np.asarray(R, dtype=float).reshape(-1)
    m = MARGIN_RAD
    theta_c = np.arctan2(np.hypot(c[:, 1], c[:, 2]), c[:, 0])
    lo = np.maximum(theta_c - R - m, 0.0)
    hi = np.minimum(theta_c + R + m, np.pi)
    pole = (theta_c - R <= 10 * m) | (theta_c + R >= np.pi - 10 * m)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.sin(np.minimum(R + m, np.pi / 2)) / (np.sin(theta_c) - m)
        half = np.where(pole, np.pi, np.arcsin(np.clip(ratio, 0.0, 1.0)) + m)
    s_lo = np.maximum(np.minimum(np.sin(lo), np.sin(hi)) - m, 0.0)
    s_hi = np.where(
        (lo <= np.pi / 2) & (hi >= np.pi / 2),
        1.0,
        np.minimum(np.maximum(np.sin(lo), np.sin(hi)) + m, 1.0),
    )
    with np.errstate(divide="ignore"):
        d_hi = np.minimum(np.arcsin(np.minimum(1.0, s / s_lo)) + m, np.pi / 2)
        d_lo = np.maximum(np.arcsin(np.minimum(1.0, s / s_hi)) - m, 0.0)
    z_lo = np.maximum(np.minimum(lo, _zd(lo, s)) - m, 0.0)
    z_hi = np.maximum(hi, _zd(hi, s)) + m
    alpha = np.arctan2(c[:, 2], c[:, 1])
    return np.column_stack([alpha, half, d_lo, d_hi, s_lo, z_lo, z_hi])


@numba.njit(cache=True, inline="always")
def _circle(x):
    """|x| on the circle [rad]."""
    return abs((x + np.pi) % (2.0 * np.pi) - np.pi)


@numba.njit(cache=True, inline="always")
def _psi_up(t, eta, d_sum, a):
    return min(d_sum, eta + 2.0 * np.arcsin(min(1.0, a * np.sin(min(t, np.pi) / 2.0))) + MARGIN_RAD)


@numba.njit(cache=True, inline="always")
def _trade(C, eta, d_sum, a, e_phi, k):
    """A lower bound of min over t in [0, pi] of e_phi (C - psi(t))+ + k t (the module docstring), a <= 1."""
    r = k / e_phi
    cands = np.empty(5)
    cands[0] = 0.0
    cands[1] = np.pi
    x = (a * a - r * r) / (a * a * (1.0 - r * r)) if r < 1.0 else 0.0
    cands[2] = 2.0 * np.arcsin(np.sqrt(min(max(x, 0.0), 1.0)))
    cands[3] = 2.0 * np.arcsin(min(np.sin(min(max(d_sum - eta, 0.0), np.pi) / 2.0) / a, 1.0))
    cands[4] = 2.0 * np.arcsin(min(np.sin(min(max(C - eta, 0.0), np.pi) / 2.0) / a, 1.0))
    best = np.inf
    for i in range(5):
        t = cands[i]
        lb = e_phi * max(0.0, C - _psi_up(t + TAU_RAD, eta, d_sum, a)) + k * max(0.0, t - TAU_RAD)
        best = min(best, lb)
    return best


@numba.njit(cache=True, inline="always")
def polar_cost(X, a, Y, b, col, pw):
    """The lower bound [W*s] of the wrist's energy between any wrists of states X[a] and Y[b], whose
    `polar_columns` start at column col; pw = (e_phi, e_rho, k, s) (`polar_weights`)."""
    e_phi, e_rho, k, s = pw[0], pw[1], pw[2], pw[3]
    da = Y[b, col] - X[a, col]
    h = X[a, col + 1] + Y[b, col + 1] + MARGIN_RAD
    C = max(0.0, _circle(da) - h)
    C_across = max(0.0, _circle(da - np.pi) - h)
    d_sum = X[a, col + 3] + Y[b, col + 3]
    eta = max(0.0, X[a, col + 3] - Y[b, col + 2], Y[b, col + 3] - X[a, col + 2])
    S = min(X[a, col + 4], Y[b, col + 4])
    z_lo_a, z_hi_a, z_lo_b, z_hi_b = X[a, col + 5], X[a, col + 6], Y[b, col + 5], Y[b, col + 6]
    across = e_phi * max(0.0, C_across - d_sum) + e_rho * (z_lo_a + z_lo_b)
    ratio = s / S * (1 + 1e-12) if S > 0.0 else np.inf
    if ratio <= 1.0:
        phi_part = _trade(C, eta, d_sum, ratio, e_phi, k)
    else:
        phi_part = e_phi * max(0.0, C - d_sum)
    same = phi_part + e_rho * max(0.0, z_lo_a - z_hi_b, z_lo_b - z_hi_a)
    return min(same, across) * (1 - 1e-12)
