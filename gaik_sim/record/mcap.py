"""One simulated cycle recorded to MCAP for Foxglove (`write_cycle_mcap`), and read back (`read_cycle`).

Channels (Foxglove well-known schemas, protobuf, from `foxglove-schemas-protobuf`):
    /tf                      foxglove.FrameTransforms  world -> base -> link1..link6 -> tool, every sample
    /scene                   foxglove.SceneUpdate      link geoms (from the MJCF), points P1..PN, tool path;
                                                       at t = 0, at every segment start and at the end
    /joint_states            foxglove.JointStates      simulated position/velocity/acceleration/effort
    /joint_states_reference  foxglove.JointStates      the reference (ruckig or topp); effort = inverse-dynamics torque
    /events                  foxglove.Log              segments, arrivals, torque-limit saturation, totals;
                                                       a topp run: each phase's limiting joint and limit
    /joint_metrics           gaik_sim.JointMetrics     (JSON schema) per-joint and total power, tracking
                                                       error, energy drawn: JointStates has no power field
Every message's log time, publish time and `timestamp` is the same integer: EPOCH_NS plus the simulated
time in ns (never the wall clock), so equal inputs give byte-identical files. Joint states, transforms
and the tool path are stored at float32 precision by default (FLOAT32_MANTISSA_BITS), see README.
"""

from __future__ import annotations

import io
import json
import platform
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import mujoco
import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.JointState_pb2 import JointState
from foxglove_schemas_protobuf.JointStates_pb2 import JointStates
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.decoder import DecoderFactory
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_protobuf.schema import build_file_descriptor_set

from ..errors import InputError, ModelError
from ..fileio import atomic_write_bytes
from ..model.robot import Robot
from ..solution import Solution
from ..sim.trace import CycleTrace

__all__ = [
    "EPOCH_NS",
    "REACHED_TOL_M",
    "TOPICS",
    "GeomPrimitive",
    "CycleRecording",
    "model_primitives",
    "decimate",
    "running_integral",
    "stamp_ns",
    "write_cycle_mcap",
    "read_cycle",
]

EPOCH_NS = 946_684_800 * 1_000_000_000  # 2000-01-01T00:00:00Z: simulated t = 0
REACHED_TOL_M = 0.005  # a point counts as reached when the simulated tool passes within 5 mm of it
CHUNK_WINDOW_S = 4.0  # one chunk per 4 s of simulated time (seekable); inside a chunk the messages are grouped
                      # by channel (the message indexes give the time order), which zstd compresses better
                      # than samples interleaved across channels (801 against 832 KB for a paper cycle)
CHUNK_SIZE_BYTES = 16 * 1024 * 1024  # only a cap: chunks are cut at the window boundaries
TF_DECIMALS = 12  # relative transforms rounded to 1e-12 m / 1e-12: constant offsets and zero quaternion
                  # components become exactly constant (they compress) instead of carrying rounding noise
FLOAT32_MANTISSA_BITS = 23  # default precision of the recorded doubles: float32's, what Foxglove renders with
METRICS_DIGITS = 4  # significant digits of the JSON /joint_metrics plot series (power to 0.1 %)
WORLD, BASE = "world", "base"
LOG_NAME = "gaik_sim.simulate"
TOPICS = {
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
    "/joint_states": "foxglove.JointStates",
    "/joint_states_reference": "foxglove.JointStates",
    "/events": "foxglove.Log",
    "/joint_metrics": "gaik_sim.JointMetrics",
}
METRICS_SCHEMA = {
    "title": "gaik_sim.JointMetrics",
    "description": "Per-joint mechanical power tau*omega [W] and tracking error q - q_ref [rad]; total power "
    "[W] and total energy drawn so far (integral of the positive part of each joint's power) [W*s].",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}},
            "required": ["sec", "nsec"],
        },
        "joints": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "name": {"type": "string"},
                    "power_W": {"type": "number"},
                    "tracking_error_rad": {"type": "number"},
                },
                "required": ["name", "power_W", "tracking_error_rad"],
            },
        },
        "total_power_W": {"type": "number"},
        "total_energy_drawn_Ws": {"type": "number"},
    },
    "required": ["timestamp", "joints", "total_power_W", "total_energy_drawn_Ws"],
}
VERSIONED_PACKAGES = (
    "gaik-sim", "mujoco", "ruckig", "numpy", "mcap", "mcap-protobuf-support", "foxglove-schemas-protobuf",
    "protobuf", "zstandard", "scipy",
)
# Point marker colours (RGBA): not yet visited, reached within REACHED_TOL_M, missed.
PENDING_RGBA = (0.6, 0.6, 0.6, 0.8)
REACHED_RGBA = (0.1, 0.8, 0.2, 0.9)
MISSED_RGBA = (0.9, 0.15, 0.1, 0.9)
PATH_RGBA = (0.1, 0.5, 1.0, 1.0)
POINT_DIAMETER_M = 0.08
LABEL_OFFSET_M = 0.12
PATH_THICKNESS_M = 0.01


# --- time ----------------------------------------------------------------------------------------------

def stamp_ns(time_s) -> np.ndarray:
    """Integer ns since the Unix epoch of simulated times [s]: EPOCH_NS + round(t * 1e9)."""
    return EPOCH_NS + np.rint(np.asarray(time_s, dtype=float) * 1e9).astype(np.int64)


def _timestamp(t_ns: int) -> Timestamp:
    return Timestamp(seconds=t_ns // 1_000_000_000, nanos=t_ns % 1_000_000_000)


# --- geometry --------------------------------------------------------------------------------------------

def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of wxyz quaternions, broadcast over leading axes."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def _qconj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _qrotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit wxyz quaternions q (..., 4)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def _relative_chain(pos_m: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parent-relative transforms of a chain of world poses (T, F, 3)/(T, F, 4) whose frame 0 is the root."""
    parent_q, child_q = quat_wxyz[:, :-1], quat_wxyz[:, 1:]
    rel_q = _qmul(_qconj(parent_q), child_q)
    rel_p = _qrotate(_qconj(parent_q), pos_m[:, 1:] - pos_m[:, :-1])
    return rel_p, rel_q / np.linalg.norm(rel_q, axis=-1, keepdims=True)


def _compose_chain(rel_p: np.ndarray, rel_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
    frame_ids = {i: name for name in frames if (i := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)) >= 0}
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
        rgba = tuple(float(c) for c in (model.mat_rgba[matid] if matid >= 0 else model.geom_rgba[g]))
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
            parts = [("cylinder", pos, (2 * r, 2 * r, 2 * h)), ("sphere", pos + cap, (2 * r,) * 3),
                     ("sphere", pos - cap, (2 * r,) * 3)]
        else:
            gname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"#{g}"
            raise ModelError(f"geom {gname}: type {mujoco.mjtGeom(gtype).name} has no Foxglove primitive")
        out.extend(
            GeomPrimitive(frame, kind, tuple(map(float, p)), tuple(map(float, quat)), tuple(map(float, sz)), rgba)
            for kind, p, sz in parts
        )
    return tuple(out)


# --- message builders ------------------------------------------------------------------------------------

def _color(rgba) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _pose(pos=(0.0, 0.0, 0.0), quat_wxyz=(1.0, 0.0, 0.0, 0.0)) -> Pose:
    w, x, y, z = quat_wxyz
    return Pose(position=Vector3(x=pos[0], y=pos[1], z=pos[2]), orientation=Quaternion(x=x, y=y, z=z, w=w))


def _link_entity(stamp: Timestamp, body: str, prims: Sequence[GeomPrimitive]) -> SceneEntity:
    entity = SceneEntity(timestamp=stamp, frame_id=body, id=f"geoms/{body}", frame_locked=True)
    for p in prims:
        pose, size, color = _pose(p.pos_m, p.quat_wxyz), Vector3(x=p.size_m[0], y=p.size_m[1], z=p.size_m[2]), _color(p.rgba)
        if p.kind == "cube":
            entity.cubes.append(CubePrimitive(pose=pose, size=size, color=color))
        elif p.kind == "cylinder":
            entity.cylinders.append(CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0, top_scale=1.0, color=color))
        else:
            entity.spheres.append(SpherePrimitive(pose=pose, size=size, color=color))
    return entity


def _points_entity(stamp: Timestamp, points_m: np.ndarray, error_m: np.ndarray, visited: np.ndarray) -> SceneEntity:
    entity = SceneEntity(timestamp=stamp, frame_id=WORLD, id="points", frame_locked=False)
    d = POINT_DIAMETER_M
    for j, (p, err, seen) in enumerate(zip(points_m.tolist(), error_m.tolist(), visited.tolist())):
        rgba = PENDING_RGBA if not seen else REACHED_RGBA if err <= REACHED_TOL_M else MISSED_RGBA
        entity.spheres.append(SpherePrimitive(pose=_pose(p), size=Vector3(x=d, y=d, z=d), color=_color(rgba)))
        label = f"P{j + 1} {err * 1e3:.1f} mm" if seen else f"P{j + 1}"
        entity.texts.append(TextPrimitive(
            pose=_pose((p[0], p[1], p[2] + LABEL_OFFSET_M)), billboard=True, font_size=14.0,
            scale_invariant=True, color=_color((1.0, 1.0, 1.0, 1.0)), text=label,
        ))
    return entity


def _path_entity(stamp: Timestamp, path: list[Point3]) -> SceneEntity:
    line = LinePrimitive(type=LinePrimitive.LINE_STRIP, pose=_pose(), thickness=PATH_THICKNESS_M,
                         scale_invariant=False, points=path, color=_color(PATH_RGBA))
    return SceneEntity(timestamp=stamp, frame_id=WORLD, id="tool_path", frame_locked=False, lines=[line])


def _joint_states(stamp: Timestamp, names, q, qd, qdd, tau) -> JointStates:
    return JointStates(timestamp=stamp, joints=[
        JointState(name=n, position=a, velocity=b, acceleration=c, effort=d)
        for n, a, b, c, d in zip(names, q, qd, qdd, tau)
    ])


def running_integral(values: np.ndarray, time_s: np.ndarray) -> np.ndarray:
    """Trapezoidal running integral over the sample axis (axis 0) of `values` sampled at `time_s` [s]."""
    dt = np.diff(time_s).reshape((-1,) + (1,) * (values.ndim - 1))
    steps = 0.5 * (values[1:] + values[:-1]) * dt
    return np.concatenate([np.zeros((1,) + values.shape[1:]), np.cumsum(steps, axis=0)])


def _quantized(values: np.ndarray, mantissa_bits: int) -> np.ndarray:
    """`values` rounded to `mantissa_bits` explicit mantissa bits (relative step 2**-mantissa_bits): the
    dropped low bits are zero, so zstd compresses them, where simulation noise would fill them."""
    bits = np.ascontiguousarray(values, dtype=np.float64).view(np.uint64)
    drop = 52 - mantissa_bits
    if drop <= 0:
        return bits.view(np.float64)
    kept = (bits + np.uint64(1 << (drop - 1))) & np.uint64((0xFFFFFFFFFFFFFFFF >> drop) << drop)
    return kept.view(np.float64)


def _rounded(values: np.ndarray) -> list:
    """Nested lists of `values` rounded to METRICS_DIGITS significant digits (short JSON numbers)."""
    fmt = f"%.{METRICS_DIGITS}g"
    if values.ndim == 1:
        return [float(fmt % v) for v in values.tolist()]
    return [[float(fmt % v) for v in row] for row in values.tolist()]


def _sample_index(trace: CycleTrace, t_s) -> np.ndarray:
    """Index of the sample nearest to each time [s]."""
    return np.clip(np.searchsorted(trace.time_s, np.asarray(t_s) - 0.5 * trace.sample_dt_s), 0, trace.n_samples - 1)


def _events(trace: CycleTrace, arrival_error_m: np.ndarray, drawn_Ws: np.ndarray) -> list[tuple[float, int, str]]:
    """(time [s], Log level, message) of segment starts/ends, arrivals, saturation and final figures
    (the phases of a topp run: `_phase_events`)."""
    n, names = trace.points_m.shape[0], trace.joint_names
    ev = []
    for j in range(n):
        k = (j + 1) % n
        dur = trace.segment_end_s[j] - trace.segment_start_s[j]
        ev.append((trace.segment_start_s[j], Log.INFO, f"segment {j + 1} P{j + 1}->P{k + 1} starts ({dur:.3f} s)"))
        ev.append((trace.segment_end_s[j], Log.INFO, f"segment {j + 1} P{j + 1}->P{k + 1} ends"))
    arrivals = np.append(trace.arrival_s, trace.segment_end_s[-1])
    for j, (t, err) in enumerate(zip(arrivals.tolist(), arrival_error_m.tolist())):
        label = f"P{j % n + 1}" + (" (cycle closed)" if j == n else "")
        ok = err <= REACHED_TOL_M
        ev.append((t, Log.INFO if ok else Log.WARNING,
                   f"arrived at {label}: error {err * 1e3:.1f} mm ({'reached' if ok else 'missed'}, tolerance {REACHED_TOL_M * 1e3:.0f} mm)"))
    sat = np.asarray(trace.saturated, dtype=bool)
    edges = np.diff(np.vstack([np.zeros((1, sat.shape[1]), bool), sat]).astype(np.int8), axis=0)
    for i, joint in enumerate(names):
        for s in np.flatnonzero(edges[:, i] == 1):
            ev.append((trace.time_s[s], Log.WARNING, f"{joint} at its torque limit {trace.torque_limit_Nm[i]:.0f} N*m "
                       f"(segment {trace.segment[s] + 1})"))
        for s in np.flatnonzero(edges[:, i] == -1):
            ev.append((trace.time_s[s], Log.INFO, f"{joint} back within its torque limit"))
    t_end = float(max(trace.time_s[-1], trace.segment_end_s[-1]))  # the final figures close the log
    reached = int(np.sum(arrival_error_m[:n] <= REACHED_TOL_M))
    track = np.abs(trace.q_rad - trace.q_ref_rad).max(axis=0)
    peak = np.abs(trace.torque_Nm).max(axis=0) / trace.torque_limit_Nm
    net_Ws = float(running_integral(trace.power_W.sum(axis=1), trace.time_s)[-1])
    ev.append((t_end, Log.INFO, f"cycle time {trace.segment_end_s[-1]:.3f} s; energy drawn {drawn_Ws[-1].sum():.0f} W*s "
               f"(net {net_Ws:.0f} W*s); points reached {reached}/{n}, summed error {arrival_error_m[:n].sum() * 1e3:.1f} mm"))
    ev.append((t_end, Log.INFO, "max tracking error [mrad]: " + ", ".join(f"{a} {b * 1e3:.2f}" for a, b in zip(names, track))))
    ev.append((t_end, Log.INFO, "peak |torque| / limit: " + ", ".join(f"{a} {b:.2f}" for a, b in zip(names, peak))))
    return ev


def _package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def _metadata(robot: Robot, solution: Solution, settings: Mapping, summary: Mapping | None) -> dict[str, dict[str, str]]:
    """MCAP metadata records (string maps): solution, robot parameters, settings, versions, the summary's totals."""
    def dump(v) -> str:
        return v if isinstance(v, str) else json.dumps(v, sort_keys=True, default=str)

    meta = {
        "solution": {
            "path": str(solution.path) if solution.path else "",
            "objective": solution.objective or "", "formulation": solution.formulation or "",
            "points_m": dump(solution.points_m.tolist()), "joints_rad": dump(solution.joints_rad.tolist()),
        },
        "robot": {
            "name": robot.name, "source": robot.source.name,
            **{k: dump(getattr(robot, k)) for k in ("R1_m", "R2_m", "R3_m", "R4_m", "tool_m")},
            "joints": dump([asdict(j) for j in robot.joints]), "links": dump([asdict(lk) for lk in robot.links]),
            "payload": dump(asdict(robot.payload)), "balancing_joint": robot.balancing_joint,
            "balancing_stiffness_Nm_per_rad": dump(robot.balancing_stiffness_Nm_per_rad),
            "torque_limit_Nm": dump(robot.peak_torque_Nm.tolist()),
        },
        "settings": {str(k): dump(v) for k, v in settings.items()},
        "versions": _package_versions(),
    }
    if summary is not None and "totals" in summary:
        meta["totals"] = {str(k): dump(v) for k, v in summary["totals"].items()}
    return meta


# --- writer ----------------------------------------------------------------------------------------------

Message = tuple[int, str, bytes]  # (log time [ns], topic, payload)


def _arrival_error_m(trace: CycleTrace) -> np.ndarray:
    """Distance [m] of the simulated tool from P_j at its arrival, j = 1..N, then from P1 at the cycle's end."""
    n = trace.points_m.shape[0]
    idx = _sample_index(trace, np.append(trace.arrival_s, trace.segment_end_s[-1]))
    return np.linalg.norm(trace.tool_pos_m[idx] - trace.points_m[np.arange(n + 1) % n], axis=1)


def _tf_messages(trace: CycleTrace, frames: Sequence[str], stamps: list[int], ts: list[Timestamp], bits: int) -> list[Message]:
    """/tf: world -> base is the identity (axis 2 sits at z = 0, no base height); the chain below it comes
    from the body poses; every transform, fixed ones included, in every sample."""
    T = trace.n_samples
    pos = np.concatenate([np.zeros((T, 1, 3)), trace.body_pos_m], axis=1)
    quat = np.concatenate([np.broadcast_to([1.0, 0.0, 0.0, 0.0], (T, 1, 4)), trace.body_quat_wxyz], axis=1)
    rel_p, rel_q = (_quantized(np.round(a, TF_DECIMALS), bits).tolist() for a in _relative_chain(pos, quat))
    links = list(zip(frames[1:-1], frames[2:]))
    out = []
    for t_ns, stamp, ps, qs in zip(stamps, ts, rel_p, rel_q):
        tf = [FrameTransform(timestamp=stamp, parent_frame_id=frames[0], child_frame_id=frames[1],
                             translation=Vector3(), rotation=Quaternion(w=1.0))]
        tf += [FrameTransform(timestamp=stamp, parent_frame_id=parent, child_frame_id=child,
                              translation=Vector3(x=p[0], y=p[1], z=p[2]), rotation=Quaternion(x=q[1], y=q[2], z=q[3], w=q[0]))
               for (parent, child), p, q in zip(links, ps, qs)]
        out.append((t_ns, "/tf", FrameTransforms(transforms=tf).SerializeToString()))
    return out


def _joint_messages(trace: CycleTrace, drawn_Ws: np.ndarray, stamps: list[int], ts: list[Timestamp],
                    bits: int) -> list[Message]:
    """/joint_states (simulated), /joint_states_reference (the reference, inverse-dynamics effort), /joint_metrics."""
    names, power = trace.joint_names, trace.power_W
    sim = zip(*(_quantized(a, bits).tolist() for a in (trace.q_rad, trace.qd_rad_s, trace.qdd_rad_s2, trace.torque_Nm)))
    ref = zip(*(_quantized(a, bits).tolist()
                for a in (trace.q_ref_rad, trace.qd_ref_rad_s, trace.qdd_ref_rad_s2, trace.torque_id_Nm)))
    met = zip(*(_rounded(a) for a in (power, trace.q_rad - trace.q_ref_rad, power.sum(axis=1), drawn_Ws.sum(axis=1))))
    out = []
    for t_ns, stamp, a, b, (pw, err, pw_tot, dr_tot) in zip(stamps, ts, sim, ref, met):
        doc = {
            "timestamp": {"sec": stamp.seconds, "nsec": stamp.nanos},
            "joints": [{"name": n, "power_W": p, "tracking_error_rad": e} for n, p, e in zip(names, pw, err)],
            "total_power_W": pw_tot, "total_energy_drawn_Ws": dr_tot,
        }
        out += [(t_ns, "/joint_states", _joint_states(stamp, names, *a).SerializeToString()),
                (t_ns, "/joint_states_reference", _joint_states(stamp, names, *b).SerializeToString()),
                (t_ns, "/joint_metrics", json.dumps(doc, separators=(",", ":")).encode())]
    return out


def _scene_messages(trace: CycleTrace, prims: Sequence[GeomPrimitive], frames: Sequence[str], arrival_error_m: np.ndarray,
                    stamps: list[int], ts: list[Timestamp], bits: int) -> list[Message]:
    """/scene at t = 0, at every segment start and at the end, each one complete (a seek shows the latest);
    a point is marked from its arrival on; at the end P1 shows the error of the return to it."""
    tool_path = [Point3(x=x, y=y, z=z) for x, y, z in _quantized(trace.tool_pos_m, bits).tolist()]
    n = trace.points_m.shape[0]
    by_frame = {f: [p for p in prims if p.body == f] for f in frames}
    samples = set(_sample_index(trace, np.append(trace.segment_start_s, 0.0)).tolist()) | {trace.n_samples - 1}
    out = []
    for s in sorted(samples):
        visited = trace.arrival_s <= trace.time_s[s] + 0.5 * trace.sample_dt_s
        entities = [_link_entity(ts[s], f, p) for f, p in by_frame.items() if p]
        error = arrival_error_m[np.r_[n if s == trace.n_samples - 1 else 0, 1:n]]
        entities += [_points_entity(ts[s], trace.points_m, error, visited), _path_entity(ts[s], tool_path)]
        out.append((stamps[s], "/scene", SceneUpdate(entities=entities).SerializeToString()))
    return out


def _phase_events(summary: Mapping | None) -> list[tuple[float, int, str]]:
    """(time [s], Log level, message) of each phase of a torque-limited (topp) run: which limit of which
    joint sets the speed (summary.json's segments[].topp.phases; none for a ruckig run)."""
    ev = []
    for j, seg in enumerate((summary or {}).get("segments", [])):
        for ph in seg.get("topp", {}).get("phases", []):
            bound = "positive" if ph["sign"] >= 0 else "negative"
            ev.append((ph["start_s"], Log.INFO, f"segment {j + 1} {seg['label']}: {ph['limit']}-limited by {ph['joint']} "
                       f"({bound} bound) for {ph['end_s'] - ph['start_s']:.3f} s (peak {ph['ratio']:.3f} of its limit)"))
    return ev


def _event_messages(trace: CycleTrace, arrival_error_m: np.ndarray, drawn_Ws: np.ndarray,
                    summary: Mapping | None = None) -> list[Message]:
    out = []
    for t, level, text in _events(trace, arrival_error_m, drawn_Ws) + _phase_events(summary):
        t_ns = int(stamp_ns(t))
        out.append((t_ns, "/events", Log(timestamp=_timestamp(t_ns), level=level, message=text, name=LOG_NAME).SerializeToString()))
    return out


def _encode(messages: list[Message], metadata: Mapping[str, Mapping[str, str]], attachments) -> bytes:
    """The MCAP file: schemas and channels in TOPICS order, one chunk per CHUNK_WINDOW_S of messages (grouped
    by channel, each channel in log-time order), then metadata and attachments."""
    buf = io.BytesIO()
    writer = Writer(buf, chunk_size=CHUNK_SIZE_BYTES, compression=CompressionType.ZSTD)
    writer.start(profile="", library="gaik-sim mcaplog")
    channel_ids = {}
    for topic, schema_name in TOPICS.items():
        if topic == "/joint_metrics":
            schema_id = writer.register_schema(schema_name, "jsonschema", json.dumps(METRICS_SCHEMA, sort_keys=True).encode())
            encoding = "json"
        else:
            cls = {"/tf": FrameTransforms, "/scene": SceneUpdate, "/events": Log}.get(topic, JointStates)
            schema_id = writer.register_schema(schema_name, "protobuf", build_file_descriptor_set(cls).SerializeToString())
            encoding = "protobuf"
        channel_ids[topic] = writer.register_channel(topic, encoding, schema_id)
    order = {topic: i for i, topic in enumerate(TOPICS)}
    window_ns = int(CHUNK_WINDOW_S * 1e9)
    sequence = dict.fromkeys(TOPICS, 0)
    current = None
    for t_ns, topic, data in sorted(messages, key=lambda m: ((m[0] - EPOCH_NS) // window_ns, order[m[1]], m[0])):
        window = (t_ns - EPOCH_NS) // window_ns
        if current is not None and window != current:
            writer.flush()  # close the chunk at the window boundary
        current = window
        writer.add_message(channel_ids[topic], log_time=t_ns, data=data, publish_time=t_ns, sequence=sequence[topic])
        sequence[topic] += 1
    for name, record in metadata.items():
        writer.add_metadata(name, dict(record))
    for name, media_type, data in attachments:
        writer.add_attachment(create_time=EPOCH_NS, log_time=EPOCH_NS, name=name, media_type=media_type, data=data)
    writer.finish()
    return buf.getvalue()


def write_cycle_mcap(
    path: str | Path,
    trace: CycleTrace,
    *,
    robot: Robot,
    solution: Solution,
    mjcf_files: Mapping[str, str],
    rate_hz: float | None = None,
    settings: Mapping | None = None,
    summary: Mapping | None = None,
    mantissa_bits: int = FLOAT32_MANTISSA_BITS,
) -> Path:
    """Write the cycle to `path` (chunked, zstd, indexed), atomically: a failure leaves nothing there.

    trace: the sampled cycle; rate_hz: recording sample rate [Hz] (None: the trace's; else it must
    divide the trace's rate); mjcf_files: the simulated model, file name -> MJCF text, the first one
    compiled with the others as its includes (its geoms become the link primitives; all are attached,
    with the solution file and the robot data file); settings and summary["totals"]: stored as
    metadata; mantissa_bits: precision of the recorded joint states, transforms and tool path (52 =
    exact doubles; the float32 default keeps one paper cycle at 100 Hz under 1 MB, see
    scripts/30_bench_mcap.py).
    """
    trace.validate()
    if rate_hz is not None:
        trace = decimate(trace, rate_hz)
    names = list(mjcf_files)
    try:
        model = mujoco.MjModel.from_xml_string(mjcf_files[names[0]], assets={n: mjcf_files[n].encode() for n in names[1:]})
    except (ValueError, IndexError) as exc:
        raise ModelError(f"{names[0] if names else 'MJCF'}: cannot compile the model for the recording ({exc})") from None
    frames = (WORLD, BASE) + tuple(trace.body_names)
    stamps = stamp_ns(trace.time_s).tolist()
    ts = [_timestamp(t) for t in stamps]
    arrival_error = _arrival_error_m(trace)
    drawn = running_integral(np.maximum(trace.power_W, 0.0), trace.time_s)
    bits = int(mantissa_bits)
    messages = (_tf_messages(trace, frames, stamps, ts, bits) + _joint_messages(trace, drawn, stamps, ts, bits)
                + _scene_messages(trace, model_primitives(model, frames), frames, arrival_error, stamps, ts, bits)
                + _event_messages(trace, arrival_error, drawn, summary))
    settings = {**(settings or {}), "recording_rate_hz": 1.0 / trace.sample_dt_s, "mantissa_bits": bits}
    data = _encode(messages, _metadata(robot, solution, settings, summary), _attachments(robot, solution, mjcf_files))
    return atomic_write_bytes(path, data)


def _attachments(robot: Robot, solution: Solution, mjcf_files: Mapping[str, str]) -> list[tuple[str, str, bytes]]:
    """(name, media type, bytes): the solution file, the robot data file and the MJCF files."""
    out = []
    if solution.path is not None:
        out.append((solution.path.name, "application/json", solution.path.read_bytes()))
    out.append((robot.source.name, "application/toml", robot.source.read_bytes()))
    out += [(name, "application/xml", text.encode()) for name, text in mjcf_files.items()]
    return out


def decimate(trace: CycleTrace, rate_hz: float) -> CycleTrace:
    """Every k-th sample of `trace` for a rate of `rate_hz` [Hz], k = trace rate / rate_hz an integer;
    a joint counts as saturated at a kept sample if it was at any sample up to the next kept one."""
    stride_f = 1.0 / (rate_hz * trace.sample_dt_s)
    stride = int(round(stride_f))
    if not (np.isfinite(stride_f) and stride >= 1 and abs(stride_f - stride) <= 1e-6 * stride_f):
        raise InputError(f"recording rate {rate_hz:g} Hz (--mcap-rate) must divide the trace's sample rate "
                         f"{1.0 / trace.sample_dt_s:g} Hz (--sample-rate)")
    if stride == 1:
        return trace
    idx = np.arange(0, trace.n_samples, stride)
    per_sample = ("time_s", "segment", "q_ref_rad", "qd_ref_rad_s", "qdd_ref_rad_s2", "q_rad", "qd_rad_s", "qdd_rad_s2",
                  "torque_Nm", "torque_id_Nm", "body_pos_m", "body_quat_wxyz", "tool_pos_m")
    return replace(trace, sample_dt_s=trace.sample_dt_s * stride,
                   saturated=np.logical_or.reduceat(np.asarray(trace.saturated, dtype=bool), idx, axis=0),
                   **{f: getattr(trace, f)[idx] for f in per_sample})


# --- reader ----------------------------------------------------------------------------------------------

class _JsonDecoderFactory(DecoderFactory):
    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


@dataclass(frozen=True)
class CycleRecording:
    """A recording read back into arrays; all (T, ...) arrays share `time_s` (simulated time [s])."""

    joint_names: tuple[str, ...]
    frame_names: tuple[str, ...]  # world, base, link1.., tool: the /tf chain, root first
    time_s: np.ndarray  # (T,)
    q_rad: np.ndarray  # (T, J) simulated
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    torque_Nm: np.ndarray
    q_ref_rad: np.ndarray  # (T, J) reference
    qd_ref_rad_s: np.ndarray
    torque_id_Nm: np.ndarray
    power_W: np.ndarray  # (T, J) from /joint_metrics
    total_power_W: np.ndarray  # (T,)
    tracking_error_rad: np.ndarray  # (T, J) q - q_ref, from /joint_metrics
    total_energy_drawn_Ws: np.ndarray  # (T,) running
    tf_complete: np.ndarray  # (T,) bool: the /tf message of the sample links tool up to world
    frame_pos_m: np.ndarray  # (T, F, 3) world positions of frame_names composed from /tf
    frame_quat_wxyz: np.ndarray  # (T, F, 4)
    scene_time_s: np.ndarray  # (S,) times of the /scene updates
    events: tuple[tuple[float, str, str], ...]  # (time [s], level name, message)
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, bytes]
    schemas: dict[str, str]  # topic -> schema name
    message_counts: dict[str, int]  # topic -> messages decoded

    @property
    def tool_pos_m(self) -> np.ndarray:
        """World position of the `tool` frame [m], (T, 3)."""
        return self.frame_pos_m[:, self.frame_names.index("tool")]


def _ns(stamp) -> int:
    return stamp.seconds * 1_000_000_000 + stamp.nanos


def _stamps_ns(msg) -> list[int]:
    """Every timestamp inside a decoded message [ns]."""
    if isinstance(msg, dict):
        return [msg["timestamp"]["sec"] * 1_000_000_000 + msg["timestamp"]["nsec"]]
    parts = getattr(msg, "transforms", None) or getattr(msg, "entities", None) or [msg]
    return [_ns(p.timestamp) for p in parts]


def read_cycle(path: str | Path) -> CycleRecording:
    """Decode every message of a cycle recording with its channel's schema and return it as arrays."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: recording not found")
    topics: dict[str, list] = {t: [] for t in TOPICS}
    schemas, counts = {}, dict.fromkeys(TOPICS, 0)
    try:
        with path.open("rb") as fh:
            reader = make_reader(fh, decoder_factories=[ProtobufDecoderFactory(), _JsonDecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
                schemas[channel.topic] = schema.name
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                topics.setdefault(channel.topic, []).append((message.log_time, message.publish_time, decoded))
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            attachments = {a.name: bytes(a.data) for a in reader.iter_attachments()}
    except (McapError, ValueError, EOFError, OSError) as exc:
        raise InputError(f"{path}: not an MCAP recording of a cycle ({exc})") from None
    missing = [t for t in ("/tf", "/joint_states", "/joint_states_reference", "/joint_metrics") if not topics[t]]
    if missing:
        raise InputError(f"{path}: not a cycle recording, no messages on {', '.join(missing)}")

    def stamped(topic):
        out = []
        for log_ns, pub_ns, msg in topics[topic]:
            inner = set(_stamps_ns(msg))
            if inner != {log_ns} or pub_ns != log_ns:
                raise InputError(f"{path}: {topic} message logged at {log_ns} ns, published at {pub_ns} ns, stamped {sorted(inner)}")
            out.append(msg)
        return out

    states, refs, metrics = stamped("/joint_states"), stamped("/joint_states_reference"), stamped("/joint_metrics")
    joint_names = tuple(j.name for j in states[0].joints)
    time_s = (np.array([_ns(m.timestamp) for m in states], dtype=np.int64) - EPOCH_NS) * 1e-9

    def joint_array(msgs, field):
        return np.array([[getattr(j, field) for j in m.joints] for m in msgs])

    # /tf: compose each sample's chain from its own message only (fixed frames are re-sent every sample).
    tf_msgs = [m for _, _, m in topics["/tf"]]
    first = tf_msgs[0].transforms
    frame_names = (first[0].parent_frame_id,) + tuple(t.child_frame_id for t in first)
    parent_of = dict(zip(frame_names[1:], frame_names[:-1]))
    rel_p = np.zeros((len(tf_msgs), len(frame_names) - 1, 3))
    rel_q = np.tile([1.0, 0.0, 0.0, 0.0], (len(tf_msgs), len(frame_names) - 1, 1))
    complete = np.zeros(len(tf_msgs), dtype=bool)
    for s, msg in enumerate(tf_msgs):
        got = {t.child_frame_id: t for t in msg.transforms}
        chain_ok = all(c in got and got[c].parent_frame_id == parent_of[c] for c in frame_names[1:])
        complete[s] = chain_ok and "tool" in got
        for f, child in enumerate(frame_names[1:]):
            if child in got:
                t = got[child]
                rel_p[s, f] = (t.translation.x, t.translation.y, t.translation.z)
                rel_q[s, f] = (t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z)
    pos, quat = _compose_chain(rel_p, rel_q)
    root = np.zeros((len(tf_msgs), 1, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (len(tf_msgs), 1, 1))
    levels = {v: k for k, v in Log.Level.items()}
    return CycleRecording(
        joint_names=joint_names,
        frame_names=frame_names,
        time_s=time_s,
        q_rad=joint_array(states, "position"),
        qd_rad_s=joint_array(states, "velocity"),
        qdd_rad_s2=joint_array(states, "acceleration"),
        torque_Nm=joint_array(states, "effort"),
        q_ref_rad=joint_array(refs, "position"),
        qd_ref_rad_s=joint_array(refs, "velocity"),
        torque_id_Nm=joint_array(refs, "effort"),
        power_W=np.array([[j["power_W"] for j in m["joints"]] for m in metrics]),
        total_power_W=np.array([m["total_power_W"] for m in metrics]),
        tracking_error_rad=np.array([[j["tracking_error_rad"] for j in m["joints"]] for m in metrics]),
        total_energy_drawn_Ws=np.array([m["total_energy_drawn_Ws"] for m in metrics]),
        tf_complete=complete,
        frame_pos_m=np.concatenate([root[0], pos], axis=1),
        frame_quat_wxyz=np.concatenate([root[1], quat], axis=1),
        scene_time_s=(np.array([_ns(e.timestamp) for m in stamped("/scene") for e in m.entities[:1]], dtype=np.int64)
                      - EPOCH_NS) * 1e-9,
        events=tuple(((_ns(m.timestamp) - EPOCH_NS) * 1e-9, levels[m.level], m.message) for m in stamped("/events")),
        metadata=metadata,
        attachments=attachments,
        schemas=schemas,
        message_counts=counts,
    )
