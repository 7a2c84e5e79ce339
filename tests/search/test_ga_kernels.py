"""The compiled generation (search.ga_kernels) against the numpy GA it replaced, bit for bit."""

import itertools

import numpy as np
import pytest

from gaik_sim.search.ga import CROSSOVERS, MUTATIONS, REINSERTIONS, GASettings, GeneticAlgorithm
from gaik_sim.search.ga_kernels import stable_order


class NumpyGA:
    """The former numpy implementation of GeneticAlgorithm's generation (commit 8f3a892), the reference."""

    def __init__(self, lower, upper, settings, seed):
        self.lower, self.upper, self.s = (
            np.asarray(lower, float),
            np.asarray(upper, float),
            settings,
        )
        self.n = settings.population_size or 4 * self.lower.size
        n_sel = round(settings.selection_fraction * self.n)
        self.n_children = max(2, n_sel - n_sel % 2)
        self.rng = np.random.default_rng(seed)
        p = settings.selection_pressure
        self.rank = 2.0 - p + 2.0 * (p - 1.0) * np.arange(self.n) / (self.n - 1)
        self.population = self.fitness = None
        self.best_fitness, self.best_x = np.inf, None

    def ask(self):
        if self.population is None:
            return self.rng.uniform(self.lower, self.upper, size=(self.n, self.lower.size))
        s, rng = self.s, self.rng
        order = np.argsort(-self.fitness, kind="stable")
        cum = np.cumsum(self.rank)
        k = self.n_children
        pointers = (rng.random() + np.arange(k)) * (cum[-1] / k)
        picked = order[np.minimum(np.searchsorted(cum, pointers, side="right"), self.n - 1)]
        parents = self.population[picked[rng.permutation(k)]]
        a, b = parents[0::2], parents[1::2]
        n_pairs, g = a.shape
        cross = (rng.random(n_pairs) < s.crossover_rate)[:, None]
        if s.crossover == "uniform":
            take = rng.random((n_pairs, g)) < 0.5
            c1, c2 = np.where(take, a, b), np.where(take, b, a)
        else:
            d = s.crossover_extension
            shape = (n_pairs, g) if s.crossover == "intermediate" else (n_pairs, 1)
            alpha1 = rng.uniform(-d, 1 + d, size=shape)
            alpha2 = rng.uniform(-d, 1 + d, size=shape)
            c1, c2 = a + alpha1 * (b - a), b + alpha2 * (a - b)
        children = np.concatenate([np.where(cross, c1, a), np.where(cross, c2, b)])
        mask = rng.random(children.shape) < s.mutation_rate
        n = int(np.count_nonzero(mask))
        if s.mutation == "bga":
            r = rng.integers(0, 1 << 16, size=(4, n), dtype=np.uint16)
            delta = (r[0] & r[1] & r[2] & r[3]) / 32768.0
            step = np.where(rng.random(n) < 0.5, -1.0, 1.0) * delta
        else:
            step = rng.normal(0.0, 1.0, n)
        scale = (self.upper - self.lower) * np.ones_like(children)
        children[mask] = children[mask] + (step * s.mutation_range) * scale[mask]
        return np.clip(children, self.lower, self.upper)

    def tell(self, x, f):
        f = np.where(np.isfinite(f), f, np.inf)
        i = int(np.argmin(f))
        if f[i] < self.best_fitness:
            self.best_fitness, self.best_x = float(f[i]), x[i].copy()
        if self.population is None:
            self.population, self.fitness = x, f
            return
        keep = self.n - x.shape[0]
        if self.s.reinsertion == "elitist":
            kept = np.argsort(self.fitness, kind="stable")[:keep]
        else:
            kept = self.rng.choice(self.n, size=keep, replace=False)
        self.population = np.concatenate([self.population[kept], x])
        self.fitness = np.concatenate([self.fitness[kept], f])


def rugged(x):
    """A test fitness with ties (rounded), failures (NaN, inf) and values at the bounds."""
    f = np.round(np.sum((x - 0.3) ** 2, axis=1) + 0.1 * np.sin(20 * x[:, 0]), 3)
    f[x[:, 1] > 0.97] = np.nan
    f[x[:, 2] < -0.97] = np.inf
    return f


SETTINGS = list(itertools.product(CROSSOVERS, MUTATIONS, REINSERTIONS))


@pytest.mark.parametrize(("crossover", "mutation", "reinsertion"), SETTINGS)
def test_300_generations_equal_the_numpy_ga_bit_for_bit(crossover, mutation, reinsertion):
    settings = GASettings(
        crossover=crossover, mutation=mutation, reinsertion=reinsertion, population_size=60
    )
    lower, upper = -np.ones(12), np.ones(12)
    seed = 11 + SETTINGS.index((crossover, mutation, reinsertion))
    ga, ref = GeneticAlgorithm(lower, upper, settings, seed), NumpyGA(lower, upper, settings, seed)
    for _ in range(301):  # the initial population, then 300 generations
        x, y = ga.ask(), ref.ask()
        assert np.array_equal(x, y)
        ga.tell(rugged(x))
        ref.tell(y, rugged(y))
    assert ga.generation == 300
    assert np.array_equal(ga.population, ref.population)
    assert np.array_equal(ga.fitness, ref.fitness)
    assert ga.best_fitness == ref.best_fitness and np.array_equal(ga.best_x, ref.best_x)
    assert ga.state_dict()["rng"] == ref.rng.bit_generator.state


@pytest.mark.parametrize("mutation", MUTATIONS)
def test_paper_sizes_equal_the_numpy_ga(mutation):
    """240 x 60 genes, the paper's run, some odd settings: 50 generations."""
    settings = GASettings(mutation=mutation, selection_pressure=1.7, crossover_extension=0.3)
    lower, upper = np.linspace(-3, -0.5, 60), np.linspace(0.5, 5, 60)
    ga, ref = GeneticAlgorithm(lower, upper, settings, 3), NumpyGA(lower, upper, settings, 3)
    for _ in range(51):
        x, y = ga.ask(), ref.ask()
        assert np.array_equal(x, y)
        ga.tell(rugged(x))
        ref.tell(y, rugged(y))
    assert np.array_equal(ga.population, ref.population)


def test_stable_order_is_numpys_stable_argsort():
    rng = np.random.default_rng(0)
    for n in (0, 1, 2, 3, 7, 64, 240, 241, 1000):
        keys = np.round(rng.normal(size=n), 1)
        keys[rng.random(n) < 0.1] = np.inf
        keys[rng.random(n) < 0.1] = -np.inf
        keys[rng.random(n) < 0.1] = -0.0
        for k in (keys, -keys):
            assert np.array_equal(stable_order(k), np.argsort(k, kind="stable"))
