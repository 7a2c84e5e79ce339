"""The paper's criteria over a closed cycle, vectorised over a population of shape (pop, N, 6).

Segment j runs from point j to point (j + 1) mod N, so the return P_N -> P_1 is segment N-1.
    D_j   = |p_target_j - fk(q_j)|                          [m]      eq. (9), per point
    T_p2p = max_i |dq_i [deg]| / velocity_i [deg/s]          [s]      eq. (5); |.| added, the paper's
                                                                              brackets read as magnitudes
    A_p2p = sum_i |dq_i [rad]|                               [rad]    eq. (7)
    E_p2p = sum_i |dq_i [deg]| * EP_r,i [W*s/deg]            [W*s]    eq. (3)
The weighted objectives (10)-(13) need a unit for D and E that the paper never states; see
`Weights` and tests/test_criteria.py.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..kinematics.forward import tool_points
from ..model.robot import Robot

__all__ = [
    "CycleCriteria",
    "Weights",
    "OBJECTIVES",
    "evaluate_cycle",
    "segment_deltas",
    "objective_value",
    "WS_PER_WH",
    "MM_PER_M",
]

OBJECTIVES = ("time", "angle", "energy", "combined")
WS_PER_WH = 3600.0
MM_PER_M = 1000.0


@dataclass(frozen=True)
class CycleCriteria:
    """Criteria arrays; leading shape is the population shape (e.g. (pop,) or ())."""

    D_m: np.ndarray  # (..., N) positioning error per point
    T_seg_s: np.ndarray  # (..., N) per segment, segment j = P_j -> P_{j+1 mod N}
    A_seg_rad: np.ndarray  # (..., N)
    E_seg_Ws: np.ndarray  # (..., N)

    @property
    def D_tr_m(self) -> np.ndarray:
        return self.D_m.sum(axis=-1)

    @property
    def T_s(self) -> np.ndarray:
        return self.T_seg_s.sum(axis=-1)

    @property
    def A_rad(self) -> np.ndarray:
        return self.A_seg_rad.sum(axis=-1)

    @property
    def E_Ws(self) -> np.ndarray:
        return self.E_seg_Ws.sum(axis=-1)

    def totals(self) -> dict[str, np.ndarray]:
        return {"D_tr_m": self.D_tr_m, "T_s": self.T_s, "A_rad": self.A_rad, "E_Ws": self.E_Ws}

    def as_dict(self) -> dict:
        """One cycle's criteria as plain floats: totals, per point and per segment (segment j = P_j -> P_j+1)."""
        if self.D_m.ndim != 1:
            raise ValueError(f"as_dict() needs a single cycle, D_m.shape={self.D_m.shape}")
        out = {k: float(v) for k, v in self.totals().items()}
        out["E_Wh"] = out["E_Ws"] / WS_PER_WH
        out["D_m"] = self.D_m.tolist()
        out["T_seg_s"] = self.T_seg_s.tolist()
        out["A_seg_rad"] = self.A_seg_rad.tolist()
        out["E_seg_Ws"] = self.E_seg_Ws.tolist()
        return out


@dataclass(frozen=True)
class Weights:
    """Weights of eqs. (10)-(13) and the units they act on.

    The paper prints beta = 20, gamma = 15, delta = 20 and FF_combined = D + 5E + 10T + 5A, with no
    unit for D or E. With D in metres and E in W*s the positioning term vanishes and the optimum
    is to hardly move (tests/test_criteria.py); with D in millimetres and E in W*h
    (eq. (4) gives 9.2 W*h for Table 7, the paper prints 8.6 "Ws") the weights balance as the
    paper describes: one second of cycle time is worth 20 mm of positioning error.
    """

    beta: float = 20.0  # FF_time:  D + beta * T
    gamma: float = 15.0  # FF_angle: D + gamma * A
    delta: float = 20.0  # FF_energy: D + delta * E
    combined_E: float = 5.0
    combined_T: float = 10.0
    combined_A: float = 5.0
    D_unit: str = "mm"  # "m" or "mm"
    E_unit: str = "Wh"  # "Ws" or "Wh"

    def __post_init__(self):
        if self.D_unit not in ("m", "mm"):
            raise ValueError(f"D_unit={self.D_unit!r}, expected 'm' or 'mm'")
        if self.E_unit not in ("Ws", "Wh"):
            raise ValueError(f"E_unit={self.E_unit!r}, expected 'Ws' or 'Wh'")

    @property
    def D_scale(self) -> float:
        """Factor from metres to the unit D is weighted in."""
        return MM_PER_M if self.D_unit == "mm" else 1.0

    @property
    def E_scale(self) -> float:
        """Factor from W*s to the unit E is weighted in."""
        return 1.0 / WS_PER_WH if self.E_unit == "Wh" else 1.0

    def as_dict(self) -> dict:
        return asdict(self)


def segment_deltas(q_rad: np.ndarray) -> np.ndarray:
    """Joint changes [rad] of the closed cycle, shape (..., N, 6): row j is q_{j+1 mod N} - q_j."""
    q = np.asarray(q_rad, dtype=float)
    return np.roll(q, -1, axis=-2) - q


def evaluate_cycle(robot: Robot, q_rad: np.ndarray, points_m: np.ndarray) -> CycleCriteria:
    """All criteria of cycles `q_rad` [rad], shape (..., N, 6), against targets `points_m` [m], (N, 3)."""
    q = np.asarray(q_rad, dtype=float)
    points = np.asarray(points_m, dtype=float)
    if (
        q.ndim < 2
        or q.shape[-1] != 6
        or q.shape[-2] != points.shape[0]
        or points.shape[-1:] != (3,)
    ):
        raise ValueError(
            f"q_rad.shape={q.shape} and points_m.shape={points.shape}, expected (..., N, 6) and (N, 3)"
        )
    D = np.linalg.norm(tool_points(robot, q) - points, axis=-1)
    dq_deg = np.degrees(np.abs(segment_deltas(q)))
    return CycleCriteria(
        D_m=D,
        T_seg_s=(dq_deg / robot.velocity_deg_s).max(axis=-1),
        A_seg_rad=np.radians(dq_deg).sum(axis=-1),
        E_seg_Ws=(dq_deg * robot.energy_Ws_per_deg).sum(axis=-1),
    )


def objective_value(
    crit: CycleCriteria, objective: str, weights: Weights = Weights()
) -> np.ndarray:
    """FF_time, FF_angle, FF_energy or FF_combined (eqs. 10-13) in the units `weights` names."""
    D = crit.D_tr_m * weights.D_scale
    E = crit.E_Ws * weights.E_scale
    if objective == "time":
        return D + weights.beta * crit.T_s
    if objective == "angle":
        return D + weights.gamma * crit.A_rad
    if objective == "energy":
        return D + weights.delta * E
    if objective == "combined":
        return (
            D
            + weights.combined_E * E
            + weights.combined_T * crit.T_s
            + weights.combined_A * crit.A_rad
        )
    raise ValueError(f"objective={objective!r}, expected one of {', '.join(OBJECTIVES)}")
