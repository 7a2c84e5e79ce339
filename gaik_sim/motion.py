"""Ruckig point-to-point motions of a closed cycle, sampled as a vectorised piecewise-cubic.

Segment j runs P_j -> P_{j+1 mod N}: one offline ruckig trajectory, all six joints time-synchronised,
at rest at both ends, within the Table 1 velocities and the data file's acceleration and jerk
limits (`Robot.velocity_rad_s`, `accel_rad_s2`, `jerk_rad_s3`). Ruckig's profiles are made of 7
constant-jerk phases per joint; `CycleMotion` keeps their knots so that any number of sample times
are evaluated at once in numpy (same values as `Trajectory.at_time`, tests/test_motion.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory

from .errors import GaikError
from .robot import Robot

__all__ = ["CycleMotion", "MotionError", "PathMotion", "Phase", "plan_cycle", "plan_segment", "segment_label"]

N_PHASES = 7


class MotionError(GaikError):
    """Ruckig cannot compute a segment's motion (the message names the segment)."""


def segment_label(j: int, n: int) -> str:
    """'P1->P2' for segment 0 of a cycle of n points."""
    return f"P{j + 1}->P{(j + 1) % n + 1}"


def plan_segment(robot: Robot, q_start_rad: np.ndarray, q_end_rad: np.ndarray) -> Trajectory:
    """Time-optimal, time-synchronised rest-to-rest ruckig trajectory between two configurations [rad]."""
    inp = InputParameter(6)
    inp.current_position = np.asarray(q_start_rad, dtype=float).tolist()
    inp.target_position = np.asarray(q_end_rad, dtype=float).tolist()
    inp.current_velocity = inp.current_acceleration = [0.0] * 6
    inp.target_velocity = inp.target_acceleration = [0.0] * 6
    inp.max_velocity = robot.velocity_rad_s.tolist()
    inp.max_acceleration = robot.accel_rad_s2.tolist()
    inp.max_jerk = robot.jerk_rad_s3.tolist()
    trajectory = Trajectory(6)
    try:
        result = Ruckig(6).calculate(inp, trajectory)
    except RuckigError as exc:
        raise MotionError(f"ruckig refused the input ({' '.join(str(exc).split())})") from None
    if result not in (Result.Working, Result.Finished):
        raise MotionError(f"ruckig failed ({result.name})")
    return trajectory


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
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, self.duration_s)
        seg = self.segment_of(t)
        local = np.minimum(t - self.start_s[seg], self.duration_seg_s[seg])
        # Flatten (segment, joint, phase) so one searchsorted per joint finds every sample's phase.
        n = self.n_segments
        offset = np.arange(n) * (2.0 * self.duration_seg_s.max() + 1.0)  # keeps segments' knots apart and sorted
        keys = (self.knot_t_s[:, :, 1:N_PHASES] + offset[:, None, None]).transpose(1, 0, 2).reshape(6, -1)
        x = local + offset[seg]
        table = np.stack([self.knot_t_s[..., :N_PHASES], self.jerk_rad_s3, self.knot_a_rad_s2[..., :N_PHASES],
                          self.knot_v_rad_s[..., :N_PHASES], self.knot_p_rad[..., :N_PHASES]], axis=-1)
        table = table.transpose(1, 0, 2, 3).reshape(6, n * N_PHASES, 5)  # (joint, segment * phase, field)
        out = [np.empty((t.shape[0], 6)) for _ in range(4)]
        for i in range(6):
            flat = np.searchsorted(keys[i], x, side="right") - seg * (N_PHASES - 1)
            row = table[i, seg * N_PHASES + np.clip(flat, 0, N_PHASES - 1)]
            dt, j, a, v, p = local - row[:, 0], row[:, 1], row[:, 2], row[:, 3], row[:, 4]
            out[0][:, i] = p + dt * (v + dt * (a / 2 + dt * j / 6))
            out[1][:, i] = v + dt * (a + dt * j / 2)
            out[2][:, i] = a + dt * j
            out[3][:, i] = j
        return tuple(out)


def plan_cycle(robot: Robot, joints_rad: np.ndarray) -> CycleMotion:
    """Ruckig motions of the closed cycle through `joints_rad` [rad], (N, 6); MotionError names the segment."""
    q = np.asarray(joints_rad, dtype=float)
    if q.ndim != 2 or q.shape[1] != 6 or q.shape[0] < 2:
        raise ValueError(f"joints_rad.shape={q.shape}, expected (N >= 2, 6)")
    n = q.shape[0]
    shape = (n, 6, N_PHASES + 1)
    kt, kp, kv, ka = np.zeros(shape), np.zeros(shape), np.zeros(shape), np.zeros(shape)
    jerk = np.zeros((n, 6, N_PHASES))
    duration = np.zeros(n)
    for j in range(n):
        label = segment_label(j, n)
        if not np.all(np.isfinite(q[[j, (j + 1) % n]])):
            raise MotionError(f"segment {label}: a configuration is not finite")
        try:
            trajectory = plan_segment(robot, q[j], q[(j + 1) % n])
        except MotionError as exc:
            raise MotionError(f"segment {label}: {exc}") from None
        duration[j] = trajectory.duration
        for i, prof in enumerate(trajectory.profiles[0]):
            if prof.brake.duration > 0 or prof.accel.duration > 0:
                raise MotionError(f"segment {label}: unexpected brake/accel pre-profile on joint {robot.joint_names[i]}")
            kt[j, i, 1:] = np.cumsum(prof.t)
            kp[j, i], kv[j, i], ka[j, i] = prof.p, prof.v, prof.a
            jerk[j, i] = prof.j
    return CycleMotion(q.copy(), duration, kt, kp, kv, ka, jerk)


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
        flat = np.clip(np.searchsorted(piece_start, t, side="right") - 1, seg * n_pieces, seg * n_pieces + n_pieces - 1)
        k = flat - seg * n_pieces
        dt = np.minimum(local - self.knot_t_s[seg, k], self.knot_t_s[seg, k + 1] - self.knot_t_s[seg, k])
        sd0, sdd = self.knot_sd_1_s[seg, k], self.sdd_1_s2.ravel()[flat]
        s = self.knot_s[seg, k] + dt * (sd0 + 0.5 * sdd * dt)
        sd = sd0 + sdd * dt
        q0 = self.joints_rad[seg]
        dq = np.roll(self.joints_rad, -1, axis=0)[seg] - q0
        return q0 + s[:, None] * dq, sd[:, None] * dq, sdd[:, None] * dq, np.zeros_like(dq)
