"""Ruckig point-to-point motions of a closed cycle, sampled as a vectorised piecewise-cubic.

Segment j runs P_j -> P_{j+1 mod N}: one offline ruckig trajectory, all six joints time-synchronised,
at rest at both ends, within the Table 1 velocities and the data file's acceleration and jerk
limits (`Robot.velocity_rad_s`, `accel_rad_s2`, `jerk_rad_s3`). Ruckig's profiles are made of 7
constant-jerk phases per joint; `CycleMotion` keeps their knots so that any number of sample times
are evaluated at once in one compiled loop (same values as `Trajectory.at_time`, tests/test_motion.py).
`plan_cycles` plans many cycles into a `MotionBatch` (the same arrays with a leading candidate axis;
a cycle ruckig cannot plan is marked, never raised), sampled the same way on a uniform grid.
Only each phase's duration and jerk are read from ruckig; positions, velocities and accelerations at
the knots are integrated in numpy with ruckig's own formula (same values, a third of the Python calls).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory

from .. import kernel_cache  # noqa: F401 (stamps this module's cached kernels)
from ..errors import MotionError
from ..model.robot import Robot

__all__ = [
    "CycleMotion",
    "MotionBatch",
    "MotionError",
    "PathMotion",
    "Phase",
    "plan_cycle",
    "plan_cycles",
    "plan_segment",
    "segment_label",
]

N_PHASES = 7
_END_TOL = (
    1e-8  # [rad], [rad/s]: a profile integrated from the start must end at rest on the target
)


def segment_label(j: int, n: int) -> str:
    """'P1->P2' for segment 0 of a cycle of n points."""
    return f"P{j + 1}->P{(j + 1) % n + 1}"


class _Planner:
    """One reusable ruckig instance for a robot's time-synchronised rest-to-rest segments."""

    def __init__(self, robot: Robot):
        self.inp = InputParameter(6)
        self.inp.current_velocity = self.inp.current_acceleration = [0.0] * 6
        self.inp.target_velocity = self.inp.target_acceleration = [0.0] * 6
        self.inp.max_velocity = robot.velocity_rad_s.tolist()
        self.inp.max_acceleration = robot.accel_rad_s2.tolist()
        self.inp.max_jerk = robot.jerk_rad_s3.tolist()
        self.ruckig = Ruckig(6)
        self.trajectory = Trajectory(6)

    def plan(self, q_start_rad, q_end_rad) -> Trajectory:
        """The planner's trajectory object, overwritten by the next call; MotionError if ruckig fails."""
        self.inp.current_position = q_start_rad
        self.inp.target_position = q_end_rad
        try:
            result = self.ruckig.calculate(self.inp, self.trajectory)
        except RuckigError as exc:
            raise MotionError(f"ruckig refused the input ({' '.join(str(exc).split())})") from None
        # an error code the Python enum does not list (e.g. -101 for huge positions)
        except ValueError as exc:
            raise MotionError(f"ruckig failed ({exc})") from None
        if result not in (Result.Working, Result.Finished):
            raise MotionError(f"ruckig failed ({result.name})")
        return self.trajectory


def plan_segment(robot: Robot, q_start_rad: np.ndarray, q_end_rad: np.ndarray) -> Trajectory:
    """Time-optimal, time-synchronised rest-to-rest ruckig trajectory between two configurations [rad]."""
    return _Planner(robot).plan(
        np.asarray(q_start_rad, dtype=float).tolist(), np.asarray(q_end_rad, dtype=float).tolist()
    )


class _SegmentTimeline:
    """Segment timing shared by the motion types: needs `duration_seg_s` [s], (N,)."""

    duration_seg_s: np.ndarray

    @property
    def n_segments(self) -> int:
        return self.duration_seg_s.shape[0]

    @property
    def start_s(self) -> np.ndarray:
        """Start time of each segment in the cycle [s], (N,)."""
        return np.concatenate([[0.0], np.cumsum(self.duration_seg_s)[:-1]])

    @property
    def end_s(self) -> np.ndarray:
        return np.cumsum(self.duration_seg_s)

    @property
    def duration_s(self) -> float:
        return float(self.duration_seg_s.sum())

    def segment_of(self, t_s: np.ndarray) -> np.ndarray:
        """Segment index of each cycle time [s] (times past the end belong to the last segment)."""
        t = np.asarray(t_s, dtype=float)
        return np.clip(np.searchsorted(self.end_s, t, side="right"), 0, self.n_segments - 1)


@dataclass(frozen=True)
class CycleMotion(_SegmentTimeline):
    """A closed cycle's reference motion. Arrays over segments N, joints 6 and phase knots 8.

    knot_t_s[j, i, k] is the start of phase k of joint i in segment j (local time); knot_p/v/a are the
    position [rad], velocity [rad/s], acceleration [rad/s^2] there and jerk_rad_s3[j, i, k] the
    constant jerk of phase k (k < 7)."""

    joints_rad: np.ndarray  # (N, 6) the cycle's configurations
    duration_seg_s: np.ndarray  # (N,)
    knot_t_s: np.ndarray  # (N, 6, 8)
    knot_p_rad: np.ndarray  # (N, 6, 8)
    knot_v_rad_s: np.ndarray  # (N, 6, 8)
    knot_a_rad_s2: np.ndarray  # (N, 6, 8)
    jerk_rad_s3: np.ndarray  # (N, 6, 7)

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Reference at cycle times `t_s` [s], (T,): q [rad], qd [rad/s], qdd [rad/s^2], jerk [rad/s^3],
        each (T, 6). Before 0 and after the end the arm rests on P_1."""
        t = np.asarray(t_s, dtype=float)
        return _sample(
            self.duration_seg_s[None],
            self.knot_t_s[None],
            self.knot_p_rad[None],
            self.knot_v_rad_s[None],
            self.knot_a_rad_s2[None],
            self.jerk_rad_s3[None],
            np.zeros(t.shape[0], dtype=np.intp),
            t,
        )


@numba.njit(cache=True, nogil=True)
def _sample_kernel(start, end, total, dur, kt, kp, kv, ka, jk, cand, t, q, qd, qdd, jerk):
    n = dur.shape[1]
    phase = np.zeros(6, dtype=np.intp)
    seg, c_prev, x_prev = 0, -1, np.inf
    for s in range(t.shape[0]):
        c = cand[s]
        x = min(max(t[s], 0.0), total[c])
        # Sorted times of one motion (a grid) resume the searches where the last sample left them.
        seg0 = seg
        if c != c_prev or not x >= x_prev:
            seg = 0
        while seg < n - 1 and end[c, seg] <= x:  # = clip(searchsorted(end, x, "right"), 0, n - 1)
            seg += 1
        if seg != seg0 or c != c_prev or not x >= x_prev:
            phase[:] = 0
        c_prev, x_prev = c, x
        local = min(x - start[c, seg], dur[c, seg])
        for i in range(6):
            k = phase[i]
            while k < N_PHASES - 1 and kt[c, seg, i, k + 1] <= local:
                k += 1
            phase[i] = k
            dt, j, a, v = (
                local - kt[c, seg, i, k],
                jk[c, seg, i, k],
                ka[c, seg, i, k],
                kv[c, seg, i, k],
            )
            q[s, i] = kp[c, seg, i, k] + dt * (v + dt * (a / 2 + dt * j / 6))
            qd[s, i] = v + dt * (a + dt * j / 2)
            qdd[s, i] = a + dt * j
            jerk[s, i] = j


def _sample(dur, kt, kp, kv, ka, jk, cand, t):
    """Motions (P, N, ...) sampled at (candidate, cycle time [s]) pairs: q, qd, qdd, jerk, each (S, 6)."""
    end = np.cumsum(dur, axis=1)
    start = np.concatenate([np.zeros((dur.shape[0], 1)), end[:, :-1]], axis=1)
    out = tuple(np.empty((t.shape[0], 6)) for _ in range(4))
    _sample_kernel(start, end, dur.sum(axis=1), dur, kt, kp, kv, ka, jk, cand, t, *out)
    return out


@dataclass(frozen=True)
class MotionBatch:
    """Ruckig motions of P closed cycles: `CycleMotion`'s arrays with a leading candidate axis P.
    error[p] says why cycle p could not be planned (its arrays are then zeros), None if it was."""

    joints_rad: np.ndarray  # (P, N, 6)
    duration_seg_s: np.ndarray  # (P, N)
    knot_t_s: np.ndarray  # (P, N, 6, 8)
    knot_p_rad: np.ndarray
    knot_v_rad_s: np.ndarray
    knot_a_rad_s2: np.ndarray
    jerk_rad_s3: np.ndarray  # (P, N, 6, 7)
    error: tuple

    @property
    def ok(self) -> np.ndarray:
        return np.array([e is None for e in self.error], dtype=bool)

    @property
    def duration_s(self) -> np.ndarray:
        """Cycle time of each motion [s], (P,) (as `CycleMotion.duration_s`)."""
        return self.duration_seg_s.sum(axis=1)

    def motion(self, p: int) -> CycleMotion:
        return CycleMotion(
            self.joints_rad[p].copy(),
            self.duration_seg_s[p].copy(),
            self.knot_t_s[p].copy(),
            self.knot_p_rad[p].copy(),
            self.knot_v_rad_s[p].copy(),
            self.knot_a_rad_s2[p].copy(),
            self.jerk_rad_s3[p].copy(),
        )

    def sample(
        self, candidate: np.ndarray, t_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """q, qd, qdd, jerk (S, 6) of motion `candidate[s]` at its cycle time `t_s[s]` [s]."""
        return _sample(
            self.duration_seg_s,
            self.knot_t_s,
            self.knot_p_rad,
            self.knot_v_rad_s,
            self.knot_a_rad_s2,
            self.jerk_rad_s3,
            np.asarray(candidate, dtype=np.intp),
            np.asarray(t_s, dtype=float),
        )

    def grid(
        self, interval_s: float, candidates: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Uniform grids k * interval_s, k = 0..ceil(duration / interval_s), of the given motions, end to end:
        candidate (S,), t_s (S,) and the offset of each motion's first sample (len(candidates) + 1,)."""
        cand = np.asarray(candidates, dtype=np.intp)
        n = np.ceil(self.duration_s[cand] / interval_s - 1e-9).astype(np.intp) + 1
        offsets = np.concatenate([[0], np.cumsum(n)])
        k = np.arange(offsets[-1]) - np.repeat(offsets[:-1], n)
        return np.repeat(cand, n), k * interval_s, offsets


def plan_cycle(robot: Robot, joints_rad: np.ndarray) -> CycleMotion:
    """Ruckig motions of the closed cycle through `joints_rad` [rad], (N, 6); MotionError names the segment."""
    q = np.asarray(joints_rad, dtype=float)
    if q.ndim != 2 or q.shape[1] != 6 or q.shape[0] < 2:
        raise ValueError(f"joints_rad.shape={q.shape}, expected (N >= 2, 6)")
    batch = plan_cycles(robot, q[None])
    if batch.error[0] is not None:
        raise MotionError(batch.error[0])
    return batch.motion(0)


def plan_cycles(robot: Robot, joints_rad: np.ndarray) -> MotionBatch:
    """Ruckig motions of P closed cycles `joints_rad` [rad], (P, N, 6); a cycle that cannot be planned gets
    an error naming its segment (never raised). One ruckig call per segment, knots integrated in numpy."""
    q = np.asarray(joints_rad, dtype=float)
    if q.ndim != 3 or q.shape[2] != 6 or q.shape[1] < 2:
        raise ValueError(f"joints_rad.shape={q.shape}, expected (P, N >= 2, 6)")
    P, n = q.shape[:2]
    planner = _Planner(robot)
    phase_t = np.zeros((P, n, 6, N_PHASES))
    jerk = np.zeros((P, n, 6, N_PHASES))
    duration = np.zeros((P, n))
    error: list[str | None] = [None] * P
    finite = np.isfinite(q).all(axis=2)
    rows = q.tolist()
    for p in range(P):
        for j in range(n):
            k = (j + 1) % n
            if not (finite[p, j] and finite[p, k]):
                error[p] = f"segment {segment_label(j, n)}: a configuration is not finite"
                break
            try:
                trajectory = planner.plan(rows[p][j], rows[p][k])
            except MotionError as exc:
                error[p] = f"segment {segment_label(j, n)}: {exc}"
                break
            duration[p, j] = trajectory.duration
            profiles = trajectory.profiles[0]
            phase_t[p, j] = [prof.t for prof in profiles]
            jerk[p, j] = [prof.j for prof in profiles]
    bad = np.array([e is not None for e in error], dtype=bool)
    phase_t[bad], jerk[bad], duration[bad] = 0.0, 0.0, 0.0
    shape = (P, n, 6, N_PHASES + 1)
    kt, kp, kv, ka = np.zeros(shape), np.zeros(shape), np.zeros(shape), np.zeros(shape)
    kt[..., 1:] = np.cumsum(phase_t, axis=-1)
    kp[..., 0] = np.where(bad[:, None, None], 0.0, q)
    for k in range(N_PHASES):  # ruckig's Profile integration, phase by phase
        dt, j, a, v = phase_t[..., k], jerk[..., k], ka[..., k], kv[..., k]
        kp[..., k + 1] = kp[..., k] + dt * (v + dt * (a / 2 + dt * j / 6))
        kv[..., k + 1] = v + dt * (a + dt * j / 2)
        ka[..., k + 1] = a + dt * j
    target = np.roll(q, -1, axis=1)
    miss = (
        (np.abs(kp[..., -1] - target) > _END_TOL)
        | (np.abs(kv[..., -1]) > _END_TOL)
        | (np.abs(ka[..., -1]) > _END_TOL)
    )
    for p, j in zip(*np.nonzero(miss.any(axis=2) & ~bad[:, None]), strict=False):
        if error[p] is None:  # a brake or accel pre-profile would start the main profile elsewhere
            error[p] = (
                f"segment {segment_label(j, n)}: the ruckig profile does not end at rest on the target"
            )
            kt[p], kp[p], kv[p], ka[p], jerk[p], duration[p] = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    return MotionBatch(q.copy(), duration, kt, kp, kv, ka, jerk, tuple(error))


@dataclass(frozen=True)
class Phase:
    """A stretch of a segment whose speed one limit sets: `limit` "torque" or "velocity" of `joint`, at
    its positive or negative bound (`sign` +1 / -1); start_s/end_s are cycle times [s]; `ratio` is the
    largest |torque| / limit (or |velocity| / limit) of that joint over the phase."""

    segment: int
    start_s: float
    end_s: float
    limit: str
    joint: str
    sign: int
    ratio: float

    @property
    def label(self) -> str:
        """'+torque omega', '-velocity psi'."""
        return f"{'+' if self.sign >= 0 else '-'}{self.limit} {self.joint}"


@dataclass(frozen=True)
class PathMotion(_SegmentTimeline):
    """A closed cycle along the straight joint-space line of each segment, q = q_j + s (q_{j+1} - q_j)
    with the path parameter s in [0, 1], rest to rest. Each segment is K pieces of constant path
    acceleration (so each joint's acceleration is piecewise constant and its jerk zero inside a piece).
    Arrays over segments N and knots K + 1 (local times; a segment that does not move takes 0 s)."""

    joints_rad: np.ndarray  # (N, 6) the cycle's configurations
    duration_seg_s: np.ndarray  # (N,)
    knot_t_s: np.ndarray  # (N, K+1) local time of each knot
    knot_s: np.ndarray  # (N, K+1) path parameter at each knot
    knot_sd_1_s: np.ndarray  # (N, K+1) path speed s' [1/s] at each knot
    sdd_1_s2: np.ndarray  # (N, K) constant path acceleration s'' [1/s^2] of each piece
    phases: tuple[Phase, ...] = ()  # the limiting constraint of each stretch, in time order

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Reference at cycle times `t_s` [s], (T,): q [rad], qd [rad/s], qdd [rad/s^2], jerk [rad/s^3]
        (zero: the acceleration only jumps between pieces), each (T, 6). Outside [0, end] the arm
        rests on P_1."""
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, self.duration_s)
        seg = self.segment_of(t)
        local = np.minimum(t - self.start_s[seg], self.duration_seg_s[seg])
        n_pieces = self.sdd_1_s2.shape[1]
        # Knot times made global and non-decreasing, one search for every sample's piece.
        piece_start = (self.knot_t_s[:, :-1] + self.start_s[:, None]).ravel()
        flat = np.clip(
            np.searchsorted(piece_start, t, side="right") - 1,
            seg * n_pieces,
            seg * n_pieces + n_pieces - 1,
        )
        k = flat - seg * n_pieces
        dt = np.minimum(
            local - self.knot_t_s[seg, k], self.knot_t_s[seg, k + 1] - self.knot_t_s[seg, k]
        )
        sd0, sdd = self.knot_sd_1_s[seg, k], self.sdd_1_s2.ravel()[flat]
        s = self.knot_s[seg, k] + dt * (sd0 + 0.5 * sdd * dt)
        sd = sd0 + sdd * dt
        q0 = self.joints_rad[seg]
        dq = np.roll(self.joints_rad, -1, axis=0)[seg] - q0
        return q0 + s[:, None] * dq, sd[:, None] * dq, sdd[:, None] * dq, np.zeros_like(dq)
