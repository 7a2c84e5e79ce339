"""Recording: one simulated cycle to MCAP for Foxglove (`writer.write_cycle_mcap`), and read back
(`reader.read_cycle`); the channels and their schemas in `schema`, the arm drawn in `scene`.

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

from .reader import CycleRecording, read_cycle
from .scene import MISSED_RGBA, PENDING_RGBA, REACHED_RGBA, GeomPrimitive, model_primitives
from .schema import (
    CHUNK_SIZE_BYTES,
    CHUNK_WINDOW_S,
    EPOCH_NS,
    FLOAT32_MANTISSA_BITS,
    METRICS_SCHEMA,
    REACHED_TOL_M,
    TOPICS,
    stamp_ns,
)
from .writer import decimate, write_cycle_mcap

__all__ = [
    "CHUNK_SIZE_BYTES",
    "CHUNK_WINDOW_S",
    "EPOCH_NS",
    "FLOAT32_MANTISSA_BITS",
    "METRICS_SCHEMA",
    "MISSED_RGBA",
    "PENDING_RGBA",
    "REACHED_RGBA",
    "REACHED_TOL_M",
    "TOPICS",
    "CycleRecording",
    "GeomPrimitive",
    "decimate",
    "model_primitives",
    "read_cycle",
    "stamp_ns",
    "write_cycle_mcap",
]
