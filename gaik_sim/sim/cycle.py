"""Simulation in the loop: a cycle's ruckig motion through the MuJoCo model of the arm.

The reference is ruckig's jerk-limited motion (`motion.plan_cycle`) or, with motion="topp", the
torque-limited time-optimal motion along the same straight joint-space lines (`topp.plan_topp`).
Two views of the same motion:
- inverse dynamics along the exact reference (`mj_inverse`): the motor torque the motion needs;
  the balancing spring is a passive joint force, so it is never part of a motor torque;
- forward simulation: the model's servo actuators (PD, `mjcf`) plus a feed-forward motor fed with
  the inverse-dynamics torque track the reference under the joints' torque limits. The controller
  lives in the model, so the whole run is one open-loop control sequence for `mujoco.rollout`
  (a C loop; several MjData in threads for batches). The feed-forward is the inverse dynamics on a
  FEEDFORWARD_INTERVAL_S grid, interpolated linearly to every physics step; the PD absorbs the rest.
  A topp reference gets its feed-forward at every physics step instead: its acceleration jumps between
  pieces, and the 10 ms interpolation smears each jump (paper-combined: 10 mrad tracking error, 19 % of
  steps at a torque limit; at every 1 ms step 0.4 mrad and 5 %).

The trace's simulated acceleration is the finite difference of the simulated velocity over one step.

Energy bookkeeping from motor torque tau and joint velocity omega, per joint and per segment:
drawn = integral of max(tau * omega, 0) dt (no recovery), net = integral of tau * omega dt.

`summary.json` (written by `simulate-cycle`, the `summary` dict of `simulate_cycle`):
    format            "gaik-sim/simulation@1"
    robot, joint_names, solution (set by the CLI, path or null)
    model             {data_file, data_sha256, mjcf_sha256, balancing, balancing_joint,
                       balancing_stiffness_Nm_per_rad, torque_limit_Nm[6], rated_torque_Nm[6]}
    settings          {timestep_s, sample_rate_hz, integrator, servo_bandwidth_hz, servo_damping_ratio,
                       feedforward_interval_s, motion "ruckig" | "topp"}
    versions          {gaik_sim, mujoco, ruckig, numpy, scipy (the topp planner's LP), python}
    segments[N]       {label "P1->P2", start_s, end_s,
                       analytic {T_p2p_s, A_rad, E_Ws},
                       ruckig {duration_s, ratio_to_T_p2p} (always planned, also beside a topp run),
                       topp (topp runs) {duration_s, ratio_to_T_p2p, ratio_to_ruckig,
                           phases [{start_s, end_s (cycle time), limit "torque" | "velocity", joint, sign +1 | -1
                           (the limit's positive or negative bound), ratio (peak |value| / limit)}]},
                       simulated / inverse_dynamics {energy_drawn_Ws, energy_net_Ws, energy_drawn_joint_Ws[6],
                           energy_net_joint_Ws[6], peak_torque_joint_Nm[6], peak_torque_ratio_joint[6],
                           torque_margin_joint_Nm[6], peak_power_W (all joints), peak_power_joint_W[6]},
                       simulated also {tracking_error_max_joint_rad[6], saturated_fraction_joint[6]}}
    points[N]         {label "P1", target_m[3], analytic_tool_m[3], simulated_tool_m[3], arrival_s,
                       D_analytic_m, D_simulated_m, simulated_minus_analytic_m}
                      (P1's simulated position is taken at the end of the cycle, on the return)
    totals            {analytic {T_s, A_rad, E_Ws, E_Wh, D_tr_m}, ruckig {duration_s, ratio_to_T},
                       topp (topp runs) {duration_s, ratio_to_T, ratio_to_ruckig, grid_intervals},
                       simulated and inverse_dynamics {the per-segment keys, summed (energies) or
                           maximised (peaks) over segments, plus energy_drawn_Wh, peak_torque_ratio},
                       simulated also {D_tr_m, tracking_error_max_rad, tracking_error_max_joint_rad[6],
                           saturated_fraction (steps with any joint at its limit), saturated_fraction_joint[6],
                           tool_error_max_m (simulated vs analytic tool point, max over points)},
                       electrical {energy_Ws (at the meter), copper_loss_Ws, gear_loss_Ws, drive_loss_Ws, dumped_Ws
                           (braking resistor), standby_Ws, mechanical_net_Ws, duration_s, mean_power_W, per axis
                           energy_joint_Ws[6] (drawn from the DC bus), returned_joint_Ws[6], copper_loss_joint_Ws[6],
                           gear_loss_joint_Ws[6], drive_loss_joint_Ws[6]; plus energy_Wh, dc_bus}}
                      (segments[j].electrical: the same keys over the segment; from the forward simulation,
                       gaik_sim.criteria.electrical)
All figures are in SI units named in the keys; ratios are torque / torque limit.
"""

from __future__ import annotations

import hashlib
import platform
from dataclasses import dataclass

import mujoco
import numpy as np
import ruckig
import scipy
from mujoco import rollout

from .. import __version__
from ..criteria.paper import WS_PER_WH, evaluate_cycle
from ..criteria.electrical import summary_figures as electrical_figures
from ..errors import GaikError, InputError
from ..kinematics.forward import LINK_FRAME_NAMES, tool_points
from ..model.mjcf import SERVO_BANDWIDTH_HZ, SERVO_DAMPING_RATIO, compile_robot, data_fingerprint, robot_mjcf
from ..motion.jerk_limited import CycleMotion, PathMotion, plan_cycle, segment_label
from ..model.robot import Robot
from ..motion.torque_limited import plan_topp
from .trace import CycleTrace

__all__ = [
    "SimulationError",
    "SimulationResult",
    "BatchSimulator",  # noqa: F822 (gaik_sim.sim.batch, through __getattr__)
    "ReferenceSamples",  # noqa: F822
    "simulate_cycle",
    "SUMMARY_FORMAT",
    "FEEDFORWARD_INTERVAL_S",
    "MAX_TIMESTEP_S",
    "MOTIONS",
]

SUMMARY_FORMAT = "gaik-sim/simulation@1"
MOTIONS = ("ruckig", "topp")
FEEDFORWARD_INTERVAL_S = 0.01
# Explicit (Euler) servo damping is stable for timestep * max eigenvalue(M^-1 Kv) < 2. Along the paper
# cycles that eigenvalue reaches 417 1/s (the coupled theta-psi inertia is smaller than its diagonal),
# so 4.8 ms is the edge: at 5 ms axis 3 rings against its torque limit. 2 ms keeps a factor 2.4 and
# agrees with 1 ms within 0.12 % of energy drawn (scripts/20_bench_simulation.py).
MAX_TIMESTEP_S = 0.002
_STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS  # time, qpos, qvel
_DIVERGED_RAD = 1e3
_JUMP_RAD = 0.1  # per step; the fastest joint moves 3.3 rad/s * 2 ms = 0.007 rad


class SimulationError(GaikError):
    """The simulation went unstable (NaN, MuJoCo warning) or cannot be set up; names the segment."""


class _Plant:
    """The compiled arm at one timestep [s], with inverse dynamics and open-loop rollouts (the building
    block of `simulate_cycle` and `BatchSimulator`; scripts and tests that study torques use it too)."""

    def __init__(self, robot: Robot, timestep_s: float, balancing: bool, threads: int = 1):
        if not (np.isfinite(timestep_s) and 0 < timestep_s <= MAX_TIMESTEP_S):
            raise InputError(f"timestep {timestep_s:g} s is outside (0, {MAX_TIMESTEP_S:g}] s: the "
                             f"{SERVO_BANDWIDTH_HZ:g} Hz servo rings at coarser steps")
        self.robot = robot
        self.xml = robot_mjcf(robot)
        self.model = compile_robot(robot, self.xml)
        self.model.opt.timestep = timestep_s
        self.balancing = balancing
        if not balancing:
            self.model.jnt_stiffness[robot.joint_names.index(robot.balancing_joint)] = 0.0
        self.dt = timestep_s
        self.datas = [mujoco.MjData(self.model) for _ in range(max(1, threads))]
        self.limit_Nm = self.model.jnt_actfrcrange[:, 1].copy()
        n = len(robot.joints)
        self.kv_over_kp = self.model.actuator_biasprm[n:, 2] / self.model.actuator_biasprm[n:, 1]
        self.nstate = mujoco.mj_stateSize(self.model, _STATE_SPEC)

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Motor torques [N*m], (T, 6), that realise (q, qd, qdd) exactly (mj_inverse, springs passive)."""
        m, d = self.model, self.datas[0]
        out = np.empty_like(q)
        for k in range(q.shape[0]):
            d.qpos[:] = q[k]
            d.qvel[:] = qd[k]
            d.qacc[:] = qdd[k]
            mujoco.mj_inverse(m, d)
            out[k] = d.qfrc_inverse
        return out

    def n_steps(self, duration_s: float) -> int:
        """Physics steps covering [0, duration]: step k starts at k * dt, the last one at or after the end."""
        return int(np.ceil(duration_s / self.dt - 1e-9)) + 1

    def controls(self, motion: CycleMotion, nstep: int, interval_s: float = FEEDFORWARD_INTERVAL_S):
        """Open-loop controls (nstep, 12) = [feed-forward torque (6), servo setpoint (6)] and the reference;
        the feed-forward on a grid of `interval_s` [s], interpolated linearly to the steps.

        Returns ctrl, (q, qd, qdd) on the step grid, and (t, tau) of the feed-forward grid."""
        t_step = np.arange(nstep) * self.dt
        q, qd, qdd, _ = motion.sample(t_step)
        t_ff, qf, qdf, tau_ff = self.reference_dynamics(motion, t_step[-1], interval_s)
        ctrl = np.empty((nstep, 12))
        # Linear interpolation on the uniform feed-forward grid (t_ff[-1] >= t_step[-1]).
        x = t_step / interval_s
        k = np.minimum(x.astype(int), len(t_ff) - 2) if len(t_ff) > 1 else np.zeros(nstep, dtype=int)
        w = (x - k)[:, None] if len(t_ff) > 1 else np.zeros((nstep, 1))
        ctrl[:, :6] = tau_ff[k] * (1 - w) + tau_ff[np.minimum(k + 1, len(t_ff) - 1)] * w
        ctrl[:, 6:] = q + self.kv_over_kp * qd
        return ctrl, (q, qd, qdd), (t_ff, qf, qdf, tau_ff)

    def reference_dynamics(self, motion: CycleMotion, until_s: float, interval_s: float = FEEDFORWARD_INTERVAL_S):
        """Inverse dynamics along the reference on a grid of `interval_s` [s] covering [0, until_s]:
        times [s], q [rad], qd [rad/s], motor torque [N*m]."""
        t_ff = np.arange(int(np.ceil(until_s / interval_s - 1e-9)) + 1) * interval_s
        qf, qdf, qddf, _ = motion.sample(t_ff)
        return t_ff, qf, qdf, self.inverse_dynamics(qf, qdf, qddf)

    def initial_state(self, q0: np.ndarray) -> np.ndarray:
        d = self.datas[0]
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = q0
        state = np.empty(self.nstate)
        mujoco.mj_getState(self.model, d, state, _STATE_SPEC)
        return state

    def run(self, initial: np.ndarray, ctrl: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """Roll out (P, nstep, 12) controls from (P, nstate) states: states after each step, sensors at
        the start of each step, and the number of MuJoCo warnings raised."""
        for d in self.datas:
            mujoco.mj_resetData(self.model, d)
        # Zero warm-start for every rollout: results do not depend on which thread ran what before.
        state, sensordata = rollout.rollout(self.model, self.datas, initial, ctrl,
                                            control_spec=mujoco.mjtState.mjSTATE_CTRL,
                                            initial_warmstart=np.zeros((1, self.model.nv)))
        return state, sensordata, int(sum(d.warning.number.sum() for d in self.datas))

    def fingerprint(self) -> dict:
        return {
            "data_file": self.robot.source.name,
            "data_sha256": data_fingerprint(self.robot),
            "mjcf_sha256": hashlib.sha256(self.xml.encode()).hexdigest(),
            "balancing": self.balancing,
            "balancing_joint": self.robot.balancing_joint,
            "balancing_stiffness_Nm_per_rad": self.robot.balancing_stiffness_Nm_per_rad if self.balancing else 0.0,
            "torque_limit_Nm": self.limit_Nm.tolist(),
            "rated_torque_Nm": self.robot.rated_torque_Nm.tolist(),
        }


def _grid_weights(t_s: np.ndarray, end_s: float, interval_s: float = FEEDFORWARD_INTERVAL_S) -> np.ndarray:
    """Left-Riemann weights [s] of a uniform grid of `interval_s` [s], clipped to the motion's end."""
    return np.diff(np.minimum(np.append(t_s, t_s[-1] + interval_s), end_s))


def _split_state(initial: np.ndarray, states: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """qpos and qvel at the start of every step and qvel after the last one, from a rollout's states."""
    qpos = np.concatenate([initial[None, 1:7], states[:-1, 1:7]])
    qvel_all = np.concatenate([initial[None, 7:13], states[:, 7:13]])
    return qpos, qvel_all[:-1], qvel_all


def _energy(torque: np.ndarray, qd: np.ndarray, dt: np.ndarray | float, seg: np.ndarray, n_seg: int,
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


def _totals(per_segment: list[dict], limit: np.ndarray) -> dict:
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


def _bad_steps(states: np.ndarray, sensors: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
    """(nstep,) bool: a non-finite control, state or sensor, a diverging state or a one-step jump."""
    bad = ~(np.isfinite(states).all(axis=-1) & np.isfinite(sensors).all(axis=-1) & np.isfinite(ctrl).all(axis=-1))
    bad |= np.abs(states[:, 1:7]).max(axis=-1) > _DIVERGED_RAD
    bad[1:] |= np.abs(np.diff(states[:, 1:7], axis=0)).max(axis=-1) > _JUMP_RAD
    return bad


def _check_finite(plant: _Plant, motion: CycleMotion, states: np.ndarray, sensors: np.ndarray, ctrl: np.ndarray,
                  warnings: int) -> None:
    """Raise SimulationError naming the segment of the first bad step: a non-finite control, state or
    sensor, a diverging state, or a jump (MuJoCo resets the state when it warns of an unstable
    acceleration). MuJoCo does not record when a warning happened: one without a bad step names the cycle."""
    bad = _bad_steps(states, sensors, ctrl)
    if not (bad.any() or warnings):
        return
    what = f"{warnings} MuJoCo warning(s)" if warnings else "NaN or diverging state"
    if not bad.any():
        raise SimulationError(f"cycle: simulation unstable ({what}); try a smaller --timestep")
    t = int(np.argmax(bad)) * plant.dt
    j = int(motion.segment_of(np.array([t]))[0])
    raise SimulationError(f"segment {segment_label(j, motion.n_segments)}: simulation unstable ({what}) "
                          f"at t = {t:.3f} s; try a smaller --timestep")


@dataclass(frozen=True)
class SimulationResult:
    """One simulated cycle: the sampled trace and the JSON-ready summary (structure in the module docstring)."""

    trace: CycleTrace
    summary: dict


def simulate_cycle(robot: Robot, joints_rad: np.ndarray, points_m: np.ndarray, *, timestep_s: float = 0.001,
                   sample_rate_hz: float = 100.0, balancing: bool = True, motion: str = "ruckig") -> SimulationResult:
    """Simulate one closed cycle through `joints_rad` [rad], (N, 6), aimed at `points_m` [m], (N, 3).

    timestep_s: physics step [s]; sample_rate_hz: trace sample rate [Hz] (its interval must be a
    multiple of the timestep); balancing: keep the axis-2 balancing spring; motion: the reference the
    servo follows, "ruckig" (jerk-limited) or "topp" (torque-limited time-optimal, `topp`).
    Raises MotionError (ruckig or topp) or SimulationError (unstable, warnings), both naming the segment."""
    if motion not in MOTIONS:
        raise InputError(f"motion={motion!r}, expected one of {', '.join(MOTIONS)}")
    motion_type = motion
    q_cycle = np.asarray(joints_rad, dtype=float)
    points = np.asarray(points_m, dtype=float)
    crit = evaluate_cycle(robot, q_cycle, points)
    if not (np.isfinite(sample_rate_hz) and sample_rate_hz > 0):
        raise InputError(f"sample_rate_hz={sample_rate_hz}, expected a positive number")
    stride_f = 1.0 / (sample_rate_hz * timestep_s)
    stride = int(round(stride_f))
    if stride < 1 or abs(stride_f - stride) > 1e-6 * stride_f:
        raise InputError(f"sample interval 1/{sample_rate_hz:g} Hz is not a multiple of the timestep {timestep_s:g} s")
    plant = _Plant(robot, timestep_s, balancing)
    ruckig_motion = plan_cycle(robot, q_cycle)
    motion = ruckig_motion if motion_type == "ruckig" else plan_topp(plant, q_cycle)
    n, dt = motion.n_segments, plant.dt
    # Whole sample intervals, so that the trace's last sample is at rest after the motion's end.
    nstep = (int(np.ceil(motion.duration_s / (stride * dt) - 1e-9))) * stride + 1
    ff_interval = FEEDFORWARD_INTERVAL_S if motion_type == "ruckig" else dt
    ctrl, (q_ref, qd_ref, qdd_ref), (t_ff, q_ff, qd_ff, tau_ff) = plant.controls(motion, nstep, ff_interval)
    initial = plant.initial_state(q_cycle[0])
    states, sensors, warnings = plant.run(initial[None], ctrl[None])
    states, sensors = states[0], sensors[0]
    _check_finite(plant, motion, states, sensors, ctrl, warnings)

    qpos, qvel, qvel_all = _split_state(initial, states)
    torque = sensors[:, :6]
    t_step = np.arange(nstep) * dt
    seg_step = motion.segment_of(t_step)
    limit = plant.limit_Nm
    sim_seg = _energy(torque, qvel, dt, seg_step, n, limit)
    saturated = np.abs(torque) >= limit * (1 - 1e-9)
    tracking = np.abs(qpos - q_ref)
    bounds = np.searchsorted(seg_step, np.arange(n + 1))
    for j, s in enumerate(sim_seg):
        lo, hi = bounds[j], bounds[j + 1]
        s["tracking_error_max_joint_rad"] = tracking[lo:hi].max(axis=0).tolist() if hi > lo else [0.0] * 6
        s["saturated_fraction_joint"] = saturated[lo:hi].mean(axis=0).tolist() if hi > lo else [0.0] * 6
    id_seg = _energy(tau_ff, qd_ff, _grid_weights(t_ff, motion.duration_s, ff_interval), motion.segment_of(t_ff), n, limit)
    elec_seg, elec_tot = electrical_figures(robot, torque, qvel, dt, bounds)

    # Trace at the sample rate.
    idx = np.arange(0, nstep, stride)
    t_s = t_step[idx]
    if stride * dt == ff_interval and np.allclose(t_ff[: len(idx)], t_s):
        tau_id = tau_ff[: len(idx)]
    elif ff_interval == dt:
        tau_id = tau_ff[idx]
    else:
        tau_id = plant.inverse_dynamics(q_ref[idx], qd_ref[idx], qdd_ref[idx])
    qdd_sim = np.diff(qvel_all, axis=0) / dt
    body = sensors[:, 6:].reshape(nstep, 7, 7)
    arrival = motion.start_s
    trace = CycleTrace(
        joint_names=robot.joint_names,
        body_names=LINK_FRAME_NAMES,
        sample_dt_s=stride * dt,
        time_s=t_s,
        segment=seg_step[idx],
        segment_start_s=motion.start_s,
        segment_end_s=motion.end_s,
        arrival_s=arrival,
        q_ref_rad=q_ref[idx],
        qd_ref_rad_s=qd_ref[idx],
        qdd_ref_rad_s2=qdd_ref[idx],
        q_rad=qpos[idx],
        qd_rad_s=qvel[idx],
        qdd_rad_s2=qdd_sim[idx],
        torque_Nm=torque[idx],
        torque_id_Nm=tau_id,
        torque_limit_Nm=limit.copy(),
        saturated=saturated[idx],
        body_pos_m=body[idx, :, :3],
        body_quat_wxyz=body[idx, :, 3:],
        tool_pos_m=body[idx, 6, :3],
        points_m=points.copy(),
    )
    trace.validate()

    # Tool at each operating point: P_{j+1} at the end of segment j (P1 at the end of the cycle).
    k_arrive = np.minimum(np.ceil(np.roll(motion.end_s, 1) / dt - 1e-9).astype(int), nstep - 1)
    k_arrive[0] = nstep - 1
    tool_sim = body[k_arrive, 6, :3]
    tool_fk = tool_points(robot, q_cycle)
    D_sim = np.linalg.norm(tool_sim - points, axis=1)
    sim_err = np.linalg.norm(tool_sim - tool_fk, axis=1)

    segments = []
    for j in range(n):
        T_p2p = float(crit.T_seg_s[j])
        segments.append({
            "label": segment_label(j, n),
            "start_s": float(motion.start_s[j]),
            "end_s": float(motion.end_s[j]),
            "analytic": {"T_p2p_s": T_p2p, "A_rad": float(crit.A_seg_rad[j]), "E_Ws": float(crit.E_seg_Ws[j])},
            "ruckig": {"duration_s": float(ruckig_motion.duration_seg_s[j]),
                       "ratio_to_T_p2p": float(ruckig_motion.duration_seg_s[j] / T_p2p) if T_p2p > 0 else None},
            "simulated": sim_seg[j],
            "inverse_dynamics": id_seg[j],
            "electrical": elec_seg[j],
        })
    pts = [{
        "label": f"P{j + 1}",
        "target_m": points[j].tolist(),
        "analytic_tool_m": tool_fk[j].tolist(),
        "simulated_tool_m": tool_sim[j].tolist(),
        "arrival_s": float(arrival[j]),
        "D_analytic_m": float(crit.D_m[j]),
        "D_simulated_m": float(D_sim[j]),
        "simulated_minus_analytic_m": float(sim_err[j]),
    } for j in range(n)]
    sim_tot = _totals(sim_seg, limit)
    sim_tot.update({
        "D_tr_m": float(D_sim.sum()),
        "tracking_error_max_rad": float(tracking.max()),
        "tracking_error_max_joint_rad": tracking.max(axis=0).tolist(),
        "saturated_fraction": float(saturated.any(axis=1).mean()),
        "saturated_fraction_joint": saturated.mean(axis=0).tolist(),
        "tool_error_max_m": float(sim_err.max()),
    })
    T_total = float(crit.T_s)
    summary = {
        "format": SUMMARY_FORMAT,
        "robot": robot.name,
        "joint_names": list(robot.joint_names),
        "solution": None,
        "model": plant.fingerprint(),
        "settings": {
            "timestep_s": dt,
            "sample_rate_hz": float(sample_rate_hz),
            "integrator": mujoco.mjtIntegrator(plant.model.opt.integrator).name,
            "servo_bandwidth_hz": SERVO_BANDWIDTH_HZ,
            "servo_damping_ratio": SERVO_DAMPING_RATIO,
            "feedforward_interval_s": ff_interval,
            "motion": motion_type,
        },
        "versions": _versions(),
        "segments": segments,
        "points": pts,
        "totals": {
            "analytic": {"T_s": T_total, "A_rad": float(crit.A_rad), "E_Ws": float(crit.E_Ws),
                         "E_Wh": float(crit.E_Ws / WS_PER_WH), "D_tr_m": float(crit.D_tr_m)},
            "ruckig": {"duration_s": ruckig_motion.duration_s,
                       "ratio_to_T": ruckig_motion.duration_s / T_total if T_total > 0 else None},
            "simulated": sim_tot,
            "inverse_dynamics": _totals(id_seg, limit),
            "electrical": elec_tot,
        },
    }
    if motion_type == "topp":
        _add_topp(summary, motion, ruckig_motion, crit)
    return SimulationResult(trace=trace, summary=summary)


def _add_topp(summary: dict, motion: PathMotion, ruckig_motion: CycleMotion, crit) -> None:
    """summary's `topp` blocks: per segment the torque-limited duration beside ruckig's and eq. (5)'s,
    and its phases (which limit of which joint sets the speed, cycle times [s])."""
    def ratio(x: float, y: float) -> float | None:
        return float(x / y) if y > 0 else None

    for j, seg in enumerate(summary["segments"]):
        d = float(motion.duration_seg_s[j])
        seg["topp"] = {"duration_s": d, "ratio_to_T_p2p": ratio(d, float(crit.T_seg_s[j])),
                       "ratio_to_ruckig": ratio(d, float(ruckig_motion.duration_seg_s[j])),
                       "phases": [{"start_s": p.start_s, "end_s": p.end_s, "limit": p.limit, "joint": p.joint,
                                   "sign": p.sign, "ratio": p.ratio} for p in motion.phases if p.segment == j]}
    summary["totals"]["topp"] = {"duration_s": motion.duration_s, "ratio_to_T": ratio(motion.duration_s, float(crit.T_s)),
                                 "ratio_to_ruckig": ratio(motion.duration_s, ruckig_motion.duration_s),
                                 "grid_intervals": int(motion.sdd_1_s2.shape[1])}


def _versions() -> dict:
    return {"gaik_sim": __version__, "mujoco": mujoco.__version__, "ruckig": getattr(ruckig, "__version__", "unknown"),
            "numpy": np.__version__, "scipy": scipy.__version__, "python": platform.python_version()}


def __getattr__(name: str):
    # BatchSimulator and ReferenceSamples live in gaik_sim.sim.batch (which imports this module's plant)
    if name in ("BatchSimulator", "ReferenceSamples"):
        from . import batch

        return getattr(batch, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
