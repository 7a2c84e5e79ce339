"""Objectives in the loop: a cycle's energy or time from its motion or simulation instead of eq. (4) / (5).

A LoopProblem wraps a PaperProblem or ExactProblem of its objective (every other attribute is the wrapped
problem's) and replaces one criterion by a measured figure (`measure`, per cycle, memoised):
  energy: "simulated"  energy drawn by the motors [W*s] (`sim.batch.BatchSimulator.evaluate`),
          "electrical" energy at the meter [W*s] (`electrical` on `BatchSimulator.reference_samples`);
          with uncertainty sets, the mean over one simulator per parameter set (`model.parameters.parameter_sets`);
  time:   "ruckig"     cycle time of the jerk-limited motions [s] (`motion.jerk_limited.plan_cycles`, no dynamics),
          "topp"       cycle time of the torque-limited time-optimal motions [s] (`motion.torque_limited.plan_topp`).
Fitness: paper, FF_<objective> of eqs. (10)-(13) with the figure in place of E or T (`criteria.paper.objective_value`);
exact, the figure where the positioning constraint holds, NaN elsewhere. A cycle whose motion, plan or
simulation fails (in any parameter set) scores NaN. Search methods that need per-segment costs (the exact
search's DP and SLP) keep eq. (4) / (5) as their surrogate and accept a cycle only on this fitness.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ..criteria.electrical import candidate_figures
from ..criteria.energy import DEFAULT_ENERGY_INTERVAL_S
from ..criteria.paper import objective_value
from ..errors import MotionError
from ..kinematics.compiled import cycle_criteria
from ..motion.jerk_limited import plan_cycles
from .analytic import CRITERION_KEYS

__all__ = [
    "ENERGY_MODELS",
    "MAX_UNCERTAINTY_SETS",
    "TIME_MODELS",
    "ElectricalEnergyProblem",
    "LoopProblem",
    "RuckigTimeProblem",
    "SimulatedEnergyProblem",
    "ToppTimeProblem",
    "loop_problem",
]

MAX_UNCERTAINTY_SETS = (
    64  # each set holds a compiled model and costs one batch evaluation per population
)
MEMO_SIZE = 4096  # cycles; the exact search re-evaluates its incumbent, the GA its elite


class LoopProblem:
    """Base of the in-the-loop objectives: memo, feasibility and the fitness assembly around `measure`.

    Subclasses set `objective` (whose criterion they replace), `model` (its name), `figure` (the key of
    `measure`'s output the fitness uses) and implement `measure(q (M, N, 6) [rad]) -> {key: (M,)}`.
    `slow`: re-evaluating a whole resumed population would cost minutes (the driver checks only the best).
    """

    objective: str
    model: str
    figure: str
    slow = True

    def __init__(self, base):
        if base.objective != self.objective:
            raise ValueError(
                f"the {self.model} model needs objective {self.objective!r}, found {base.objective!r}"
            )
        self.base = base
        self._memo: dict[bytes, tuple[float, ...]] = {}
        self._keys: tuple[str, ...] | None = None

    def __getattr__(self, name):
        if name == "base":  # not yet set (copy / unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.base, name)

    def measure(self, q_rad: np.ndarray) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def figures(self, population: np.ndarray) -> dict[str, np.ndarray]:
        """`measure`'s figures (P,) of a population (P, N*6), NaN where it fails; memoised per cycle."""
        x = np.ascontiguousarray(population, dtype=float).reshape(-1, self.base.n_points * 6)
        keys = [row.tobytes() for row in x]
        todo = [i for i, k in enumerate(keys) if k not in self._memo]
        if todo:
            out = self.measure(x[todo].reshape(len(todo), self.base.n_points, 6))
            self._keys = tuple(out)
            for n, i in enumerate(todo):
                if len(self._memo) >= MEMO_SIZE:
                    self._memo.pop(next(iter(self._memo)))
                self._memo[keys[i]] = tuple(float(out[k][n]) for k in self._keys)
        if self._keys is None:  # an empty population before any measurement
            return {}
        vals = np.array([self._memo[k] for k in keys], dtype=float).reshape(
            len(keys), len(self._keys)
        )
        return {k: vals[:, i] for i, k in enumerate(self._keys)}

    def evaluate(self, population: np.ndarray) -> np.ndarray:
        """Fitness (P,) with the measured figure; NaN where it fails (and, exact, where a point is beyond its limit)."""
        base = self.base
        x = np.asarray(population, dtype=float).reshape(-1, base.n_points * 6)
        crit = cycle_criteria(base._constants, x.reshape(-1, base.n_points, 6), base.points_m)
        fitness = np.full(x.shape[0], np.nan)
        rows = (
            np.flatnonzero(base.feasible(crit))
            if base.formulation == "exact"
            else np.arange(x.shape[0])
        )
        if rows.size:
            value = self.figures(x[rows])[self.figure]
            if base.formulation == "exact":
                fitness[rows] = value
            else:
                totals = {k: v[rows] for k, v in crit.totals().items()}
                totals[CRITERION_KEYS[self.objective]] = value
                fitness[rows] = objective_value(
                    SimpleNamespace(**totals), self.objective, base.weights
                )
        return fitness

    def record(self, x: np.ndarray) -> dict[str, float]:
        """The figures of one individual (N*6,) for the solution's optimizer record, keys `<model>_<figure>`."""
        return {
            f"{self.model}_{k}": float(v[0]) for k, v in self.figures(np.asarray(x)[None]).items()
        }


class _SimulatorEnergy(LoopProblem):
    """An energy measured by one BatchSimulator per parameter set (default: the nominal robot), averaged
    over the sets; `peak_torque_ratio` (where measured) is the largest over the sets."""

    objective = "energy"

    def __init__(self, base, simulators=None):
        super().__init__(base)
        if simulators is None:
            from ..sim.batch import BatchSimulator

            simulators = [BatchSimulator(base.robot)]
        self.simulators = list(simulators)
        if not self.simulators:
            raise ValueError("at least one simulator is needed")

    def per_set(self, simulator, q_rad: np.ndarray) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def measure(self, q_rad: np.ndarray) -> dict[str, np.ndarray]:
        runs = [self.per_set(sim, q_rad) for sim in self.simulators]
        return {
            k: (np.max if k == "peak_torque_ratio" else np.mean)([r[k] for r in runs], axis=0)
            for k in runs[0]
        }


class SimulatedEnergyProblem(_SimulatorEnergy):
    """E = energy drawn by the motors [W*s] (ruckig motion, inverse dynamics of the MuJoCo model, positive
    motor power only: `BatchSimulator.evaluate`)."""

    model = "simulated"
    figure = "energy_drawn_Ws"

    def per_set(self, simulator, q_rad):
        out = simulator.evaluate(q_rad)
        return {
            "energy_drawn_Ws": out["energy_drawn_Ws"],
            "peak_torque_ratio": out["peak_torque_ratio"],
        }


class ElectricalEnergyProblem(_SimulatorEnergy):
    """E = energy at the meter [W*s] (`criteria.electrical.candidate_figures` of the inverse-dynamics torques and
    velocities along the ruckig reference, `BatchSimulator.reference_samples`, with the cabinet's standby)."""

    model = "electrical"
    figure = "energy_Ws"
    KEYS = ("energy_Ws", "copper_loss_Ws", "dumped_Ws", "standby_Ws")

    def per_set(self, simulator, q_rad):
        out = {k: np.full(q_rad.shape[0], np.nan) for k in self.KEYS}
        for lo in range(0, q_rad.shape[0], simulator.INVERSE_CHUNK):
            ref = simulator.reference_samples(q_rad[lo : lo + simulator.INVERSE_CHUNK])
            for k, v in candidate_figures(simulator.robot, ref, self.KEYS).items():
                out[k][lo : lo + v.shape[0]] = v
        return out


class RuckigTimeProblem(LoopProblem):
    """T = cycle time of ruckig's jerk-limited motions [s] (`motion.jerk_limited.plan_cycles`;
    kinematic limits only)."""

    objective = "time"
    model = "ruckig"
    figure = "duration_s"
    slow = False

    def measure(self, q_rad):
        motions = plan_cycles(self.base.robot, q_rad)
        return {"duration_s": np.where(motions.ok, motions.duration_s, np.nan)}


class ToppTimeProblem(LoopProblem):
    """T = cycle time of the torque- and velocity-limited time-optimal motions along the straight
    joint-space segments [s] (`motion.torque_limited.plan_topp` on the MuJoCo model, about 50 ms a cycle); NaN where no
    motion within the torque limits exists."""

    objective = "time"
    model = "topp"
    figure = "duration_s"

    def __init__(self, base, plant=None):
        super().__init__(base)
        if plant is None:
            from ..sim.plant import MAX_TIMESTEP_S, Plant

            plant = Plant(base.robot, MAX_TIMESTEP_S, balancing=True)
        self.plant = plant

    def measure(self, q_rad):
        from ..motion.torque_limited import plan_topp

        out = np.full(q_rad.shape[0], np.nan)
        for m, q in enumerate(q_rad):
            try:
                out[m] = plan_topp(self.plant, q).duration_s
            except MotionError:
                pass
        return {"duration_s": out}


# The registries: each model's problem class by name; "analytic" keeps the paper's criterion (no wrapper).
ENERGY_MODELS = {
    "analytic": None,
    "simulated": SimulatedEnergyProblem,
    "electrical": ElectricalEnergyProblem,
}
TIME_MODELS = {"analytic": None, "ruckig": RuckigTimeProblem, "topp": ToppTimeProblem}


def loop_problem(
    base,
    energy_model: str = "analytic",
    time_model: str = "analytic",
    uncertainty: int = 0,
    seed: int = 0,
    energy_interval_s: float = DEFAULT_ENERGY_INTERVAL_S,
):
    """`base` itself (both models analytic) or wrapped in the LoopProblem of its model; `uncertainty` > 0
    (energy models simulated / electrical): the mean over that many parameter sets drawn with `seed`;
    `energy_interval_s` [s]: those models' inverse-dynamics grid (`sim.batch.BatchSimulator`)."""
    if energy_model not in ENERGY_MODELS or time_model not in TIME_MODELS:
        raise ValueError(
            f"energy_model={energy_model!r}, time_model={time_model!r}: expected one of "
            f"{tuple(ENERGY_MODELS)} and {tuple(TIME_MODELS)}"
        )
    if energy_model != "analytic" and time_model != "analytic":
        raise ValueError(
            "an energy model and a time model cannot both replace a criterion (one objective)"
        )
    if uncertainty and energy_model == "analytic":
        raise ValueError("uncertainty sets need the simulated or electrical energy model")
    if energy_model != "analytic":
        from ..sim.batch import BatchSimulator

        robots = [base.robot]
        if uncertainty:
            from ..model.parameters import parameter_sets

            robots = parameter_sets(base.robot, uncertainty, seed)[1]
        simulators = [BatchSimulator(r, energy_interval_s=energy_interval_s) for r in robots]
        return ENERGY_MODELS[energy_model](base, simulators)
    if time_model != "analytic":
        return TIME_MODELS[time_model](base)
    return base
