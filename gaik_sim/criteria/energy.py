"""The one energy integral of gaik-sim: energy drawn (positive power only, no recovery) and net [W*s]
from time-ordered samples of joint torque [N*m] and velocity [rad/s], as left-Riemann sums (each
sample's power held over its own interval). The simulation's summary (`segment_energy`), the batch
evaluator (`sample_energy`) and the recording's running series (`running_energy_Ws`) all use it."""

import numba
import numpy as np

from .. import kernel_cache  # noqa: F401 (stamps this module's cached kernels)
from .paper import WS_PER_WH

# [s] Grid of the inverse-dynamics energy along a motion: simulate_cycle's feed-forward grid by default.
# Its error grows with the square of the interval (docs/simulation.md): 0.005 % of the energy drawn at
# 10 ms, 0.09 % at 40 ms, 0.14 % at 50 ms, worst case over scripts/20_bench_simulation.py's 240 cycles.
DEFAULT_ENERGY_INTERVAL_S = 0.01
MAX_ENERGY_INTERVAL_S = 0.05


def energy_interval_ok(interval_s) -> bool:
    """Whether `interval_s` is a number [s] in (0, MAX_ENERGY_INTERVAL_S] (not a bool)."""
    return (
        isinstance(interval_s, (int, float))
        and not isinstance(interval_s, bool)
        and 0 < interval_s <= MAX_ENERGY_INTERVAL_S
    )


__all__ = [
    "DEFAULT_ENERGY_INTERVAL_S",
    "MAX_ENERGY_INTERVAL_S",
    "energy_interval_ok",
    "energy_totals",
    "grid_weights",
    "running_energy_Ws",
    "sample_energy",
    "segment_energy",
]


def grid_weights(t_s: np.ndarray, end_s: float, interval_s: float) -> np.ndarray:
    """Left-Riemann weights [s] of a uniform grid of `interval_s` [s], clipped to the motion's end."""
    return np.diff(np.minimum(np.append(t_s, t_s[-1] + interval_s), end_s))


def segment_energy(
    torque: np.ndarray,
    qd: np.ndarray,
    dt: np.ndarray | float,
    seg: np.ndarray,
    n_seg: int,
    limit: np.ndarray,
) -> list[dict]:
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
        out.append(
            {
                "energy_drawn_Ws": float(drawn[j].sum()),
                "energy_net_Ws": float(net[j].sum()),
                "energy_drawn_joint_Ws": drawn[j].tolist(),
                "energy_net_joint_Ws": net[j].tolist(),
                "peak_torque_joint_Nm": peak.tolist(),
                "peak_torque_ratio_joint": (peak / limit).tolist(),
                "torque_margin_joint_Nm": (limit - peak).tolist(),
                "peak_power_W": float(power[lo:hi].sum(axis=1).max()) if hi > lo else 0.0,
                "peak_power_joint_W": power[lo:hi].max(axis=0).tolist() if hi > lo else [0.0] * 6,
            }
        )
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
        "peak_power_joint_W": np.max(
            [s["peak_power_joint_W"] for s in per_segment], axis=0
        ).tolist(),
    }


def running_energy_Ws(power_W: np.ndarray, dt_s: np.ndarray | float) -> np.ndarray:
    """Energy [W*s] up to each sample (T, ...) of `power_W` [W] sampled every `dt_s` [s] (scalar or (T,)):
    zero at the first sample, then the left-Riemann sum of the samples before."""
    power = np.asarray(power_W, dtype=float)
    dt = np.broadcast_to(np.asarray(dt_s, dtype=float), power.shape[:1]).reshape(
        (-1,) + (1,) * (power.ndim - 1)
    )
    return np.concatenate(
        [np.zeros((1,) + power.shape[1:]), np.cumsum(power[:-1] * dt[:-1], axis=0)]
    )


@numba.njit(cache=True, nogil=True)
def sample_energy(tau, qd, dt, offsets, limit):
    """One pass over the samples (S, 6) of each candidate k (rows offsets[k]:offsets[k + 1]): energy drawn
    and net [W*s] (left Riemann sums of tau * qd * dt per joint, drawn counting positive power only,
    then summed over the joints), max over joints of max |tau| / limit, and whether every tau is finite."""
    P, nj = offsets.shape[0] - 1, tau.shape[1]
    drawn, net, peak = np.zeros(P), np.zeros(P), np.zeros(P)
    finite = np.ones(P, dtype=np.bool_)
    d, n, m = np.empty(nj), np.empty(nj), np.empty(nj)
    for k in range(P):
        d[:] = 0.0
        n[:] = 0.0
        m[:] = 0.0
        for s in range(offsets[k], offsets[k + 1]):
            for i in range(nj):
                t = tau[s, i]
                power = t * qd[s, i] * dt[s]
                n[i] += power
                if power > 0.0:
                    d[i] += power
                m[i] = max(m[i], abs(t))
                if not np.isfinite(t):
                    finite[k] = False
        for i in range(nj):
            drawn[k] += d[i]
            net[k] += n[i]
            peak[k] = max(peak[k], m[i] / limit[i])
    return drawn, net, peak, finite
