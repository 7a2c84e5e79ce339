"""A cycle recording read back from MCAP (`read_cycle`) into arrays, checked against its schemas."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.decoder import DecoderFactory
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory

from ..errors import InputError
from .scene import compose_chain
from .schema import EPOCH_NS, TOPICS

__all__ = ["CycleRecording", "read_cycle"]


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
            reader = make_reader(
                fh, decoder_factories=[ProtobufDecoderFactory(), _JsonDecoderFactory()]
            )
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=True
            ):
                schemas[channel.topic] = schema.name
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                topics.setdefault(channel.topic, []).append(
                    (message.log_time, message.publish_time, decoded)
                )
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            attachments = {a.name: bytes(a.data) for a in reader.iter_attachments()}
    except (McapError, ValueError, EOFError, OSError) as exc:
        raise InputError(f"{path}: not an MCAP recording of a cycle ({exc})") from None
    missing = [
        t
        for t in ("/tf", "/joint_states", "/joint_states_reference", "/joint_metrics")
        if not topics[t]
    ]
    if missing:
        raise InputError(f"{path}: not a cycle recording, no messages on {', '.join(missing)}")

    def stamped(topic):
        out = []
        for log_ns, pub_ns, msg in topics[topic]:
            inner = set(_stamps_ns(msg))
            if inner != {log_ns} or pub_ns != log_ns:
                raise InputError(
                    f"{path}: {topic} message logged at {log_ns} ns, published at {pub_ns} ns, stamped {sorted(inner)}"
                )
            out.append(msg)
        return out

    states, refs, metrics = (
        stamped("/joint_states"),
        stamped("/joint_states_reference"),
        stamped("/joint_metrics"),
    )
    joint_names = tuple(j.name for j in states[0].joints)
    time_s = (np.array([_ns(m.timestamp) for m in states], dtype=np.int64) - EPOCH_NS) * 1e-9

    def joint_array(msgs, field):
        return np.array([[getattr(j, field) for j in m.joints] for m in msgs])

    # /tf: compose each sample's chain from its own message only (fixed frames are re-sent every sample).
    tf_msgs = [m for _, _, m in topics["/tf"]]
    first = tf_msgs[0].transforms
    frame_names = (first[0].parent_frame_id,) + tuple(t.child_frame_id for t in first)
    parent_of = dict(zip(frame_names[1:], frame_names[:-1], strict=False))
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
    pos, quat = compose_chain(rel_p, rel_q)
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
        tracking_error_rad=np.array(
            [[j["tracking_error_rad"] for j in m["joints"]] for m in metrics]
        ),
        total_energy_drawn_Ws=np.array([m["total_energy_drawn_Ws"] for m in metrics]),
        tf_complete=complete,
        frame_pos_m=np.concatenate([root[0], pos], axis=1),
        frame_quat_wxyz=np.concatenate([root[1], quat], axis=1),
        scene_time_s=(
            np.array(
                [_ns(e.timestamp) for m in stamped("/scene") for e in m.entities[:1]],
                dtype=np.int64,
            )
            - EPOCH_NS
        )
        * 1e-9,
        events=tuple(
            ((_ns(m.timestamp) - EPOCH_NS) * 1e-9, levels[m.level], m.message)
            for m in stamped("/events")
        ),
        metadata=metadata,
        attachments=attachments,
        schemas=schemas,
        message_counts=counts,
    )
