"""What a cycle recording holds: its channels and their schemas, the JSON metrics schema, time stamps and precision."""

from __future__ import annotations

import numpy as np
from google.protobuf.timestamp_pb2 import Timestamp

__all__ = [
    "BASE",
    "CHUNK_SIZE_BYTES",
    "CHUNK_WINDOW_S",
    "EPOCH_NS",
    "FLOAT32_MANTISSA_BITS",
    "LOG_NAME",
    "METRICS_DIGITS",
    "METRICS_SCHEMA",
    "REACHED_TOL_M",
    "TF_DECIMALS",
    "TOPICS",
    "VERSIONED_PACKAGES",
    "WORLD",
    "stamp_ns",
    "timestamp",
]

EPOCH_NS = 946_684_800 * 1_000_000_000  # 2000-01-01T00:00:00Z: simulated t = 0


REACHED_TOL_M = 0.005  # a point counts as reached when the simulated tool passes within 5 mm of it


CHUNK_WINDOW_S = (
    4.0  # one chunk per 4 s of simulated time (seekable); inside a chunk the messages are grouped
)


# by channel (the message indexes give the time order), which zstd compresses better
# than samples interleaved across channels (801 against 832 KB for a paper cycle)
CHUNK_SIZE_BYTES = 16 * 1024 * 1024  # only a cap: chunks are cut at the window boundaries


TF_DECIMALS = (
    12  # relative transforms rounded to 1e-12 m / 1e-12: constant offsets and zero quaternion
)


# components become exactly constant (they compress) instead of carrying rounding noise
FLOAT32_MANTISSA_BITS = (
    23  # default precision of the recorded doubles: float32's, what Foxglove renders with
)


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
            "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0},
            },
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
    "gaik-sim",
    "mujoco",
    "ruckig",
    "numpy",
    "mcap",
    "mcap-protobuf-support",
    "foxglove-schemas-protobuf",
    "protobuf",
    "zstandard",
    "scipy",
)


def stamp_ns(time_s) -> np.ndarray:
    """Integer ns since the Unix epoch of simulated times [s]: EPOCH_NS + round(t * 1e9)."""
    return EPOCH_NS + np.rint(np.asarray(time_s, dtype=float) * 1e9).astype(np.int64)


def timestamp(t_ns: int) -> Timestamp:
    return Timestamp(seconds=t_ns // 1_000_000_000, nanos=t_ns % 1_000_000_000)
