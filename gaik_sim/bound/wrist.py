"""Cells over the wrist joints, for any arm with the closed-form arm solution (`kinematics.inverse.arm_layout`).

A cell is a box of joints 4-6 [rad] inside their ranges. Over a cell, interval forward kinematics of the
wrist (`reach_box`) encloses u, the tool point in joint 3's frame (`kinematics.inverse.reach_vector`);
over u's box and a box of tool points p, `arm_enclosure` encloses joints 1-3 of every configuration
`kinematics.inverse.arm_from_reach` gives, per arm branch. Rewritten so each quantity depends on few others
(the names of `arm_from_reach`: pp = R1^T (p - o1), b1, b2 = e1 x b1 the plane of joint 1's turn, c1,
c2 = n x c1 the plane of joints 2 and 3):
  z = pp . e1,  x1 = pp . b1,  x2 = pp . b2,  rxy = |(x1, x2)|,  A = (h0 + (R23 u) . n - (n . e1) z) / |n_perp|
  joint 1 = atan2(x2, x1) + acos(A / rxy)      (joint-1 branch 0),  ... - acos(A / rxy)   (branch 1)
  w = A b1 -+ sqrt(rxy^2 - A^2) b2 + z e1 - o2 (joint 1's turn undone),  D^2 = (w . c1)^2 + (w . c2)^2
  m = |((R23 u) . c1, (R23 u) . c2)|,  alpha = atan2((R23 u) . c2, (R23 u) . c1)
  joint 3 = sigma (s acos((D^2 - l2^2 - m^2) / (2 l2 m)) - alpha)
  joint 2 = atan2(w . c2, w . c1) - s acos((D^2 + l2^2 - m^2) / (2 l2 D))      (elbow branch s = +1, -1),
every joint cut into its pieces inside its range (a joint whose range is wider than 2 pi holds a
configuration at more than one turn). Every operation is in outward-rounded interval arithmetic
(`interval`); the constants derived from the chain (the unit vectors, l2, h0) are intervals 1e-14 wide
about their floats, so the enclosure holds the exact closed form of a chain within 1e-14 of the data
file's (the balls' 1e-9 m margin covers the floats' rounding of the chain itself).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..kinematics.inverse import arm_layout, reach_vector
from ..problems.analytic import ExactProblem
from . import interval as iv
from .ball import MAX_BOX_ROWS, ball_rows
from .settings import BOUND_OBJECTIVES, BoundSettings

__all__ = [
    "initial_wrist_cells",
    "joint_pieces",
    "moving_wrist_joints",
    "reach_box",
    "split_wrist_cells",
    "wrist_arm_enclosure",
    "wrist_point_states",
    "wrist_weights",
]

CONST_TOL = 1e-14  # half-width of the derived constants' intervals (relative above 1)
N_PIECES = 7  # turns k = -3..3 of a joint's unwrapped interval; the largest ranges are +-2 pi


def _c(x):
    x = np.asarray(x, dtype=float)
    t = CONST_TOL * np.maximum(1.0, np.abs(x))
    return x - t, x + t


def _dot(f, box):
    """f . x over the box x (3 intervals), f (3,) floats taken as intervals `_c`."""
    out = (0.0, 0.0)
    for k in range(3):
        out = iv.add(out, iv.mul(_c(f[k]), box[k]))
    return out


def _rotate(axis: str, c, s, x):
    """Rotation by an angle with cosine and sine intervals c, s about the named axis, of the box x."""
    x0, x1, x2 = x
    if axis == "z":
        return iv.sub(iv.mul(c, x0), iv.mul(s, x1)), iv.add(iv.mul(s, x0), iv.mul(c, x1)), x2
    if axis == "y":
        return iv.add(iv.mul(c, x0), iv.mul(s, x2)), x1, iv.sub(iv.mul(c, x2), iv.mul(s, x0))
    return x0, iv.sub(iv.mul(c, x1), iv.mul(s, x2)), iv.add(iv.mul(s, x1), iv.mul(c, x2))


def reach_box(robot, q_lo, q_hi):
    """Interval enclosure (3 intervals of (M,) arrays) [m] of the tool point in joint 3's frame over the wrist
    boxes q_lo..q_hi (M, 3) [rad] of joints 4-6, as `kinematics.forward.chain_points(first=3)` composes it."""
    M = q_lo.shape[0]
    x = tuple((np.full(M, t), np.full(M, t)) for t in robot.tool_m)
    for i in (5, 4, 3):
        joint = robot.joints[i]
        a = (q_lo[:, i - 3], q_hi[:, i - 3])
        c, s = iv.cos(a), iv.sin(a)
        if joint.axis.startswith("-"):
            s = (-s[1], -s[0])
        x = _rotate(joint.axis[-1], c, s, x)
        if joint.origin_rotation is not None:
            r = joint.origin_rotation
            x = tuple(
                iv.add(
                    iv.add(iv.mul(iv.const(r[k][0]), x[0]), iv.mul(iv.const(r[k][1]), x[1])),
                    iv.mul(iv.const(r[k][2]), x[2]),
                )
                for k in range(3)
            )
        x = tuple(iv.add(x[k], iv.const(joint.origin_xyz_m[k])) for k in range(3))
    return x


@lru_cache(maxsize=16)
def _frames(robot):
    """The closed form's constants (module docstring), floats; once per robot (every enclosure needs them)."""
    g = arm_layout(robot)
    ne = float(g.n @ g.e1)
    n_perp = g.n - ne * g.e1
    npn = float(np.linalg.norm(n_perp))
    b1 = n_perp / npn
    b2 = np.cross(g.e1, b1)
    c1 = g.L - (g.n @ g.L) * g.n
    l2 = float(np.linalg.norm(c1))
    c1 = c1 / l2
    c2 = np.cross(g.n, c1)
    return {
        "g": g,
        "ne": ne,
        "npn": npn,
        "h0": float(g.n @ g.o2 + g.n @ g.L),
        "l2": l2,
        "fn": g.R23.T @ g.n,
        "f1": g.R23.T @ c1,
        "f2": g.R23.T @ c2,
        "ge": g.R1 @ g.e1,
        "g1": g.R1 @ b1,
        "g2": g.R1 @ b2,
        "w1": np.array([b1 @ c1, b2 @ c1, g.e1 @ c1, g.o2 @ c1]),
        "w2": np.array([b1 @ c2, b2 @ c2, g.e1 @ c2, g.o2 @ c2]),
    }


def _w_along(f, A, wb2, z):
    """w . c for the coefficients f = (b1 . c, b2 . c, e1 . c, o2 . c)."""
    out = iv.add(iv.mul(_c(f[0]), A), iv.mul(_c(f[1]), wb2))
    return iv.sub(iv.add(out, iv.mul(_c(f[2]), z)), _c(f[3]))


def _acos_ratio(num, den, ok):
    """acos(num / den) for den >= 0: the whole [0, pi] where den's interval reaches 0 (the ratio is then
    unbounded: a point on a joint's axis), else as `interval.acos`."""
    pos = den[0] > 0
    d = np.where(pos, den[0], 1.0), np.where(pos, den[1], 1.0)
    lo, hi, ok_r = iv.acos(iv.div_pos(num, d), ok)
    return np.where(pos, lo, 0.0), np.where(pos, hi, iv.tup(np.pi)), np.where(pos, ok_r, ok)


def wrist_arm_enclosure(robot, u, p_lo, p_hi):
    """Per row i, the tool point's box u (3 intervals of (M,)) [m] in joint 3's frame and the tool-point box
    p_lo[i]..p_hi[i] (M, 3) [m]: lo, hi (M, 4, 3) [rad] of joints 1-3 (unwrapped, before `joint_pieces`) per
    arm branch b (joint-1 branch b // 2, elbow branch b % 2, as `arm_from_reach`), ok (M, 4): False where
    the branch holds no configuration."""
    F = _frames(robot)
    g = F["g"]
    M = p_lo.shape[0]
    p = tuple(iv.sub((p_lo[:, k], p_hi[:, k]), _c(g.o1[k])) for k in range(3))
    z, x1, x2 = _dot(F["ge"], p), _dot(F["g1"], p), _dot(F["g2"], p)
    Mn, mx, my = _dot(F["fn"], u), _dot(F["f1"], u), _dot(F["f2"], u)
    ok0 = np.ones(M, dtype=bool)
    rxy2 = iv.add(iv.sqr(x1), iv.sqr(x2))
    rxy_lo, rxy_hi, ok0 = iv.sqrt(rxy2, ok0)
    A = iv.div_pos(iv.sub(iv.add(_c(F["h0"]), Mn), iv.mul(_c(F["ne"]), z)), _c(F["npn"]))
    ac_lo, ac_hi, ok0 = _acos_ratio(A, (rxy_lo, rxy_hi), ok0)
    root_lo, root_hi, ok0 = iv.sqrt(iv.sub(rxy2, iv.sqr(A)), ok0)
    psi = iv.atan2_box(x2, x1)
    m2 = iv.add(iv.sqr(mx), iv.sqr(my))
    m_lo, m_hi, ok0 = iv.sqrt(m2, ok0)
    alpha = iv.atan2_box(my, mx)
    l2 = _c(F["l2"])
    l2sq, two_l2 = iv.sqr(l2), iv.mul((2.0, 2.0), l2)
    lo, hi = np.zeros((M, 4, 3)), np.zeros((M, 4, 3))
    ok = np.zeros((M, 4), dtype=bool)
    for jb in (0, 1):
        if jb == 0:
            q0, wb2 = iv.add(psi, (ac_lo, ac_hi)), (-root_hi, -root_lo)
        else:
            q0, wb2 = iv.sub(psi, (ac_lo, ac_hi)), (root_lo, root_hi)
        wx, wy = _w_along(F["w1"], A, wb2, z), _w_along(F["w2"], A, wb2, z)
        D2 = iv.add(iv.sqr(wx), iv.sqr(wy))
        D_lo, D_hi, ok1 = iv.sqrt(D2, ok0)
        cg_lo, cg_hi, okg = _acos_ratio(
            iv.sub(iv.sub(D2, l2sq), m2), iv.mul(two_l2, (m_lo, m_hi)), ok1
        )
        ca_lo, ca_hi, oka = _acos_ratio(
            iv.sub(iv.add(D2, l2sq), m2), iv.mul(two_l2, (D_lo, D_hi)), ok1
        )
        beta = iv.atan2_box(wy, wx)
        for eb, s2 in ((0, 1.0), (1, -1.0)):
            b = 2 * jb + eb
            gamma = (cg_lo, cg_hi) if s2 > 0 else (-cg_hi, -cg_lo)
            q2 = iv.sub(gamma, alpha)
            if g.sigma < 0:
                q2 = (-q2[1], -q2[0])
            q1 = iv.sub(beta, (ca_lo, ca_hi)) if s2 > 0 else iv.add(beta, (ca_lo, ca_hi))
            for k, q in enumerate((q0, q1, q2)):
                lo[:, b, k], hi[:, b, k] = q
            ok[:, b] = okg & oka
    return lo, hi, ok


def joint_pieces(lo, hi, lo_r, hi_r):
    """The pieces inside [lo_r, hi_r] of {x + 2 pi k} for unwrapped intervals lo..hi (R,): (piece lo, hi (R,
    N_PIECES), ok (R, N_PIECES)), one column per turn k = -3..3; an interval 2 pi wide or more gives the whole
    range (in column 3): every angle of the range is then in it."""
    k = np.arange(N_PIECES) - N_PIECES // 2
    plo = np.maximum(lo[:, None] + iv.TWO_PI * k, lo_r)
    phi = np.minimum(hi[:, None] + iv.TWO_PI * k, hi_r)
    ok = plo <= phi
    full = hi - lo >= iv.TWO_PI
    ok[full] = False
    ok[full, N_PIECES // 2] = True
    plo[full, N_PIECES // 2], phi[full, N_PIECES // 2] = lo_r, hi_r
    return plo, phi, ok


@lru_cache(maxsize=16)
def moving_wrist_joints(robot, samples: int = 64) -> np.ndarray:
    """Which of joints 4-6 move the tool point (3,) bool: a joint that turns it by less than 1e-12 m between
    random wrists (joint 6 with the tool on its axis) is left whole in the cells (its cost is then least
    with it kept still, which every cell allows); a choice of cells only, so a wrong guess costs speed,
    never validity (the enclosures take the whole cell)."""
    rng = np.random.default_rng(0)
    lo, hi = robot.lower_rad[3:], robot.upper_rad[3:]
    q = rng.uniform(lo, hi, (samples, 3))
    u = reach_vector(robot, q)
    out = np.zeros(3, dtype=bool)
    for j in range(3):
        moved = q.copy()
        moved[:, j] = rng.uniform(lo[j], hi[j], samples)
        out[j] = np.max(np.abs(reach_vector(robot, moved) - u)) > 1e-12
    out.flags.writeable = False  # cached: shared by every caller
    return out


def initial_wrist_cells(robot, max_width_rad: float) -> np.ndarray:
    """The first grid (K, 6) [q4_lo, q4_hi, q5_lo, q5_hi, q6_lo, q6_hi]: each wrist range that moves the tool
    point (`moving_wrist_joints`) cut into equal parts no wider than max_width_rad, the others whole."""
    edges = []
    moving = moving_wrist_joints(robot)
    for j in (3, 4, 5):
        lo, hi = robot.lower_rad[j], robot.upper_rad[j]
        n = max(1, int(np.ceil((hi - lo) / max_width_rad - 1e-9))) if moving[j - 3] else 1
        e = np.linspace(lo, hi, n + 1)
        e[0], e[-1] = lo, hi
        edges.append(e)
    idx = np.meshgrid(*(np.arange(len(e) - 1) for e in edges), indexing="ij")
    cols = []
    for e, i in zip(edges, idx, strict=True):
        cols += [e[i.ravel()], e[i.ravel() + 1]]
    return np.column_stack(cols)


def split_wrist_cells(cells: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Each cell (K, 6) cut in two across its side of the largest width times weights (3,) (the objective's
    per rad of joints 4-6, 0 for a side never cut): (2K, 6)."""
    width = (cells[:, 1::2] - cells[:, 0::2]) * weights
    j = np.argmax(width, axis=1)
    rows = np.arange(len(cells))
    mid = 0.5 * (cells[rows, 2 * j] + cells[rows, 2 * j + 1])
    a, b = cells.copy(), cells.copy()
    a[rows, 2 * j + 1] = mid
    b[rows, 2 * j] = mid
    return np.stack([a, b], axis=1).reshape(-1, 6)


def wrist_weights(problem: ExactProblem) -> tuple[np.ndarray, float | np.ndarray, int]:
    """(weights (6,) per rad, wrist weight(s) 0, DP mode) over wrist cells, whose states hold every joint: A and
    E sums (mode 0) of w_i |d q_i| (1, or e_i [W*s/rad]), T a max (mode 1) of |d q_i| / velocity_i, FF_combined's
    segment part (mode 2) both, (w_E e_i + w_A) then w_T / velocity_i (12,), in the paper's units. Nothing is
    relaxed: each is the objective's own segment cost (`criteria.paper`), rounded down."""
    robot = problem.robot
    vel = np.radians(robot.velocity_deg_s)
    e = robot.energy_Ws_per_deg * (180.0 / np.pi)
    down = 1 - 1e-12
    if problem.objective == "combined":
        wt = problem.weights
        per_rad = wt.combined_E * wt.E_scale * e + wt.combined_A
        return np.concatenate([per_rad, wt.combined_T / vel]) * down, np.zeros(2), 2
    if problem.objective == "angle":
        return np.ones(6) * down, 0.0, 0
    if problem.objective == "energy":
        return e * down, 0.0, 0
    if problem.objective == "time":
        return (1.0 / vel) * down, 0.0, 1
    raise ValueError(
        f"objective={problem.objective!r}, expected one of {', '.join(BOUND_OBJECTIVES)}"
    )


def _parts(cells: np.ndarray, n: int) -> np.ndarray:
    """Every cell (K, 6) cut into n x n x n equal parts (K n^3, 6), in cell order; the outer faces exact."""
    t = np.arange(n + 1) / n
    idx = np.stack(np.meshgrid(*(np.arange(n),) * 3, indexing="ij"), -1).reshape(-1, 3)
    out = np.empty((len(cells), n**3, 6))
    for j in range(3):
        lo, hi = cells[:, 2 * j : 2 * j + 1], cells[:, 2 * j + 1 : 2 * j + 2]
        e = lo + (hi - lo) * t[None]
        e[:, -1] = hi[:, 0]
        out[:, :, 2 * j], out[:, :, 2 * j + 1] = e[:, idx[:, j]], e[:, idx[:, j] + 1]
    return out.reshape(-1, 6)


def _pieces_rows(lo, hi, robot):
    """Rows (R, 3) of joints 1-3 expanded into their pieces inside the ranges (`joint_pieces`): (lo, hi, the
    input row of each, the pieces' turns coded k0 7^2 + k1 7 + k2)."""
    rows, code = np.arange(len(lo)), np.zeros(len(lo), dtype=np.int64)
    for j in range(3):
        plo, phi, pok = joint_pieces(lo[:, j], hi[:, j], robot.lower_rad[j], robot.upper_rad[j])
        r, k = np.nonzero(pok)
        lo, hi = lo[r].copy(), hi[r].copy()
        lo[:, j], hi[:, j] = plo[r, k], phi[r, k]
        rows, code = rows[r], code[r] * N_PIECES + k
    return lo, hi, rows, code


def _wrist_states(robot, cells, lo, hi, ok, cell, dist):
    """States (lo, hi (S, 6), cell index (S,), distance (S,)) from the rows of `ball_rows`: the hull per (cell,
    arm branch, pieces of joints 1-3), joints 4-6 the cell's own intervals, the least distance of the rows'
    boxes; in cell order."""
    keys, los, his, ds = [], [], [], []
    for b in range(4):
        sel = np.flatnonzero(ok[:, b])
        plo, phi, rows, code = _pieces_rows(lo[sel, b], hi[sel, b], robot)
        keys.append((cell[sel[rows]] * 4 + b) * N_PIECES**3 + code)
        los.append(plo)
        his.append(phi)
        ds.append(dist[sel[rows]])
    key = np.concatenate(keys)
    order = np.argsort(key, kind="stable")
    key = key[order]
    start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    if not start.size:
        return np.empty((0, 6)), np.empty((0, 6)), np.empty(0, dtype=np.int64), np.empty(0)
    arm_lo = np.minimum.reduceat(np.concatenate(los)[order], start, axis=0)
    arm_hi = np.maximum.reduceat(np.concatenate(his)[order], start, axis=0)
    d = np.minimum.reduceat(np.concatenate(ds)[order], start)
    c = key[start] // (4 * N_PIECES**3)
    return (
        np.column_stack([arm_lo, cells[c, 0::2]]),
        np.column_stack([arm_hi, cells[c, 1::2]]),
        c,
        d,
    )


def wrist_point_states(
    robot, cells: np.ndarray, centre_m: np.ndarray, radius_m: float, settings: BoundSettings
):
    """States of one point over wrist cells (K, 6) and its tolerance ball (centre_m (3,), radius_m): (lo, hi (S,
    6) [rad], direction centres (S, 3) and radii (S,), all 0, cell index (S,), distance [m] (S,)), one per cell,
    arm branch and pieces of joints 1-3 that holds a configuration. Each cell's enclosure is the hull over
    its subcells^3 parts (ball_subcells^3 where the ball is cut into boxes); a part's boxes are no wider
    than p_side_factor times its reach box's widest side (at least min_p_side_m). In chunks of about
    MAX_BOX_ROWS boxes."""
    n = settings.subcells if 2 * radius_m <= settings.min_p_side_m else settings.ball_subcells
    lo_r, hi_r = robot.lower_rad, robot.upper_rad
    part = _parts(cells, n)
    part_cell = np.repeat(np.arange(len(cells)), n**3)
    u = reach_box(robot, part[:, 0::2], part[:, 1::2])
    target = np.maximum(
        settings.p_side_factor * np.max([hi - lo for lo, hi in u], axis=0), settings.min_p_side_m
    )
    # boxes of a part: about the ball's cross-section over the box side squared (they meet a thin shell)
    boxes = np.maximum(1.0, (2.0 * radius_m / target) ** 2).reshape(len(cells), n**3).sum(1)
    chunk = np.repeat(np.floor(np.cumsum(boxes) / MAX_BOX_ROWS), n**3)  # whole cells per chunk
    found = [(np.empty((0, 6)), np.empty((0, 6)), np.empty(0, dtype=np.int64), np.empty(0))]
    for c in np.unique(chunk):
        rows_c = np.flatnonzero(chunk == c)
        u_c = tuple((lo[rows_c], hi[rows_c]) for lo, hi in u)

        def enclose(rows, p_lo, p_hi, u_c=u_c):
            lo, hi, ok = wrist_arm_enclosure(
                robot, tuple((a[rows], b[rows]) for a, b in u_c), p_lo, p_hi
            )
            for j in range(3):  # a joint with no piece in its range holds no configuration
                for b in range(4):
                    ok[:, b] &= joint_pieces(lo[:, b, j], hi[:, b, j], lo_r[j], hi_r[j])[2].any(1)
            return lo, hi, ok

        found.append(
            _wrist_states(
                robot,
                cells,
                *ball_rows(enclose, part_cell[rows_c], centre_m, radius_m, target[rows_c]),
            )
        )
    lo, hi, cell_of, dist = (np.concatenate(x) for x in zip(*found, strict=True))
    zeros = np.zeros(len(cell_of))
    return lo, hi, np.zeros((len(cell_of), 3)), zeros, cell_of, dist
