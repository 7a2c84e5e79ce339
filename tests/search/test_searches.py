"""The searches' registry (jobs.settings.FORMULATIONS): one API test over every formulation's search."""

import numpy as np
import pytest

from gaik_sim.jobs.settings import FORMULATIONS, RunSettings, build_search
from gaik_sim.search.exact import SearchSettings
from gaik_sim.search.ga import GASettings

SMALL = {"ga": GASettings(population_size=24), "search": SearchSettings(relaxed_directions=0)}


@pytest.mark.slow
@pytest.mark.parametrize("name", FORMULATIONS)
def test_every_search_steps_keeps_its_best_and_restores_its_state(robot, points, name):
    """Each search improves or keeps its best over steps, scores its best with the problem's own fitness,
    estimates its memory, and continues from a restored state exactly as it would have."""
    f = FORMULATIONS[name]
    run = RunSettings(objective="angle", formulation=name, **{f.settings: SMALL[f.settings]})
    problem, search = build_search(robot, points, run)
    assert isinstance(search, f.search) and isinstance(problem, f.problem)
    assert f.search.working_bytes(len(points), SMALL[f.settings]) > 0
    search.step()
    first = search.best_fitness
    search.step()
    assert np.isfinite(first) and search.best_fitness <= first
    assert search.best_fitness == pytest.approx(problem.evaluate(search.best_x[None])[0], rel=1e-12)
    state = search.state_dict()
    _, twin = build_search(robot, points, run)
    twin.load_state_dict(state)
    search.step()
    twin.step()
    assert twin.generation == search.generation
    np.testing.assert_array_equal(twin.best_x, search.best_x)
