"""The compiled arm in MuJoCo: inverse dynamics, open-loop rollouts and their checks (the building
block of `cycle.simulate_cycle` and `sim.batch.BatchSimulator`)."""

import hashlib

import mujoco
import numpy as np
from mujoco import rollout

from ..criteria.energy import DEFAULT_ENERGY_INTERVAL_S
from ..errors import InputError, SimulationError
from ..model.mjcf import SERVO_BANDWIDTH_HZ, compile_robot, data_fingerprint, robot_mjcf
from ..model.robot import Robot
from ..model.robot_file import robot_file_name
from ..motion.jerk_limited import CycleMotion, segment_label

__all__ = [
    "FEEDFORWARD_INTERVAL_S",
    "MAX_TIMESTEP_S",
    "STATE_SPEC",
    "Plant",
    "bad_steps",
    "check_finite",
    "split_state",
]

FEEDFORWARD_INTERVAL_S = DEFAULT_ENERGY_INTERVAL_S
# Explicit (Euler) servo damping is stable for timestep * max eigenvalue(M^-1 Kv) < 2. Along the paper
# cycles that eigenvalue reaches 417 1/s (the coupled theta-psi inertia is smaller than its diagonal),
# so 4.8 ms is the edge: at 5 ms axis 3 rings against its torque limit. 2 ms keeps a factor 2.4 and
# agrees with 1 ms within 0.12 % of energy drawn (scripts/20_bench_simulation.py).
MAX_TIMESTEP_S = 0.002
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS  # time, qpos, qvel
_DIVERGED_RAD = 1e3
_JUMP_RAD = 0.1  # per step; the fastest joint moves 3.3 rad/s * 2 ms = 0.007 rad


class Plant:
    """The compiled arm at one timestep [s], with inverse dynamics and open-loop rollouts (the building
    block of `simulate_cycle` and `BatchSimulator`; scripts and tests that study torques use it too)."""

    def __init__(self, robot: Robot, timestep_s: float, balancing: bool, threads: int = 1):
        if not (np.isfinite(timestep_s) and 0 < timestep_s <= MAX_TIMESTEP_S):
            raise InputError(
                f"timestep {timestep_s:g} s is outside (0, {MAX_TIMESTEP_S:g}] s: the "
                f"{SERVO_BANDWIDTH_HZ:g} Hz servo rings at coarser steps"
            )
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
        self.nstate = mujoco.mj_stateSize(self.model, STATE_SPEC)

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
        k = (
            np.minimum(x.astype(int), len(t_ff) - 2)
            if len(t_ff) > 1
            else np.zeros(nstep, dtype=int)
        )
        w = (x - k)[:, None] if len(t_ff) > 1 else np.zeros((nstep, 1))
        ctrl[:, :6] = tau_ff[k] * (1 - w) + tau_ff[np.minimum(k + 1, len(t_ff) - 1)] * w
        ctrl[:, 6:] = q + self.kv_over_kp * qd
        return ctrl, (q, qd, qdd), (t_ff, qf, qdf, tau_ff)

    def reference_dynamics(
        self, motion: CycleMotion, until_s: float, interval_s: float = FEEDFORWARD_INTERVAL_S
    ):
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
        mujoco.mj_getState(self.model, d, state, STATE_SPEC)
        return state

    def run(self, initial: np.ndarray, ctrl: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """Roll out (P, nstep, 12) controls from (P, nstate) states: states after each step, sensors at
        the start of each step, and the number of MuJoCo warnings raised."""
        for d in self.datas:
            mujoco.mj_resetData(self.model, d)
        # Zero warm-start for every rollout: results do not depend on which thread ran what before.
        state, sensordata = rollout.rollout(
            self.model,
            self.datas,
            initial,
            ctrl,
            control_spec=mujoco.mjtState.mjSTATE_CTRL,
            initial_warmstart=np.zeros((1, self.model.nv)),
        )
        return state, sensordata, int(sum(d.warning.number.sum() for d in self.datas))

    def fingerprint(self) -> dict:
        return {
            "data_file": self.robot.source.name,
            "robot_file": robot_file_name(self.robot.source),
            "data_sha256": data_fingerprint(self.robot),
            "mjcf_sha256": hashlib.sha256(self.xml.encode()).hexdigest(),
            "balancing": self.balancing,
            "balancing_joint": self.robot.balancing_joint,
            "balancing_stiffness_Nm_per_rad": self.robot.balancing_stiffness_Nm_per_rad
            if self.balancing
            else 0.0,
            "torque_limit_Nm": self.limit_Nm.tolist(),
            "rated_torque_Nm": self.robot.rated_torque_Nm.tolist(),
        }


def split_state(
    initial: np.ndarray, states: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """qpos and qvel at the start of every step and qvel after the last one, from a rollout's states."""
    qpos = np.concatenate([initial[None, 1:7], states[:-1, 1:7]])
    qvel_all = np.concatenate([initial[None, 7:13], states[:, 7:13]])
    return qpos, qvel_all[:-1], qvel_all


def bad_steps(states: np.ndarray, sensors: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
    """(nstep,) bool: a non-finite control, state or sensor, a diverging state or a one-step jump."""
    bad = ~(
        np.isfinite(states).all(axis=-1)
        & np.isfinite(sensors).all(axis=-1)
        & np.isfinite(ctrl).all(axis=-1)
    )
    bad |= np.abs(states[:, 1:7]).max(axis=-1) > _DIVERGED_RAD
    bad[1:] |= np.abs(np.diff(states[:, 1:7], axis=0)).max(axis=-1) > _JUMP_RAD
    return bad


def check_finite(
    plant: Plant,
    motion: CycleMotion,
    states: np.ndarray,
    sensors: np.ndarray,
    ctrl: np.ndarray,
    warnings: int,
) -> None:
    """Raise SimulationError naming the segment of the first bad step: a non-finite control, state or
    sensor, a diverging state, or a jump (MuJoCo resets the state when it warns of an unstable
    acceleration). MuJoCo does not record when a warning happened: one without a bad step names the cycle."""
    bad = bad_steps(states, sensors, ctrl)
    if not (bad.any() or warnings):
        return
    what = f"{warnings} MuJoCo warning(s)" if warnings else "NaN or diverging state"
    if not bad.any():
        raise SimulationError(f"cycle: simulation unstable ({what}); try a smaller --timestep")
    t = int(np.argmax(bad)) * plant.dt
    j = int(motion.segment_of(np.array([t]))[0])
    raise SimulationError(
        f"segment {segment_label(j, motion.n_segments)}: simulation unstable ({what}) "
        f"at t = {t:.3f} s; try a smaller --timestep"
    )
