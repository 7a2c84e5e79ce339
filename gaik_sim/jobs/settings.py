"""What an optimisation run is (`RunSettings`) and the problem and search it builds."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..criteria.energy import (
    DEFAULT_ENERGY_INTERVAL_S,
    MAX_ENERGY_INTERVAL_S,
    energy_interval_ok,
)
from ..criteria.paper import OBJECTIVES, Weights
from ..errors import InputError
from ..model.robot import Robot
from ..parallel.executors import ExecutorProblem
from ..problems.analytic import ExactProblem, PaperProblem
from ..problems.in_loop import (
    ENERGY_MODELS,
    MAX_UNCERTAINTY_SETS,
    TIME_MODELS,
    loop_problem,
)
from ..search.exact import CycleSearch, SearchSettings
from ..search.ga import GASearch, GASettings

__all__ = [
    "EXACT_TIME_LIMIT_S",
    "FORMULATIONS",
    "Formulation",
    "MEMORY_BUDGET_BYTES",
    "PAPER_GENERATIONS",
    "RunSettings",
    "build_problem",
    "build_search",
]

PAPER_GENERATIONS = 750_000  # the paper's protocol


EXACT_TIME_LIMIT_S = 300.0


# a search estimated to need more (GeneticAlgorithm / CycleSearch.working_bytes) is refused
MEMORY_BUDGET_BYTES = 2 * 2**30


@dataclass(frozen=True)
class RunSettings:
    """What a run is: objective, formulation, seed, stopping rule and the optimiser's settings.

    generations / time_limit_s: stop at whichever comes first; with neither, the paper formulation runs
    the paper's 750,000 generations and the exact one 300 s. slack_m [m]: exact formulation,
    the positioning slack the points out of reach share (ExactProblem). energy_model / time_model: the
    energy or time of the objective from eq. (4) / (5) ("analytic") or measured in the loop (`problems.in_loop`);
    uncertainty: with a simulated or electrical energy model, the mean over that many parameter sets
    drawn with the run's seed (0: the nominal robot). energy_interval_s [s]: with a simulated or electrical
    energy model, the grid of the inverse dynamics along each motion (`sim.batch.BatchSimulator`; coarser
    is faster, its error in docs/simulation.md).
    """

    objective: str
    formulation: str
    seed: int = 0
    generations: int | None = None
    time_limit_s: float | None = None
    ga: GASettings = field(default_factory=GASettings)
    search: SearchSettings = field(default_factory=SearchSettings)
    weights: Weights = field(default_factory=Weights)
    slack_m: float = 0.9e-3
    energy_model: str = "analytic"
    time_model: str = "analytic"
    uncertainty: int = 0
    energy_interval_s: float = DEFAULT_ENERGY_INTERVAL_S
    checkpoint_interval_s: float = 5.0

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise InputError(
                f"objective {self.objective!r} is unknown, expected one of {', '.join(OBJECTIVES)}"
            )
        if self.formulation not in FORMULATIONS:
            raise InputError(
                f"formulation {self.formulation!r} is unknown, expected one of {', '.join(FORMULATIONS)}"
            )
        if self.energy_model not in ENERGY_MODELS:
            raise InputError(
                f"energy model {self.energy_model!r} is unknown, expected one of {', '.join(ENERGY_MODELS)}"
            )
        if self.energy_model != "analytic" and self.objective != "energy":
            raise InputError(
                f"--energy-model {self.energy_model} needs --objective energy, found {self.objective}"
            )
        if self.time_model not in TIME_MODELS:
            raise InputError(
                f"time model {self.time_model!r} is unknown, expected one of {', '.join(TIME_MODELS)}"
            )
        if self.time_model != "analytic" and self.objective != "time":
            raise InputError(
                f"--time-model {self.time_model} needs --objective time, found {self.objective}"
            )
        u = self.uncertainty
        if (
            isinstance(u, bool)
            or not isinstance(u, (int, np.integer))
            or not 0 <= u <= MAX_UNCERTAINTY_SETS
        ):
            raise InputError(
                f"--uncertainty must be an integer in [0, {MAX_UNCERTAINTY_SETS}], found {u!r}"
            )
        h = self.energy_interval_s
        if not energy_interval_ok(h):
            raise InputError(
                f"--energy-interval-s must be a number in (0, {MAX_ENERGY_INTERVAL_S:g}] s, found {h!r}"
            )
        if h != DEFAULT_ENERGY_INTERVAL_S and self.energy_model == "analytic":
            raise InputError(
                "--energy-interval-s needs --energy-model simulated or electrical (eq. (4) samples nothing)"
            )
        if u and self.energy_model == "analytic":
            raise InputError(
                "--uncertainty needs --energy-model simulated or electrical (eq. (4) has no uncertain parameters)"
            )
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, (int, np.integer))
            or not 0 <= self.seed < 2**63
        ):
            raise InputError(f"seed must be an integer in [0, 2**63), found {self.seed!r}")
        if self.generations is not None and self.generations <= 0:
            raise InputError(f"generations must be positive, found {self.generations}")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise InputError(f"time limit must be positive, found {self.time_limit_s}")

    @property
    def stop_generations(self) -> int | None:
        if self.generations is None and self.time_limit_s is None and self.formulation == "paper":
            return PAPER_GENERATIONS
        return self.generations

    @property
    def stop_time_s(self) -> float | None:
        if self.generations is None and self.time_limit_s is None and self.formulation == "exact":
            return EXACT_TIME_LIMIT_S
        return self.time_limit_s

    def optimizer_settings(self) -> dict:
        """The settings that define the search (stored in best.json and checked on --resume)."""
        out = {"objective": self.objective, "formulation": self.formulation, "seed": self.seed}
        if self.energy_model != "analytic":
            out["energy_model"] = self.energy_model
        if self.time_model != "analytic":
            out["time_model"] = self.time_model
        if self.uncertainty:
            out["uncertainty"] = self.uncertainty
        if self.energy_interval_s != DEFAULT_ENERGY_INTERVAL_S:
            out["energy_interval_s"] = self.energy_interval_s
        if self.formulation == "paper":
            out["ga"] = self.ga.as_dict()
            out["weights"] = self.weights.as_dict()
        else:
            out["search"] = self.search.as_dict()
            out["slack_m"] = self.slack_m
            if self.objective == "combined":
                out["weights"] = self.weights.as_dict()
        return out


@dataclass(frozen=True)
class Formulation:
    """A formulation of the cycle problem and the search that solves it (an entry of FORMULATIONS).

    problem: built as problem(robot, points_m, objective, weights, **options), options being the RunSettings
    fields named in problem_options; search: built as search(problem, settings, seed), settings being the
    RunSettings field named `settings`, with `working_bytes(n_points, settings)`; takes_executor: whether
    its populations can be evaluated on an executor."""

    problem: type
    search: type
    settings: str
    problem_options: tuple[str, ...] = ()
    takes_executor: bool = False


# The registry of formulations and their searches, by name.
FORMULATIONS = {
    "paper": Formulation(PaperProblem, GASearch, "ga", takes_executor=True),
    "exact": Formulation(ExactProblem, CycleSearch, "search", problem_options=("slack_m",)),
}


def build_problem(robot: Robot, points_m: np.ndarray, run: RunSettings):
    """The problem of a run (picklable through `functools.partial`: executors build one per worker)."""
    f = FORMULATIONS[run.formulation]
    options = {name: getattr(run, name) for name in f.problem_options}
    problem = f.problem(robot, points_m, run.objective, run.weights, **options)
    return loop_problem(
        problem, run.energy_model, run.time_model, run.uncertainty, run.seed, run.energy_interval_s
    )


def _check_memory(n_points: int, run: RunSettings) -> None:
    """Refuse a number of points whose search would not fit in MEMORY_BUDGET_BYTES (before building anything:
    the GA's population grows as points^2, the exact DP's table as points x bank^2)."""
    f = FORMULATIONS[run.formulation]

    def need(n: int) -> int:
        return f.search.working_bytes(n, getattr(run, f.settings))

    if need(n_points) > MEMORY_BUDGET_BYTES:
        most = next((n for n in range(n_points, 0, -1) if need(n) <= MEMORY_BUDGET_BYTES), 0)
        raise InputError(
            f"{n_points} points: the {run.formulation} search would need about {need(n_points) / 2**30:.1f} GiB "
            f"(budget {MEMORY_BUDGET_BYTES / 2**30:.0f} GiB); it holds at most {most} points"
        )


def build_search(robot: Robot, points_m: np.ndarray, run: RunSettings, executor=None):
    """(problem, search) for a run. With an executor (paper formulation only: the GA evaluates whole
    populations, the exact search one cycle at a time) the GA's populations are evaluated on it.
    InputError if the search would need more than MEMORY_BUDGET_BYTES for these points."""
    _check_memory(len(points_m), run)
    problem = build_problem(robot, points_m, run)
    f = FORMULATIONS[run.formulation]
    if executor is not None and not f.takes_executor:
        raise InputError(
            "an executor serves the paper formulation's GA populations; the exact search "
            "evaluates one cycle at a time (spread exact runs with --sweep)"
        )
    searched = problem if executor is None else ExecutorProblem(problem, executor)
    return problem, f.search(searched, getattr(run, f.settings), run.seed)
