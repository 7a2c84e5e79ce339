"""Rigorous enclosures of the arm joints over a cell of reach directions and a box of tool points.

A cell is a box in (lat, lon) [rad] of the unit reach direction v = (cos lat cos lon, sin lat,
cos lat sin lon) (pole along the psi axis y, see `kinematics.inverse.reach_vector`); a tool-point box is a box in
(x, y, z) [m]. `arm_enclosure` returns, per arm branch, intervals that contain omega, theta, psi of
every configuration `kinematics.inverse.arm_from_reach` gives for a direction in the cell and a point in the box, and
marks a branch empty where no such configuration exists inside the joint ranges.

The closed form it encloses (the same as `kinematics.inverse.arm_from_reach`, rewritten so each quantity is a monotone
function of few others): with u = R3 x + L v, m^2 = ux^2 + uz^2, beta = atan2(ux, uz) (ux > 0),
  omega = phi0 - asin(uy / rxy)              (omega branch 0),  phi0 - pi + asin(uy / rxy)  (branch 1)
  a     = +-sqrt(rxy^2 - uy^2) - R1,  D^2 = a^2 + pz^2
  psi   = s acos((D^2 - R2^2 - m^2) / (2 R2 m)) - beta
  theta = atan2(a, pz) - s acos((D^2 + R2^2 - m^2) / (2 R2 D))       (psi branch s = +1, -1),
each wrapped into [-pi, pi) and kept only inside the joint ranges (tests/test_bound.py checks it equals
`arm_from_reach`). Every operation is evaluated in interval arithmetic with outward rounding (`interval`).
"""

from __future__ import annotations

import numpy as np

from ..kinematics.inverse import paper_lengths
from . import interval as iv

__all__ = ["arm_enclosure", "cell_directions", "omega_pieces"]


def omega_pieces(a, lo_r, hi_r):
    """{wrap(x) : x in a} inside [lo_r, hi_r] as up to three separate intervals (omega's range is the whole
    circle, so an interval across +-pi leaves a piece at each end): lists of (lo, hi, ok)."""
    out = []
    full = a[1] - a[0] >= iv.TWO_PI
    for k in (-1, 0, 1):
        plo, phi = np.maximum(a[0] + k * iv.TWO_PI, lo_r), np.minimum(a[1] + k * iv.TWO_PI, hi_r)
        if k == 0:
            plo, phi = np.where(full, lo_r, plo), np.where(full, hi_r, phi)
            out.append((plo, phi, plo <= phi))
        else:
            out.append((plo, phi, (plo <= phi) & ~full))
    return out


def cell_directions(lat, lon):
    """Centre directions (M, 3) and angular radii (M,) [rad] of (lat, lon) cells (each (lo, hi) arrays):
    every direction of the cell lies within the radius of the centre (meridian, then parallel:
    angle <= |d lat| + cos(lat) |d lon|), widened for rounding."""
    clat, clon = 0.5 * (lat[0] + lat[1]), 0.5 * (lon[0] + lon[1])
    hlat, hlon = 0.5 * (lat[1] - lat[0]), 0.5 * (lon[1] - lon[0])
    cosmax = np.where(
        (lat[0] <= 0) & (lat[1] >= 0), 1.0, np.maximum(np.cos(lat[0]), np.cos(lat[1]))
    )
    radius = (hlat + np.minimum(cosmax * (1 + 1e-12), 1.0) * hlon) * (1 + 1e-12) + 1e-12
    v = np.stack([np.cos(clat) * np.cos(clon), np.sin(clat), np.cos(clat) * np.sin(clon)], -1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True), radius


def direction_box(lat, lon):
    """Interval enclosures of vx, vy, vz over (lat, lon) cells, lat within [-pi/2, pi/2]."""
    vy = iv.tdown(np.sin(lat[0])), iv.tup(np.sin(lat[1]))
    c0, c1 = np.cos(lat[0]), np.cos(lat[1])
    coslat = (
        np.maximum(iv.tdown(np.minimum(c0, c1)), 0.0),
        np.where((lat[0] <= 0) & (lat[1] >= 0), 1.0, iv.tup(np.maximum(c0, c1))),
    )
    vx = iv.mul(coslat, iv.cos(lon))
    vz = iv.mul(coslat, iv.sin(lon))
    return vx, vy, vz


def arm_enclosure(robot, lat, lon, p_lo, p_hi):
    """Per cell i (lat[0][i]..lat[1][i], lon likewise) and tool-point box p_lo[i]..p_hi[i] (M, 3) [m]:
    lo, hi (M, 4, 3) [rad] of omega (unwrapped: see `omega_pieces`), theta, psi (inside their ranges) per
    arm branch b (omega branch b // 2, psi branch b % 2, as `kinematics.inverse.arm_from_reach`), and ok (M, 4): False
    where the branch holds no configuration inside the ranges."""
    M = lat[0].shape[0]
    r1, r2, r3, r4 = paper_lengths(robot, "the certified bound")
    L = iv.const(np.hypot(r4 + robot.tool_m[0], np.hypot(robot.tool_m[1], robot.tool_m[2])))
    R1, R2, R3 = iv.const(r1), iv.const(r2), iv.const(r3)
    vx, vy, vz = direction_box(lat, lon)
    ux, uy, uz = iv.add(R3, iv.mul(L, vx)), iv.mul(L, vy), iv.mul(L, vz)
    m2 = iv.add(iv.sqr(ux), iv.sqr(uz))
    # Also m^2 = R3^2 + L^2 (1 - vy^2) + 2 R3 L vx (v is a unit vector): intersect the two enclosures.
    alt = iv.add(
        iv.add(iv.sqr(R3), iv.mul(iv.sqr(L), iv.sub((1.0, 1.0), iv.sqr(vy)))),
        iv.mul(iv.mul((2.0, 2.0), iv.mul(R3, L)), vx),
    )
    m2 = np.maximum(m2[0], alt[0]), np.minimum(m2[1], alt[1])
    ok0 = np.ones(M, dtype=bool)
    m_lo, m_hi, ok0 = iv.sqrt(m2, ok0 & (m2[0] <= m2[1]))
    m = np.maximum(m_lo, 1e-300), m_hi
    beta = iv.atan2_box(ux, uz)  # ux > 0: no branch cut
    px, py, pz = (p_lo[:, 0], p_hi[:, 0]), (p_lo[:, 1], p_hi[:, 1]), (p_lo[:, 2], p_hi[:, 2])
    rxy2 = iv.add(iv.sqr(px), iv.sqr(py))
    rxy_lo, rxy_hi, ok0 = iv.sqrt(rxy2, ok0)
    # a box on joint 1's axis: uy / rxy is unbounded there, asin then spans its whole range
    rxy = np.maximum(rxy_lo, 1e-300), np.maximum(rxy_hi, 1e-300)
    phi0 = iv.atan2_box(py, px)
    s_lo, s_hi, ok0 = iv.asin(iv.div_pos(uy, rxy), ok0)
    root_lo, root_hi, ok0 = iv.sqrt(iv.sub(rxy2, iv.sqr(uy)), ok0)
    lo = np.zeros((M, 4, 3))
    hi = np.zeros((M, 4, 3))
    ok = np.zeros((M, 4), dtype=bool)
    lo_r, hi_r = robot.lower_rad, robot.upper_rad
    R2sq = iv.sqr(R2)
    for ob in (0, 1):
        if ob == 0:
            a = iv.sub((root_lo, root_hi), R1)
            omega = iv.sub(phi0, (s_lo, s_hi))
        else:
            a = iv.sub((-root_hi, -root_lo), R1)
            omega = iv.add(iv.sub(phi0, iv.const(np.pi)), (s_lo, s_hi))
        D2 = iv.add(iv.sqr(a), iv.sqr(pz))
        D_lo, D_hi, ok1 = iv.sqrt(D2, ok0)
        D = np.maximum(D_lo, 1e-300), D_hi
        c_lo, c_hi, okc = iv.acos(
            iv.div_pos(iv.sub(iv.sub(D2, R2sq), m2), iv.mul(iv.mul((2.0, 2.0), R2), m)), ok1
        )
        al_lo, al_hi, oka = iv.acos(
            iv.div_pos(iv.sub(iv.add(D2, R2sq), m2), iv.mul(iv.mul((2.0, 2.0), R2), D)), ok1
        )
        gam = iv.atan2_box(a, pz)
        for sb, sign in ((0, 1.0), (1, -1.0)):
            b = 2 * ob + sb
            if sign > 0:
                psi = iv.sub((c_lo, c_hi), beta)
                theta = iv.sub(gam, (al_lo, al_hi))
            else:
                psi = iv.sub((-c_hi, -c_lo), beta)
                theta = iv.add(gam, (al_lo, al_hi))
            t_lo, t_hi, okt = iv.wrapped_into(theta, lo_r[1], hi_r[1])
            p_lo_, p_hi_, okp = iv.wrapped_into(psi, lo_r[2], hi_r[2])
            lo[:, b, 0], hi[:, b, 0] = omega
            lo[:, b, 1], hi[:, b, 1] = t_lo, t_hi
            lo[:, b, 2], hi[:, b, 2] = p_lo_, p_hi_
            ok[:, b] = okc & oka & okt & okp
    return lo, hi, ok
