"""Inverse kinematics of the tool point, inside the joint ranges, vectorised over any batch.

- `solve_ik`: box-constrained damped least squares (Levenberg-Marquardt) from given starts;
  joints at a bound whose gradient pushes outwards are frozen, every step is clipped into the box.
- `nearest_reachable`: multi-start `solve_ik`, the joint configuration whose tool point is nearest
  to each target (P9 of the paper lies 0.0513 m outside the workspace, psi at its -28 deg limit).
- `wrist_family`: every configuration with the same arm joints and the same tool point as a given
  one: for any phi, two (rho, epsilon) solve it in closed form (a point on the workspace boundary,
  such as P9's nearest reachable point, is reached only by this one-parameter family).
- `arm_ik`: closed-form omega, theta, psi for given wrist angles (phi, rho, epsilon); the tool point
  leaves those three free, so (phi, rho, epsilon) plus one of four arm branches is an exact
  parametrisation of every configuration reaching a point.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import ModelError
from ..model.robot import Robot
from .arm_numeric import numeric_arm
from .forward import chain_points, link_frames, tool_points

__all__ = [
    "ArmLayout",
    "N_ARM_BRANCHES",
    "arm_layout",
    "arm_from_reach",
    "arm_ik",
    "jacobian",
    "nearest_reachable",
    "paper_lengths",
    "reach_length_m",
    "reach_vector",
    "solve_ik",
    "wrap_angle",
    "wrist_family",
    "wrist_fibre",
    "wrist_fibre_points",
    "wrist_for_direction",
]

N_ARM_BRANCHES = 4  # 2 omega (facing / reaching over backwards) x 2 psi (elbow up / down)


def wrap_angle(a_rad: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi) [rad]."""
    return (np.asarray(a_rad) + np.pi) % (2.0 * np.pi) - np.pi


def jacobian(robot: Robot, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tool points [m] (..., 3) and their Jacobian d p / d q [m/rad] (..., 3, 6)."""
    frames = link_frames(robot, q_rad)
    p = frames[..., 6, :3, 3]
    cols = []
    for i, axis in enumerate(robot.axis_vectors):
        world = frames[..., i, :3, :3] @ axis
        cols.append(np.cross(world, p - frames[..., i, :3, 3]))
    return p, np.stack(cols, axis=-1)


def solve_ik(
    robot: Robot,
    targets_m: np.ndarray,
    q0_rad: np.ndarray,
    *,
    iterations: int = 60,
    tol_m: float = 1e-10,
    damping: float = 1e-3,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles [rad] (..., 6) inside the ranges that bring the tool nearest to `targets_m` [m] (..., 3).

    Starts from `q0_rad` (..., 6) (clipped into the ranges); `damping` is the initial LM factor relative
    to the largest diagonal entry of J^T J. Stops early once every residual is below `tol_m` [m].
    Returns (q_rad, distance_m (...)); a local method: use several starts (`nearest_reachable`) for a global answer.
    """
    lo, hi = robot.lower_rad, robot.upper_rad
    targets = np.asarray(targets_m, dtype=float)
    q0 = np.asarray(q0_rad, dtype=float)
    shape = np.broadcast_shapes(targets.shape[:-1], q0.shape[:-1])
    q = np.clip(np.broadcast_to(q0, shape + (6,)), lo, hi)
    targets = np.broadcast_to(targets, shape + (3,))
    p, J = jacobian(robot, q)
    r = p - targets
    cost = np.einsum("...i,...i->...", r, r)
    lam = np.full(cost.shape, damping)
    eye = np.eye(6)
    for _ in range(iterations):
        if np.all(cost < tol_m**2):
            break
        g = np.einsum("...ij,...i->...j", J, r)
        # Freeze joints held at a bound by the gradient (descent would push them out of the box).
        frozen = ((q <= lo) & (g > 0)) | ((q >= hi) & (g < 0))
        Jf = np.where(frozen[..., None, :], 0.0, J)
        H = np.einsum("...ki,...kj->...ij", Jf, Jf)
        scale = np.maximum(np.max(np.diagonal(H, axis1=-2, axis2=-1), axis=-1), 1e-12)
        A = H + (lam * scale)[..., None, None] * eye + frozen[..., None, :] * eye
        gf = np.where(frozen, 0.0, g)
        step = np.linalg.solve(A, -gf[..., None])[..., 0]
        q_new = np.clip(q + step, lo, hi)
        p_new, J_new = jacobian(robot, q_new)
        r_new = p_new - targets
        cost_new = np.einsum("...i,...i->...", r_new, r_new)
        better = cost_new < cost
        q = np.where(better[..., None], q_new, q)
        r = np.where(better[..., None], r_new, r)
        J = np.where(better[..., None, None], J_new, J)
        cost = np.where(better, cost_new, cost)
        lam = np.where(better, np.maximum(lam / 3.0, 1e-9), np.minimum(lam * 4.0, 1e6))
    return q, np.sqrt(cost)


NEAREST_TIE_M = 1e-9  # starts this close to the nearest distance [m] are ties


def nearest_reachable(
    robot: Robot,
    points_m: np.ndarray,
    seeds: int | np.ndarray = 48,
    rng: np.random.Generator | int | None = 0,
    *,
    iterations: int = 150,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The configuration inside the joint ranges whose tool point is nearest to each target.

    points_m: (N, 3) targets [m]. seeds: number of random starts per point (uniform in the ranges,
    drawn from `rng`, deterministic for a given seed) or an array (S, 6) of starts [rad].
    Returns q_rad (N, 6), reached_m (N, 3) and distance_m (N,).

    For a point out of reach the nearest configuration is often not unique (the paper's P9: a family
    of wrist angles reaches the same nearest distance), and the starts converge onto it equal to the
    last bits, which depend on the BLAS kernel of the machine. So the lowest start within
    NEAREST_TIE_M of the nearest distance is taken: the same configuration on every machine.
    """
    points = np.asarray(points_m, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points_m.shape={points.shape}, expected (N, 3)")
    if np.ndim(seeds) == 0:
        rng = np.random.default_rng(rng)
        starts = rng.uniform(robot.lower_rad, robot.upper_rad, size=(int(seeds), 6))
    else:
        starts = np.asarray(seeds, dtype=float).reshape(-1, 6)
    q, dist = solve_ik(
        robot, points[:, None, :], starts[None, :, :], iterations=iterations, tol_m=1e-12
    )
    best = np.argmax(dist <= np.min(dist, axis=1, keepdims=True) + NEAREST_TIE_M, axis=1)
    rows = np.arange(points.shape[0])
    q_best = q[rows, best]
    return q_best, tool_points(robot, q_best), dist[rows, best]


def reach_vector(robot: Robot, wrist_rad: np.ndarray) -> np.ndarray:
    """The tool point u [m] (..., 3) in joint 3's frame (after its rotation) for wrist angles (..., 3) of
    joints 4-6: for the paper's arm u = R3 x + Rx(phi) Ry(rho) (R4 x + Rx(epsilon) t)."""
    w3 = np.asarray(wrist_rad, dtype=float)
    q = np.concatenate([np.zeros(w3.shape[:-1] + (3,)), w3], axis=-1)
    return chain_points(robot, q, robot.tool_m, first=3)


def paper_lengths(robot: Robot, what: str) -> tuple[float, float, float, float]:
    """(R1, R2, R3, R4) [m] of an arm with the paper's layout; ModelError naming `what` for any other."""
    lengths = robot.paper_lengths_m
    if lengths is None:
        raise ModelError(
            f"{robot.name}: {what} needs the paper's chain layout (axes z, y, y, x, y, x with the wrist's "
            "axes meeting on the forearm's); this arm has another"
        )
    return lengths


def reach_length_m(robot: Robot) -> float:
    """|R4 x + t| [m]: the distance from the wrist centre to the tool point, whatever the wrist angles."""
    r4 = paper_lengths(robot, "the wrist-centre reach")[3]
    return float(np.hypot(r4 + robot.tool_m[0], np.hypot(robot.tool_m[1], robot.tool_m[2])))


def wrist_for_direction(robot: Robot, v: np.ndarray) -> np.ndarray:
    """Wrist angles (phi, rho, epsilon = 0) [rad] (..., 3) whose reach u - R3 x points along the unit vector
    v (..., 3) (psi frame); rho is in its range wherever rho's range lets v point (`search.relaxation.cap_rad`)."""
    v = np.asarray(v, dtype=float)
    tx, ty, tz = robot.tool_m
    r4 = paper_lengths(robot, "the wrist direction")[3]
    n = np.array([r4 + tx, ty, tz]) / reach_length_m(robot)  # R4 x + Rx(0) t, normalised
    # x of Ry(rho) n equals v_x
    rho = np.arctan2(n[2], n[0]) + np.arccos(np.clip(v[..., 0], -1.0, 1.0))
    my = n[1]
    mz = -np.sin(rho) * n[0] + np.cos(rho) * n[2]
    # Rx(phi) turns (my, mz) onto (v_y, v_z)
    phi = np.arctan2(v[..., 2], v[..., 1]) - np.arctan2(mz, my)
    return np.stack([wrap_angle(phi), wrap_angle(rho), np.zeros_like(rho)], axis=-1)


@dataclass(frozen=True)
class ArmLayout:
    """What the closed-form arm solution needs of a chain whose joints 2 and 3 are parallel: joint 1's
    origin o1 [m], rotation R1 and axis e1; joint 2's origin o2 [m] in joint 1's frame; n, the common axis
    of joints 2 and 3 in joint 1's frame; sigma = +-1 (joint 3's axis along or against joint 2's); L, joint
    3's origin [m] in joint 1's frame at q2 = 0, relative to joint 2's; R23, the rotation taking joint 3's
    frame into joint 1's at q2 = q3 = 0."""

    o1: np.ndarray
    R1: np.ndarray
    e1: np.ndarray
    o2: np.ndarray
    n: np.ndarray
    sigma: float
    L: np.ndarray
    R23: np.ndarray


PARALLEL_TOL = 1e-9


@lru_cache(maxsize=16)
def arm_layout(robot: Robot) -> ArmLayout | None:
    """The arm's closed-form data, None unless joints 2 and 3 are parallel and not parallel to joint 1."""
    o, R, e = robot.origin_xyz_m, robot.origin_rotation, robot.axis_vectors
    n = R[1] @ e[1]
    along = R[2] @ e[2]  # joint 3's axis in joint 2's frame
    sigma = float(np.sign(along @ e[1]))
    if (
        np.linalg.norm(along - sigma * e[1]) > PARALLEL_TOL
        or np.linalg.norm(np.cross(n, e[0])) < 1e-6
    ):
        return None
    L = R[1] @ o[2]
    if np.linalg.norm(L - (n @ L) * n) < 1e-9:
        return None
    return ArmLayout(o1=o[0], R1=R[0], e1=e[0], o2=o[1], n=n, sigma=sigma, L=L, R23=R[1] @ R[2])


def _turn(e: np.ndarray, angle: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v (..., 3) turned by angle (...) [rad] about the unit axis e (3,) (Rodrigues)."""
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    return v * c + np.cross(e, v) * s + e * (v @ e)[..., None] * (1.0 - c)


def arm_from_reach(
    robot: Robot, points_m: np.ndarray, reach_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form joints 1-3 [rad] (..., 4, 3) placing the tool on `points_m` (..., 3) [m] for the tool
    point `reach_m` (..., 3) [m] in joint 3's frame (`reach_vector`), one row per arm branch (joint-1
    branch b // 2, elbow branch b % 2), and excess (..., 4): |cos| of the elbow angle minus 1, > 0 (and
    joints 2, 3 NaN) where the point is out of the branch's reach. Joint ranges are not applied.

    Joints 2 and 3 turn about one axis n: the tool's height along n is fixed by the wrist, which fixes
    joint 1 (two branches); joints 2 and 3 are then a planar two-link arm (two elbow branches). A chain
    without that layout is solved numerically (`arm_numeric.numeric_arm`: rows in order of residual,
    excess = residual minus its tolerance [m])."""
    g = arm_layout(robot)
    if g is None:
        return numeric_arm(robot, points_m, reach_m, N_ARM_BRANCHES)
    p, u = np.broadcast_arrays(np.asarray(points_m, dtype=float), np.asarray(reach_m, dtype=float))
    M = u @ g.R23.T  # the tool point relative to joint 3, in joint 1's frame at q2 = q3 = 0
    pp = (p - g.o1) @ g.R1  # R1^T (p - o1)
    h = g.n @ g.o2 + g.n @ g.L + M @ g.n
    ne = g.n @ g.e1
    n_perp = g.n - ne * g.e1
    b1 = n_perp / np.linalg.norm(n_perp)
    b2 = np.cross(g.e1, b1)
    c1 = g.L - (g.n @ g.L) * g.n
    l2 = float(np.linalg.norm(c1))
    c1 = c1 / l2
    c2 = np.cross(g.n, c1)
    mx, my = M @ c1, M @ c2
    m = np.hypot(mx, my)
    alpha = np.arctan2(my, mx)
    out = np.empty(p.shape[:-1] + (N_ARM_BRANCHES, 3))
    excess = np.empty(p.shape[:-1] + (N_ARM_BRANCHES,))
    with np.errstate(invalid="ignore", divide="ignore"):
        x1, x2 = pp @ b1, pp @ b2
        psi = np.arctan2(x2, x1)
        C = (h - ne * (pp @ g.e1)) / (np.linalg.norm(n_perp) * np.hypot(x1, x2))
        for b in range(N_ARM_BRANCHES):
            q0 = psi + (np.arccos(C) if b // 2 == 0 else -np.arccos(C))
            w = _turn(g.e1, -q0, pp) - g.o2
            wx, wy = w @ c1, w @ c2
            K = (wx * wx + wy * wy - l2 * l2 - m * m) / (2.0 * l2)
            excess[..., b] = np.abs(K / m) - 1.0
            gamma = np.arccos(K / m) if b % 2 == 0 else -np.arccos(K / m)
            q2 = g.sigma * (gamma - alpha)
            q1 = np.arctan2(wy, wx) - np.arctan2(m * np.sin(gamma), l2 + m * np.cos(gamma))
            out[..., b, :] = np.stack([wrap_angle(q0), wrap_angle(q1), wrap_angle(q2)], axis=-1)
        # joint 1 out of reach too (the point closer to joint 1's axis than the wrist's offset): excess
        excess = np.where(
            np.isnan(out[..., 0]) & ~np.isnan(excess), np.abs(C)[..., None] - 1.0, excess
        )
    return out, excess


def arm_ik(
    robot: Robot, points_m: np.ndarray, wrist_rad: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form omega, theta, psi placing the tool on `points_m` for wrist angles (phi, rho, epsilon).
    points_m (..., 3) [m], wrist_rad (..., 3) [rad]. Returns q_rad (..., 4, 6), one row per arm branch
    (omega branch b // 2, psi branch b % 2), and valid (..., 4): a solution exists and every joint is
    inside its range. Invalid rows hold NaN where no solution exists.
    """
    p, w3 = np.broadcast_arrays(
        np.asarray(points_m, dtype=float), np.asarray(wrist_rad, dtype=float)
    )
    arm, _ = arm_from_reach(robot, p, reach_vector(robot, w3))
    out = np.concatenate([arm, np.broadcast_to(w3[..., None, :], arm.shape)], axis=-1)
    lo, hi = robot.lower_rad, robot.upper_rad
    valid = np.all((out >= lo) & (out <= hi), axis=-1)  # NaN compares False
    return out, valid


def wrist_fibre(robot: Robot, v: np.ndarray, eps_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """phi, rho [rad] (..., 2), one per rho branch (phi in [-pi, pi), rho wrapped, ranges not checked; NaN
    where no wrist at that epsilon reaches v), turning the reach onto the unit vector v (..., 3) (psi
    frame) at epsilon eps_rad (...):
    v = Rx(phi) Ry(rho) n, n = (R4 x + Rx(epsilon) t) / |R4 x + t| (`search.relaxation.wrist_direction`'s v)."""
    tx, ty, tz = robot.tool_m
    L = reach_length_m(robot)
    c0 = (paper_lengths(robot, "the wrist fibre")[3] + tx) / L
    u = np.asarray(eps_rad, dtype=float) + np.arctan2(tz, ty)
    s = np.hypot(ty, tz) / L
    ny, nz = s * np.cos(u), s * np.sin(u)
    v = np.asarray(v, dtype=float)
    # x of Ry(rho) n equals v_x: no solution at this epsilon where |v_x| > |(c0, n_z)| (NaN there)
    ratio = v[..., 0] / np.hypot(c0, nz)
    with np.errstate(invalid="ignore"):
        ac = np.arccos(np.where(np.abs(ratio) <= 1.0 + 1e-12, np.clip(ratio, -1.0, 1.0), np.nan))
    rho = wrap_angle(np.stack([np.arctan2(nz, c0) + ac, np.arctan2(nz, c0) - ac], axis=-1))
    b = -c0 * np.sin(rho) + nz[..., None] * np.cos(rho)
    phi = np.arctan2(v[..., 2], v[..., 1])[..., None] - np.arctan2(b, ny[..., None])
    return wrap_angle(phi), rho


def wrist_fibre_points(robot: Robot, v: np.ndarray, eps_rad: np.ndarray) -> np.ndarray:
    """The wrists (phi, rho, epsilon) [rad] (P, 3) inside the ranges whose reach points along the unit
    vector v (3,), at each epsilon of eps_rad (M,): both rho branches, every turn of phi."""
    eps = np.asarray(eps_rad, dtype=float)
    phi, rho = wrist_fibre(robot, np.asarray(v, dtype=float)[None], eps)
    w = np.stack(
        [
            np.stack([phi[:, b] + 2 * np.pi * t, rho[:, b], eps], -1)
            for b in range(2)
            for t in (-1, 0, 1)
        ]
    ).reshape(-1, 3)
    lo, hi = robot.lower_rad[3:], robot.upper_rad[3:]
    return w[np.all((w >= lo) & (w <= hi), axis=1)]


def wrist_family(
    robot: Robot, q_rad: np.ndarray, phi_rad: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Configurations (M, 2, 6) with q_rad's arm joints (6,), phi = phi_rad (M,) and the same tool point.

    The upper-arm reach u = Rx(phi) (R3 x + Ry(rho) (R4 x + Rx(epsilon) t)) fixes the tool point for
    fixed omega, theta, psi; for each phi, Rx(-phi) u is met by two epsilon and one rho each.
    Returns (q_rad, valid (M, 2)): valid = a solution exists and every joint is inside its range.
    """
    q = np.asarray(q_rad, dtype=float)
    phi = np.asarray(phi_rad, dtype=float)
    tx, ty, tz = robot.tool_m
    _, _, r3, r4 = paper_lengths(robot, "the wrist family")
    vx = r4 + tx
    u = reach_vector(robot, q[3:6])
    wy = np.cos(phi) * u[1] + np.sin(phi) * u[2]  # Rx(-phi) u
    wz = -np.sin(phi) * u[1] + np.cos(phi) * u[2]
    rho_t, gamma = np.hypot(ty, tz), np.arctan2(tz, ty)
    out = np.empty(phi.shape + (2, 6))
    with np.errstate(invalid="ignore"):
        c = np.arccos(wy / rho_t)
        for k, sign in enumerate((1.0, -1.0)):
            eps = wrap_angle(sign * c - gamma)
            nvz = rho_t * np.sin(gamma + eps)
            rho = wrap_angle(np.arctan2(u[0] - r3, wz) - np.arctan2(vx, nvz))
            out[..., k, :3] = q[:3]
            out[..., k, 3], out[..., k, 4], out[..., k, 5] = phi, rho, eps
    valid = np.all((out >= robot.lower_rad) & (out <= robot.upper_rad), axis=-1)
    return out, valid
