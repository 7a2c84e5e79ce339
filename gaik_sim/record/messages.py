"""The messages of a cycle recording, built from the trace: transforms, joint states, metrics,
the scene and the event log, each stamped with simulated time."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.JointState_pb2 import JointState
from foxglove_schemas_protobuf.JointStates_pb2 import JointStates
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from ..criteria.energy import running_energy_Ws
from ..sim.trace import CycleTrace
from .scene import (
    GeomPrimitive,
    link_entity,
    path_entity,
    points_entity,
    relative_chain,
)
from .schema import (
    LOG_NAME,
    METRICS_DIGITS,
    REACHED_TOL_M,
    TF_DECIMALS,
    stamp_ns,
    timestamp,
)

__all__ = [
    "Message",
    "arrival_error_m",
    "event_messages",
    "joint_messages",
    "scene_messages",
    "tf_messages",
]


def _joint_states(stamp: Timestamp, names, q, qd, qdd, tau) -> JointStates:
    return JointStates(
        timestamp=stamp,
        joints=[
            JointState(name=n, position=a, velocity=b, acceleration=c, effort=d)
            for n, a, b, c, d in zip(names, q, qd, qdd, tau, strict=False)
        ],
    )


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
    return np.clip(
        np.searchsorted(trace.time_s, np.asarray(t_s) - 0.5 * trace.sample_dt_s),
        0,
        trace.n_samples - 1,
    )


def _events(
    trace: CycleTrace, arrival_error_m: np.ndarray, drawn_Ws: np.ndarray, summary: Mapping | None
) -> list[tuple[float, int, str]]:
    """(time [s], Log level, message) of segment starts/ends, arrivals, saturation and final figures
    (the phases of a topp run: `_phase_events`)."""
    n, names = trace.points_m.shape[0], trace.joint_names
    ev = []
    for j in range(n):
        k = (j + 1) % n
        dur = trace.segment_end_s[j] - trace.segment_start_s[j]
        ev.append(
            (
                trace.segment_start_s[j],
                Log.INFO,
                f"segment {j + 1} P{j + 1}->P{k + 1} starts ({dur:.3f} s)",
            )
        )
        ev.append((trace.segment_end_s[j], Log.INFO, f"segment {j + 1} P{j + 1}->P{k + 1} ends"))
    arrivals = np.append(trace.arrival_s, trace.segment_end_s[-1])
    for j, (t, err) in enumerate(zip(arrivals.tolist(), arrival_error_m.tolist(), strict=False)):
        label = f"P{j % n + 1}" + (" (cycle closed)" if j == n else "")
        ok = err <= REACHED_TOL_M
        ev.append(
            (
                t,
                Log.INFO if ok else Log.WARNING,
                f"arrived at {label}: error {err * 1e3:.1f} mm "
                f"({'reached' if ok else 'missed'}, tolerance {REACHED_TOL_M * 1e3:.0f} mm)",
            )
        )
    sat = np.asarray(trace.saturated, dtype=bool)
    edges = np.diff(np.vstack([np.zeros((1, sat.shape[1]), bool), sat]).astype(np.int8), axis=0)
    for i, joint in enumerate(names):
        for s in np.flatnonzero(edges[:, i] == 1):
            ev.append(
                (
                    trace.time_s[s],
                    Log.WARNING,
                    f"{joint} at its torque limit {trace.torque_limit_Nm[i]:.0f} N*m "
                    f"(segment {trace.segment[s] + 1})",
                )
            )
        for s in np.flatnonzero(edges[:, i] == -1):
            ev.append((trace.time_s[s], Log.INFO, f"{joint} back within its torque limit"))
    t_end = float(max(trace.time_s[-1], trace.segment_end_s[-1]))  # the final figures close the log
    reached = int(np.sum(arrival_error_m[:n] <= REACHED_TOL_M))
    track = np.abs(trace.q_rad - trace.q_ref_rad).max(axis=0)
    peak = np.abs(trace.torque_Nm).max(axis=0) / trace.torque_limit_Nm
    if summary is not None:  # the simulation's own figures, from every physics step
        drawn_total, net_Ws = (
            summary["totals"]["simulated"][k] for k in ("energy_drawn_Ws", "energy_net_Ws")
        )
    else:
        drawn_total = float(drawn_Ws[-1].sum())
        net_Ws = float(running_energy_Ws(trace.power_W.sum(axis=1), trace.sample_dt_s)[-1])
    ev.append(
        (
            t_end,
            Log.INFO,
            f"cycle time {trace.segment_end_s[-1]:.3f} s; energy drawn {drawn_total:.0f} W*s "
            f"(net {net_Ws:.0f} W*s); points reached {reached}/{n}, "
            f"summed error {arrival_error_m[:n].sum() * 1e3:.1f} mm",
        )
    )
    ev.append(
        (
            t_end,
            Log.INFO,
            "max tracking error [mrad]: "
            + ", ".join(f"{a} {b * 1e3:.2f}" for a, b in zip(names, track, strict=False)),
        )
    )
    ev.append(
        (
            t_end,
            Log.INFO,
            "peak |torque| / limit: "
            + ", ".join(f"{a} {b:.2f}" for a, b in zip(names, peak, strict=False)),
        )
    )
    return ev


Message = tuple[int, str, bytes]  # (log time [ns], topic, payload)


def arrival_error_m(trace: CycleTrace) -> np.ndarray:
    """Distance [m] of the simulated tool from P_j at its arrival, j = 1..N, then from P1 at the cycle's end."""
    n = trace.points_m.shape[0]
    idx = _sample_index(trace, np.append(trace.arrival_s, trace.segment_end_s[-1]))
    return np.linalg.norm(trace.tool_pos_m[idx] - trace.points_m[np.arange(n + 1) % n], axis=1)


def tf_messages(
    trace: CycleTrace, frames: Sequence[str], stamps: list[int], ts: list[Timestamp], bits: int
) -> list[Message]:
    """/tf: world -> base is the identity (axis 2 sits at z = 0, no base height); the chain below it comes
    from the body poses; every transform, fixed ones included, in every sample."""
    T = trace.n_samples
    pos = np.concatenate([np.zeros((T, 1, 3)), trace.body_pos_m], axis=1)
    quat = np.concatenate(
        [np.broadcast_to([1.0, 0.0, 0.0, 0.0], (T, 1, 4)), trace.body_quat_wxyz], axis=1
    )
    rel_p, rel_q = (
        _quantized(np.round(a, TF_DECIMALS), bits).tolist() for a in relative_chain(pos, quat)
    )
    links = list(zip(frames[1:-1], frames[2:], strict=False))
    out = []
    for t_ns, stamp, ps, qs in zip(stamps, ts, rel_p, rel_q, strict=False):
        tf = [
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=frames[0],
                child_frame_id=frames[1],
                translation=Vector3(),
                rotation=Quaternion(w=1.0),
            )
        ]
        tf += [
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=parent,
                child_frame_id=child,
                translation=Vector3(x=p[0], y=p[1], z=p[2]),
                rotation=Quaternion(x=q[1], y=q[2], z=q[3], w=q[0]),
            )
            for (parent, child), p, q in zip(links, ps, qs, strict=False)
        ]
        out.append((t_ns, "/tf", FrameTransforms(transforms=tf).SerializeToString()))
    return out


def joint_messages(
    trace: CycleTrace, drawn_Ws: np.ndarray, stamps: list[int], ts: list[Timestamp], bits: int
) -> list[Message]:
    """/joint_states (simulated), /joint_states_reference (the reference, inverse-dynamics effort), /joint_metrics."""
    names, power = trace.joint_names, trace.power_W
    sim = zip(
        *(
            _quantized(a, bits).tolist()
            for a in (trace.q_rad, trace.qd_rad_s, trace.qdd_rad_s2, trace.torque_Nm)
        ),
        strict=False,
    )
    ref = zip(
        *(
            _quantized(a, bits).tolist()
            for a in (trace.q_ref_rad, trace.qd_ref_rad_s, trace.qdd_ref_rad_s2, trace.torque_id_Nm)
        ),
        strict=False,
    )
    met = zip(
        *(
            _rounded(a)
            for a in (power, trace.q_rad - trace.q_ref_rad, power.sum(axis=1), drawn_Ws.sum(axis=1))
        ),
        strict=False,
    )
    out = []
    for t_ns, stamp, a, b, (pw, err, pw_tot, dr_tot) in zip(
        stamps, ts, sim, ref, met, strict=False
    ):
        doc = {
            "timestamp": {"sec": stamp.seconds, "nsec": stamp.nanos},
            "joints": [
                {"name": n, "power_W": p, "tracking_error_rad": e}
                for n, p, e in zip(names, pw, err, strict=False)
            ],
            "total_power_W": pw_tot,
            "total_energy_drawn_Ws": dr_tot,
        }
        out += [
            (t_ns, "/joint_states", _joint_states(stamp, names, *a).SerializeToString()),
            (t_ns, "/joint_states_reference", _joint_states(stamp, names, *b).SerializeToString()),
            (t_ns, "/joint_metrics", json.dumps(doc, separators=(",", ":")).encode()),
        ]
    return out


def scene_messages(
    trace: CycleTrace,
    prims: Sequence[GeomPrimitive],
    frames: Sequence[str],
    arrival_error_m: np.ndarray,
    stamps: list[int],
    ts: list[Timestamp],
    bits: int,
) -> list[Message]:
    """/scene at t = 0, at every segment start and at the end, each one complete (a seek shows the latest);
    a point is marked from its arrival on; at the end P1 shows the error of the return to it."""
    tool_path = [Point3(x=x, y=y, z=z) for x, y, z in _quantized(trace.tool_pos_m, bits).tolist()]
    n = trace.points_m.shape[0]
    by_frame = {f: [p for p in prims if p.body == f] for f in frames}
    samples = set(_sample_index(trace, np.append(trace.segment_start_s, 0.0)).tolist()) | {
        trace.n_samples - 1
    }
    out = []
    for s in sorted(samples):
        visited = trace.arrival_s <= trace.time_s[s] + 0.5 * trace.sample_dt_s
        entities = [link_entity(ts[s], f, p) for f, p in by_frame.items() if p]
        error = arrival_error_m[np.r_[n if s == trace.n_samples - 1 else 0, 1:n]]
        entities += [
            points_entity(ts[s], trace.points_m, error, visited),
            path_entity(ts[s], tool_path),
        ]
        out.append((stamps[s], "/scene", SceneUpdate(entities=entities).SerializeToString()))
    return out


def _phase_events(summary: Mapping | None) -> list[tuple[float, int, str]]:
    """(time [s], Log level, message) of each phase of a torque-limited (topp) run: which limit of which
    joint sets the speed (summary.json's segments[].topp.phases; none for a ruckig run)."""
    ev = []
    for j, seg in enumerate((summary or {}).get("segments", [])):
        for ph in seg.get("topp", {}).get("phases", []):
            bound = "positive" if ph["sign"] >= 0 else "negative"
            ev.append(
                (
                    ph["start_s"],
                    Log.INFO,
                    f"segment {j + 1} {seg['label']}: {ph['limit']}-limited by {ph['joint']} "
                    f"({bound} bound) for {ph['end_s'] - ph['start_s']:.3f} s (peak {ph['ratio']:.3f} of its limit)",
                )
            )
    return ev


def event_messages(
    trace: CycleTrace,
    arrival_error_m: np.ndarray,
    drawn_Ws: np.ndarray,
    summary: Mapping | None = None,
) -> list[Message]:
    out = []
    for t, level, text in _events(trace, arrival_error_m, drawn_Ws, summary) + _phase_events(
        summary
    ):
        t_ns = int(stamp_ns(t))
        out.append(
            (
                t_ns,
                "/events",
                Log(
                    timestamp=timestamp(t_ns), level=level, message=text, name=LOG_NAME
                ).SerializeToString(),
            )
        )
    return out
