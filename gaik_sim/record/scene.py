"""The arm and the cell drawn for Foxglove: link geoms from the compiled model, points, tool path;
pose chains (quaternions w, x, y, z)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from ..errors import ModelError
from .schema import REACHED_TOL_M, WORLD

__all__ = [
    "GeomPrimitive",
    "LABEL_OFFSET_M",
    "MISSED_RGBA",
    "PATH_RGBA",
    "PATH_THICKNESS_M",
    "PENDING_RGBA",
    "POINT_DIAMETER_M",
    "REACHED_RGBA",
    "compose_chain",
    "link_entity",
    "model_primitives",
    "path_entity",
    "points_entity",
    "relative_chain",
]

# Point marker colours (RGBA): not yet visited, reached within REACHED_TOL_M, missed.
PENDING_RGBA = (0.6, 0.6, 0.6, 0.8)


REACHED_RGBA = (0.1, 0.8, 0.2, 0.9)


MISSED_RGBA = (0.9, 0.15, 0.1, 0.9)


PATH_RGBA = (0.1, 0.5, 1.0, 1.0)


POINT_DIAMETER_M = 0.08


LABEL_OFFSET_M = 0.12


PATH_THICKNESS_M = 0.01


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of wxyz quaternions, broadcast over leading axes."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def _qconj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _qrotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit wxyz quaternions q (..., 4)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def relative_chain(pos_m: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parent-relative transforms of a chain of world poses (T, F, 3)/(T, F, 4) whose frame 0 is the root."""
    parent_q, child_q = quat_wxyz[:, :-1], quat_wxyz[:, 1:]
    rel_q = _qmul(_qconj(parent_q), child_q)
    rel_p = _qrotate(_qconj(parent_q), pos_m[:, 1:] - pos_m[:, :-1])
    return rel_p, rel_q / np.linalg.norm(rel_q, axis=-1, keepdims=True)


def compose_chain(rel_p: np.ndarray, rel_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World poses of a chain from parent-relative transforms (T, F, 3)/(T, F, 4), root at the identity."""
    pos, quat = np.zeros(rel_p.shape), np.empty(rel_q.shape)
    p, q = np.zeros(rel_p[:, 0].shape), np.broadcast_to([1.0, 0.0, 0.0, 0.0], rel_q[:, 0].shape)
    for f in range(rel_p.shape[1]):
        p, q = p + _qrotate(q, rel_p[:, f]), _qmul(q, rel_q[:, f])
        pos[:, f], quat[:, f] = p, q
    return pos, quat


@dataclass(frozen=True)
class GeomPrimitive:
    """One Foxglove primitive of a body: kind 'cube' | 'cylinder' | 'sphere' (cylinders along local z),
    pose in the body frame, full extents [m] (Foxglove's `size`), colour RGBA in [0, 1]."""

    body: str
    kind: str
    pos_m: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]
    size_m: tuple[float, float, float]
    rgba: tuple[float, float, float, float]


def _frame_of_body(model: mujoco.MjModel, body_id: int, frame_ids: Mapping[int, str]):
    """(frame name, pos, wxyz quat of the body in that frame) for the nearest named ancestor reached
    through fixed bodies only, or None if a joint intervenes or no named frame is reached."""
    pos, quat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    while body_id not in frame_ids:
        if body_id == 0 or model.body_jntnum[body_id] > 0:
            return None
        pos = model.body_pos[body_id] + _qrotate(model.body_quat[body_id], pos)
        quat = _qmul(model.body_quat[body_id], quat)
        body_id = int(model.body_parentid[body_id])
    return frame_ids[body_id], pos, quat


def model_primitives(model: mujoco.MjModel, frames: Sequence[str]) -> tuple[GeomPrimitive, ...]:
    """The model's geoms as Foxglove primitives in the named body frames, matching the MJCF exactly.

    A geom of a body welded (no joint) below a named body, e.g. the payload on link6, is expressed in
    that body's frame. Takes the visual geoms (group 2, MuJoCo Menagerie convention) if the model has
    any, else every geom; planes are left out (Foxglove draws its own grid); a capsule becomes a
    cylinder and two spheres, an ellipsoid a scaled sphere. Frames that are not bodies (the tool
    site) carry no geoms.
    """
    frame_ids = {
        i: name
        for name in frames
        if (i := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)) >= 0
    }
    visual_only = bool(np.any(model.geom_group == 2))
    out = []
    for g in range(model.ngeom):
        gtype, size = int(model.geom_type[g]), model.geom_size[g]
        if (visual_only and model.geom_group[g] != 2) or gtype == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        where = _frame_of_body(model, int(model.geom_bodyid[g]), frame_ids)
        if where is None:
            continue
        frame, body_pos, body_quat = where
        pos = body_pos + _qrotate(body_quat, model.geom_pos[g])
        quat = _qmul(body_quat, model.geom_quat[g])
        matid = model.geom_matid[g]
        rgba = tuple(
            float(c) for c in (model.mat_rgba[matid] if matid >= 0 else model.geom_rgba[g])
        )
        r, h = size[0], size[1]
        if gtype == mujoco.mjtGeom.mjGEOM_BOX:
            parts = [("cube", pos, 2 * size)]
        elif gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
            parts = [("cylinder", pos, (2 * r, 2 * r, 2 * h))]
        elif gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
            parts = [("sphere", pos, (2 * r,) * 3)]
        elif gtype == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            parts = [("sphere", pos, 2 * size)]
        elif gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
            cap = _qrotate(quat, np.array([0.0, 0.0, h]))
            parts = [
                ("cylinder", pos, (2 * r, 2 * r, 2 * h)),
                ("sphere", pos + cap, (2 * r,) * 3),
                ("sphere", pos - cap, (2 * r,) * 3),
            ]
        else:
            gname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"#{g}"
            raise ModelError(
                f"geom {gname}: type {mujoco.mjtGeom(gtype).name} has no Foxglove primitive"
            )
        out.extend(
            GeomPrimitive(
                frame,
                kind,
                tuple(map(float, p)),
                tuple(map(float, quat)),
                tuple(map(float, sz)),
                rgba,
            )
            for kind, p, sz in parts
        )
    return tuple(out)


def _color(rgba) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _pose(pos=(0.0, 0.0, 0.0), quat_wxyz=(1.0, 0.0, 0.0, 0.0)) -> Pose:
    w, x, y, z = quat_wxyz
    return Pose(
        position=Vector3(x=pos[0], y=pos[1], z=pos[2]), orientation=Quaternion(x=x, y=y, z=z, w=w)
    )


def link_entity(stamp: Timestamp, body: str, prims: Sequence[GeomPrimitive]) -> SceneEntity:
    entity = SceneEntity(timestamp=stamp, frame_id=body, id=f"geoms/{body}", frame_locked=True)
    for p in prims:
        pose, size, color = (
            _pose(p.pos_m, p.quat_wxyz),
            Vector3(x=p.size_m[0], y=p.size_m[1], z=p.size_m[2]),
            _color(p.rgba),
        )
        if p.kind == "cube":
            entity.cubes.append(CubePrimitive(pose=pose, size=size, color=color))
        elif p.kind == "cylinder":
            entity.cylinders.append(
                CylinderPrimitive(
                    pose=pose, size=size, bottom_scale=1.0, top_scale=1.0, color=color
                )
            )
        else:
            entity.spheres.append(SpherePrimitive(pose=pose, size=size, color=color))
    return entity


def points_entity(
    stamp: Timestamp, points_m: np.ndarray, error_m: np.ndarray, visited: np.ndarray
) -> SceneEntity:
    entity = SceneEntity(timestamp=stamp, frame_id=WORLD, id="points", frame_locked=False)
    d = POINT_DIAMETER_M
    for j, (p, err, seen) in enumerate(
        zip(points_m.tolist(), error_m.tolist(), visited.tolist(), strict=False)
    ):
        rgba = PENDING_RGBA if not seen else REACHED_RGBA if err <= REACHED_TOL_M else MISSED_RGBA
        entity.spheres.append(
            SpherePrimitive(pose=_pose(p), size=Vector3(x=d, y=d, z=d), color=_color(rgba))
        )
        label = f"P{j + 1} {err * 1e3:.1f} mm" if seen else f"P{j + 1}"
        entity.texts.append(
            TextPrimitive(
                pose=_pose((p[0], p[1], p[2] + LABEL_OFFSET_M)),
                billboard=True,
                font_size=14.0,
                scale_invariant=True,
                color=_color((1.0, 1.0, 1.0, 1.0)),
                text=label,
            )
        )
    return entity


def path_entity(stamp: Timestamp, path: list[Point3]) -> SceneEntity:
    line = LinePrimitive(
        type=LinePrimitive.LINE_STRIP,
        pose=_pose(),
        thickness=PATH_THICKNESS_M,
        scale_invariant=False,
        points=path,
        color=_color(PATH_RGBA),
    )
    return SceneEntity(
        timestamp=stamp, frame_id=WORLD, id="tool_path", frame_locked=False, lines=[line]
    )
