"""Torque-limited time-optimal motions along each segment's straight joint-space line (TOPP, an LP swept).

Segment j moves on q(s) = q_j + s dq, dq = q_{j+1} - q_j, s in [0, 1], rest to rest. Along it the motor
torque is affine in the path acceleration s'' and the squared path speed x = s'^2, plus the viscous term:

    tau(s) = a(s) s'' + b(s) x + d s' + c(s),   a = M(q) dq (armature included), b = dq^T C(q) dq,
    d = damping * dq (joint damping, a passive force), c = gravity - balancing spring.

a, b and c come from the model's inverse dynamics at three (q, qd, qdd) per knot: (q, 0, 0), (q, 0, dq)
and (q, dq, 0) (minus d, read from the model's joint damping). On a uniform grid of K pieces, piece i
has constant s'' = (x_{i+1} - x_i) / (2 ds) (x linear in s: toppra's "ParametrizeConstAccel"), and the
torque limits |tau_j| <= tau_max_j are imposed at both ends of every piece with that piece's s''; the
velocity limits |dq_j| s' <= v_j bound x from above (x <= r^2). s' = sqrt(x) is concave, so the viscous
term is replaced by d x / 2r, which lies within |d| r / 2 of it on [0, r^2]; each limit is tightened by
the side that matters (one two-sided row per limit, joint and knot). Every row couples two neighbouring
knots, y_i and y_{i+1} of y = x / r^2 in [0, 1] (`speed_rows`). Maximising sum y is an LP, which
`motion.reachability.largest_profile` solves for all segments at once by a reachability sweep (TOPP-RA's
backward controllable intervals and forward greedy pass, O(K)). Where every row couples its knots with
opposite signs (or one), the feasible profiles have a pointwise maximum, which the sweep reaches: the
LP's optimum and the time-optimal profile on the grid. A row whose signs agree (|a_j| < 2 ds |b_j| at
a knot: FANUC and UR10e, not the paper's arm) has none; where the sweep's profile breaks such a row the
segment is solved by the LP (HiGHS, scipy's milp). solver="lp" solves every segment that way (the
reference: the same durations to 4.4e-16 relative, tests/motion/test_reachability.py).

Between knots the torque follows a(s), b(s), c(s) of the path; the planned motion's inverse dynamics
on a 10 x finer grid stays within TORQUE_TOLERANCE of the limits (tests/motion/test_torque_limited.py, every committed
cycle; measured: never above them). The time is conservative: on a single joint it lies within 2e-3
of the analytic optimum on the default grid (the piece in which a phase ends cannot switch inside).
Why not toppra (0.6.10): its JointTorqueConstraint takes inv_dyn(q, qs, qss) - c as the coefficient of
s'^2, which charges viscous friction as d s'^2 instead of d s'; with our own coefficients in a toppra
constraint (TOPPRA, seidel, ParametrizeConstAccel) the paper energy cycle took 10.517 s, but its
inverse dynamics reached 1.055 x a torque limit between the knots.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from ..errors import MotionError
from .jerk_limited import PathMotion, Phase, segment_label
from .reachability import check_solver, largest_profile

__all__ = [
    "GRID_INTERVALS",
    "TORQUE_TOLERANCE",
    "path_coefficients",
    "path_torque",
    "plan_topp",
    "plan_topp_cycle",
    "plan_topp_durations",
    "speed_rows",
]

GRID_INTERVALS = (
    50  # pieces per segment (100 shortens the paper's cycles by 0.3 %, at twice the cost)
)
# Stated bound on |torque| / limit - 1 of the planned motion's inverse dynamics between the knots
# (tests/test_topp.py, 10 x finer grid, the paper's and our cycles; measured: below 1e-12).
TORQUE_TOLERANCE = 1e-3
_STILL_RAD = 1e-9  # a segment whose joints all move less than this takes no time
_MIN_SPEED = (
    1e-9  # of the velocity-limited speed: an interior knot slower than this cannot be passed
)
# A limit binds in a piece when within this fraction of it: the rows are tightened by up to half the
# damping torque at the velocity limit (under 1 % of a torque limit here).
_BINDING_SLACK = 0.02

InverseDynamics = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def path_coefficients(
    inverse_dynamics: InverseDynamics,
    q0: np.ndarray,
    dq: np.ndarray,
    s: np.ndarray,
    damping: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """a, b, c (M, K+1, n) and d (M, 1, n) of tau = a s'' + b s'^2 + d s' + c on the grid s, for M
    segments starting at q0 (M, n) moving by dq (M, n)."""
    m, n = dq.shape
    q = q0[:, None, :] + s[None, :, None] * dq[:, None, :]
    rate = np.broadcast_to(dq[:, None, :], q.shape)
    zero = np.zeros_like(q)
    # One batched call: (q, 0, 0), (q, 0, dq), (q, dq, 0).
    tau = inverse_dynamics(
        np.concatenate([q, q, q]).reshape(-1, n),
        np.concatenate([zero, zero, rate]).reshape(-1, n),
        np.concatenate([zero, rate, zero]).reshape(-1, n),
    ).reshape(3, m, -1, n)
    d = (damping * dq)[:, None, :]
    c = tau[0]
    return tau[1] - c, tau[2] - c - d, c, d


def path_torque(a, b, c, d, sdd, sd) -> np.ndarray:
    """Motor torque [N*m] from the path coefficients, path acceleration s'' and speed s' (broadcast)."""
    return a * sdd + b * sd**2 + d * sd + c


def plan_topp_cycle(
    joints_rad: np.ndarray,
    *,
    inverse_dynamics: InverseDynamics,
    velocity_rad_s: np.ndarray,
    torque_limit_Nm: np.ndarray,
    damping_Nms_per_rad: np.ndarray,
    joint_names: Sequence[str],
    intervals: int = GRID_INTERVALS,
    solver: str = "sweep",
) -> PathMotion:
    """Torque- and velocity-limited time-optimal rest-to-rest motions of the closed cycle through
    `joints_rad` [rad], (N, n), each segment on its straight joint-space line.

    inverse_dynamics(q, qd, qdd) -> motor torque [N*m], all (T, n); velocity_rad_s, torque_limit_Nm,
    damping_Nms_per_rad: (n,) limits and the joints' viscous damping (the part of the inverse dynamics
    linear in qd); intervals: pieces per segment; solver: "sweep" or "lp" (`motion.reachability`, the
    same profile). Raises MotionError naming the segment when no motion within the torque limits exists."""
    q_cycle = np.asarray(joints_rad, dtype=float)
    if q_cycle.ndim != 2 or q_cycle.shape[0] < 2:
        raise ValueError(f"joints_rad.shape={q_cycle.shape}, expected (N >= 2, n)")
    n_seg, n = q_cycle.shape
    vmax, tmax, damping = _limits(velocity_rad_s, torque_limit_Nm, damping_Nms_per_rad, n)
    check_solver(solver)
    if len(joint_names) != n:
        raise ValueError(f"joint_names has {len(joint_names)} names, expected {n}")
    finite = np.isfinite(q_cycle).all(axis=1)
    if not finite.all():
        bad = int(np.flatnonzero(~(finite & np.roll(finite, -1)))[0])
        raise MotionError(f"segment {segment_label(bad, n_seg)}: a configuration is not finite")
    K = int(intervals)
    s = np.linspace(0.0, 1.0, K + 1)
    ds = 1.0 / K
    dq_all = np.roll(q_cycle, -1, axis=0) - q_cycle
    moving = np.flatnonzero(np.abs(dq_all).max(axis=1) > _STILL_RAD)
    knot_t = np.zeros((n_seg, K + 1))
    knot_sd = np.zeros((n_seg, K + 1))
    sdd = np.zeros((n_seg, K))
    phases: list[Phase] = []
    if moving.size:
        dq = dq_all[moving]
        a, b, c, d, x, failures = _profiles(
            inverse_dynamics, q_cycle[moving], dq, s, damping, vmax, tmax, joint_names, solver
        )
        if failures:
            m, why = failures[0]
            raise MotionError(f"segment {segment_label(int(moving[m]), n_seg)}: {why}")
        sd_m = np.sqrt(x)
        knot_sd[moving] = sd_m
        sdd[moving] = np.diff(x, axis=1) / (2 * ds)
        knot_t[moving, 1:] = _knot_times(sd_m)
    duration = knot_t[:, -1].copy()
    start = np.concatenate([[0.0], np.cumsum(duration)[:-1]])
    if moving.size:
        phases = _phases(
            a, b, c, d, x, dq, vmax, tmax, knot_t[moving] + start[moving, None], moving, joint_names
        )
    return PathMotion(
        q_cycle.copy(),
        duration,
        knot_t,
        np.broadcast_to(s, (n_seg, K + 1)).copy(),
        knot_sd,
        sdd,
        tuple(phases),
    )


def plan_topp_durations(
    joints_rad: np.ndarray,
    *,
    inverse_dynamics: InverseDynamics,
    velocity_rad_s: np.ndarray,
    torque_limit_Nm: np.ndarray,
    damping_Nms_per_rad: np.ndarray,
    intervals: int = GRID_INTERVALS,
    per_lp: int = 50,
    solver: str = "sweep",
) -> np.ndarray:
    """Torque-limited cycle times [s], (P,), of P closed cycles `joints_rad` [rad], (P, N, n): the
    `duration_s` of `plan_topp_cycle` for each, NaN where it would raise (no motion within the limits,
    a configuration not finite). Never raises for a bad cycle.

    The segments of `per_lp` cycles share one inverse-dynamics call and one sweep (one LP with
    solver="lp"); a segment's profile is the one it has alone."""
    q = np.asarray(joints_rad, dtype=float)
    if q.ndim != 3 or q.shape[1] < 2:
        raise ValueError(f"joints_rad.shape={q.shape}, expected (P, N >= 2, n)")
    limits = _limits(velocity_rad_s, torque_limit_Nm, damping_Nms_per_rad, q.shape[2])
    check_solver(solver)
    s = np.linspace(0.0, 1.0, int(intervals) + 1)
    out = np.full(q.shape[0], np.nan)
    ok = np.flatnonzero(np.isfinite(q).all(axis=(1, 2)))
    per = max(1, int(per_lp))
    for lo in range(0, ok.size, per):
        group = ok[lo : lo + per]
        out[group] = _cycle_durations(q[group], inverse_dynamics, s, *limits, solver)
    return out


def _cycle_durations(
    q: np.ndarray,
    inverse_dynamics: InverseDynamics,
    s: np.ndarray,
    vmax: np.ndarray,
    tmax: np.ndarray,
    damping: np.ndarray,
    solver: str,
) -> np.ndarray:
    """Cycle times [s], (G,), of G cycles (G, N, n), NaN where a segment has no motion."""
    G, N, n = q.shape
    dq = (np.roll(q, -1, axis=1) - q).reshape(G * N, n)
    moving = np.flatnonzero(np.abs(dq).max(axis=1) > _STILL_RAD)
    seg_t = np.zeros(G * N)
    if moving.size:
        names = [f"q{i}" for i in range(n)]
        *_, x, failures = _profiles(
            inverse_dynamics,
            q.reshape(G * N, n)[moving],
            dq[moving],
            s,
            damping,
            vmax,
            tmax,
            names,
            solver,
        )
        bad = np.zeros(moving.size, dtype=bool)
        bad[[m for m, _ in failures]] = True
        seg_t[moving[~bad]] = _knot_times(np.sqrt(x[~bad]))[:, -1]
        seg_t[moving[bad]] = np.nan
    return seg_t.reshape(G, N).sum(axis=1)


def _limits(
    velocity_rad_s, torque_limit_Nm, damping_Nms_per_rad, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The velocity and torque limits and the damping as (n,) arrays; ValueError naming a bad one."""
    vmax, tmax = np.asarray(velocity_rad_s, dtype=float), np.asarray(torque_limit_Nm, dtype=float)
    damping = np.asarray(damping_Nms_per_rad, dtype=float)
    for name, v in (
        ("velocity_rad_s", vmax),
        ("torque_limit_Nm", tmax),
        ("damping_Nms_per_rad", damping),
    ):
        if (
            v.shape != (n,)
            or not np.all(np.isfinite(v))
            or (v is not damping and not np.all(v > 0))
        ):
            raise ValueError(
                f"{name}={v.tolist()}, expected {n} finite{'' if v is damping else ' positive'} values"
            )
    return vmax, tmax, damping


def _profiles(inverse_dynamics, q0, dq, s, damping, vmax, tmax, names, solver):
    """Path coefficients a, b, c, d and the maximal squared path speed x (M, K+1) [1/s^2] of M moving
    segments from q0 (M, n) by dq (M, n), and why segments have none: (segment, reason), in the order
    they are reported (a pose the drives cannot hold, no profile, a knot too slow to pass)."""
    a, b, c, d = path_coefficients(inverse_dynamics, q0, dq, s, damping)
    # velocity-limited path speed [1/s], (M,)
    r = np.min(vmax / np.maximum(np.abs(dq), 1e-300), axis=1)
    failures = _held_beyond(c, tmax, s, names)
    held = np.ones(len(dq), dtype=bool)
    held[[m for m, _ in failures]] = False
    fine = held.copy()
    x = np.zeros((len(dq), s.size))
    if held.any():
        rows = speed_rows(a[held], b[held], c[held], d[held], r[held], tmax)
        y, ok = largest_profile(*rows, solver=solver)
        x[held] = y * (r[held] ** 2)[:, None]
        none = np.flatnonzero(held)[~ok]
        fine[none] = False
        failures += [(int(m), "no speed profile keeps every torque within its limit") for m in none]
    slow = (np.sqrt(x[:, 1:-1]) < _MIN_SPEED * r[:, None]) & fine[:, None]
    failures += [
        (
            int(m),
            f"no motion within the torque limits passes s = {s[np.argmax(slow[m]) + 1]:.3f} of the path",
        )
        for m in np.flatnonzero(slow.any(axis=1))
    ]
    return a, b, c, d, x, failures


def _knot_times(sd: np.ndarray) -> np.ndarray:
    """Local time [s] of knots 1..K from the path speeds sd (M, K+1) at the knots (constant s'' per piece)."""
    return np.cumsum(2 * (1.0 / (sd.shape[1] - 1)) / (sd[:, 1:] + sd[:, :-1]), axis=1)


def _held_beyond(c: np.ndarray, tmax: np.ndarray, s: np.ndarray, names: Sequence[str]) -> list:
    """(segment, reason) of each segment with a pose of its path that needs more than a joint's limit at rest."""
    over = np.abs(c) > tmax
    out = []
    for m in np.flatnonzero(over.any(axis=(1, 2))):
        k, j = np.argwhere(over[m])[0]
        out.append(
            (
                int(m),
                f"{names[j]} needs {abs(c[m, k, j]):.0f} N*m at rest at s = {s[k]:.3f} of the path, "
                f"above its limit {tmax[j]:.0f} N*m",
            )
        )
    return out


def speed_rows(a, b, c, d, r, tmax) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The rows lower <= left y_i + right y_{i+1} <= upper of each piece i, (K, 2n, M) each (piece,
    row, segment), on y = x / r^2 in [0, 1]: the torque of joint j at the piece's left (row j) and
    right knot (row n + j) over its limit tmax [N*m] (n,), from the coefficients (M, K+1, n) of
    `path_coefficients` and the velocity-limited path speeds r [1/s] (M,)."""
    M, K1, n = a.shape
    K = K1 - 1
    ds = 1.0 / K
    rr = r[:, None, None]
    # On 0 <= s' <= r: x / 2r <= s' <= x / 2r + r / 2 (x = s'^2), so d s' lies between d x / 2r and
    # d x / 2r + d r / 2. One linear row per limit, its upper and lower bound tightened by that band.
    b_lin = b + d / (2 * rr)
    up = (tmax - c - np.maximum(d, 0.0) * rr / 2) / tmax
    lo = (-tmax - c - np.minimum(d, 0.0) * rr / 2) / tmax
    scale = (r**2)[:, None, None] / tmax  # x = r^2 y, y in [0, 1] (velocity limit)
    A, B = a * (scale / (2 * ds)), b_lin * scale
    left, right, lower, upper = (np.empty((K, 2 * n, M)) for _ in range(4))
    for end, k in ((0, slice(0, K)), (1, slice(1, K1))):
        rows = slice(end * n, (end + 1) * n)
        left[:, rows] = (B[:, k] - A[:, k] if end == 0 else -A[:, k]).transpose(1, 2, 0)
        right[:, rows] = (A[:, k] if end == 0 else A[:, k] + B[:, k]).transpose(1, 2, 0)
        lower[:, rows] = lo[:, k].transpose(1, 2, 0)
        upper[:, rows] = up[:, k].transpose(1, 2, 0)
    return left, right, lower, upper


def _phases(a, b, c, d, x, dq, vmax, tmax, knot_t_cycle, moving, names) -> list[Phase]:
    """Per piece the limit closest to binding (a joint's torque at either end of the piece, with its
    sign, or a joint's velocity), merged into phases of consecutive pieces with the same limit."""
    n = len(names)
    sd = np.sqrt(x)
    u = np.diff(x, axis=1) * (x.shape[1] - 1) / 2  # s'' per piece (ds = 1/K)
    tau_l = path_torque(a[:, :-1], b[:, :-1], c[:, :-1], d, u[..., None], sd[:, :-1, None])
    tau_r = path_torque(a[:, 1:], b[:, 1:], c[:, 1:], d, u[..., None], sd[:, 1:, None])
    tau = np.where(np.abs(tau_l) >= np.abs(tau_r), tau_l, tau_r)  # (M, K, n)
    # (M, K, n)
    vel_ratio = np.maximum(sd[:, :-1], sd[:, 1:])[..., None] * np.abs(dq)[:, None, :] / vmax
    both = np.concatenate([np.abs(tau) / tmax, vel_ratio], axis=2)  # (M, K, 2n)
    which = np.argmax(both, axis=2)
    sign = np.where(
        which < n,
        np.sign(np.take_along_axis(tau, np.minimum(which, n - 1)[..., None], 2)[..., 0]),
        np.sign(dq[np.arange(len(dq))[:, None], np.maximum(which - n, 0)]),
    )
    # A piece where no limit binds (the one in which a phase ends: the switch falls inside it) joins the
    # phase before it (the first binding phase, at a segment's start).
    binding = both.max(axis=2) >= 1.0 - _BINDING_SLACK
    last = np.maximum.accumulate(np.where(binding, np.arange(binding.shape[1]), -1), axis=1)
    src = np.where(last >= 0, last, np.argmax(binding, axis=1)[:, None])
    which, sign = np.take_along_axis(which, src, 1), np.take_along_axis(sign, src, 1)
    key = which * 2 + (sign < 0)
    out = []
    for m in range(x.shape[0]):
        cuts = np.flatnonzero(np.diff(key[m])) + 1
        for lo, hi in zip(
            np.concatenate([[0], cuts]), np.concatenate([cuts, [key.shape[1]]]), strict=False
        ):
            w = which[m, lo]
            out.append(
                Phase(
                    segment=int(moving[m]),
                    start_s=float(knot_t_cycle[m, lo]),
                    end_s=float(knot_t_cycle[m, hi]),
                    limit="torque" if w < n else "velocity",
                    joint=names[w % n],
                    sign=int(sign[m, lo]),
                    ratio=float(both[m, lo:hi, w].max()),
                )
            )
    return out


def plan_topp(
    plant, joints_rad: np.ndarray, intervals: int = GRID_INTERVALS, solver: str = "sweep"
) -> PathMotion:
    """`plan_topp_cycle` on a `sim.plant.Plant`: its inverse dynamics (mj_inverse; sensors off while
    planning, the torque needs none), torque limits and joint damping, the robot's velocity limits."""
    model = plant.model
    flags = model.opt.disableflags
    model.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_SENSOR
    try:
        return plan_topp_cycle(
            joints_rad,
            inverse_dynamics=plant.inverse_dynamics,
            velocity_rad_s=plant.robot.velocity_rad_s,
            torque_limit_Nm=plant.limit_Nm,
            damping_Nms_per_rad=model.dof_damping.copy(),
            joint_names=plant.robot.joint_names,
            intervals=intervals,
            solver=solver,
        )
    finally:
        model.opt.disableflags = flags
