"""The GA on its own (no kinematics): operators, bounds, determinism, checkpointing."""

import itertools
import json

import numpy as np
import pytest

from gaik_sim.fileio import dumps_json
from gaik_sim.search.ga import (
    CROSSOVERS,
    MUTATIONS,
    REINSERTIONS,
    GASettings,
    GeneticAlgorithm,
)


def sphere(x):
    return np.sum((x - 0.3) ** 2, axis=1)


def run(ga, n, f=sphere):
    while ga.generation < n:
        x = ga.ask()
        ga.tell(f(x))
    return ga


def test_paper_sizes():
    ga = GeneticAlgorithm(np.zeros(60), np.ones(60))
    assert ga.population_size == 240
    assert ga.ask().shape == (240, 60)
    ga.tell(sphere(ga.ask()))
    children = ga.ask()
    assert children.shape == (168, 60)  # 70 % of 240
    ga.tell(sphere(children))
    assert ga.population.shape == (240, 60) and ga.generation == 1 and ga.evaluations == 408


@pytest.mark.parametrize("crossover", CROSSOVERS)
@pytest.mark.parametrize("mutation", MUTATIONS)
def test_operators_converge_and_stay_in_bounds(crossover, mutation):
    lo, hi = -np.ones(8), np.ones(8) * 2
    ga = GeneticAlgorithm(lo, hi, GASettings(crossover=crossover, mutation=mutation), seed=1)
    x0 = ga.ask()
    f0 = sphere(x0).min()
    ga.tell(sphere(x0))
    for _ in range(150):
        x = ga.ask()
        assert np.all(x >= lo) and np.all(x <= hi)
        ga.tell(sphere(x))
    assert ga.best_fitness < 0.05 * f0
    np.testing.assert_allclose(sphere(ga.best_x[None])[0], ga.best_fitness)


def test_elitist_best_never_lost_and_random_reinsertion_runs():
    ga = GeneticAlgorithm(np.zeros(5), np.ones(5), seed=2)
    best = []
    for _ in range(30):
        x = ga.ask()
        ga.tell(sphere(x))
        best.append(ga.fitness.min())
    assert all(b2 <= b1 for b1, b2 in itertools.pairwise(best))
    ga2 = run(
        GeneticAlgorithm(np.zeros(5), np.ones(5), GASettings(reinsertion="random"), seed=2), 30
    )
    assert ga2.generation == 30
    assert REINSERTIONS == ("elitist", "random")


def test_sus_prefers_fitter_individuals():
    ga = GeneticAlgorithm(np.zeros(3), np.ones(3), seed=3)
    x = ga.ask()
    ga.tell(np.arange(x.shape[0], dtype=float))  # individual 0 best
    counts = np.bincount(
        np.concatenate([ga._select() for _ in range(200)]), minlength=ga.population_size
    )
    assert counts[:6].sum() > 3 * counts[-6:].sum()


def test_nan_fitness_is_ignored():
    ga = GeneticAlgorithm(np.zeros(4), np.ones(4), seed=4)
    x = ga.ask()
    f = sphere(x)
    f[::2] = np.nan
    ga.tell(f)
    assert np.isfinite(ga.best_fitness) and ga.best_fitness == np.nanmin(f)


def test_same_seed_same_result_and_checkpoint_resume_is_bit_identical():
    a = run(GeneticAlgorithm(np.zeros(6), np.ones(6), seed=7), 40)
    b = GeneticAlgorithm(np.zeros(6), np.ones(6), seed=7)
    run(b, 15)
    state = json.loads(dumps_json(b.state_dict()))  # through JSON, as a checkpoint file
    c = GeneticAlgorithm(np.zeros(6), np.ones(6), seed=999)
    c.load_state_dict(state)
    run(c, 40)
    np.testing.assert_array_equal(a.population, c.population)
    assert a.best_fitness == c.best_fitness and a.evaluations == c.evaluations


def test_bad_settings_and_state_rejected():
    with pytest.raises(ValueError, match="crossover"):
        GASettings(crossover="nope")
    with pytest.raises(ValueError, match="mutation_rate"):
        GASettings(mutation_rate=1.5)
    ga = run(GeneticAlgorithm(np.zeros(6), np.ones(6), seed=7), 2)
    state = ga.state_dict()
    other = GeneticAlgorithm(np.zeros(7), np.ones(7))
    with pytest.raises(ValueError):
        other.load_state_dict(state)


def test_working_bytes_bounds_the_measured_peak_of_a_generation():
    import tracemalloc

    for n_genes in (60, 240):
        ga = GeneticAlgorithm(np.zeros(n_genes), np.ones(n_genes), seed=0)
        tracemalloc.start()
        run(ga, 3)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        held = ga.population.nbytes
        assert held < peak <= GeneticAlgorithm.working_bytes(n_genes) < 3 * peak


@pytest.mark.parametrize("uniform", [False, True])
@pytest.mark.parametrize("per_gene", [False, True])
def test_compiled_operators_equal_the_numpy_formulas_bit_for_bit(uniform, per_gene):
    """search.ga_kernels against the elementwise numpy the GA used before them."""
    from gaik_sim.search.ga_kernels import blend_children, mutate

    rng = np.random.default_rng(5)
    n_pairs, g = 84, 60
    parents = rng.uniform(-3, 3, (2 * n_pairs, g))
    a, b = parents[0::2], parents[1::2]
    cross = rng.random(n_pairs) < 0.7
    alpha1 = rng.uniform(-0.25, 1.25, (n_pairs, g if per_gene else 1))
    alpha2 = rng.uniform(-0.25, 1.25, alpha1.shape)
    if uniform:
        take = alpha1 < 0.5
        c1, c2 = np.where(take, a, b), np.where(take, b, a)
    else:
        c1, c2 = a + alpha1 * (b - a), b + alpha2 * (a - b)
    want = np.concatenate([np.where(cross[:, None], c1, a), np.where(cross[:, None], c2, b)])
    # the rows are picked by index from a population (here reversed)
    population, picked = parents[::-1].copy(), np.arange(2 * n_pairs)[::-1].copy()
    got = blend_children(population, picked, cross, alpha1, alpha2, uniform, np.empty_like(parents))
    assert np.array_equal(got, want)
    lower, upper = np.full(g, -2.5), np.full(g, 2.0)
    mask = rng.random(want.shape) < 0.1
    rows, cols = np.nonzero(mask)
    step = rng.normal(0, 1, rows.size) * 0.1
    domain = np.broadcast_to(upper - lower, want.shape)
    want[rows, cols] += step * domain[rows, cols]
    assert np.array_equal(
        mutate(got, mask, step, upper - lower, lower, upper), np.clip(want, lower, upper)
    )
