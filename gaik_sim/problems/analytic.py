"""Optimisation problems: genes <-> joint cycles and a batch `evaluate(population) -> fitness (P,)`.

A problem knows the robot, the points and the criterion; it knows nothing of the GA. Every problem has
`lower`, `upper` (gene bounds), `evaluate(population (P, genes))` (lower is better, NaN = failed),
`joints(x) -> (N, 6)` [rad] and `criteria(x) -> CycleCriteria` of one individual.
"""

from __future__ import annotations

import numpy as np

from ..criteria.paper import (
    OBJECTIVES,
    CycleCriteria,
    Weights,
    evaluate_cycle,
    objective_value,
)
from ..errors import InputError
from ..kinematics.compiled import (
    PAIRWISE_MAX,
    cycle_criteria,
    cycle_objective,
    objective_weights,
    robot_constants,
)
from ..kinematics.forward import tool_points
from ..kinematics.inverse import nearest_reachable
from ..model.robot import Robot

__all__ = ["CRITERION_KEYS", "ExactProblem", "PaperProblem"]

# The value an exact-formulation objective minimises, by objective (keys of CycleCriteria.totals()).
REACHABLE_TOL_M = 1e-6  # a reachable point is reached (IK converges to 1e-11 m)
MAX_POINT_SLACK_M = 1e-3  # no point further than 1 mm beyond its nearest reachable point
CRITERION_KEYS = {"time": "T_s", "angle": "A_rad", "energy": "E_Ws", "combined": "FF_combined"}


class PaperProblem:
    """The paper's formulation: genes are the N x 6 joint angles [rad], fitness FF_<objective> (eqs. 10-13).

    The weights act on D in the unit `weights.D_unit` and E in `weights.E_unit` (default mm and W*h,
    the only reading under which the paper's weights balance; see criteria.Weights).
    """

    formulation = "paper"

    def __init__(
        self, robot: Robot, points_m: np.ndarray, objective: str, weights: Weights = Weights()
    ):
        if objective not in OBJECTIVES:
            raise ValueError(f"objective={objective!r}, expected one of {', '.join(OBJECTIVES)}")
        self.robot, self.objective, self.weights = robot, objective, weights
        self.points_m = np.ascontiguousarray(points_m, dtype=float)
        self.n_points = self.points_m.shape[0]
        self.lower = np.tile(robot.lower_rad, self.n_points)
        self.upper = np.tile(robot.upper_rad, self.n_points)
        self._constants = robot_constants(robot)
        self._weights = objective_weights(objective, weights)

    def evaluate(self, population: np.ndarray) -> np.ndarray:
        """FF values (P,) of a population (P, N*6): `objective_value` of its criteria, bit for bit."""
        q = np.asarray(population, dtype=float).reshape(-1, self.n_points, 6)
        return cycle_objective(self._constants, q, self.points_m, self._weights)

    @property
    def compiled(self) -> tuple | None:
        """(constants, points, weights) for `kinematics.compiled.objective_rows`, whose values are
        `evaluate`'s bit for bit; None past PAIRWISE_MAX points."""
        if self.n_points > PAIRWISE_MAX:
            return None
        return self._constants, self.points_m, self._weights

    def joints(self, x: np.ndarray) -> np.ndarray:
        """Joint cycle (N, 6) [rad] of one individual."""
        return np.asarray(x, dtype=float).reshape(self.n_points, 6)

    def criteria(self, x: np.ndarray) -> CycleCriteria:
        """Criteria of one individual (numpy reference path)."""
        return evaluate_cycle(self.robot, self.joints(x), self.points_m)


class ExactProblem:
    """Positioning as a constraint, the criterion T [s], A [rad], E [W*s] or FF_combined minimised.

    A reachable point must be reached within REACHABLE_TOL_M; the points out of reach share the slack
    `slack_m` [m] beyond their nearest reachable distance (`kinematics.inverse.nearest_reachable`), at most 1 mm each.
    So D_tr <= sum of nearest distances + slack_m (0.0513 + 0.0009 m for the paper's points).

    Genes are the N x 6 joint angles [rad]; `evaluate` is NaN for a cycle that breaks the constraint.
    FF_combined keeps the paper's weights (D in mm, E in W*h, `Weights`). Segment costs for search
    methods: `segment_weights` (w_T, w_A, w_E) on (T [s], A [rad], E [W*s]) per segment, plus
    `node_cost` per configuration (the weighted D of FF_combined, zero otherwise).
    """

    formulation = "exact"

    def __init__(
        self,
        robot: Robot,
        points_m: np.ndarray,
        objective: str,
        weights: Weights = Weights(),
        slack_m: float = 0.9e-3,
        nearest_seeds: int = 48,
    ):
        if objective not in OBJECTIVES:
            raise ValueError(f"objective={objective!r}, expected one of {', '.join(OBJECTIVES)}")
        if not 0 < slack_m <= 1e-3:
            raise ValueError(f"slack_m={slack_m}, expected in (0, 0.001]")
        self.robot, self.objective, self.weights = robot, objective, weights
        self.points_m = np.ascontiguousarray(points_m, dtype=float)
        self.n_points = self.points_m.shape[0]
        self.slack_m = slack_m
        if not np.all(np.isfinite(self.points_m)):
            raise InputError("points must be finite")
        self.nearest_q_rad, reached, self.d_min_m = nearest_reachable(
            robot, self.points_m, seeds=nearest_seeds, rng=0
        )
        # e.g. a point at 1e300 m: no distance, and inf <= inf would pass
        if not np.all(np.isfinite(self.d_min_m)):
            far = np.flatnonzero(~np.isfinite(self.d_min_m)) + 1
            raise InputError(
                f"points {far.tolist()}: their distance to the workspace is not finite (coordinates too large)"
            )
        self.reachable = self.d_min_m < 1e-9
        self.targets_m = np.where(self.reachable[:, None], self.points_m, reached)
        n_out = int((~self.reachable).sum())
        share = min(MAX_POINT_SLACK_M, slack_m / max(n_out, 1))
        self.limit_m = self.d_min_m + np.where(self.reachable, REACHABLE_TOL_M, share)
        self.lower = np.tile(robot.lower_rad, self.n_points)
        self.upper = np.tile(robot.upper_rad, self.n_points)
        self.criterion_key = CRITERION_KEYS[objective]
        self.segment_weights = {
            "time": (1.0, 0.0, 0.0),
            "angle": (0.0, 1.0, 0.0),
            "energy": (0.0, 0.0, 1.0),
            "combined": (
                weights.combined_T,
                weights.combined_A,
                weights.combined_E * weights.E_scale,
            ),
        }[objective]
        self._constants = robot_constants(robot)

    def distances(self, j: int, q_rad: np.ndarray) -> np.ndarray:
        """Distance [m] (M,) of configurations (M, 6) from point j."""
        return np.linalg.norm(tool_points(self.robot, q_rad) - self.points_m[j], axis=-1)

    def distances_all(self, q_rad: np.ndarray) -> np.ndarray:
        """Distance [m] (N,) of a cycle's configurations (N, 6) from their points."""
        return np.linalg.norm(tool_points(self.robot, q_rad) - self.points_m, axis=-1)

    def within_tolerance(self, j: int, q_rad: np.ndarray) -> np.ndarray:
        """Which configurations (M, 6) keep point j within its limit."""
        return self.distances(j, q_rad) <= self.limit_m[j]

    def node_cost(self, j: int, q_rad: np.ndarray) -> np.ndarray:
        """Per-configuration part of the objective (M,): weighted D for FF_combined, else 0."""
        if self.objective != "combined":
            return np.zeros(q_rad.shape[0])
        return self.distances(j, q_rad) * self.weights.D_scale

    def evaluate(self, population: np.ndarray) -> np.ndarray:
        """Criterion values (P,) of a population (P, N*6); NaN where a point is beyond its limit."""
        q = np.asarray(population, dtype=float).reshape(-1, self.n_points, 6)
        crit = cycle_criteria(self._constants, q, self.points_m)
        if self.objective == "combined":
            value = objective_value(crit, "combined", self.weights)
        else:
            value = crit.totals()[self.criterion_key]
        return np.where(self.feasible(crit), value, np.nan)

    def feasible(self, crit: CycleCriteria) -> np.ndarray:
        """Which cycles (P,) of `crit` keep every point within its limit."""
        return np.all(crit.D_m <= self.limit_m + 1e-12, axis=-1)

    joints = PaperProblem.joints
    criteria = PaperProblem.criteria
