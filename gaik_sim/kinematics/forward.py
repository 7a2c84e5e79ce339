"""Forward kinematics of the paper's chain, vectorised over any leading shape.

Convention (the one that reproduces the paper's Table 3, see runs/paper/reproduction.md from
scripts/01_reproduce_paper.py, and tests/test_kinematics.py):
    TM = A(omega) B(R1) C(theta) D(R2) E(psi) F(phi) G(R3) H(rho) I(R4) J(epsilon),
    tool point = TM @ [0.3, 0, -0.1, 1].
Eq. (15) of the paper stops at I, which leaves epsilon (matrix J) without effect on the tool, and
eq. (16) uses [R6x, 0, R6z]; with either, the paper's own joint tables miss every operating point
by 0.1 m or more. With J included and the tool at z = -0.1 in the flange frame, Table 3 reaches
9 of its 10 points within 0.01 m. Rotations: A about z, C/E/H about y, F/J about x (Table 2).
"""

from __future__ import annotations

import numpy as np

from ..model.robot import Robot

__all__ = ["tool_points", "link_frames", "LINK_FRAME_NAMES"]

LINK_FRAME_NAMES = ("link1", "link2", "link3", "link4", "link5", "link6", "tool")


def _rot_z(c, s, x, y, z):
    return c * x - s * y, s * x + c * y, z


def _rot_y(c, s, x, y, z):
    return c * x + s * z, y, -s * x + c * z


def _rot_x(c, s, x, y, z):
    return x, c * y - s * z, s * y + c * z


def tool_points(robot: Robot, q_rad: np.ndarray) -> np.ndarray:
    """Tool points [m], shape (..., 3), of joint angles `q_rad` [rad], shape (..., 6)."""
    q = np.asarray(q_rad, dtype=float)
    if q.shape[-1:] != (6,):
        raise ValueError(f"q_rad.shape={q.shape}, expected (..., 6)")
    c, s = np.cos(q), np.sin(q)
    tx, ty, tz = robot.tool_m
    # Compose from the flange outwards: p <- R_i p + offset_i.
    x, y, z = _rot_x(c[..., 5], s[..., 5], tx, ty, tz)
    x = x + robot.R4_m
    x, y, z = _rot_y(c[..., 4], s[..., 4], x, y, z)
    x = x + robot.R3_m
    x, y, z = _rot_x(c[..., 3], s[..., 3], x, y, z)
    x, y, z = _rot_y(c[..., 2], s[..., 2], x, y, z)
    z = z + robot.R2_m
    x, y, z = _rot_y(c[..., 1], s[..., 1], x, y, z)
    x = x + robot.R1_m
    x, y, z = _rot_z(c[..., 0], s[..., 0], x, y, z)
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def _rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    m = np.zeros(angle.shape + (4, 4))
    m[..., 3, 3] = 1.0
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    k = 3 - i - j
    m[..., k, k] = 1.0
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = -s
    m[..., j, i] = s
    return m


def _translation(v) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = v
    return m


def link_frames(robot: Robot, q_rad: np.ndarray) -> np.ndarray:
    """World poses (4x4 homogeneous) of link1..link6 and the tool, shape (..., 7, 4, 4).

    Frame i sits on joint i's axis, after its rotation; the tool frame is the flange frame moved to
    the tool point. Order as in LINK_FRAME_NAMES.
    """
    q = np.asarray(q_rad, dtype=float)
    if q.shape[-1:] != (6,):
        raise ValueError(f"q_rad.shape={q.shape}, expected (..., 6)")
    offsets = (
        np.zeros(3),
        np.array([robot.R1_m, 0.0, 0.0]),
        np.array([0.0, 0.0, robot.R2_m]),
        np.zeros(3),
        np.array([robot.R3_m, 0.0, 0.0]),
        np.array([robot.R4_m, 0.0, 0.0]),
    )
    frames = np.empty(q.shape[:-1] + (7, 4, 4))
    pose = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))
    for i, joint in enumerate(robot.joints):
        pose = pose @ _translation(offsets[i]) @ _rotation(joint.axis, q[..., i])
        frames[..., i, :, :] = pose
    frames[..., 6, :, :] = pose @ _translation(robot.tool_m)
    return frames
