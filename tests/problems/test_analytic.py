"""Problems: paper FF on genes, the exact formulation's constraint set, its search and SLP refinement."""

import numpy as np
import pytest

from gaik_sim.criteria.paper import Weights, evaluate_cycle, objective_value
from gaik_sim.problems.analytic import ExactProblem, PaperProblem
from gaik_sim.search.exact import CycleSearch, SearchSettings
from gaik_sim.search.ga import GASearch, GASettings
from gaik_sim.search.refine import refine_cycle

OBJECTIVES = ("time", "angle", "energy", "combined")


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_paper_problem_equals_reference_ff(robot, points, rng, objective):
    prob = PaperProblem(robot, points, objective)
    pop = rng.uniform(prob.lower, prob.upper, size=(50, 60))
    ref = objective_value(
        evaluate_cycle(robot, pop.reshape(50, 10, 6), points), objective, Weights()
    )
    np.testing.assert_allclose(prob.evaluate(pop), ref, rtol=1e-12)


def test_paper_ff_with_mm_approaches_the_points_and_with_m_does_not(robot, points):
    """D in mm: a 300-generation GA gets D_tr far below a random population's; D in m: it hardly moves D."""
    pop = np.random.default_rng(0).uniform(
        np.tile(robot.lower_rad, 10), np.tile(robot.upper_rad, 10), size=(240, 60)
    )
    d_random = np.median(evaluate_cycle(robot, pop.reshape(240, 10, 6), points).D_tr_m)
    found = {}
    for unit in ("mm", "m"):
        prob = PaperProblem(robot, points, "time", Weights(D_unit=unit))
        search = GASearch(prob, GASettings(), seed=1)
        for _ in range(300):
            search.step()
        found[unit] = float(prob.criteria(search.best_x).D_tr_m)
    assert found["mm"] < 0.1 * d_random
    assert found["m"] > 0.5 * d_random


@pytest.fixture(scope="module")
def exact_time(robot, points):
    return ExactProblem(robot, points, "time")


def test_exact_problem_constraint_set(exact_time, paper_joints):
    prob = exact_time
    assert prob.reachable.sum() == 9 and not prob.reachable[8]
    assert 0.0510 < prob.d_min_m[8] < 0.0517
    assert prob.limit_m.sum() <= prob.d_min_m.sum() + 0.9e-3 + 9 * 1e-6 + 1e-12
    assert np.all(prob.limit_m - prob.d_min_m <= 1e-3)
    # The paper's time solution misses its points by more than the limit: infeasible here.
    assert np.isnan(prob.evaluate(paper_joints["time"].reshape(1, -1)))[0]
    # Nearest-reachable joints at every point: feasible, value = T of that cycle.
    x = prob.nearest_q_rad.reshape(1, -1)
    assert prob.evaluate(x)[0] == pytest.approx(float(prob.criteria(x[0]).T_s), rel=1e-12)


@pytest.mark.slow
def test_cycle_search_short_run_beats_paper_time(exact_time, paper_joints, robot, points):
    search = CycleSearch(exact_time, SearchSettings(), seed=0)
    for _ in range(30):
        search.step()
    crit = exact_time.criteria(search.best_x)
    paper_T = float(evaluate_cycle(robot, paper_joints["time"], points).T_s)
    assert float(crit.D_tr_m) <= 0.0523
    assert float(crit.T_s) < paper_T - 1.0
    assert search.best_fitness == pytest.approx(float(crit.T_s), rel=1e-12)


@pytest.mark.slow
def test_cycle_search_checkpoint_resume_identical(exact_time):
    a = CycleSearch(exact_time, SearchSettings(stall_iterations=3, polish_lps=3), seed=4)
    for _ in range(12):
        a.step()
    b = CycleSearch(exact_time, SearchSettings(stall_iterations=3, polish_lps=3), seed=4)
    for _ in range(5):
        b.step()
    c = CycleSearch(exact_time, SearchSettings(stall_iterations=3, polish_lps=3), seed=99)
    c.load_state_dict(b.state_dict())
    for _ in range(7):
        c.step()
    np.testing.assert_array_equal(a.best_x, c.best_x)


@pytest.mark.slow
def test_refine_improves_and_stays_feasible(robot, points):
    prob = ExactProblem(robot, points, "energy")
    search = CycleSearch(
        prob, SearchSettings(polish_lps=0, stall_iterations=1000, relaxed_directions=0), seed=0
    )
    search.step()  # one DP through global banks only
    x, f, lps = refine_cycle(prob, search.best_x, iterations=30)
    assert lps > 0 and np.isfinite(f)
    assert f < 0.99 * search.best_fitness
    assert prob.evaluate(x[None])[0] == f
    d = prob.distances_all(x.reshape(10, 6))
    assert np.all(d <= prob.limit_m)
