"""The exact search's banks: a bank that comes out empty is refilled, and the state it resumes from."""

import json
from pathlib import Path

import numpy as np
import pytest

from gaik_sim.model.points import load_points
from gaik_sim.model.robot_file import load_robot
from gaik_sim.problems.analytic import ExactProblem
from gaik_sim.search.exact import CycleSearch, SearchSettings

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def problem():
    return ExactProblem(load_robot(), load_points(), "time")


def test_seed_1_kick_that_emptied_p10s_bank_now_steps(problem):
    """Seed 1 at generation 22,800 kicks P1, P2, P3 and P10 to the 24 shared wrists only; none of them admits
    an arm solution at P10 (about 1 in 5 wrists does), which stopped the 2-minute run. Now the bank is refilled."""
    state = json.loads((DATA / "exact-time-seed1-gen22800.json").read_text())["state"]
    search = CycleSearch(problem, SearchSettings(), seed=1)
    search.load_state_dict(state)
    assert search._free.tolist() == [True, True, True] + [False] * 6 + [True]
    # The state as it was: P10's own bank (shared wrists only) is empty.
    rng = search.rng.bit_generator.state
    banks = search._banks(search.best_x.reshape(-1, 6), search._free)
    assert search.bank_fallbacks == 1 and all(b.shape[0] for b in banks)
    assert np.all(problem.distances(9, banks[9]) <= problem.limit_m[9])
    search.rng.bit_generator.state, search.bank_fallbacks = rng, 0
    search.step()
    assert search.generation == 22801 and search.bank_fallbacks == 1
    assert np.isfinite(search.best_fitness) and search.best_fitness <= state["best_fitness"]


@pytest.mark.slow
def test_empty_banks_fall_back_to_wider_then_nearest(problem):
    """With no shared wrists a kicked point has no bank of its own: one wider draw refills it, or, if that
    draw too holds no arm solution, the point's nearest configuration and its twins."""
    settings = SearchSettings(global_samples=0, restart_bank_size=1)
    base = CycleSearch(problem, SearchSettings(), seed=0)
    for _ in range(3):
        base.step()
    cycle = base.best_x.reshape(-1, 6)
    free = np.zeros(problem.n_points, dtype=bool)
    free[[2, 8, 9]] = True  # P3, P9 (out of reach) and P10
    paths = set()
    for seed in range(20):
        search = CycleSearch(problem, settings, seed=seed)
        banks = search._banks(cycle, free)
        assert search.bank_fallbacks == 3
        for j in np.flatnonzero(free):
            assert banks[j].shape[0] and np.all(
                problem.distances(j, banks[j]) <= problem.limit_m[j]
            )
        nearest = problem.nearest_q_rad[9]
        paths.add("nearest" if np.array_equal(banks[9][0], nearest) else "wider")
        x = search._dp(cycle, banks=banks)
        assert np.isfinite(problem.evaluate(x[None])[0])
    assert paths == {"nearest", "wider"}


@pytest.mark.slow
def test_forged_state_refused(problem):
    search = CycleSearch(problem, SearchSettings(relaxed_directions=0), seed=0)
    for _ in range(2):
        search.step()
    good = json.loads(json.dumps(search.state_dict()))
    for key, value, needle in [
        ("best_fitness", -1.0, "its cycle's fitness"),
        ("stall", 41, "stall"),
        ("restarts", True, "integer"),
        ("free", [1] * 10, "booleans"),
        ("current_x", [0.0] * 59, "shape"),
    ]:
        other = CycleSearch(problem, SearchSettings(relaxed_directions=0), seed=0)
        with pytest.raises((ValueError, TypeError), match=needle):
            other.load_state_dict({**good, key: value})
    CycleSearch(problem, SearchSettings(relaxed_directions=0), seed=0).load_state_dict(good)


@pytest.mark.slow
def test_relaxation_skipped_where_its_tables_would_not_fit():
    """Every point reachable: the relaxation's start point has up to 4 x 20,000 states and its tables grow
    as their square, so the search starts from global banks instead (at once, nothing computed)."""
    points = np.array([[1.6, 0.2, 0.3], [1.5, -0.4, 0.6], [1.4, 0.5, 1.0]])
    problem = ExactProblem(load_robot(), points, "angle")
    assert problem.reachable.all()
    search = CycleSearch(problem, SearchSettings(), seed=0)
    assert search._relaxed_banks() is None and search.evaluations == 0
    search.step()
    assert np.isfinite(search.best_fitness)
    assert (
        CycleSearch(problem, SearchSettings(relaxed_directions=200), seed=0)._relaxed_banks()
        is not None
    )
