"""The one energy integral of gaik-sim: energy drawn (positive power only, no recovery) and net [W*s]
from time-ordered samples of joint torque [N*m] and velocity [rad/s], as left-Riemann sums."""

import numpy as np

from .paper import WS_PER_WH

__all__ = ["energy_totals", "grid_weights", "segment_energy"]


def grid_weights(t_s: np.ndarray, end_s: float, interval_s: float) -> np.ndarray:
    """Left-Riemann weights [s] of a uniform grid of `interval_s` [s], clipped to the motion's end."""
    return np.diff(np.minimum(np.append(t_s, t_s[-1] + interval_s), end_s))

def segment_energy(torque: np.ndarray, qd: np.ndarray, dt: np.ndarray | float, seg: np.ndarray, n_seg: int,
            limit: np.ndarray) -> list[dict]:
    """Per-segment energy and torque figures from time-ordered samples of torque and velocity
    (left Riemann sums); `seg` is each sample's segment, non-decreasing."""
    power = torque * qd
    dtv = np.broadcast_to(np.asarray(dt, dtype=float), seg.shape)[:, None]
    bounds = np.searchsorted(seg, np.arange(n_seg + 1))

    def per_segment(x: np.ndarray) -> np.ndarray:
        cs = np.concatenate([np.zeros((1, 6)), np.cumsum(x, axis=0)])
        return cs[bounds[1:]] - cs[bounds[:-1]]

    drawn = per_segment(np.maximum(power, 0.0) * dtv)
    net = per_segment(power * dtv)
    out = []
    for j in range(n_seg):
        lo, hi = bounds[j], bounds[j + 1]
        peak = np.abs(torque[lo:hi]).max(axis=0) if hi > lo else np.zeros(6)
        out.append({
            "energy_drawn_Ws": float(drawn[j].sum()),
            "energy_net_Ws": float(net[j].sum()),
            "energy_drawn_joint_Ws": drawn[j].tolist(),
            "energy_net_joint_Ws": net[j].tolist(),
            "peak_torque_joint_Nm": peak.tolist(),
            "peak_torque_ratio_joint": (peak / limit).tolist(),
            "torque_margin_joint_Nm": (limit - peak).tolist(),
            "peak_power_W": float(power[lo:hi].sum(axis=1).max()) if hi > lo else 0.0,
            "peak_power_joint_W": power[lo:hi].max(axis=0).tolist() if hi > lo else [0.0] * 6,
        })
    return out


def energy_totals(per_segment: list[dict], limit: np.ndarray) -> dict:
    drawn = np.sum([s["energy_drawn_joint_Ws"] for s in per_segment], axis=0)
    net = np.sum([s["energy_net_joint_Ws"] for s in per_segment], axis=0)
    peak = np.max([s["peak_torque_joint_Nm"] for s in per_segment], axis=0)
    return {
        "energy_drawn_Ws": float(drawn.sum()),
        "energy_net_Ws": float(net.sum()),
        "energy_drawn_Wh": float(drawn.sum() / WS_PER_WH),
        "energy_drawn_joint_Ws": drawn.tolist(),
        "energy_net_joint_Ws": net.tolist(),
        "peak_torque_joint_Nm": peak.tolist(),
        "peak_torque_ratio_joint": (peak / limit).tolist(),
        "peak_torque_ratio": float((peak / limit).max()),
        "torque_margin_joint_Nm": (limit - peak).tolist(),
        "peak_power_W": max(s["peak_power_W"] for s in per_segment),
        "peak_power_joint_W": np.max([s["peak_power_joint_W"] for s in per_segment], axis=0).tolist(),
    }
