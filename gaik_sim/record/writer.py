"""One simulated cycle written to MCAP (`write_cycle_mcap`): every message stamped with simulated
time, so equal inputs give byte-identical files."""

from __future__ import annotations

import io
import json
import platform
from collections.abc import Mapping, Sequence
from dataclasses import asdict, replace
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import mujoco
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
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

from ..criteria.energy import running_energy_Ws
from ..errors import InputError, ModelError
from ..fileio import atomic_write_bytes
from ..model.robot import Robot
from ..sim.trace import CycleTrace
from ..solution import Solution
from .scene import (
    GeomPrimitive,
    link_entity,
    model_primitives,
    path_entity,
    points_entity,
    relative_chain,
)
from .schema import (
    BASE,
    CHUNK_SIZE_BYTES,
    CHUNK_WINDOW_S,
    EPOCH_NS,
    FLOAT32_MANTISSA_BITS,
    LOG_NAME,
    METRICS_DIGITS,
    METRICS_SCHEMA,
    REACHED_TOL_M,
    TF_DECIMALS,
    TOPICS,
    VERSIONED_PACKAGES,
    WORLD,
    stamp_ns,
    timestamp,
)

__all__ = ["Message", "decimate", "write_cycle_mcap"]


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


def _package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def _metadata(
    robot: Robot, solution: Solution, settings: Mapping, summary: Mapping | None
) -> dict[str, dict[str, str]]:
    """MCAP metadata records (string maps): solution, robot parameters, settings, versions, the summary's totals."""

    def dump(v) -> str:
        return v if isinstance(v, str) else json.dumps(v, sort_keys=True, default=str)

    meta = {
        "solution": {
            "path": str(solution.path) if solution.path else "",
            "objective": solution.objective or "",
            "formulation": solution.formulation or "",
            "points_m": dump(solution.points_m.tolist()),
            "joints_rad": dump(solution.joints_rad.tolist()),
        },
        "robot": {
            "name": robot.name,
            "source": robot.source.name,
            **{k: dump(getattr(robot, k)) for k in ("R1_m", "R2_m", "R3_m", "R4_m", "tool_m")},
            "joints": dump([asdict(j) for j in robot.joints]),
            "links": dump([asdict(lk) for lk in robot.links]),
            "payload": dump(asdict(robot.payload)),
            "balancing_joint": robot.balancing_joint,
            "balancing_stiffness_Nm_per_rad": dump(robot.balancing_stiffness_Nm_per_rad),
            "torque_limit_Nm": dump(robot.peak_torque_Nm.tolist()),
        },
        "settings": {str(k): dump(v) for k, v in settings.items()},
        "versions": _package_versions(),
    }
    if summary is not None and "totals" in summary:
        meta["totals"] = {str(k): dump(v) for k, v in summary["totals"].items()}
    return meta


Message = tuple[int, str, bytes]  # (log time [ns], topic, payload)


def _arrival_error_m(trace: CycleTrace) -> np.ndarray:
    """Distance [m] of the simulated tool from P_j at its arrival, j = 1..N, then from P1 at the cycle's end."""
    n = trace.points_m.shape[0]
    idx = _sample_index(trace, np.append(trace.arrival_s, trace.segment_end_s[-1]))
    return np.linalg.norm(trace.tool_pos_m[idx] - trace.points_m[np.arange(n + 1) % n], axis=1)


def _tf_messages(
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


def _joint_messages(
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


def _scene_messages(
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


def _event_messages(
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


def _encode(
    messages: list[Message], metadata: Mapping[str, Mapping[str, str]], attachments
) -> bytes:
    """The MCAP file: schemas and channels in TOPICS order, one chunk per CHUNK_WINDOW_S of messages (grouped
    by channel, each channel in log-time order), then metadata and attachments."""
    buf = io.BytesIO()
    writer = Writer(buf, chunk_size=CHUNK_SIZE_BYTES, compression=CompressionType.ZSTD)
    writer.start(profile="", library="gaik-sim mcaplog")
    channel_ids = {}
    for topic, schema_name in TOPICS.items():
        if topic == "/joint_metrics":
            schema_id = writer.register_schema(
                schema_name, "jsonschema", json.dumps(METRICS_SCHEMA, sort_keys=True).encode()
            )
            encoding = "json"
        else:
            cls = {"/tf": FrameTransforms, "/scene": SceneUpdate, "/events": Log}.get(
                topic, JointStates
            )
            schema_id = writer.register_schema(
                schema_name, "protobuf", build_file_descriptor_set(cls).SerializeToString()
            )
            encoding = "protobuf"
        channel_ids[topic] = writer.register_channel(topic, encoding, schema_id)
    order = {topic: i for i, topic in enumerate(TOPICS)}
    window_ns = int(CHUNK_WINDOW_S * 1e9)
    sequence = dict.fromkeys(TOPICS, 0)
    current = None
    for t_ns, topic, data in sorted(
        messages, key=lambda m: ((m[0] - EPOCH_NS) // window_ns, order[m[1]], m[0])
    ):
        window = (t_ns - EPOCH_NS) // window_ns
        if current is not None and window != current:
            writer.flush()  # close the chunk at the window boundary
        current = window
        writer.add_message(
            channel_ids[topic],
            log_time=t_ns,
            data=data,
            publish_time=t_ns,
            sequence=sequence[topic],
        )
        sequence[topic] += 1
    for name, record in metadata.items():
        writer.add_metadata(name, dict(record))
    for name, media_type, data in attachments:
        writer.add_attachment(
            create_time=EPOCH_NS, log_time=EPOCH_NS, name=name, media_type=media_type, data=data
        )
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
        model = mujoco.MjModel.from_xml_string(
            mjcf_files[names[0]], assets={n: mjcf_files[n].encode() for n in names[1:]}
        )
    except (ValueError, IndexError) as exc:
        raise ModelError(
            f"{names[0] if names else 'MJCF'}: cannot compile the model for the recording ({exc})"
        ) from None
    frames = (WORLD, BASE) + tuple(trace.body_names)
    stamps = stamp_ns(trace.time_s).tolist()
    ts = [timestamp(t) for t in stamps]
    arrival_error = _arrival_error_m(trace)
    drawn = running_energy_Ws(np.maximum(trace.power_W, 0.0), trace.sample_dt_s)
    bits = int(mantissa_bits)
    messages = (
        _tf_messages(trace, frames, stamps, ts, bits)
        + _joint_messages(trace, drawn, stamps, ts, bits)
        + _scene_messages(
            trace, model_primitives(model, frames), frames, arrival_error, stamps, ts, bits
        )
        + _event_messages(trace, arrival_error, drawn, summary)
    )
    settings = {
        **(settings or {}),
        "recording_rate_hz": 1.0 / trace.sample_dt_s,
        "mantissa_bits": bits,
    }
    data = _encode(
        messages,
        _metadata(robot, solution, settings, summary),
        _attachments(robot, solution, mjcf_files),
    )
    return atomic_write_bytes(path, data)


def _attachments(
    robot: Robot, solution: Solution, mjcf_files: Mapping[str, str]
) -> list[tuple[str, str, bytes]]:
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
        raise InputError(
            f"recording rate {rate_hz:g} Hz (--mcap-rate) must divide the trace's sample rate "
            f"{1.0 / trace.sample_dt_s:g} Hz (--sample-rate)"
        )
    if stride == 1:
        return trace
    idx = np.arange(0, trace.n_samples, stride)
    per_sample = (
        "time_s",
        "segment",
        "q_ref_rad",
        "qd_ref_rad_s",
        "qdd_ref_rad_s2",
        "q_rad",
        "qd_rad_s",
        "qdd_rad_s2",
        "torque_Nm",
        "torque_id_Nm",
        "body_pos_m",
        "body_quat_wxyz",
        "tool_pos_m",
    )
    return replace(
        trace,
        sample_dt_s=trace.sample_dt_s * stride,
        saturated=np.logical_or.reduceat(np.asarray(trace.saturated, dtype=bool), idx, axis=0),
        **{f: getattr(trace, f)[idx] for f in per_sample},
    )
