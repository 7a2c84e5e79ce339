"""Evaluation backends: chunking, identical results across serial / threads / Ray, dead workers, bad addresses."""

from __future__ import annotations

import functools
import os
import socket
import sys
from pathlib import Path

import numpy as np
import pytest
import ray.cloudpickle

from gaik_sim.errors import ExecutorError, InputError
from gaik_sim.parallel.executors import (
    EXECUTORS,
    ExecutorProblem,
    RayExecutor,
    check_ray_address,
    chunk_slices,
    concat_results,
    make_executor,
)
from gaik_sim.problems.analytic import PaperProblem
from gaik_sim.problems.in_loop import SimulatedEnergyProblem
from gaik_sim.search.ga import GASettings, GeneticAlgorithm

# Ray workers cannot import this test module: ship its test evaluators by value.
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def factory(robot, points):
    return functools.partial(PaperProblem, robot, points, "combined")


@pytest.fixture(scope="module")
def population(robot, points, paper_joints):
    """The paper's four printed cycles plus random ones: (64, 60) genes [rad]."""
    rng = np.random.default_rng(7)
    lo, hi = np.tile(robot.lower_rad, len(points)), np.tile(robot.upper_rad, len(points))
    printed = np.clip(np.stack([q.reshape(-1) for q in paper_joints.values()]), lo, hi)
    return np.concatenate([printed, rng.uniform(lo, hi, (60, lo.size))])


@pytest.mark.parametrize("n, k", [(240, 2), (240, 7), (5, 8), (1, 3), (10, 1)])
def test_chunk_slices_cover_in_order_with_balanced_sizes(n, k):
    slices = chunk_slices(n, k)
    covered = np.concatenate([np.arange(n)[s] for s in slices])
    sizes = [s.stop - s.start for s in slices]
    assert np.array_equal(covered, np.arange(n))
    assert len(slices) == min(k, n) and min(sizes) >= 1 and max(sizes) - min(sizes) <= 1


def test_concat_results_arrays_and_dicts():
    parts = [
        {"a": np.array([1.0]), "ok": np.array([True])},
        {"a": np.array([2.0, 3.0]), "ok": np.array([False, True])},
    ]
    out = concat_results(parts)
    assert out["a"].tolist() == [1.0, 2.0, 3.0] and out["ok"].tolist() == [True, False, True]
    assert concat_results([np.array([1, 2]), np.array([3])]).tolist() == [1, 2, 3]


def test_unknown_executor_is_an_input_error(factory):
    with pytest.raises(InputError, match="expected one of serial, threads, ray"):
        make_executor("dask", factory)


def test_unreachable_and_malformed_addresses_fail_fast():
    with socket.socket() as s:  # a port nobody listens on: bind, read the number, close
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ExecutorError, match=rf"127\.0\.0\.1:{port}.*unreachable"):
        check_ray_address(f"127.0.0.1:{port}", timeout_s=2.0)
    with pytest.raises(ExecutorError, match="unreachable"):
        check_ray_address(f"ray://127.0.0.1:{port}", timeout_s=2.0)
    with pytest.raises(InputError, match="expected 'auto', 'host:port'"):
        check_ray_address("no-port-here")


@pytest.mark.slow
@pytest.mark.parametrize("kind", EXECUTORS)
def test_every_executor_returns_the_serial_numbers(ray_local, factory, population, kind):
    """The registry's API: each backend, built by name, evaluates a population to the serial numbers."""
    expected = factory().evaluate(population)
    assert np.isfinite(expected).all() and np.unique(expected).size == len(population)
    with make_executor(kind, factory, workers=2, chunks_per_worker=3) as ex:
        assert isinstance(ex, EXECUTORS[kind]) and ex.workers == (1 if kind == "serial" else 2)
        assert np.array_equal(ex.evaluate(population), expected), kind


@pytest.mark.slow
def test_ga_run_is_identical_across_executors(ray_local, factory):
    def run(kind: str):
        local = factory()
        with make_executor(kind, factory, workers=2) as ex:
            problem = ExecutorProblem(local, ex)
            ga = GeneticAlgorithm(
                problem.lower, problem.upper, GASettings(population_size=40), seed=11
            )
            while ga.generation < 8:
                x = ga.ask()
                ga.tell(problem.evaluate(x))
            return ga.best_x, ga.best_fitness, ga.fitness

    serial = run("serial")
    for kind in ("threads", "ray"):
        other = run(kind)
        assert np.array_equal(other[0], serial[0]) and other[1] == serial[1], kind
        assert np.array_equal(other[2], serial[2]), kind


class DiesOnFlag:
    """Test evaluator: its process exits hard on a chunk holding candidate 0 while the flag file exists."""

    def __init__(self, inner_factory, flag: str, consume: bool):
        self.inner, self.flag, self.consume = inner_factory(), Path(flag), consume

    def evaluate(self, chunk):
        if self.flag.exists() and np.any(np.all(chunk == self.marker, axis=1)):
            if self.consume:
                self.flag.unlink()
            os._exit(3)
        return self.inner.evaluate(chunk)

    marker: np.ndarray


def _dies_on_flag(inner_factory, flag, consume, marker):
    ev = DiesOnFlag(inner_factory, flag, consume)
    ev.marker = marker
    return ev


@pytest.mark.slow
def test_a_dead_ray_worker_is_restarted_and_its_chunk_retried(
    ray_local, factory, population, tmp_path
):
    flag = tmp_path / "die-once"
    flag.touch()
    dying = functools.partial(_dies_on_flag, factory, str(flag), True, population[0])
    with RayExecutor(dying, workers=2, max_restarts=2) as ex:
        got = ex.evaluate(population)
    assert not flag.exists()  # the worker did die once
    assert np.array_equal(got, factory().evaluate(population))


@pytest.mark.slow
def test_a_worker_that_keeps_dying_is_named(ray_local, factory, population, tmp_path):
    flag = tmp_path / "die-always"
    flag.touch()
    dying = functools.partial(_dies_on_flag, factory, str(flag), False, population[0])
    with (
        RayExecutor(dying, workers=2, max_restarts=0) as ex,
        pytest.raises(
            ExecutorError, match=r"Ray worker 0 died evaluating \(candidates 0\.\.31\).*0 restarts"
        ),
    ):
        ex.evaluate(population)


class Raises:
    def __init__(self, exc):
        self.exc = exc

    def evaluate(self, chunk):
        raise self.exc


@pytest.mark.slow
def test_an_evaluator_exception_is_reported_with_its_worker(ray_local, population):
    with (
        RayExecutor(functools.partial(Raises, ValueError("bad chunk")), workers=2) as ex,
        pytest.raises(
            ExecutorError, match="Ray worker 0 failed evaluating .*ValueError: bad chunk"
        ),
    ):
        ex.evaluate(population)
    with (
        RayExecutor(functools.partial(Raises, InputError("named input")), workers=1) as ex,
        pytest.raises(InputError, match="named input"),
    ):
        ex.evaluate(population)


@pytest.mark.slow
def test_simulated_figures_are_identical_across_executors(ray_local, robot, paper_joints):
    """The MuJoCo batch evaluator (dict of (P,) arrays) through every backend: same numbers, bit for bit."""
    from gaik_sim.sim.batch import BatchSimulator

    rng = np.random.default_rng(3)
    printed = np.clip(np.stack(list(paper_joints.values())), robot.lower_rad, robot.upper_rad)
    cycles = np.clip(
        printed[rng.integers(0, 4, 6)] + rng.normal(0, 0.05, (6,) + printed.shape[1:]),
        robot.lower_rad,
        robot.upper_rad,
    )
    sim = functools.partial(BatchSimulator, robot, threads=1)
    expected = sim().evaluate(cycles)
    assert expected["ok"].all() and np.unique(expected["energy_drawn_Ws"]).size == len(cycles)
    for kind in ("threads", "ray"):
        with make_executor(kind, sim, workers=2) as ex:
            got = ex.evaluate(cycles)
        assert sorted(got) == sorted(expected), kind
        for key in expected:
            np.testing.assert_array_equal(got[key], expected[key], err_msg=f"{kind}: {key}")


@pytest.mark.slow
def test_the_executor_benchmark_measures_every_backend(ray_local):
    from conftest import load_script

    bench = load_script("50_bench_executors.py")
    fig = bench.measure(workers=1, candidates=2, repeats=1)
    for case in ("simulated", "analytic"):
        assert set(fig[case]) == {"serial", "threads", "ray"} and all(
            v > 0 for v in fig[case].values()
        )
    # Ray was already up
    assert 0 < fig["ray"]["overhead_per_generation_s"] < 1.0 and "init_s" not in fig["ray"]
    assert "Ray overhead per generation" in bench.format_report(fig)


def _simulated_energy_problem(robot, points):
    return SimulatedEnergyProblem(PaperProblem(robot, points, "energy"))


@pytest.mark.slow
def test_a_simulated_fitness_ga_is_identical_on_ray(ray_local, robot, points, paper_joints):
    """The GA with MuJoCo energy in the loop, population 8 seeded near the paper's energy cycle."""
    factory = functools.partial(_simulated_energy_problem, robot, points)
    start = np.clip(paper_joints["energy"], robot.lower_rad, robot.upper_rad).reshape(-1)

    def run(kind: str):
        with make_executor(kind, factory, workers=2) as ex:
            problem = ExecutorProblem(factory(), ex)
            ga = GeneticAlgorithm(
                np.maximum(problem.lower, start - 0.05),
                np.minimum(problem.upper, start + 0.05),
                GASettings(population_size=8),
                seed=5,
            )
            while ga.generation < 3:
                ga.tell(problem.evaluate(ga.ask()))
            return ga.best_x, ga.fitness

    serial, on_ray = run("serial"), run("ray")
    assert np.isfinite(serial[1]).all()
    assert np.array_equal(on_ray[0], serial[0]) and np.array_equal(on_ray[1], serial[1])


@pytest.mark.slow
def test_optimize_cycle_single_run_is_identical_on_every_executor(ray_local, tmp_path):
    """`optimize-cycle --executor threads|ray` evaluates the GA's populations there; best.json is byte-identical."""
    from gaik_sim.cli.optimize import main as optimize_main

    outputs = {}
    for kind in ("serial", "threads", "ray"):
        out = tmp_path / kind / "best.json"
        argv = [
            "--objective",
            "energy",
            "--formulation",
            "paper",
            "--generations",
            "40",
            "--seed",
            "7",
            "--executor",
            kind,
            "--workers",
            "2",
            "--quiet",
            "--out",
            str(out),
        ]
        assert optimize_main(argv) == 0
        outputs[kind] = out.read_bytes()
    assert outputs["threads"] == outputs["serial"] and outputs["ray"] == outputs["serial"]


@pytest.mark.parametrize(
    "argv,needle",
    [
        (
            ["--formulation", "exact", "--executor", "ray"],
            "exact search evaluates one cycle at a time",
        ),
        (["--formulation", "paper", "--ray-address", "auto"], "--ray-address needs --executor ray"),
    ],
)
def test_optimize_cycle_refuses_executor_options_that_cannot_apply(tmp_path, capsys, argv, needle):
    from gaik_sim.cli.optimize import main as optimize_main

    with pytest.raises(SystemExit) as exc:
        optimize_main(["--objective", "time", "--out", str(tmp_path / "best.json"), *argv])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and needle in err and err.count("\n") == 1
    assert not (tmp_path / "best.json").exists()
