"""Batches of generations (search.ga_batch) against the GA's ask / evaluate / tell, bit for bit."""

import copy
import itertools

import numpy as np
import pytest

from gaik_sim.jobs.settings import RunSettings, build_search
from gaik_sim.search.ga import CROSSOVERS, REINSERTIONS, GASearch, GASettings
from gaik_sim.search.ga_batch import run_generations


def searches(robot, points, **ga):
    """Two equal paper-GA searches after their initial population."""
    run = RunSettings("time", "paper", seed=5, ga=GASettings(**ga))
    problem, a = build_search(robot, points, run)
    a.step()
    return problem, a, copy.deepcopy(a)


def one_by_one(problem, search, generation):
    """Generations one by one up to `generation`."""
    while search.generation < generation:
        search.ga.tell(problem.evaluate(search.ga.ask()))


def assert_same(a, b):
    x, y = a.ga, b.ga
    assert x.generation == y.generation and x.evaluations == y.evaluations
    assert np.array_equal(x.population, y.population)
    assert np.array_equal(x.fitness, y.fitness) and np.array_equal(x._order, y._order)
    assert x.best_fitness == y.best_fitness and np.array_equal(x.best_x, y.best_x)
    assert x.state_dict()["rng"] == y.state_dict()["rng"]


@pytest.mark.parametrize(
    ("crossover", "reinsertion"), list(itertools.product(CROSSOVERS, REINSERTIONS))
)
def test_batches_equal_generations_one_by_one(robot, points, crossover, reinsertion):
    problem, batched, ref = searches(robot, points, crossover=crossover, reinsertion=reinsertion)
    while batched.generation < 250:
        batched.step(250 - batched.generation)
    one_by_one(problem, ref, 250)
    assert_same(batched, ref)


@pytest.mark.parametrize("threads", [False, True])
@pytest.mark.parametrize("reinsertion", REINSERTIONS)
def test_batch_sizes_thread_shares_and_threads_change_nothing(robot, points, threads, reinsertion):
    """Batches of 1 to 60 generations, the first thread taking none, some or all of the children."""
    problem, batched, ref = searches(robot, points, selection_pressure=1.6, reinsertion=reinsertion)
    ga = batched.ga
    for k, split in ((1, 0), (7, 168), (60, 5), (23, 100), (9, 84)):
        best, best_x = np.array([ga.best_fitness]), ga.best_x.copy()
        run_generations(
            ga.population,
            ga.fitness,
            ga._order,
            ga._cum,
            ga._stream,
            ga._rates,
            ga._scale,
            ga.lower,
            ga.upper,
            ga._code,
            ga._elitist,
            ga.n_children,
            k,
            *problem.compiled,
            best,
            best_x,
            np.array([split]),
            threads,
        )
        ga.generation += k
        ga.evaluations += k * ga.n_children
        if best[0] < ga.best_fitness:
            ga.best_fitness, ga.best_x = float(best[0]), best_x
    one_by_one(problem, ref, ga.generation)
    assert_same(batched, ref)


def test_gaussian_mutation_and_single_steps_go_one_by_one(robot, points):
    problem, a, ref = searches(robot, points, mutation="gaussian")
    a.step(50)
    assert a.generation == 2  # one more, no batch: the gaussian steps are numpy's
    problem, a, ref = searches(robot, points)
    assert a.generation == 1  # the initial population and a generation
    a.step(9)
    assert a.generation == 10
    one_by_one(problem, ref, 10)
    assert_same(a, ref)


def test_problems_that_wrap_another_are_evaluated_as_they_say(robot, points):
    """An objective in the loop or an executor passes `compiled` on from the problem it wraps: no batch."""
    from gaik_sim.parallel.executors import ExecutorProblem

    run = RunSettings("time", "paper", seed=2, time_model="ruckig")
    problem, search = build_search(robot, points, run)
    assert search._compiled is None and problem.compiled is not None  # passed on from PaperProblem
    search.step()
    search.step(20)
    assert search.generation == 2
    _, plain = build_search(robot, points, RunSettings("time", "paper", seed=2))

    class Local:
        def evaluate(self, population):
            return plain.problem.evaluate(population)

    wrapped = GASearch(ExecutorProblem(plain.problem, Local()), GASettings(), seed=2)
    assert wrapped._compiled is None and plain._compiled is not None
