"""Interval arithmetic with outward rounding: intervals are (lo, hi) pairs of arrays.

Every operation is evaluated in interval arithmetic: + - * / and sqrt are correctly
rounded in IEEE doubles, so widening each result by at least one unit in the last place (`down`, `up`:
|x| 2.3e-16 + 1e-300, cheaper than np.spacing) makes it outward; libm's sin, cos, asin, acos and
atan2 are within 2 ulp (glibc's documented bounds), so their results are widened by 4 ulp plus 1e-15
absolute (which also covers np.pi's rounding).
Monotone functions are evaluated at the interval ends; atan2 over a box at its corners (the angular
range of a box that does not hold the origin is spanned by its corners); asin/acos arguments are
intersected with [-1, 1] and sqrt arguments with [0, inf): the part cut off holds no configuration.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "ABS",
    "TWO_PI",
    "ULP",
    "acos",
    "add",
    "asin",
    "atan2_box",
    "const",
    "cos",
    "div_pos",
    "down",
    "mul",
    "sin",
    "sqr",
    "sqrt",
    "sub",
    "tdown",
    "tup",
    "up",
    "wrapped_into",
]

TWO_PI = 2.0 * np.pi
ABS = 1e-15  # absolute widening of transcendental results [rad or 1]


ULP = 2.3e-16  # above 2^-52: |x| * ULP + 1e-300 is at least one ulp of x, subnormals and 0 included


def down(x, k=1):
    """x moved down by at least k ulp (tests/bound/test_bound.py checks it against np.nextafter)."""
    return x - (np.abs(x) * (k * ULP) + k * 1e-300)


def up(x, k=1):
    return x + (np.abs(x) * (k * ULP) + k * 1e-300)


def tdown(x):
    return down(x, 4) - ABS


def tup(x):
    return up(x, 4) + ABS


def add(a, b):
    return down(a[0] + b[0]), up(a[1] + b[1])


def sub(a, b):
    return down(a[0] - b[1]), up(a[1] - b[0])


def mul(a, b):
    p = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    return down(np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3]))), up(
        np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3]))
    )


def div_pos(a, b):
    """a / b for b > 0 throughout."""
    p = (a[0] / b[0], a[0] / b[1], a[1] / b[0], a[1] / b[1])
    return down(np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3]))), up(
        np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3]))
    )


def sqr(a):
    lo2, hi2 = a[0] * a[0], a[1] * a[1]
    lo = np.where(a[0] >= 0, lo2, np.where(a[1] <= 0, hi2, 0.0))
    return down(np.maximum(lo, 0.0)), up(np.maximum(lo2, hi2))


def sqrt(a, ok):
    """sqrt over the non-negative part; ok cleared where the interval is entirely negative."""
    ok = ok & (a[1] >= 0)
    return (
        np.maximum(down(np.sqrt(np.maximum(a[0], 0.0))), 0.0),
        up(np.sqrt(np.maximum(a[1], 0.0))),
        ok,
    )


def acos(a, ok):
    """acos over the part inside [-1, 1] (decreasing); ok cleared where nothing is inside."""
    ok = ok & (a[0] <= 1.0) & (a[1] >= -1.0)
    lo, hi = np.clip(a[0], -1.0, 1.0), np.clip(a[1], -1.0, 1.0)
    return np.maximum(tdown(np.arccos(hi)), 0.0), tup(np.arccos(lo)), ok


def asin(a, ok):
    ok = ok & (a[0] <= 1.0) & (a[1] >= -1.0)
    lo, hi = np.clip(a[0], -1.0, 1.0), np.clip(a[1], -1.0, 1.0)
    return tdown(np.arcsin(lo)), tup(np.arcsin(hi)), ok


def cos(a):
    """cos over intervals of width < 2 pi: the ends, and 1 / -1 where a multiple of 2 pi / an odd multiple
    of pi lies inside (tested with a margin, so a near miss only widens)."""
    c0, c1 = np.cos(a[0]), np.cos(a[1])
    lo, hi = np.minimum(c0, c1), np.maximum(c0, c1)
    k_max = np.floor(a[1] / TWO_PI + 1e-12)  # largest k with 2 pi k <= hi
    has_max = k_max * TWO_PI >= a[0] - 1e-12
    k_min = np.floor((a[1] - np.pi) / TWO_PI + 1e-12)
    has_min = k_min * TWO_PI + np.pi >= a[0] - 1e-12
    return np.where(has_min, -1.0, tdown(lo)), np.where(has_max, 1.0, tup(hi))


def sin(a):
    # sin x = cos(x - pi/2); the shift's rounding is within cos's margin
    return cos((a[0] - np.pi / 2, a[1] - np.pi / 2))


def atan2_box(y, x):
    """Unwrapped interval of atan2 over the box y x x; (-pi, pi) (full) where the box holds the origin.
    A box left of the origin that straddles the negative x axis gets angles in (0, 2 pi)."""
    corners = [np.arctan2(yy, xx) for yy in y for xx in x]
    lo = np.minimum(np.minimum(corners[0], corners[1]), np.minimum(corners[2], corners[3]))
    hi = np.maximum(np.maximum(corners[0], corners[1]), np.maximum(corners[2], corners[3]))
    cut = (x[1] < 0) & (y[0] <= 0) & (y[1] >= 0)
    wrapped = [np.where(c < 0, c + TWO_PI, c) for c in corners]
    lo = np.where(
        cut, np.minimum(np.minimum(wrapped[0], wrapped[1]), np.minimum(wrapped[2], wrapped[3])), lo
    )
    hi = np.where(
        cut, np.maximum(np.maximum(wrapped[0], wrapped[1]), np.maximum(wrapped[2], wrapped[3])), hi
    )
    origin = (x[0] <= 0) & (x[1] >= 0) & (y[0] <= 0) & (y[1] >= 0)
    return np.where(origin, -np.pi - 1e-9, tdown(lo)), np.where(origin, np.pi + 1e-9, tup(hi))


def const(x):
    x = float(x)
    return down(x), up(x)


def wrapped_into(a, lo_r, hi_r):
    """Hull of {wrap(x) : x in a} inside [lo_r, hi_r] (a range within [-pi, pi]); ok False where empty."""
    lo, hi = np.full(a[0].shape, np.inf), np.full(a[0].shape, -np.inf)
    for k in (-2, -1, 0, 1, 2):
        plo, phi = np.maximum(a[0] + k * TWO_PI, lo_r), np.minimum(a[1] + k * TWO_PI, hi_r)
        hit = plo <= phi
        lo, hi = np.where(hit, np.minimum(lo, plo), lo), np.where(hit, np.maximum(hi, phi), hi)
    full = a[1] - a[0] >= TWO_PI
    return np.where(full, lo_r, lo), np.where(full, hi_r, hi), (lo <= hi) | full
