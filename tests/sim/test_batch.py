"""The batch evaluator: the inverse path against simulate_cycle's mj_inverse bookkeeping, the forward
mode, failures scored NaN, and the benchmark script."""

import os
import signal

import numpy as np
import pytest
from conftest import load_script

from gaik_sim.criteria.energy import energy_totals, grid_weights, sample_energy, segment_energy
from gaik_sim.errors import InputError
from gaik_sim.motion.jerk_limited import plan_cycle
from gaik_sim.parallel import pool
from gaik_sim.sim.batch import BatchSimulator
from gaik_sim.sim.plant import FEEDFORWARD_INTERVAL_S, Plant


@pytest.mark.slow
def test_batch_matches_single_cycles_and_scores_failures_nan(robot, paper_joints, energy_cycle):
    q = np.stack(
        [np.clip(paper_joints[k], robot.lower_rad, robot.upper_rad) for k in ("energy", "combined")]
    )
    bad = q[:1].copy()
    bad[0, 4, 1] = np.nan
    batch = np.concatenate([q, bad])
    out = BatchSimulator(robot).evaluate(batch)
    assert out["ok"].tolist() == [True, True, False]
    assert all(
        np.isnan(out[k][2])
        for k in ("energy_drawn_Ws", "energy_net_Ws", "motion_time_s", "peak_torque_ratio")
    )
    single = energy_cycle[1].summary["totals"]
    assert out["energy_drawn_Ws"][0] == pytest.approx(
        single["inverse_dynamics"]["energy_drawn_Ws"], rel=1e-12
    )
    assert out["motion_time_s"][0] == pytest.approx(single["ruckig"]["duration_s"], rel=1e-12)
    assert out["peak_torque_ratio"][0] == pytest.approx(
        single["inverse_dynamics"]["peak_torque_ratio"], rel=1e-12
    )
    simulator = BatchSimulator(robot, mode="forward", timestep_s=0.002)
    forward = simulator.evaluate(batch)
    assert forward["ok"].tolist() == [True, True, False]
    np.testing.assert_allclose(
        forward["energy_drawn_Ws"][:2], out["energy_drawn_Ws"][:2], rtol=0.01
    )
    # Deterministic whatever the order (and so the thread) each candidate runs in.
    reverse = simulator.evaluate(batch[::-1])
    np.testing.assert_array_equal(reverse["energy_drawn_Ws"][::-1], forward["energy_drawn_Ws"])


@pytest.mark.parametrize("balancing", [True, False], ids=["balancing", "no-balancing"])
def test_batch_energies_equal_the_mj_inverse_bookkeeping(robot, paper_joints, balancing):
    """The four paper cycles: Pinocchio batch path against simulate_cycle's inverse-dynamics figures
    (mj_inverse on the same grid, summed per segment by the same functions)."""
    q = np.stack(
        [
            np.clip(paper_joints[k], robot.lower_rad, robot.upper_rad)
            for k in ("time", "angle", "energy", "combined")
        ]
    )
    batch = BatchSimulator(robot, balancing=balancing)
    out = batch.evaluate(q)
    ref = batch.reference_samples(q)
    assert out["ok"].all() and ref.ok.all()
    plant = Plant(robot, 0.002, balancing)
    for p, cycle in enumerate(q):
        motion = plan_cycle(robot, cycle)
        t, _, qd, tau = plant.reference_dynamics(motion, motion.duration_s)
        dt = grid_weights(t, motion.duration_s, FEEDFORWARD_INTERVAL_S)
        totals = energy_totals(
            segment_energy(tau, qd, dt, motion.segment_of(t), motion.n_segments, plant.limit_Nm),
            plant.limit_Nm,
        )
        rows = slice(ref.offsets[p], ref.offsets[p + 1])
        np.testing.assert_array_equal(ref.t_s[rows], t)
        np.testing.assert_array_equal(ref.dt_s[rows], dt)
        np.testing.assert_array_equal(ref.qd_rad_s[rows], qd)
        assert np.all(np.abs(ref.torque_Nm[rows] - tau) <= 1e-9 * np.abs(tau).max(axis=0))
        assert out["energy_drawn_Ws"][p] == pytest.approx(totals["energy_drawn_Ws"], rel=1e-12)
        assert out["energy_net_Ws"][p] == pytest.approx(totals["energy_net_Ws"], rel=1e-9)
        assert out["peak_torque_ratio"][p] == pytest.approx(totals["peak_torque_ratio"], rel=1e-12)
        assert out["motion_time_s"][p] == motion.duration_s
    drawn = ref.per_candidate(
        np.maximum(ref.torque_Nm * ref.qd_rad_s * ref.dt_s[:, None], 0.0)
    ).sum(axis=1)
    np.testing.assert_allclose(drawn, out["energy_drawn_Ws"], rtol=1e-12)
    if not balancing:  # axis 2 cannot hold the arm: the ratio flags it
        assert np.all(out["peak_torque_ratio"] > 1.0)


def test_bad_candidates_score_nan_and_leave_the_others_alone(robot, paper_joints):
    good = np.clip(paper_joints["energy"], robot.lower_rad, robot.upper_rad)
    bad = np.repeat(good[None], 5, axis=0)
    bad[0, 3, 1] = np.nan  # not finite
    bad[1, 5, 2] = np.inf
    bad[2, 2, 0] = 1e200  # ruckig refuses it
    bad[3, 7, 4] = robot.upper_rad[4] + 1e-6  # outside the joint range
    bad[4, 0, 5] = -1e6
    batch = np.concatenate([bad[:2], good[None], bad[2:], good[None]])
    simulator = BatchSimulator(robot)
    out = simulator.evaluate(batch)
    assert out["ok"].tolist() == [False, False, True, False, False, False, True]
    for key in ("energy_drawn_Ws", "energy_net_Ws", "motion_time_s", "peak_torque_ratio"):
        assert np.isnan(out[key][~out["ok"]]).all()
        assert out[key][2] == out[key][6] == simulator.evaluate(good[None])[key][0]
    ref = simulator.reference_samples(batch)
    assert ref.ok.tolist() == out["ok"].tolist()
    assert np.all(np.diff(ref.offsets)[~ref.ok] == 0) and ref.offsets[-1] == len(ref.t_s)
    empty = simulator.evaluate(np.zeros((0, 10, 6)))
    assert all(v.shape == (0,) for v in empty.values())


@pytest.mark.slow
def test_worker_processes_give_the_same_numbers_and_survive_a_dead_worker(
    robot, paper_joints, caplog
):
    """Two worker processes against this process, bit for bit, bad candidates included; a one-off
    evaluation never waits for them to start; a killed worker costs speed, not results."""
    rng = np.random.default_rng(4)
    printed = np.clip(np.stack(list(paper_joints.values())), robot.lower_rad, robot.upper_rad)
    n = BatchSimulator.PARALLEL_MIN
    cycles = np.clip(
        printed[rng.integers(0, 4, n)] + rng.normal(0, 0.05, (n, 10, 6)),
        robot.lower_rad,
        robot.upper_rad,
    )
    cycles[3, 2, 1] = np.nan
    cycles[9, 5, 0] = robot.upper_rad[0] + 1e-3
    expected = BatchSimulator(robot, processes=1).evaluate(cycles)
    expected_off = BatchSimulator(robot, balancing=False, processes=1).evaluate(cycles[:1])
    assert expected["ok"].sum() == n - 2
    pool.stop_workers()  # an earlier test's workers would serve the first evaluation
    with BatchSimulator(robot, processes=2) as batch:
        results = [batch.evaluate(cycles)]
        assert pool.pool_size() == 0  # the first large population: evaluated here
        # the second one starts the workers in the background
        results.append(batch.evaluate(cycles))
        assert pool.pool_size() == 2
        batch.start_workers()
        results.append(batch.evaluate(cycles))
        # A second simulator (another robot: the balancing unit off) shares the workers.
        other = BatchSimulator(robot, balancing=False, processes=2)
        assert other.evaluate(cycles)["energy_drawn_Ws"][0] == expected_off["energy_drawn_Ws"][0]
        os.kill(pool.worker_pids()[0], signal.SIGKILL)
        results.append(batch.evaluate(cycles))
        assert "worker process died" in caplog.text and pool.pool_size() == 0
    for got in results:
        for key in expected:
            np.testing.assert_array_equal(got[key], expected[key], err_msg=key)


def test_a_coarser_energy_grid_stays_within_its_stated_error(robot, paper_joints):
    """The four paper cycles on the 40 ms grid against the 10 ms default and a 1 ms grid: within the 0.1 %
    docs/simulation.md states for it (0.09 % worst case over the benchmark's 240 cycles), and the
    default grid within 0.01 % of the fine one. An interval outside (0, 50 ms] is refused."""
    q = np.clip(np.stack(list(paper_joints.values())), robot.lower_rad, robot.upper_rad)
    drawn = {
        h: BatchSimulator(robot, processes=1, energy_interval_s=h).evaluate(q)["energy_drawn_Ws"]
        for h in (0.001, FEEDFORWARD_INTERVAL_S, 0.04)
    }
    assert np.abs(drawn[0.04] / drawn[0.001] - 1).max() < 1e-3
    assert np.abs(drawn[FEEDFORWARD_INTERVAL_S] / drawn[0.001] - 1).max() < 1e-4
    assert not np.array_equal(drawn[0.04], drawn[FEEDFORWARD_INTERVAL_S])
    for bad in (0.0, -0.01, 0.051, float("nan"), "0.01", True):
        with pytest.raises(InputError, match="energy_interval_s"):
            BatchSimulator(robot, energy_interval_s=bad)


@pytest.mark.slow
def test_the_forward_simulation_converges_to_the_reference_integral(robot, paper_joints):
    """The 1 ms forward simulation draws about 0.1 % less than the inverse dynamics along the reference:
    a first-order time-step error of the forward run, not of the grid. Halving the step halves the gap,
    and the Richardson limit 2 E(0.5 ms) - E(1 ms) lies within 0.01 % of the reference integral."""
    q = np.clip(paper_joints["energy"], robot.lower_rad, robot.upper_rad)[None]
    reference = BatchSimulator(robot, processes=1, energy_interval_s=0.001).evaluate(q)
    forward = {
        dt: BatchSimulator(robot, mode="forward", timestep_s=dt).evaluate(q)["energy_drawn_Ws"][0]
        for dt in (0.001, 0.0005)
    }
    exact = reference["energy_drawn_Ws"][0]
    gap = {dt: exact - e for dt, e in forward.items()}
    assert 5e-4 < gap[0.001] / exact < 2e-3  # the forward run draws less
    assert 1.8 < gap[0.001] / gap[0.0005] < 2.2  # first order in the step
    assert abs(2 * forward[0.0005] - forward[0.001] - exact) / exact < 1e-4


def test_one_pass_figures_equal_numpy_and_flag_non_finite_torques(rng):
    """The fused reduction against its numpy definition; a NaN or inf torque marks only its own candidate."""
    tau, qd = rng.normal(0.0, 100.0, (2, 40, 6))
    dt = rng.uniform(0.0, 0.01, 40)
    offsets = np.array([0, 12, 12, 30, 35, 40])
    tau[31, 3], tau[36, 0] = np.nan, -np.inf
    limit = rng.uniform(50.0, 150.0, 6)
    drawn, net, peak, finite = sample_energy(tau, qd, dt, offsets, limit)
    assert finite.tolist() == [True, True, True, False, False]
    for k in (0, 2):
        rows = slice(offsets[k], offsets[k + 1])
        power = tau[rows] * qd[rows] * dt[rows, None]
        assert drawn[k] == pytest.approx(np.maximum(power, 0.0).sum(), rel=1e-14)
        assert net[k] == pytest.approx(power.sum(), rel=1e-12)
        assert peak[k] == (np.abs(tau[rows]) / limit).max()
    assert drawn[1] == net[1] == peak[1] == 0.0  # no samples


@pytest.mark.slow
def test_benchmark_script_runs_with_tiny_budgets(robot):
    bench = load_script("20_bench_simulation.py")
    q, points = bench.paper_cycles(robot)
    rows = bench.realtime_factors(robot, q[2:3], points, repeats=1)
    assert rows[0]["motion_s"] > 10 and rows[0]["rollout_x"] > 1 and rows[0]["simulate_cycle_x"] > 1
    speed = bench.inverse_speed(
        robot, bench.perturbed(robot, q[2:3], 2), repeats=1, loop_candidates=1
    )
    assert (
        speed["samples"] > 2 * 1600
        and speed["batch_per_s"] > 0
        and speed["loop_per_s"] > 0
        and speed["ratio"] > 0
    )
    assert speed["one_process_per_s"] > 0 and speed["batch_cpu_ms"] > 0
    assert set(speed["parts_cpu_ms"]) == {
        "plan (ruckig)",
        "sample",
        "dynamics, 1 thread",
        "dynamics, 2 threads",
        "reductions",
    }
    batch = bench.batch_figures(robot, q[2:3], points, n_candidates=2, repeats=1)
    assert [b["mode"] for b in batch] == ["inverse", "forward", "forward"]
    assert all(b["candidates_per_s"] > 0 and b["max_rel_diff_vs_1ms"] < 0.01 for b in batch)
    grids = bench.energy_grids(
        robot, bench.perturbed(robot, q[2:3], 2), [0.01, 0.04], repeats=1, forward_candidates=1
    )
    assert [g["interval_s"] for g in grids["rows"]] == [0.01, 0.04]
    assert grids["rows"][0]["vs_reference"] < grids["rows"][1]["vs_reference"] < 1e-3
    assert grids["reference_vs_forward_limit"] < 1e-4 < grids["reference_vs_forward_1ms"]
    ga = bench.ga_speed(robot, points, generations=1)
    assert ga["per_s"] > 0
    tiny = "--candidates 2 --repeats 1 --ga-generations 1 --skip-cycles --forward-candidates 1"
    assert bench.main([*tiny.split(), "--intervals", "0.04", "--convergence-candidates", "1"]) == 0
