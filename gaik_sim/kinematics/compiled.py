"""Compiled (numba) twin of `kinematics.forward.tool_points` + `criteria.paper.evaluate_cycle` for the GA's hot loop.

One fused kernel per population: tool point, error per point and the segment criteria of every cycle
(its scratch: a few arrays of the population's size). It equals the numpy reference to 1e-12
(tests/kinematics/). Profiling showed the numpy reference to be the GA's bottleneck;
scripts/10_bench_optimizer.py prints both timings.
`cycle_objective` also sums the criteria and weighs them in the kernel (`criteria.paper.objective_value`
bit for bit: numpy's pairwise summation order). A population of PARALLEL_MIN_CANDIDATES or more may be
split over numba's threads (NUMBA_NUM_THREADS, the cores by default), when that is measured to be faster
(`ThreadChoice`: on cores busy with other work one thread is); each candidate is computed alone, so the
result is the same on any number of them. The kernels' time is mostly the sines and cosines (libm's
sincos, 6 per configuration); the chain after them is vectorised over the candidates (`_block`).
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from .. import kernel_cache  # noqa: F401 (stamps this module's cached kernels)
from ..criteria.paper import OBJECTIVES, CycleCriteria, Weights
from ..model.robot import AXIS_INDEX, Robot

__all__ = [
    "PAIRWISE_MAX",
    "PARALLEL_MIN_CANDIDATES",
    "ThreadChoice",
    "cycle_criteria",
    "cycle_objective",
    "objective_rows",
    "objective_weights",
    "robot_constants",
]


_PER_JOINT = 15  # origin x, y, z; axis index; axis sign; rotated (0/1); rotation rows (9)
_TOOL = 6 * _PER_JOINT
_VELOCITY = _TOOL + 3
_ENERGY = _VELOCITY + 6


def robot_constants(robot: Robot) -> np.ndarray:
    """Packed constants for the kernel: per joint its origin [m], axis, sign and frame rotation; the tool
    point [m]; velocity [deg/s] x6; energy [W*s/deg] x6."""
    joints = [
        [
            *j.origin_xyz_m,
            AXIS_INDEX[j.axis[-1]],
            axis.sum(),  # the sign: one component is +-1, the others 0
            0.0 if j.origin_rotation is None else 1.0,
            *rotation.ravel(),
        ]
        for j, axis, rotation in zip(
            robot.joints, robot.axis_vectors, robot.origin_rotation, strict=True
        )
    ]
    return np.concatenate(
        [np.ravel(joints), robot.tool_m, robot.velocity_deg_s, robot.energy_Ws_per_deg]
    ).astype(np.float64)


PARALLEL_MIN_CANDIDATES = 64  # below this, starting the threads costs more than they save


@numba.njit(cache=True, fastmath=False, nogil=True)
def _block(q, p0, p1, points, c, D, T, A, E):
    """Tool-point error per point and segment criteria of candidates p0 to p1 - 1, into those rows of
    D, T, A, E. The sines and cosines of all their joint angles first (libm's sincos, the kernel's cost),
    then each step of the chain (the arithmetic of `forward.chain_points`) over all candidates at once,
    which the compiler vectorises: per candidate the same operations in the same order as one by one."""
    B, N = p1 - p0, q.shape[1]
    deg = 180.0 / math.pi
    Q, cos_, sin_ = np.empty((N, 6, B)), np.empty((N, 6, B)), np.empty((N, 6, B))
    for b in range(B):
        for j in range(N):
            for i in range(6):
                v = q[p0 + b, j, i]
                Q[j, i, b] = v
                cos_[j, i, b] = math.cos(v)
                sin_[j, i, b] = c[i * _PER_JOINT + 4] * math.sin(v)  # the axis sign
    X, Y, Z = np.empty(B), np.empty(B), np.empty(B)
    Dj, Tj, Aj, Ej = np.empty((N, B)), np.empty((N, B)), np.empty((N, B)), np.empty((N, B))
    for j in range(N):
        for b in range(B):  # loops, not slice assignments: no shape checks to compile
            X[b], Y[b], Z[b] = c[_TOOL], c[_TOOL + 1], c[_TOOL + 2]
        for i in range(5, -1, -1):
            base = i * _PER_JOINT
            co, si = cos_[j, i], sin_[j, i]
            axis = c[base + 3]
            if axis == 0.0:
                for b in range(B):
                    y, z = Y[b], Z[b]
                    Y[b], Z[b] = co[b] * y - si[b] * z, si[b] * y + co[b] * z
            elif axis == 1.0:
                for b in range(B):
                    x, z = X[b], Z[b]
                    X[b], Z[b] = co[b] * x + si[b] * z, -si[b] * x + co[b] * z
            else:
                for b in range(B):
                    x, y = X[b], Y[b]
                    X[b], Y[b] = co[b] * x - si[b] * y, si[b] * x + co[b] * y
            if c[base + 5] != 0.0:
                r0, r1, r2 = c[base + 6], c[base + 7], c[base + 8]
                r3, r4, r5 = c[base + 9], c[base + 10], c[base + 11]
                r6, r7, r8 = c[base + 12], c[base + 13], c[base + 14]
                for b in range(B):
                    x, y, z = X[b], Y[b], Z[b]
                    X[b] = r0 * x + r1 * y + r2 * z
                    Y[b] = r3 * x + r4 * y + r5 * z
                    Z[b] = r6 * x + r7 * y + r8 * z
            ox, oy, oz = c[base], c[base + 1], c[base + 2]
            if ox != 0.0:
                for b in range(B):
                    X[b] += ox
            if oy != 0.0:
                for b in range(B):
                    Y[b] += oy
            if oz != 0.0:
                for b in range(B):
                    Z[b] += oz
        px, py, pz = points[j, 0], points[j, 1], points[j, 2]
        d = Dj[j]
        for b in range(B):
            dx, dy, dz = px - X[b], py - Y[b], pz - Z[b]
            d[b] = math.sqrt(dx * dx + dy * dy + dz * dz)
        k = j + 1 if j + 1 < N else 0
        t, a, e = Tj[j], Aj[j], Ej[j]
        for b in range(B):
            t[b], a[b], e[b] = 0.0, 0.0, 0.0
        for i in range(6):
            qk, qj = Q[k, i], Q[j, i]
            velocity, energy = c[_VELOCITY + i], c[_ENERGY + i]
            for b in range(B):
                dq = abs(qk[b] - qj[b]) * deg
                t[b] = max(t[b], dq / velocity)
                a[b] += dq / deg
                e[b] += dq * energy
    for b in range(B):
        for j in range(N):
            D[p0 + b, j], T[p0 + b, j] = Dj[j, b], Tj[j, b]
            A[p0 + b, j], E[p0 + b, j] = Aj[j, b], Ej[j, b]


@numba.njit(cache=True, fastmath=False, nogil=True)
def _kernel(q, points, c, D, T, A, E):
    _block(q, np.int64(0), np.int64(q.shape[0]), points, c, D, T, A, E)


@numba.njit(cache=True, fastmath=False, nogil=True, parallel=True)
def _kernel_threads(q, points, c, D, T, A, E, n):
    # Candidates are independent: how they are split (n blocks, one a thread) cannot change a result.
    P = q.shape[0]
    for t in numba.prange(n):
        _block(q, np.int64(t * P // n), np.int64((t + 1) * P // n), points, c, D, T, A, E)


PAIRWISE_MAX = 128  # numpy sums up to this many values with 8 accumulators, more by halves


@numba.njit(cache=True, fastmath=False, nogil=True)
def _pairwise_sum(a):
    """numpy's a.sum() for a.size <= PAIRWISE_MAX (its pairwise_sum: 8 accumulators from 8 values)."""
    n = a.size
    if n < 8:
        s = 0.0
        for i in range(n):
            s += a[i]
        return s
    r0, r1, r2, r3, r4, r5, r6, r7 = a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
    i = 8
    while i < n - n % 8:
        r0, r1, r2, r3 = r0 + a[i], r1 + a[i + 1], r2 + a[i + 2], r3 + a[i + 3]
        r4, r5, r6, r7 = r4 + a[i + 4], r5 + a[i + 5], r6 + a[i + 6], r7 + a[i + 7]
        i += 8
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for k in range(i, n):
        s += a[k]
    return s


@numba.njit(cache=True, fastmath=False, nogil=True)
def _weighed(w, D, T, A, E):
    """objective_value of one cycle from its sums D [m], T [s], A [rad], E [W*s]; w = [code, D scale,
    E scale, w1, w2, w3] (`objective_weights`)."""
    code, d, e = w[0], D * w[1], E * w[2]
    if code == 0.0:
        return d + w[3] * T
    if code == 1.0:
        return d + w[3] * A
    if code == 2.0:
        return d + w[3] * e
    return (d + w[3] * e + w[4] * T) + w[5] * A


@numba.njit(cache=True, fastmath=False, nogil=True)
def _fitness(w, D, T, A, E, r):
    """objective_value of the cycle in row r of D, T, A, E (numpy's summation order)."""
    return _weighed(
        w, _pairwise_sum(D[r]), _pairwise_sum(T[r]), _pairwise_sum(A[r]), _pairwise_sum(E[r])
    )


@numba.njit(cache=True, fastmath=False, nogil=True)
def objective_rows(q, p0, p1, points, c, w, out):
    """`cycle_objective` of candidates p0 to p1 - 1 of q (P, N, 6) [rad] into those entries of out;
    w = objective_weights(...)."""
    N = q.shape[1]
    D, T, A, E = np.empty((p1, N)), np.empty((p1, N)), np.empty((p1, N)), np.empty((p1, N))
    _block(q, p0, p1, points, c, D, T, A, E)
    for p in range(p0, p1):
        out[p] = _fitness(w, D, T, A, E, p)


@numba.njit(cache=True, fastmath=False, nogil=True)
def _objective(q, points, c, w, out):
    objective_rows(q, np.int64(0), np.int64(q.shape[0]), points, c, w, out)


@numba.njit(cache=True, fastmath=False, nogil=True, parallel=True)
def _objective_threads(q, points, c, w, out, n):
    P = q.shape[0]
    for t in numba.prange(n):
        objective_rows(q, np.int64(t * P // n), np.int64((t + 1) * P // n), points, c, w, out)


class ThreadChoice:
    """Serial or threaded kernel for a population, by measured time per candidate [s]: the threaded one
    while it is faster (it is not when other programs keep the cores busy: its threads wait for each
    other). The mode in use is timed on every call (moving average), the other one once every `probe`
    calls; each mode's first call (loading, starting threads) is not timed. `clock` [s]: for tests."""

    def __init__(self, probe: int = 256, clock=time.perf_counter):
        self.probe, self.clock = probe, clock
        self.threads = numba.config.NUMBA_NUM_THREADS  # the most numba may use
        self.cost = [np.inf, np.inf]  # serial, threaded [s per candidate]
        self.timed = [False, False]
        self.mode, self.calls = 1, 0

    def upcoming(self, n: int) -> int:
        """The mode of the next `run` for n candidates: 0 serial, 1 threaded."""
        if n < PARALLEL_MIN_CANDIDATES or self.threads < 2:
            return 0
        if self.cost[1 - self.mode] == np.inf or (self.calls + 1) % self.probe == 0:
            return 1 - self.mode
        return self.mode

    def run(self, serial, threads, n: int, *args) -> None:
        """serial(*args) or threads(*args, blocks) for n candidates (blocks: one a thread), serial below
        PARALLEL_MIN_CANDIDATES or with one thread (NUMBA_NUM_THREADS=1)."""
        mode = self.upcoming(n)
        if n < PARALLEL_MIN_CANDIDATES or self.threads < 2:
            serial(*args)
            return
        self.calls += 1
        t0 = self.clock()
        if mode:
            threads(*args, self.threads)
        else:
            serial(*args)
        per = (self.clock() - t0) / n
        if not self.timed[mode]:
            self.timed[mode] = True
            return
        if mode == self.mode:
            self.cost[mode] = (
                per if self.cost[mode] == np.inf else 0.8 * self.cost[mode] + 0.2 * per
            )
        else:
            self.cost[mode] = per
        self.mode = 0 if self.cost[0] <= self.cost[1] else 1


_criteria_threads, _objective_choice = ThreadChoice(), ThreadChoice()


def _population(q_rad, points_m) -> np.ndarray:
    q = np.ascontiguousarray(q_rad, dtype=np.float64)
    if q.ndim != 3 or q.shape[2] != 6 or q.shape[1] != points_m.shape[0]:
        raise ValueError(f"q_rad.shape={q.shape}, expected (P, {points_m.shape[0]}, 6)")
    return q


def cycle_criteria(constants: np.ndarray, q_rad: np.ndarray, points_m: np.ndarray) -> CycleCriteria:
    """`criteria.paper.evaluate_cycle` for a population `q_rad` (P, N, 6) [rad]; `constants` from `robot_constants`."""
    q = _population(q_rad, points_m)
    P, N = q.shape[:2]
    D, T, A, E = (np.empty((P, N)) for _ in range(4))
    points = np.ascontiguousarray(points_m, dtype=np.float64)
    _criteria_threads.run(_kernel, _kernel_threads, P, q, points, constants, D, T, A, E)
    return CycleCriteria(D_m=D, T_seg_s=T, A_seg_rad=A, E_seg_Ws=E)


def objective_weights(objective: str, weights: Weights = Weights()) -> np.ndarray:
    """The weights of FF_<objective> for `cycle_objective`: [code, D scale, E scale, w1, w2, w3]."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective={objective!r}, expected one of {', '.join(OBJECTIVES)}")
    w = {
        "time": (weights.beta, 0.0, 0.0),
        "angle": (weights.gamma, 0.0, 0.0),
        "energy": (weights.delta, 0.0, 0.0),
        "combined": (weights.combined_E, weights.combined_T, weights.combined_A),
    }[objective]
    code = float(OBJECTIVES.index(objective))
    return np.array([code, weights.D_scale, weights.E_scale, *w])


def cycle_objective(
    constants: np.ndarray, q_rad: np.ndarray, points_m: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """objective_value(cycle_criteria(constants, q_rad, points_m), objective, w) (P,), bit for bit, for
    weights = objective_weights(objective, w)."""
    q = _population(q_rad, points_m)
    if q.shape[1] > PAIRWISE_MAX:  # numpy's sums by halves
        crit = cycle_criteria(constants, q, points_m)
        D, E = crit.D_tr_m * weights[1], crit.E_Ws * weights[2]
        code, w1, w2, w3 = int(weights[0]), weights[3], weights[4], weights[5]
        if code == 3:
            return D + w1 * E + w2 * crit.T_s + w3 * crit.A_rad
        return D + w1 * (crit.T_s, crit.A_rad, E)[code]
    out = np.empty(q.shape[0])
    points = np.ascontiguousarray(points_m, dtype=np.float64)
    _objective_choice.run(
        _objective, _objective_threads, q.shape[0], q, points, constants, weights, out
    )
    return out
