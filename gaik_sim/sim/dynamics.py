"""Batched inverse dynamics of the arm: Pinocchio's RNEA on the generated MJCF, equal to MuJoCo's mj_inverse.

MuJoCo stays the physics of every forward run and the reference (`simulate_cycle`'s inverse dynamics,
the tests); this is the batch path of `sim.batch.BatchSimulator`, where one Python call per `mj_inverse`
cost more than the dynamics. `InverseDynamics.torque` evaluates any number of states in one C++ call
(`pinocchio.rneaInParallel`, OpenMP threads, the GIL held only around it):

    motor torque [N*m] = RNEA(q, qd, qdd) + damping * qd + stiffness * (q - springref)

RNEA on the bodies and armature that `pinocchio.buildModelFromMJCF` reads from the MJCF; joint damping
and the balancing spring are MuJoCo's passive joint forces (read from the compiled MjModel, so a model
with the spring removed carries over), which a motor torque never includes. The constructor compares
the result with `mj_inverse` on random states and refuses a model on which they disagree (an MJCF
feature the parser does not read), so the two engines cannot drift apart silently. Joint-limit forces
are not modelled: states must lie within the joint ranges, as every planned motion does.
"""

from __future__ import annotations

import os
import tempfile

import mujoco
import numpy as np
import pinocchio

from ..errors import DynamicsError

__all__ = ["AGREEMENT_REL", "DynamicsError", "InverseDynamics"]

AGREEMENT_REL = 1e-9  # largest |tau - mj_inverse| / max |mj_inverse| the constructor accepts
_CHECK_STATES = 32


class InverseDynamics:
    """Motor torques of many states at once. model: the compiled MjModel of `xml` (its passive joint
    parameters and gravity are used); threads: OpenMP threads of each call."""

    def __init__(self, model: mujoco.MjModel, xml: str, threads: int = 2):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "robot.xml")
            with open(path, "w") as f:
                f.write(xml)
            self.model = pinocchio.buildModelFromMJCF(path)
        names = [model.joint(i).name for i in range(model.njnt)]
        if list(self.model.names)[1:] != names or self.model.nv != model.nv:
            raise DynamicsError(
                f"pinocchio parsed joints {list(self.model.names)[1:]}, MuJoCo has {names}"
            )
        self.model.gravity.linear = model.opt.gravity.copy()
        self.damping = model.dof_damping.copy()
        self.stiffness = model.jnt_stiffness.copy()
        self.springref = model.qpos_spring.copy()
        self.threads = max(1, int(threads))
        self.pool = pinocchio.ModelPool(self.model, self.threads)
        self._check(model)

    def torque(self, q_rad: np.ndarray, qd_rad_s: np.ndarray, qdd_rad_s2: np.ndarray) -> np.ndarray:
        """Motor torques [N*m] realising (q, qd, qdd) exactly, each (..., 6); NaN in, NaN out."""
        q, qd, qdd = (np.ascontiguousarray(x, dtype=float) for x in (q_rad, qd_rad_s, qdd_rad_s2))
        if not (q.shape == qd.shape == qdd.shape and q.shape[-1:] == (self.model.nv,)):
            raise ValueError(
                f"q.shape={q.shape}, qd.shape={qd.shape}, qdd.shape={qdd.shape}, expected equal (..., 6)"
            )
        flat = [x.reshape(-1, self.model.nv) for x in (q, qd, qdd)]
        tau = np.empty_like(flat[0])
        if tau.shape[0]:
            # Transposed views: columns are states, as rneaInParallel takes them (no copy).
            pinocchio.rneaInParallel(
                self.threads, self.pool, flat[0].T, flat[1].T, flat[2].T, tau.T
            )
        tau += self.damping * flat[1]
        for i in np.flatnonzero(self.stiffness):  # the balancing spring: one joint
            tau[:, i] += self.stiffness[i] * (flat[0][:, i] - self.springref[i])
        return tau.reshape(q.shape)

    def _check(self, model: mujoco.MjModel) -> None:
        rng = np.random.default_rng(0)
        lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
        q = rng.uniform(lo, hi, (_CHECK_STATES, model.nv))
        qd, qdd = rng.normal(0.0, 1.0, (2, _CHECK_STATES, model.nv))
        data = mujoco.MjData(model)
        ref = np.empty_like(q)
        for k in range(_CHECK_STATES):
            data.qpos[:], data.qvel[:], data.qacc[:] = q[k], qd[k], qdd[k]
            mujoco.mj_inverse(model, data)
            ref[k] = data.qfrc_inverse
        err = float(np.abs(self.torque(q, qd, qdd) - ref).max() / np.abs(ref).max())
        if not err <= AGREEMENT_REL:
            raise DynamicsError(
                f"pinocchio's inverse dynamics differ from mj_inverse by {err:.1e} (relative), "
                f"more than {AGREEMENT_REL:g}"
            )
