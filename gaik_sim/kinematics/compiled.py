"""Compiled (numba) twin of `kinematics.forward.tool_points` + `criteria.paper.evaluate_cycle` for the GA's hot loop.

One fused kernel per population: tool point, error per point and the segment criteria of every cycle,
no temporaries. It equals the numpy reference to 1e-12 (tests/test_fastkin.py). Profiling showed the
numpy reference to be the GA's bottleneck; scripts/10_bench_optimizer.py prints both timings.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..criteria.paper import CycleCriteria
from ..model.robot import Robot

__all__ = ["cycle_criteria", "robot_constants"]


def robot_constants(robot: Robot) -> np.ndarray:
    """Packed constants for the kernel: R1..R4 [m], tool [m], velocity [deg/s] x6, energy [W*s/deg] x6."""
    return np.concatenate(
        [
            [robot.R1_m, robot.R2_m, robot.R3_m, robot.R4_m],
            robot.tool_m,
            robot.velocity_deg_s,
            robot.energy_Ws_per_deg,
        ]
    ).astype(np.float64)


@numba.njit(cache=True, fastmath=False, nogil=True)
def _kernel(q, points, c, D, T, A, E):
    P, N = q.shape[0], q.shape[1]
    R1, R2, R3, R4, tx, ty, tz = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    deg = 180.0 / math.pi
    for p in range(P):
        for j in range(N):
            q0, q1, q2, q3, q4, q5 = (
                q[p, j, 0],
                q[p, j, 1],
                q[p, j, 2],
                q[p, j, 3],
                q[p, j, 4],
                q[p, j, 5],
            )
            c5, s5 = math.cos(q5), math.sin(q5)
            x, y, z = tx, c5 * ty - s5 * tz, s5 * ty + c5 * tz
            x += R4
            c4, s4 = math.cos(q4), math.sin(q4)
            x, z = c4 * x + s4 * z, -s4 * x + c4 * z
            x += R3
            c3, s3 = math.cos(q3), math.sin(q3)
            y, z = c3 * y - s3 * z, s3 * y + c3 * z
            c2, s2 = math.cos(q2), math.sin(q2)
            x, z = c2 * x + s2 * z, -s2 * x + c2 * z
            z += R2
            c1, s1 = math.cos(q1), math.sin(q1)
            x, z = c1 * x + s1 * z, -s1 * x + c1 * z
            x += R1
            c0, s0 = math.cos(q0), math.sin(q0)
            x, y = c0 * x - s0 * y, s0 * x + c0 * y
            dx, dy, dz = points[j, 0] - x, points[j, 1] - y, points[j, 2] - z
            D[p, j] = math.sqrt(dx * dx + dy * dy + dz * dz)
            k = j + 1 if j + 1 < N else 0
            t = 0.0
            a = 0.0
            e = 0.0
            for i in range(6):
                dq = abs(q[p, k, i] - q[p, j, i]) * deg
                ti = dq / c[7 + i]
                t = max(t, ti)
                a += dq / deg
                e += dq * c[13 + i]
            T[p, j] = t
            A[p, j] = a
            E[p, j] = e


def cycle_criteria(constants: np.ndarray, q_rad: np.ndarray, points_m: np.ndarray) -> CycleCriteria:
    """`criteria.paper.evaluate_cycle` for a population `q_rad` (P, N, 6) [rad]; `constants` from `robot_constants`."""
    q = np.ascontiguousarray(q_rad, dtype=np.float64)
    if q.ndim != 3 or q.shape[2] != 6 or q.shape[1] != points_m.shape[0]:
        raise ValueError(f"q_rad.shape={q.shape}, expected (P, {points_m.shape[0]}, 6)")
    P, N = q.shape[:2]
    D, T, A, E = (np.empty((P, N)) for _ in range(4))
    _kernel(q, np.ascontiguousarray(points_m, dtype=np.float64), constants, D, T, A, E)
    return CycleCriteria(D_m=D, T_seg_s=T, A_seg_rad=A, E_seg_Ws=E)
