"""Sweeps: validation of sweep files, fan-out through Ray, re-runs that skip finished entries, lost workers."""

from __future__ import annotations

import os
import socket
import sys
import tomllib
from pathlib import Path

import pytest
import ray.cloudpickle

from gaik_sim.cli.optimize import main as optimize_main
from gaik_sim.errors import ExecutorError, InputError
from gaik_sim.fileio import read_json
from gaik_sim.jobs.sweep import run_entry, run_sweep
from gaik_sim.jobs.sweep_file import load_sweep, parse_sweep

# Ray workers cannot import this test module: ship its runners by value.
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "models" / "sweeps" / "example.toml"


def test_the_example_sweep_expands_to_every_combination():
    sweep = load_sweep(EXAMPLE)
    data = tomllib.loads(EXAMPLE.read_text())
    n = (
        len(data["objectives"])
        * len(data["formulations"])
        * len(data["seeds"])
        * len(data["weights"])
    )
    names = [e.name for e in sweep.entries]
    assert len(names) == n == len(set(names))
    assert {e.weights["E_unit"] for e in sweep.entries} == {"Wh", "Ws"}


@pytest.mark.parametrize(
    "data, message",
    [
        (
            {"objectives": ["time"], "seed": [1]},
            r"unknown key 'seed' \(did you mean 'seeds'\?\); allowed: format, objectives",
        ),
        (
            {"objectives": ["time"], "weights": {"w": {"beta": 1, "gama": 2}}},
            r"unknown key in \[weights\.w\] 'gama' \(did you mean 'gamma'\?\)",
        ),
        (
            {"objectives": ["time"], "ga": {"population": 40}},
            r"unknown key in \[ga\] 'population' \(did you mean 'population_size'\?\)",
        ),
        (
            {"objectives": ["time", "speed"]},
            r"objectives\[1\] = 'speed', expected one of time, angle, energy, combined",
        ),
        (
            {"objectives": ["time"], "formulations": ["fast"]},
            r"formulations\[0\] = 'fast', expected one of paper, exact",
        ),
        (
            {"objectives": ["time"], "energy_model": "physics"},
            r"energy_model = 'physics', expected one of analytic, simulated",
        ),
        (
            {"objectives": ["time", "energy"], "energy_model": "simulated"},
            r"energy_model = 'simulated' needs objectives = \[.energy.\]",
        ),
        ({"formulations": ["paper"]}, r"'objectives' is missing"),
        ({"objectives": []}, r"'objectives' must be a non-empty list"),
        ({"objectives": ["time", "time"]}, r"'objectives' lists a value twice"),
        (
            {"objectives": ["time"], "generations": 0},
            r"generations = 0, expected a positive integer",
        ),
        (
            {"objectives": ["time"], "generations": 1.5},
            r"generations = 1.5, expected a positive integer",
        ),
        (
            {"objectives": ["time"], "time_limit_s": "60"},
            r"time_limit_s = '60', expected a positive finite number",
        ),
        (
            {"objectives": ["time"], "seeds": [0, -1]},
            r"seeds = \[0, -1\], expected a non-empty list of non-negative integers",
        ),
        (
            {"objectives": ["time"], "seeds": [True]},
            r"seeds = \[True\], expected a non-empty list of non-negative integers",
        ),
        (
            {"objectives": ["time"], "weights": {"w": {"D_unit": "km"}}},
            r"\[weights\.w\]: D_unit='km', expected 'm' or 'mm'",
        ),
        ({"objectives": ["time"], "weights": {"a b": {}}}, r"weight set name 'a b'"),
        (
            {"objectives": ["time"], "ga": {"crossover": "two-point"}},
            r"\[ga\]: crossover='two-point', expected one of",
        ),
        (
            {"objectives": ["time"], "format": "gaik-sim/sweep@9"},
            r"format must be 'gaik-sim/sweep@1'",
        ),
        # values that used to pass validation and fail only when the entry ran
        (
            {"objectives": ["energy"], "energy_interval_s": 0.04},
            r"energy_interval_s needs energy_model = .simulated. or .electrical.",
        ),
        (
            {"objectives": ["energy"], "energy_model": "simulated", "energy_interval_s": 0.2},
            r"energy_interval_s = 0.2, expected a positive finite number up to 0.05",
        ),
        (
            {"objectives": ["time"], "ga": {"population_size": 4.5}},
            r"\[ga\] population_size = 4.5, expected an integer from 4",
        ),
        (
            {"objectives": ["time"], "ga": {"population_size": 10**9}},
            r"\[ga\] population_size = 1000000000, expected an integer",
        ),
        (
            {"objectives": ["time"], "ga": {"population_size": "x"}},
            r"\[ga\] population_size = 'x', expected an integer",
        ),
        (
            {"objectives": ["time"], "ga": {"mutation_rate": float("nan")}},
            r"\[ga\] mutation_rate = nan, expected a finite number",
        ),
        (
            {"objectives": ["time"], "ga": {"crossover": 3}},
            r"\[ga\] crossover = 3, expected a string",
        ),
        (
            {"objectives": ["time"], "weights": {"w": {"beta": "x"}}},
            r"\[weights\.w\] beta = 'x', expected a finite number from 0 to 1e\+06",
        ),
        (
            {"objectives": ["time"], "weights": {"w": {"beta": float("inf")}}},
            r"\[weights\.w\] beta = inf, expected a finite number",
        ),
        (
            {"objectives": ["time"], "weights": {"w": {"gamma": -1}}},
            r"\[weights\.w\] gamma = -1, expected a finite number from 0 to 1e\+06",
        ),
        (
            {"objectives": ["time"], "ga": {"crossover_extension": 1e300}},
            r"\[ga\] crossover_extension = 1e\+300, expected a finite number from 0 to 10",
        ),
        (
            {"objectives": ["time"], "generations": 10**39},
            r"generations = 10{39}, expected a positive integer up to 1e\+09",
        ),
        (
            {"objectives": ["time"], "time_limit_s": 1e300},
            r"time_limit_s = 1e\+300, expected a positive finite number up to 1e\+07",
        ),
        (
            {"objectives": ["time"], "seeds": [2**64]},
            r"seeds = \[18446744073709551616\], expected a non-empty list",
        ),
    ],
)
def test_a_bad_sweep_is_one_error_naming_the_key_and_the_choices(data, message):
    with pytest.raises(InputError, match=rf"^sweep.toml: {message}"):
        parse_sweep(data, "sweep.toml")


def test_unreadable_sweep_files_name_the_file(tmp_path):
    with pytest.raises(InputError, match="sweep file not found"):
        load_sweep(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("objectives = [time]\n")
    with pytest.raises(InputError, match=r"bad\.toml: not valid TOML \(Invalid value"):
        load_sweep(bad)


TINY = {
    "objectives": ["time", "energy"],
    "seeds": [3],
    "generations": 15,
    "ga": {"population_size": 24},
}


def _dies_once(entry: dict, folder: str, flag: str, victim: str, consume: bool = True) -> dict:
    """Runner whose worker process exits hard on `victim` while the flag file exists."""
    if Path(flag).exists() and f"{entry['objective']}-" in victim:
        if consume:
            Path(flag).unlink()
        os._exit(3)
    return run_entry(entry, folder)


@pytest.mark.slow
def test_a_tiny_sweep_through_ray_matches_the_serial_one_and_reruns_skip_it(ray_local, tmp_path):
    sweep = parse_sweep(TINY)
    ray_out = run_sweep(sweep, tmp_path / "ray", executor="ray", workers=2)
    run_sweep(sweep, tmp_path / "serial", executor="serial")
    assert [o.status for o in ray_out] == ["done", "done"]
    for entry in sweep.entries:
        a = (tmp_path / "ray" / entry.name / "best.json").read_bytes()
        assert a == (tmp_path / "serial" / entry.name / "best.json").read_bytes()
        assert (
            read_json(tmp_path / "ray" / entry.name / "best.json")["optimizer"]["generations"] == 15
        )
    summary = read_json(tmp_path / "ray" / "summary.json")
    assert [e["name"] for e in summary["entries"]] == [e.name for e in sweep.entries]
    stamp = (tmp_path / "ray" / sweep.entries[0].name / "best.json").stat().st_mtime_ns
    again = run_sweep(sweep, tmp_path / "ray", executor="ray", workers=2)
    assert [o.status for o in again] == ["kept", "kept"]
    assert (tmp_path / "ray" / sweep.entries[0].name / "best.json").stat().st_mtime_ns == stamp
    changed = parse_sweep({**TINY, "generations": 16})
    with pytest.raises(
        InputError, match=r"time-paper-paper-seed3 was run with other settings; use another --out"
    ):
        run_sweep(changed, tmp_path / "ray", executor="serial")


@pytest.mark.slow
def test_a_lost_worker_is_retried_and_finished_entries_are_kept(ray_local, tmp_path):
    sweep = parse_sweep(TINY)
    flag = tmp_path / "die"
    flag.touch()

    def runner(e, f):
        return _dies_once(e, f, str(flag), "energy-")

    out = run_sweep(sweep, tmp_path / "once", runner, executor="ray", workers=2, max_retries=2)
    assert not flag.exists() and [o.status for o in out] == ["done", "done"]

    flag.touch()

    def runner(e, f):
        return _dies_once(e, f, str(flag), "energy-", consume=False)

    out = run_sweep(sweep, tmp_path / "always", runner, executor="ray", workers=2, max_retries=0)
    assert [o.status for o in out] == ["done", "failed"]
    assert "worker lost after 0 retries" in out[1].error
    assert (tmp_path / "always" / sweep.entries[0].name / "best.json").exists()
    assert not (tmp_path / "always" / sweep.entries[1].name).exists()
    assert "failed: worker lost" in (tmp_path / "always" / "summary.md").read_text()
    flag.unlink()
    rerun = run_sweep(sweep, tmp_path / "always", executor="ray", workers=2)
    assert [o.status for o in rerun] == ["kept", "done"]


def test_a_sweep_where_nothing_can_run_is_an_error(tmp_path):
    def fails(entry, folder):
        raise ValueError(f"no {entry['objective']}")

    with pytest.raises(
        ExecutorError, match="no sweep entry could run; the first error: ValueError: no time"
    ):
        run_sweep(parse_sweep(TINY), tmp_path / "out", fails, executor="serial")
    assert "failed: ValueError: no energy" in (tmp_path / "out" / "summary.md").read_text()


@pytest.mark.slow
def test_optimize_cycle_sweep_command(ray_local, tmp_path, capsys):
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(
        'objectives = ["angle"]\nseeds = [0]\ngenerations = 5\n[ga]\npopulation_size = 24\n'
    )
    out = tmp_path / "runs"
    assert (
        optimize_main(
            ["--sweep", str(sweep_file), "--out", str(out), "--executor", "ray", "--quiet"]
        )
        == 0
    )
    table = capsys.readouterr().out
    assert "| angle-paper-paper-seed0 | done |" in table
    assert (out / "angle-paper-paper-seed0" / "result.json").exists()
    bad = tmp_path / "bad.toml"
    bad.write_text('objectives = ["angle"]\nformulation = ["paper"]\n')
    assert optimize_main(["--sweep", str(bad), "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert (
        err.count("\n") == 1 and "unknown key 'formulation' (did you mean 'formulations'?)" in err
    )
    with pytest.raises(SystemExit) as exc:
        optimize_main(["--sweep", str(sweep_file), "--out", str(out), "--objective", "time"])
    assert exc.value.code == 2
    assert "drop --objective" in capsys.readouterr().err
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    args = [
        "--sweep",
        str(sweep_file),
        "--out",
        str(tmp_path / "nowhere"),
        "--executor",
        "ray",
        "--ray-address",
    ]
    assert optimize_main([*args, f"127.0.0.1:{port}"]) == 2
    assert f"Ray address '127.0.0.1:{port}' is unreachable" in capsys.readouterr().err
    assert not (tmp_path / "nowhere").exists()


def test_a_simulated_energy_sweep_entry_runs_on_ray(ray_local, tmp_path):
    sweep = parse_sweep(
        {
            "objectives": ["energy"],
            "energy_model": "simulated",
            "generations": 2,
            "ga": {"population_size": 8},
        }
    )
    (outcome,) = run_sweep(sweep, tmp_path, executor="ray")
    doc = read_json(tmp_path / sweep.entries[0].name / "best.json")
    assert outcome.status == "done" and doc["optimizer"]["settings"]["energy_model"] == "simulated"
    assert outcome.result["evaluations"] == doc["optimizer"]["evaluations"] > 8


def test_a_sweep_entry_takes_the_energy_grid_and_records_it_only_off_its_default(tmp_path):
    base = {"objectives": ["energy"], "energy_model": "simulated", "generations": 1}
    (default,) = parse_sweep({**base}).entries
    assert "energy_interval_s" not in default.as_dict()  # a sweep run before the key still matches
    sweep = parse_sweep({**base, "energy_interval_s": 0.04, "ga": {"population_size": 8}})
    assert sweep.entries[0].as_dict()["energy_interval_s"] == 0.04
    (outcome,) = run_sweep(sweep, tmp_path, executor="serial")
    doc = read_json(tmp_path / sweep.entries[0].name / "best.json")
    assert outcome.status == "done", outcome.error
    assert doc["optimizer"]["settings"]["energy_interval_s"] == 0.04
