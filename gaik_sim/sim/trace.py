"""The sampled record of one simulated cycle: what `sim.cycle` produces and `record`/`report` consume.

All arrays share the sample axis T (uniform samples at `sample_dt_s`, first sample at t = 0).
Joint arrays are (T, 6) in chain order; body arrays are (T, B, ...) in `body_names` order
(link1..link6 then tool). Segment j runs P_j -> P_{j+1 mod N}; point j is reached at `arrival_s[j]`
(the cycle starts at rest on P_1, so `arrival_s[0] == 0` and the return to P_1 ends the cycle).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

__all__ = ["CycleTrace"]


@dataclass(frozen=True)
class CycleTrace:
    """One cycle, reference and simulated, sampled uniformly."""

    joint_names: tuple[str, ...]
    body_names: tuple[str, ...]
    sample_dt_s: float
    time_s: np.ndarray  # (T,)
    segment: np.ndarray  # (T,) int, segment index each sample belongs to
    segment_start_s: np.ndarray  # (N,)
    segment_end_s: np.ndarray  # (N,)
    arrival_s: np.ndarray  # (N,) time the tool is due at point j
    q_ref_rad: np.ndarray  # (T, 6) ruckig reference
    qd_ref_rad_s: np.ndarray  # (T, 6)
    qdd_ref_rad_s2: np.ndarray  # (T, 6)
    q_rad: np.ndarray  # (T, 6) simulated (forward dynamics under the controller)
    qd_rad_s: np.ndarray  # (T, 6)
    qdd_rad_s2: np.ndarray  # (T, 6)
    torque_Nm: np.ndarray  # (T, 6) actuator torque applied in the forward simulation
    torque_id_Nm: np.ndarray  # (T, 6) inverse-dynamics torque along the exact reference
    torque_limit_Nm: np.ndarray  # (6,)
    saturated: np.ndarray  # (T, 6) bool, actuator at its torque limit
    body_pos_m: np.ndarray  # (T, B, 3) world position of each body frame
    body_quat_wxyz: np.ndarray  # (T, B, 4) world orientation of each body frame
    tool_pos_m: np.ndarray  # (T, 3) simulated tool point
    points_m: np.ndarray  # (N, 3) operating points

    @property
    def power_W(self) -> np.ndarray:
        """Mechanical power per joint, torque x joint velocity [W], (T, 6)."""
        return self.torque_Nm * self.qd_rad_s

    @property
    def n_samples(self) -> int:
        return self.time_s.shape[0]

    def validate(self) -> None:
        """Raise ValueError if the arrays do not agree in shape."""
        T, J, B, N = (
            self.time_s.shape[0],
            len(self.joint_names),
            len(self.body_names),
            self.points_m.shape[0],
        )
        want = {
            "segment": (T,),
            "segment_start_s": (N,),
            "segment_end_s": (N,),
            "arrival_s": (N,),
            "torque_limit_Nm": (J,),
            "body_pos_m": (T, B, 3),
            "body_quat_wxyz": (T, B, 4),
            "tool_pos_m": (T, 3),
            "points_m": (N, 3),
        }
        for f in fields(self):
            if (
                f.name.startswith(("q", "torque_"))
                and f.name != "torque_limit_Nm"
                or f.name == "saturated"
            ):
                want[f.name] = (T, J)
        for name, shape in want.items():
            got = np.shape(getattr(self, name))
            if got != shape:
                raise ValueError(f"CycleTrace.{name}.shape={got}, expected {shape}")
