"""The paper's real-coded genetic algorithm, with an ask/tell interface; it knows only bounds and fitness.

One generation (the paper's section 3, in the Sheffield GA toolbox's terms it follows):
  1. linear ranking of the population (minimisation; NaN/inf fitness ranks last),
  2. stochastic universal sampling (SUS) of `selection_fraction` (70 %) of the population as parents,
  3. crossover of consecutive parent pairs with probability `crossover_rate` (0.7),
  4. mutation of each child gene with probability `mutation_rate` (0.1), clipped into the bounds,
  5. new population = the children + `population - children` individuals of the old population kept
     unchanged (reinsertion; "elitist" keeps the best ones, so the best never gets lost).
The paper does not name its crossover, mutation or reinsertion operators; they are settings here
(`GASettings`), defaults chosen by scripts/10_bench_optimizer.py. A generation runs in compiled code
(`search.ga_kernels`) on numpy's PCG64 stream drawn there (`search.pcg64`): the same draws, in the same
order, as the numpy Generator calls of the former numpy implementation, so a seed gives the same run bit
for bit (only the gaussian mutation's normal steps are still drawn by numpy). Usage:

    ga = GeneticAlgorithm(lower, upper, GASettings(), seed=0)
    while ga.generation < n:
        x = ga.ask()
        ga.tell(problem.evaluate(x))
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from inspect import getattr_static

import numpy as np

from ..kinematics.compiled import ThreadChoice
from .checkpoint import count, restore_rng, vector
from .ga_batch import run_generations
from .ga_kernels import (
    CROSSOVER_CODES,
    clean_fitness,
    mutate,
    offspring,
    reinsert,
    select_parents,
    stable_order,
)
from .pcg64 import state_from, state_into

__all__ = ["GASearch", "CROSSOVERS", "MUTATIONS", "REINSERTIONS", "GASettings", "GeneticAlgorithm"]

CROSSOVERS = ("intermediate", "line", "uniform")
MUTATIONS = ("bga", "gaussian")
REINSERTIONS = ("elitist", "random")


@dataclass(frozen=True)
class GASettings:
    """GA settings; the first five are the paper's, the rest fill in what it leaves open.

    population_size: individuals, None = 4 x genes (the paper's 240 for 10 points x 6 joints).
    crossover: "intermediate" (extended intermediate recombination, one factor per gene drawn from
        [-d, 1 + d]), "line" (one factor per pair), "uniform" (each gene from either parent).
    crossover_extension: d above.
    mutation: "bga" (breeder-GA mutation: step = mutation_range x domain x sum_k a_k 2^-k, k < 16,
        a_k = 1 with probability 1/16, random sign) or "gaussian" (sigma = mutation_range x domain).
    reinsertion: "elitist" (keep the best old individuals) or "random" (keep old ones drawn uniformly).
    selection_pressure: linear ranking pressure in [1, 2] (2: best gets twice the average share).
    """

    population_size: int | None = None
    selection_fraction: float = 0.7
    crossover_rate: float = 0.7
    mutation_rate: float = 0.1
    crossover: str = "intermediate"
    crossover_extension: float = 0.25
    mutation: str = "bga"
    mutation_range: float = 0.1
    reinsertion: str = "elitist"
    selection_pressure: float = 2.0

    def __post_init__(self):
        checks = (
            (
                self.crossover in CROSSOVERS,
                f"crossover={self.crossover!r}, expected one of {', '.join(CROSSOVERS)}",
            ),
            (
                self.mutation in MUTATIONS,
                f"mutation={self.mutation!r}, expected one of {', '.join(MUTATIONS)}",
            ),
            (
                self.reinsertion in REINSERTIONS,
                f"reinsertion={self.reinsertion!r}, expected one of {', '.join(REINSERTIONS)}",
            ),
            (
                0 < self.selection_fraction <= 1,
                f"selection_fraction={self.selection_fraction}, expected in (0, 1]",
            ),
            (
                0 <= self.crossover_rate <= 1,
                f"crossover_rate={self.crossover_rate}, expected in [0, 1]",
            ),
            (
                0 <= self.mutation_rate <= 1,
                f"mutation_rate={self.mutation_rate}, expected in [0, 1]",
            ),
            (
                1 <= self.selection_pressure <= 2,
                f"selection_pressure={self.selection_pressure}, expected in [1, 2]",
            ),
            (
                self.population_size is None or self.population_size >= 4,
                f"population_size={self.population_size}, expected >= 4",
            ),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(message)

    def as_dict(self) -> dict:
        return asdict(self)


class GeneticAlgorithm:
    """Minimising real-coded GA over the box [lower, upper]; state is plain arrays (see `state_dict`)."""

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        settings: GASettings = GASettings(),
        seed: int = 0,
    ):
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        if (
            self.lower.ndim != 1
            or self.lower.shape != self.upper.shape
            or not np.all(self.lower < self.upper)
        ):
            raise ValueError(
                f"lower.shape={self.lower.shape}, upper.shape={self.upper.shape}: "
                "expected equal 1-D shapes, lower < upper"
            )
        self.settings = settings
        self.n_genes = self.lower.size
        self.population_size = settings.population_size or 4 * self.n_genes
        n_sel = round(settings.selection_fraction * self.population_size)
        self.n_children = max(2, n_sel - n_sel % 2)
        # numpy's Generator draws the initial population and gaussian steps and holds checkpoints;
        # between those the stream (search.pcg64) is the state: `_stream` is authoritative.
        self._rng = np.random.default_rng(seed)
        self._stream = state_from(self._rng.bit_generator)
        self.population: np.ndarray | None = None
        self.fitness: np.ndarray | None = None
        self.generation = 0
        self.evaluations = 0
        self.best_x: np.ndarray | None = None
        self.best_fitness = np.inf
        self._pending: np.ndarray | None = None
        p = settings.selection_pressure
        n = self.population_size
        # Linear ranking: position 0 = worst; sums to n.
        self._rank_fitness = 2.0 - p + 2.0 * (p - 1.0) * np.arange(n) / (n - 1)
        self._cum = np.cumsum(self._rank_fitness)
        d = settings.crossover_extension
        low, high = -d, 1 + d  # Generator.uniform(-d, 1 + d) draws low + (high - low) u
        self._rates = np.array(
            [
                settings.crossover_rate,
                low,
                high - low,
                settings.mutation_rate,
                settings.mutation_range,
            ]
        )
        self._scale = self.upper - self.lower
        self._bga = settings.mutation == "bga"
        self._code = CROSSOVER_CODES[settings.crossover] + 4 * self._bga
        self._elitist = settings.reinsertion == "elitist"
        self._work = None
        self._order: np.ndarray | None = None  # stable_order(fitness)

    @property
    def rng(self) -> np.random.Generator:
        """A numpy Generator at the GA's position in its random stream (a copy: drawing from it does not
        move the GA)."""
        rng = np.random.default_rng()
        state_into(rng.bit_generator, self._stream)
        return rng

    def _numpy_rng(self) -> np.random.Generator:
        state_into(self._rng.bit_generator, self._stream)
        return self._rng

    @staticmethod
    def working_bytes(n_genes: int, settings: GASettings = GASettings()) -> int:
        """Estimated peak memory [bytes] of a generation: the population and about six arrays of its size
        (parents, children, random draws; measured with tracemalloc, tests/test_ga.py), 8 of them in all."""
        return 8 * (settings.population_size or 4 * n_genes) * n_genes * 8

    # -- ask / tell -------------------------------------------------------------------------------
    def ask(self) -> np.ndarray:
        """Candidates to evaluate, shape (k, genes): the initial population first, then each generation's children."""
        if self._pending is None:
            self._pending = self._initial() if self.population is None else self._children()
        return self._pending

    def tell(self, fitness: np.ndarray) -> None:
        """Fitness (k,) of the last `ask()` (lower is better; NaN = failed evaluation)."""
        if self._pending is None:
            raise RuntimeError("tell() without ask()")
        x = self._pending
        f = np.asarray(fitness, dtype=float).reshape(-1)
        if f.shape != (x.shape[0],):
            raise ValueError(f"fitness.shape={f.shape}, expected ({x.shape[0]},)")
        self._pending = None
        self.evaluations += x.shape[0]
        if self.population is None:
            self.fitness, i, self._order = clean_fitness(f)
            self.population = x
            f = self.fitness
        else:
            population, fitness = np.empty_like(self.population), np.empty_like(self.fitness)
            i, self._order = reinsert(
                self.population,
                self.fitness,
                self._order,
                x,
                f,
                self._stream,
                self._elitist,
                population,
                fitness,
            )
            self.population, self.fitness = population, fitness
            self.generation += 1
            f = fitness[fitness.size - x.shape[0] :]
        if f[i] < self.best_fitness:
            self.best_fitness, self.best_x = float(f[i]), x[i].copy()

    def discard(self) -> None:
        """Forget the candidates of the last `ask()` (an interrupted generation); they are never told."""
        self._pending = None

    # -- operators --------------------------------------------------------------------------------
    def _initial(self) -> np.ndarray:
        rng = self._numpy_rng()
        x = rng.uniform(self.lower, self.upper, size=(self.population_size, self.n_genes))
        self._stream = state_from(rng.bit_generator)
        return x

    def _select(self) -> np.ndarray:
        """Stochastic universal sampling on linear-rank fitness: indices of `n_children` parents, shuffled."""
        return select_parents(self.fitness, self._order, self._cum, self.n_children, self._stream)

    def _children(self) -> np.ndarray:
        shape = (self.n_children, self.n_genes)
        if self._work is None:
            self._work = np.empty(self.n_children * self.n_genes)  # the draws, kept
        children, mask = np.empty(shape), np.empty(shape, dtype=bool)
        lower, upper, scale = self.lower, self.upper, self._scale
        n = offspring(
            self.population,
            self.fitness,
            self._order,
            self._cum,
            self._stream,
            self._rates,
            scale,
            lower,
            upper,
            self._code,
            self._work,
            children,
            mask,
        )
        if not self._bga:  # numpy's normal (ziggurat) draws
            rng = self._numpy_rng()
            step = rng.normal(0.0, 1.0, n)
            self._stream = state_from(rng.bit_generator)
            mutate(children, mask, step * self.settings.mutation_range, scale, lower, upper)
        return children

    # -- checkpoint -------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue bit-for-bit: arrays as lists, the RNG's state."""
        if self._pending is not None:
            raise RuntimeError("state_dict() between ask() and tell()")
        return {
            "generation": self.generation,
            "evaluations": self.evaluations,
            "population": None if self.population is None else self.population.tolist(),
            "fitness": None
            if self.fitness is None
            else [float(v) if np.isfinite(v) else None for v in self.fitness],
            "best_x": None if self.best_x is None else self.best_x.tolist(),
            "best_fitness": float(self.best_fitness) if np.isfinite(self.best_fitness) else None,
            "rng": self._numpy_rng().bit_generator.state,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore `state_dict()` output; ValueError/KeyError/TypeError/OverflowError on a malformed one
        (shapes, non-finite or out-of-bounds genes, a best above the population's, counts that do not add up)."""
        n, g = self.population_size, self.n_genes
        pop = vector(state["population"], (n, g), "population", self.lower, self.upper)
        fit = state["fitness"]
        if (pop is None) != (fit is None):
            raise ValueError("fitness does not match population")
        if fit is not None:
            if not isinstance(fit, list) or len(fit) != n:
                raise ValueError(
                    f"fitness has {len(fit) if isinstance(fit, list) else 'no'} entries, expected {n}"
                )
            # None stands for inf (a failed evaluation); every other entry must be finite
            told_inf = np.array([v is None for v in fit])
            fit = vector([0.0 if v is None else v for v in fit], (n,), "fitness")
            fit[told_inf] = np.inf
        best_x = vector(state["best_x"], (g,), "best_x", self.lower, self.upper)
        best = state["best_fitness"]
        best = np.inf if best is None else float(best)
        if (best_x is None) != (best == np.inf) or np.isnan(best) or best == -np.inf:
            raise ValueError(f"best_fitness = {best} does not fit best_x")
        if fit is not None and best > fit.min():
            raise ValueError(f"best_fitness = {best} is above the population's best {fit.min()}")
        generation, evaluations = count(state, "generation"), count(state, "evaluations")
        told = 0 if pop is None else n + generation * self.n_children
        if evaluations != told or (pop is None and generation):
            raise ValueError(
                f"generation {generation} and evaluations {evaluations} do not add up (expected {told})"
            )
        rng = restore_rng(state["rng"])
        self.population, self.fitness, self.best_x, self.best_fitness = pop, fit, best_x, best
        self.generation, self.evaluations = generation, evaluations
        self._rng, self._stream = rng, state_from(rng.bit_generator)
        self._order = None if fit is None else stable_order(fit)
        self._pending = None


BATCH_S = 0.02  # [s] a batch of generations: progress, checkpoints and Ctrl-C stay prompt
BATCH_MIN = 8  # the fewest generations a batch runs: its copies of the state and its start are paid once a call


def _serial(*args):
    run_generations(*args, False)


def _threads(*args):
    run_generations(*args[:-1], True)  # the last: ThreadChoice's number of threads


class GASearch:
    """The paper's GA on a problem, behind the driver's interface (`step`, `best_x`, `state_dict`, ...)."""

    @staticmethod
    def working_bytes(n_points: int, settings: GASettings = GASettings()) -> int:
        """Estimated peak memory [bytes] of a generation on a cycle of `n_points` (6 genes a point)."""
        return GeneticAlgorithm.working_bytes(6 * n_points, settings)

    def __init__(self, problem, settings: GASettings, seed: int):
        self.problem = problem
        self.ga = GeneticAlgorithm(problem.lower, problem.upper, settings, seed)
        # the problem's own class must declare it: wrappers that pass every attribute on to the problem
        # they wrap (an objective in the loop, an executor) evaluate otherwise
        declared = getattr_static(problem, "compiled", None) is not None
        self._compiled = problem.compiled if declared else None
        # generations a batch, serial and threaded, sized to take about BATCH_S
        self._batch = [BATCH_MIN, BATCH_MIN]
        self._threads = ThreadChoice()
        # the children the first thread evaluates; the second draws too (search.ga_batch)
        self._split = np.array([self.ga.n_children * 3 // 4])

    def step(self, limit: int = 1) -> None:
        """At least one generation and at most `limit`: with breeder-GA mutation on a compiled objective
        (`compiled`, declared by the problem's class), a batch of as many as take about BATCH_S (`search.ga_batch`; at
        least BATCH_MIN, or all of `limit`), else one; the same results either way."""
        ga = self.ga
        if ga.population is None:
            ga.tell(self.problem.evaluate(ga.ask()))
        compiled = self._compiled
        mode = self._threads.upcoming(BATCH_MIN * ga.n_children)
        batch = self._batch[mode]
        k = limit if limit < batch + BATCH_MIN else batch  # no short batch left over
        if compiled is None or not ga._bga or k < 2:
            ga.tell(self.problem.evaluate(ga.ask()))
            return
        population, fitness, order, s = (
            ga.population.copy(),
            ga.fitness.copy(),
            ga._order.copy(),
            ga._stream.copy(),
        )
        best = np.array([ga.best_fitness])
        best_x = np.zeros(ga.n_genes) if ga.best_x is None else ga.best_x.copy()
        args = (population, fitness, order, ga._cum, s, ga._rates, ga._scale, ga.lower, ga.upper)
        args += (ga._code, ga._elitist, ga.n_children, k, *compiled, best, best_x, self._split)
        t0 = time.perf_counter()
        self._threads.run(_serial, _threads, k * ga.n_children, *args)
        spent = max(time.perf_counter() - t0, 1e-6)
        self._batch[mode] = max(BATCH_MIN, int(k * BATCH_S / spent))
        improved = best[0] < ga.best_fitness
        # one statement: a second Ctrl-C cannot leave the state half updated
        (
            ga.population,
            ga.fitness,
            ga._order,
            ga._stream,
            ga.generation,
            ga.evaluations,
            ga.best_fitness,
            ga.best_x,
        ) = (
            population,
            fitness,
            order,
            s,
            ga.generation + k,
            ga.evaluations + k * ga.n_children,
            float(best[0]) if improved else ga.best_fitness,
            best_x if improved else ga.best_x,
        )

    generation = property(lambda self: self.ga.generation)
    evaluations = property(lambda self: self.ga.evaluations)
    best_x = property(lambda self: self.ga.best_x)
    best_fitness = property(lambda self: self.ga.best_fitness)

    def discard_step(self) -> None:
        """Forget a generation interrupted between ask and tell."""
        self.ga.discard()

    def state_dict(self) -> dict:
        return self.ga.state_dict()

    def load_state_dict(self, state: dict) -> None:
        """Restore a state; its fitness values must be those of its genes (re-evaluated; for a slow
        in-the-loop model, `problems.in_loop`, only the best, one simulation, not the whole population)."""
        self.ga.load_state_dict(state)
        ga = self.ga
        if ga.best_x is not None:
            true = float(self.problem.evaluate(ga.best_x[None])[0])
            if not abs(ga.best_fitness - true) <= 1e-9 * abs(true):
                raise ValueError(
                    f"best_fitness = {ga.best_fitness}, but best_x's fitness is {true:.9g}"
                )
        if ga.population is not None and not getattr(self.problem, "slow", False):
            true = self.problem.evaluate(ga.population)
            true = np.where(np.isfinite(true), true, np.inf)
            if not np.allclose(ga.fitness, true, rtol=1e-9, atol=0.0):
                raise ValueError("the population's fitness values are not those of its genes")
