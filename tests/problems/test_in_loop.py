"""In-the-loop objectives (gaik_sim.problems.in_loop): each fitness equals the direct computation on the paper's cycles,
NaN where the motion or plan fails, the mean over parameter sets, the memo."""

import numpy as np
import pytest

from gaik_sim.criteria.electrical import cycle_electrical
from gaik_sim.criteria.paper import Weights, evaluate_cycle
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.motion.jerk_limited import plan_cycle
from gaik_sim.motion.torque_limited import plan_topp
from gaik_sim.problems.analytic import ExactProblem, PaperProblem
from gaik_sim.problems.in_loop import (
    ENERGY_MODELS,
    TIME_MODELS,
    ElectricalEnergyProblem,
    RuckigTimeProblem,
    SimulatedEnergyProblem,
    ToppTimeProblem,
    loop_problem,
)
from gaik_sim.sim.batch import BatchSimulator
from gaik_sim.sim.cycle import simulate_cycle
from gaik_sim.sim.plant import MAX_TIMESTEP_S, Plant
from gaik_sim.solution import load_solution

W = Weights()


@pytest.fixture(scope="module")
def simulator(robot):
    return BatchSimulator(robot)


@pytest.fixture(scope="module")
def cycles(robot, paper_joints):
    """The paper's four cycles (P, N*6), clipped into the joint ranges as simulate-cycle does."""
    q = np.stack([paper_joints[k] for k in ("time", "angle", "energy", "combined")])
    return np.clip(q, robot.lower_rad, robot.upper_rad).reshape(4, -1)


@pytest.fixture(scope="module")
def exact_cycle(robot):
    """A cycle that keeps the exact formulation's positioning constraint (our eq. (5) optimum)."""
    return load_solution(MODELS_DIR / "solutions" / "gaik-time.json", robot).joints_rad.reshape(
        1, -1
    )


def _ff(robot, points, x, objective, value):
    """FF_energy / FF_time of the paper's weights with `value` in place of E [W*s] / T [s]."""
    d = evaluate_cycle(robot, x.reshape(-1, 10, 6), points).D_tr_m * W.D_scale
    return d + (W.delta * value * W.E_scale if objective == "energy" else W.beta * value)


def test_simulated_energy_problem(robot, points, cycles, simulator):
    prob = SimulatedEnergyProblem(PaperProblem(robot, points, "energy"), [simulator])
    ref = simulator.evaluate(cycles.reshape(4, 10, 6))["energy_drawn_Ws"]
    np.testing.assert_allclose(
        prob.evaluate(cycles), _ff(robot, points, cycles, "energy", ref), rtol=1e-12
    )
    # not eq. (4)
    assert not np.allclose(
        ref, evaluate_cycle(robot, cycles.reshape(4, 10, 6), points).E_Ws, rtol=0.05
    )
    with pytest.raises(ValueError, match="energy"):
        SimulatedEnergyProblem(PaperProblem(robot, points, "time"), [simulator])


def test_electrical_energy_problem(robot, points, cycles, simulator):
    prob = ElectricalEnergyProblem(PaperProblem(robot, points, "energy"), [simulator])
    ref = simulator.reference_samples(cycles.reshape(4, 10, 6))
    meter = []
    for p in range(4):
        a, b = ref.offsets[p], ref.offsets[p + 1]
        meter.append(
            float(
                cycle_electrical(robot, ref.torque_Nm[a:b], ref.qd_rad_s[a:b], ref.dt_s[a:b])[
                    "energy_Ws"
                ]
            )
        )
    np.testing.assert_allclose(
        prob.evaluate(cycles), _ff(robot, points, cycles, "energy", np.array(meter)), rtol=1e-12
    )
    # The same figure as simulate-cycle's totals.electrical (1 ms forward simulation) on the paper's energy cycle.
    forward = simulate_cycle(robot, cycles[2].reshape(10, 6), points).summary["totals"][
        "electrical"
    ]["energy_Ws"]
    assert prob.record(cycles[2])["electrical_energy_Ws"] == pytest.approx(forward, rel=5e-3)
    drawn = simulator.evaluate(cycles.reshape(4, 10, 6))["energy_drawn_Ws"]
    assert np.all(np.array(meter) > drawn)  # losses and standby on top of the mechanical energy


def test_ruckig_time_problem(robot, points, cycles):
    prob = RuckigTimeProblem(PaperProblem(robot, points, "time"))
    ref = np.array([plan_cycle(robot, x.reshape(10, 6)).duration_s for x in cycles])
    np.testing.assert_allclose(
        prob.evaluate(cycles), _ff(robot, points, cycles, "time", ref), rtol=1e-12
    )
    # eq. (5) ignores acceleration
    assert np.all(ref > evaluate_cycle(robot, cycles.reshape(4, 10, 6), points).T_s)
    bad = cycles[:1].copy()
    bad[0, 3] = np.nan
    assert np.isnan(prob.measure(bad.reshape(1, 10, 6))["duration_s"][0])


def test_topp_time_problem(robot, points, cycles, exact_cycle):
    plant = Plant(robot, MAX_TIMESTEP_S, balancing=True)
    prob = ToppTimeProblem(PaperProblem(robot, points, "time"), plant)
    ref = np.array([plan_topp(plant, x.reshape(10, 6)).duration_s for x in cycles[:2]])
    np.testing.assert_allclose(
        prob.evaluate(cycles[:2]), _ff(robot, points, cycles[:2], "time", ref), rtol=1e-12
    )
    # Exact formulation: the paper's cycles miss their points (NaN, never planned); our cycle is planned.
    exact = ToppTimeProblem(ExactProblem(robot, points, "time"), plant)
    assert np.all(np.isnan(exact.evaluate(cycles))) and not exact._memo
    assert exact.evaluate(exact_cycle)[0] == plan_topp(plant, exact_cycle.reshape(10, 6)).duration_s
    # Torque limits a hundredth of the model's: the arm cannot even hold its poses, the plan fails, NaN.
    weak = Plant(robot, MAX_TIMESTEP_S, balancing=True)
    weak.limit_Nm = weak.limit_Nm * 0.01
    assert np.isnan(
        ToppTimeProblem(PaperProblem(robot, points, "time"), weak).evaluate(cycles[:1])
    )[0]


def test_failing_candidates_score_nan_and_results_are_memoised(robot, points, cycles, simulator):
    outside = cycles[:2].copy()
    outside[1, 0] = robot.upper_rad[0] + 0.5  # leaves the joint range: not simulated
    for cls in (SimulatedEnergyProblem, ElectricalEnergyProblem):
        prob = cls(PaperProblem(robot, points, "energy"), [simulator])
        f = prob.evaluate(outside)
        assert np.isfinite(f[0]) and np.isnan(f[1])
    calls = []
    prob = RuckigTimeProblem(PaperProblem(robot, points, "time"))
    measure = prob.measure
    prob.measure = lambda q: calls.append(len(q)) or measure(q)
    first = prob.evaluate(cycles)
    np.testing.assert_array_equal(prob.evaluate(cycles[::-1]), first[::-1])
    assert calls == [4]


def test_mean_over_uncertainty_sets(robot, points, cycles):
    from gaik_sim.model.parameters import parameter_sets

    base = PaperProblem(robot, points, "energy")
    prob = loop_problem(base, "electrical", uncertainty=3, seed=5)
    assert len(prob.simulators) == 3
    _, robots = parameter_sets(robot, 3, 5)
    per_set = [
        ElectricalEnergyProblem(base, [BatchSimulator(r)]).figures(cycles)["energy_Ws"]
        for r in robots
    ]
    np.testing.assert_allclose(
        prob.figures(cycles)["energy_Ws"], np.mean(per_set, axis=0), rtol=1e-12
    )
    assert np.ptp(np.array(per_set), axis=0).min() > 0  # the sets differ
    nominal = ElectricalEnergyProblem(base).figures(cycles)["energy_Ws"]
    assert not np.allclose(nominal, np.mean(per_set, axis=0), rtol=1e-4)
    for args in (("analytic", "analytic", 2), ("simulated", "topp", 0)):
        with pytest.raises(ValueError):
            loop_problem(base, *args)
    assert loop_problem(base) is base


def test_cost_benchmark_script_with_tiny_budgets(capsys):
    from conftest import load_script

    rows = load_script("13_bench_loop_objectives.py").main(["--cycles", "2", "--topp-cycles", "1"])
    assert [r["model"] for r in rows] == ["simulated", "electrical", "ruckig", "topp"]
    assert all(r["cpu_ms"] > 0 and r["failed"] == 0 for r in rows)
    assert "CPU [ms/cycle]" in capsys.readouterr().out


@pytest.mark.parametrize(
    "kind, model", [("energy", m) for m in ENERGY_MODELS] + [("time", m) for m in TIME_MODELS]
)
def test_every_registered_model_scores_the_paper_cycles(robot, points, cycles, kind, model):
    """The registries' API: every energy and time model wraps the paper problem of its objective (or keeps it,
    "analytic"), scores a population (P, N*6) as (P,) finite fitness values and records its figures."""
    base = PaperProblem(robot, points, kind, W)
    prob = (
        loop_problem(base, energy_model=model)
        if kind == "energy"
        else loop_problem(base, time_model=model)
    )
    assert (prob is base) == (model == "analytic")
    fitness = prob.evaluate(cycles[:2])
    assert fitness.shape == (2,) and np.all(np.isfinite(fitness))
    if model != "analytic":
        assert prob.objective == kind and prob.model == model
        assert np.isfinite(prob.record(cycles[0])[f"{model}_{prob.figure}"])
