"""A relaxation of the exact formulation over wrist directions, and a global search on it.

A configuration reaching point P is an arm branch plus the wrist's reach direction v, the unit vector
from the wrist centre to the tool point in the psi frame (`kinematics.inverse.reach_vector`, |R4 x + t| fixed): the
arm joints are a closed-form function of (P, v, branch) (`kinematics.inverse.arm_from_reach`), and rho's range keeps
v within `cap_rad` of x. A wrist motion turns v by at most |d phi| + |d rho| + s |d epsilon|: phi and
rho turn v about one axis each, epsilon turns only the tool's offset t about x, which moves v's
direction by at most s = |(t_y, t_z)| / |R4 x + t| = 0.196 per rad (`wrist_turn_factor`). So for an
objective that weighs each joint's |dq| (A, and E of eq. 4)
    cost >= sum over segments of sum_j w_j |d q_j| over the arm + w_wrist * angle(v_i, v_k),
w_wrist = min(w_phi, w_rho, w_eps / s) (`relaxed_cost`; the cheapest way to turn v: 1 per rad for A,
rho's 5.0 W*s/deg for E), with 2 continuous variables per point instead of 6. `relaxed_search`
finds the cheapest closed cycle of this relaxation exactly (min-plus dynamic programming around the
ring) with v on a Fibonacci grid at the reachable points and the points out of reach at sampled
configurations within their limit; `CycleSearch` starts from it.
On the paper's points its optimum keeps v still at every reachable point and turns the wrist by a
fraction of a degree at P9 (using its slack): a basin the IK-branch search alone does not find.
"""

from __future__ import annotations

import numba
import numpy as np

from .. import kernel_cache  # noqa: F401 (stamps this module's cached kernels)
from ..kinematics.inverse import (
    arm_from_reach,
    paper_lengths,
    reach_length_m,
    reach_vector,
    wrist_for_direction,
)
from ..problems.analytic import ExactProblem

__all__ = [
    "RELAXED_OBJECTIVES",
    "cap_rad",
    "feasible_samples",
    "fibonacci_directions",
    "lower_row",
    "relaxed_cost",
    "relaxed_search",
    "relaxed_weights",
    "wrist_direction",
    "wrist_turn_factor",
]

RELAXED_OBJECTIVES = ("angle", "energy")  # objectives that weigh each joint's |dq|


def wrist_direction(robot, q_rad: np.ndarray) -> np.ndarray:
    """Unit direction v (..., 3) from the wrist centre to the tool point, in the psi frame."""
    r3 = paper_lengths(robot, "the wrist-direction relaxation")[2]
    v = reach_vector(robot, np.asarray(q_rad, dtype=float)[..., 3:6]) - np.array([r3, 0.0, 0.0])
    return v / reach_length_m(robot)


def cap_rad(robot) -> float:
    """Largest angle [rad] between v and the upper arm's x axis that rho's range allows."""
    rho_max = max(abs(robot.lower_rad[4]), abs(robot.upper_rad[4]))
    r4 = paper_lengths(robot, "the wrist-direction relaxation")[3]
    return float(
        rho_max + np.arctan2(np.hypot(robot.tool_m[1], robot.tool_m[2]), r4 + robot.tool_m[0])
    )


def wrist_turn_factor(robot) -> float:
    """s >= the angle [rad] the reach direction turns per rad of epsilon: |t_perp| / |R4 x + t|, rounded up."""
    s = np.hypot(robot.tool_m[1], robot.tool_m[2]) / reach_length_m(robot)
    return float(s * (1 + 1e-12))


def relaxed_weights(problem: ExactProblem) -> tuple[np.ndarray, float]:
    """(arm weights (3,), wrist weight) per rad of the problem's objective: 1 for A [rad], the energy per rad
    for E [W*s]; the wrist's is the least cost of turning v by one rad, min(w_phi, w_rho, w_eps / s)."""
    if problem.objective not in RELAXED_OBJECTIVES:
        raise ValueError(
            f"objective={problem.objective!r}: the relaxation holds for {', '.join(RELAXED_OBJECTIVES)}"
        )
    w = (
        np.ones(6)
        if problem.objective == "angle"
        else problem.robot.energy_Ws_per_deg * (180.0 / np.pi)
    )
    s = wrist_turn_factor(problem.robot)
    return np.ascontiguousarray(w[:3], dtype=float), float(min(w[3], w[4], w[5] / s))


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle [rad] between unit vectors, accurate near 0 (atan2 of |a x b| and a . b)."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def relaxed_cost(problem: ExactProblem, q_rad: np.ndarray) -> float:
    """The relaxed cost of a closed cycle q (N, 6) [rad]: never above its criterion (A or E)."""
    q = np.asarray(q_rad, dtype=float)
    w_arm, w_wrist = relaxed_weights(problem)
    v = wrist_direction(problem.robot, q)
    nxt = np.roll(q, -1, axis=0)
    return float(
        (np.abs(nxt[:, :3] - q[:, :3]) @ w_arm).sum()
        + w_wrist * _angle(v, np.roll(v, -1, axis=0)).sum()
    )


def fibonacci_directions(n: int, cap: float, around: np.ndarray | None = None) -> np.ndarray:
    """About n unit directions (M, 3), evenly spread over the cap of angle `cap` [rad] around x (or, given
    `around` (3,), around that unit vector)."""
    total = int(np.ceil(n * 2.0 / (1.0 - np.cos(cap))))
    i = np.arange(total) + 0.5
    x = 1.0 - 2.0 * i / total
    r = np.sqrt(1.0 - x * x)
    g = np.pi * (1.0 + 5.0**0.5) * i
    v = np.stack([x, r * np.cos(g), r * np.sin(g)], -1)[x >= np.cos(cap)]
    if around is None:
        return v
    a = np.asarray(around, dtype=float)
    # An orthonormal basis whose first axis is `around`: x maps onto it.
    helper = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e2 = np.cross(helper, a)
    e2 /= np.linalg.norm(e2)
    return v @ np.stack([a, e2, np.cross(a, e2)])


def feasible_samples(
    problem: ExactProblem, j: int, n: int, sigma_rad: float = 0.02, rng: int = 0
) -> np.ndarray:
    """n configurations (M, 6) [rad] within point j's limit (fewer if they are too hard to find): its nearest
    configuration and random perturbations of it (normal, sigma_rad per joint) that stay within the limit."""
    robot = problem.robot
    q0 = problem.nearest_q_rad[j]
    gen = np.random.default_rng(rng)
    found = [q0[None]]
    for _ in range(50):  # about 1 % of the draws land within the limit
        if sum(len(f) for f in found) >= n:
            break
        cand = np.clip(
            q0 + sigma_rad * gen.standard_normal((100 * n, 6)), robot.lower_rad, robot.upper_rad
        )
        found.append(cand[problem.distances(j, cand) <= problem.limit_m[j]])
    return np.concatenate(found)[:n]


@numba.njit(cache=True)
def lower_row(row, fa, c, a, first):
    """One predecessor a of a min-plus step: row[s] = min(row[s], fa[s] + c) for every start s, or, where
    F is the identity (first), row[a] = min(row[a], c)."""
    if first:
        row[a] = min(row[a], c)
    else:
        for s in range(row.shape[0]):
            x = fa[s] + c
            if x < row[s]:
                row[s] = x


@numba.njit(cache=True, parallel=True)
def _forward(F, limit, arm_a, v_a, arm_b, v_b, w_arm, w_wrist, first):
    """out[b, s] = min_a F[a, s] + cost(a, b); entries above limit may stay inf; first: F is the identity."""
    na, S = F.shape
    nb = arm_b.shape[0]
    out = np.full((nb, S), np.inf)
    fmin = np.empty(na)
    for a in range(na):
        fmin[a] = F[a].min()
    for b in numba.prange(nb):
        row = out[b]
        for a in range(na):
            if fmin[a] > limit:
                continue
            dot = v_a[a, 0] * v_b[b, 0] + v_a[a, 1] * v_b[b, 1] + v_a[a, 2] * v_b[b, 2]
            cx = v_a[a, 1] * v_b[b, 2] - v_a[a, 2] * v_b[b, 1]
            cy = v_a[a, 2] * v_b[b, 0] - v_a[a, 0] * v_b[b, 2]
            cz = v_a[a, 0] * v_b[b, 1] - v_a[a, 1] * v_b[b, 0]
            c = w_wrist * np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), dot)  # as _angle
            for j in range(3):
                c += w_arm[j] * abs(arm_a[a, j] - arm_b[b, j])
            if fmin[a] + c > limit:
                continue
            lower_row(row, F[a], c, a, first)
    return out


def relaxed_search(
    problem: ExactProblem,
    directions: int | np.ndarray = 20000,
    *,
    out_of_reach_samples: int = 128,
    limit: float = np.inf,
) -> tuple[float, np.ndarray]:
    """The cheapest closed cycle of the relaxation with each reachable point's v on a grid (every arm branch
    inside the ranges; `directions`: a count for `fibonacci_directions` over the cap, or the unit
    directions (M, 3) themselves) and each out-of-reach point at one of `feasible_samples`: exact
    over that grid (not a bound: the continuous minimum may lie between grid points). Returns
    (relaxed cost, cycle (N, 6) [rad]) whose wrists give the chosen directions
    (`kinematics.inverse.wrist_for_direction`; choose among their `kinematics.inverse.wrist_family`
    for the true cost). limit: cycles above it are not followed. (inf, empty) if no cycle is below
    it, or some point has no grid state."""
    robot = problem.robot
    w_arm, w_wrist = relaxed_weights(problem)
    V = (
        fibonacci_directions(directions, cap_rad(robot))
        if np.ndim(directions) == 0
        else np.asarray(directions, float)
    )
    r3 = paper_lengths(robot, "the wrist-direction relaxation")[2]
    reach_m = np.array([r3, 0.0, 0.0]) + reach_length_m(robot) * V
    arms, dirs, confs = [], [], []
    for j in range(problem.n_points):
        if problem.reachable[j]:
            arm, excess = arm_from_reach(robot, problem.points_m[j], reach_m)  # (M, 4, 3), (M, 4)
            ok = (excess <= 0.0) & np.all(
                (arm >= robot.lower_rad[:3]) & (arm <= robot.upper_rad[:3]), axis=-1
            )
            arms.append(np.ascontiguousarray(arm[ok]))
            dirs.append(V[np.nonzero(ok)[0]])
            confs.append(None)
        else:
            q = feasible_samples(problem, j, out_of_reach_samples)
            arms.append(np.ascontiguousarray(q[:, :3]))
            dirs.append(wrist_direction(robot, q))
            confs.append(q)
    N = problem.n_points
    if min(len(a) for a in arms) == 0:  # a point with no configuration on the grid: no cycle
        return np.inf, np.empty((0, 6))
    start = int(np.argmin([len(a) for a in arms]))
    order = [(start + k) % N for k in range(N)]
    S = len(arms[start])
    F = [np.zeros((S, S))]
    for k in range(N):
        a, b = order[k], order[(k + 1) % N]
        F.append(_forward(F[-1], limit, arms[a], dirs[a], arms[b], dirs[b], w_arm, w_wrist, k == 0))
    total = np.diag(F[N])
    s0 = int(np.argmin(total))
    if not np.isfinite(total[s0]):
        return np.inf, np.empty((0, 6))
    pick = {start: s0}
    nxt = start
    for k in range(N - 1, 0, -1):  # back along the ring: the predecessor that attains F
        j = order[k]
        cost = (np.abs(arms[j] - arms[nxt][pick[nxt]]) @ w_arm) + w_wrist * _angle(
            dirs[j], dirs[nxt][pick[nxt]]
        )
        pick[j] = int(np.argmin(F[k][:, s0] + cost))
        nxt = j
    cycle = np.empty((N, 6))
    for j in range(N):
        if confs[j] is not None:
            cycle[j] = confs[j][pick[j]]
        else:
            cycle[j, :3] = arms[j][pick[j]]
            cycle[j, 3:] = wrist_for_direction(robot, dirs[j][pick[j]])
    return float(total[s0]), cycle
