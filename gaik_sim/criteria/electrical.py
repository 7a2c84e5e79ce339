"""Electrical energy: what the cabinet draws from the grid for given joint torques and velocities.

Per sample and axis, from the joint torque tau [N*m] and velocity omega [rad/s] (robot.drives):
- mechanical power p = tau * omega;
- gear loss: p (1/eta_motoring - 1) when the motor drives the joint (p > 0), |p| (1 - eta_braking)
  when the joint drives the motor (p < 0);
- motor torque tau_m = tau / n, through the gear: divided by eta_motoring (p > 0) or times eta_braking
  (p < 0), unchanged at rest; copper loss R (tau_m / k_t)^2, also when holding a load at rest;
- motor terminals p + gear loss + copper loss; the inverter takes that / eta_drive from the DC bus
  when positive and returns it x eta_drive when negative (drive loss: the difference).
The DC bus ('shared' in robot.cabinet): the axes' bus powers add up; what is positive comes from the
grid, what is left negative is dumped in the braking resistor. 'per_axis': every axis on its own bus.
Energy at the meter = integral of the positive part of the bus power + standby power x time, so
energy_Ws = net mechanical + gear + copper + drive losses + dumped + standby, exactly.

Arrays are (..., T, 6) with any leading batch dims; `dt_s` is a step [s] or per-sample weights (..., T).
Simplification: the joint torque of the physics includes the rotor's reflected inertia (armature) and
the viscous friction, and all of it passes through the gear's efficiency here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.robot import Robot
from .paper import WS_PER_WH

__all__ = [
    "DriveParameters",
    "drive_parameters",
    "axis_power_W",
    "energy_figures",
    "cycle_electrical",
    "candidate_figures",
    "summary_figures",
    "LOSS_KEYS",
]

LOSS_KEYS = ("gear_loss", "copper_loss", "drive_loss")


@dataclass(frozen=True)
class DriveParameters:
    """The drives of a robot as (6,) arrays, plus the cabinet's standby power [W] and DC bus layout."""

    kt_Nm_per_A: np.ndarray
    resistance_ohm: np.ndarray
    gear_ratio: np.ndarray
    eta_motoring: np.ndarray
    eta_braking: np.ndarray
    eta_drive: np.ndarray
    standby_W: float
    shared_bus: bool


def drive_parameters(robot: Robot, *, shared_bus: bool | None = None) -> DriveParameters:
    """Arrays of robot.drives; `shared_bus` overrides robot.cabinet.dc_bus."""
    if len(robot.drives) != len(robot.joints) or robot.cabinet is None:
        raise ValueError(
            f"robot {robot.name!r} has no drive data ([[drives]] and [cabinet] in its data file)"
        )
    col = lambda key: np.array([getattr(d, key) for d in robot.drives])  # noqa: E731
    return DriveParameters(
        kt_Nm_per_A=col("motor_kt_Nm_per_A"),
        resistance_ohm=col("winding_resistance_ohm"),
        gear_ratio=col("gear_ratio"),
        eta_motoring=col("gear_efficiency_motoring"),
        eta_braking=col("gear_efficiency_braking"),
        eta_drive=col("drive_efficiency"),
        standby_W=float(robot.cabinet.standby_W),
        shared_bus=robot.cabinet.dc_bus == "shared" if shared_bus is None else bool(shared_bus),
    )


def axis_power_W(
    drives: DriveParameters, torque_Nm: np.ndarray, qd_rad_s: np.ndarray
) -> dict[str, np.ndarray]:
    """Per sample and axis [W], (..., T, 6): mechanical, gear_loss, copper_loss, drive_loss and bus power."""
    tau, qd = np.asarray(torque_Nm, dtype=float), np.asarray(qd_rad_s, dtype=float)
    if tau.shape != qd.shape or tau.shape[-1:] != drives.gear_ratio.shape:
        raise ValueError(
            f"torque_Nm.shape={tau.shape} and qd_rad_s.shape={qd.shape}, expected two equal (..., T, 6)"
        )
    mech = tau * qd
    motoring, braking = mech > 0, mech < 0
    gear = np.where(
        motoring, mech * (1.0 / drives.eta_motoring - 1.0), -mech * (1.0 - drives.eta_braking)
    )
    through = np.where(
        motoring, 1.0 / drives.eta_motoring, np.where(braking, drives.eta_braking, 1.0)
    )
    current_A = tau * through / (drives.gear_ratio * drives.kt_Nm_per_A)
    copper = drives.resistance_ohm * current_A**2
    terminals = mech + gear + copper
    bus = np.where(terminals > 0, terminals / drives.eta_drive, terminals * drives.eta_drive)
    return {
        "mechanical": mech,
        "gear_loss": gear,
        "copper_loss": copper,
        "drive_loss": bus - terminals,
        "bus": bus,
    }


def energy_figures(
    drives: DriveParameters, power: dict[str, np.ndarray], dt_s
) -> dict[str, np.ndarray]:
    """Energies [W*s] over the samples of `power` (axis_power_W): (...) arrays energy_Ws, copper_loss_Ws,
    gear_loss_Ws, drive_loss_Ws, dumped_Ws, standby_Ws, mechanical_net_Ws, duration_s, mean_power_W, and per
    axis (..., 6) *_joint_Ws of each loss, energy_joint_Ws (drawn from the bus) and returned_joint_Ws."""
    bus = power["bus"]
    w = np.broadcast_to(np.asarray(dt_s, dtype=float), bus.shape[:-1])
    integral = lambda x: np.einsum("...t,...t->...", x, w)  # noqa: E731
    per_axis = lambda x: np.einsum("...tj,...t->...j", x, w)  # noqa: E731
    if drives.shared_bus:
        total = bus.sum(axis=-1)
        drawn, dumped = integral(np.maximum(total, 0.0)), integral(np.maximum(-total, 0.0))
    else:
        drawn, dumped = (integral(np.maximum(s * bus, 0.0).sum(axis=-1)) for s in (1.0, -1.0))
    duration = w.sum(axis=-1)
    standby = drives.standby_W * duration
    energy = drawn + standby
    out = {"energy_Ws": energy, "dumped_Ws": dumped, "standby_Ws": standby}
    for key in LOSS_KEYS:
        joint = per_axis(power[key])
        out[f"{key}_Ws"], out[f"{key}_joint_Ws"] = joint.sum(axis=-1), joint
    out["mechanical_net_Ws"] = per_axis(power["mechanical"]).sum(axis=-1)
    out["energy_joint_Ws"] = per_axis(np.maximum(bus, 0.0))
    out["returned_joint_Ws"] = per_axis(np.maximum(-bus, 0.0))
    out["duration_s"] = duration
    out["mean_power_W"] = np.divide(energy, duration, out=np.zeros_like(energy), where=duration > 0)
    return out


def cycle_electrical(
    robot: Robot,
    torque_Nm: np.ndarray,
    qd_rad_s: np.ndarray,
    dt_s,
    *,
    shared_bus: bool | None = None,
) -> dict[str, np.ndarray]:
    """energy_figures of joint torques and velocities (..., T, 6) sampled at `dt_s` [s] (or weights (..., T))."""
    drives = drive_parameters(robot, shared_bus=shared_bus)
    return energy_figures(drives, axis_power_W(drives, torque_Nm, qd_rad_s), dt_s)


def candidate_figures(
    robot: Robot, ref, keys: tuple[str, ...] = ("energy_Ws",)
) -> dict[str, np.ndarray]:
    """energy_figures `keys` of each candidate of `ref` (a batch.ReferenceSamples: per-sample torques and
    velocities along P candidates' references), each (P,), NaN where a candidate is not ok."""
    drives = drive_parameters(robot)
    out = {k: np.full(ref.ok.shape[0], np.nan) for k in keys}
    for p in np.flatnonzero(ref.ok):
        lo, hi = ref.offsets[p], ref.offsets[p + 1]
        fig = energy_figures(
            drives, axis_power_W(drives, ref.torque_Nm[lo:hi], ref.qd_rad_s[lo:hi]), ref.dt_s[lo:hi]
        )
        for k in keys:
            out[k][p] = fig[k]
    return out


def summary_figures(
    robot: Robot, torque_Nm: np.ndarray, qd_rad_s: np.ndarray, dt_s: float, bounds: np.ndarray
) -> tuple[list[dict], dict]:
    """summary.json's `electrical` records of one cycle sampled at `dt_s` [s], (T, 6) arrays: one per segment
    (samples bounds[j]:bounds[j+1]) and the totals (with the bus layout and energy_Wh)."""
    drives = drive_parameters(robot)
    power = axis_power_W(drives, torque_Nm, qd_rad_s)
    record = lambda fig: {k: (v.tolist() if np.ndim(v) else float(v)) for k, v in fig.items()}  # noqa: E731
    segments = [
        record(energy_figures(drives, {k: v[lo:hi] for k, v in power.items()}, dt_s))
        for lo, hi in zip(bounds[:-1], bounds[1:], strict=False)
    ]
    totals = record(energy_figures(drives, power, dt_s))
    totals.update(
        energy_Wh=totals["energy_Ws"] / WS_PER_WH,
        dc_bus="shared" if drives.shared_bus else "per_axis",
    )
    return segments, totals
