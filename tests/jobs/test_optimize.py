"""optimize-cycle: determinism, resume, output policy, Ctrl-C, time limit, bad input (exit 2, one line)."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from gaik_sim.cli.optimize import main
from gaik_sim.jobs.optimize import optimize
from gaik_sim.jobs.settings import RunSettings, build_problem
from gaik_sim.model.robot_file import load_robot
from gaik_sim.search.exact import SearchSettings
from gaik_sim.solution import load_solution


def run_cli(*args):
    """Exit code of optimize-cycle (argparse errors exit through SystemExit)."""
    try:
        return main([*args, "--quiet"])
    except SystemExit as exc:
        return exc.code


def test_same_seed_same_bytes_other_seed_differs(tmp_path):
    a, b, c = (
        tmp_path / "a" / "best.json",
        tmp_path / "b" / "best.json",
        tmp_path / "c" / "best.json",
    )
    assert run_cli("--objective", "time", "--generations", "150", "--out", str(a)) == 0
    assert run_cli("--objective", "time", "--generations", "150", "--out", str(b)) == 0
    assert (
        run_cli("--objective", "time", "--generations", "150", "--seed", "1", "--out", str(c)) == 0
    )
    assert a.read_bytes() == b.read_bytes() != c.read_bytes()
    doc = json.loads(a.read_text())
    opt = doc["optimizer"]
    assert (
        opt["generations"] == 150
        and opt["seed"] == 0
        and opt["complete"]
        and opt["evaluations"] == 240 + 150 * 168
    )
    assert opt["settings"]["ga"]["selection_fraction"] == 0.7 and doc["weights"]["D_unit"] == "mm"
    assert "wall_time_s" not in a.read_text()
    record = json.loads((a.parent / "best.run.json").read_text())
    assert record["wall_time_s"] > 0 and record["generations"] == 150
    load_solution(a, load_robot())


def test_resume_continues_bit_identically(tmp_path):
    full, part = tmp_path / "full" / "best.json", tmp_path / "part" / "best.json"
    assert run_cli("--objective", "energy", "--generations", "200", "--out", str(full)) == 0
    assert run_cli("--objective", "energy", "--generations", "80", "--out", str(part)) == 0
    assert (
        run_cli("--objective", "energy", "--generations", "200", "--resume", "--out", str(part))
        == 0
    )
    assert full.read_bytes() == part.read_bytes()


@pytest.mark.slow
def test_exact_formulation_resume_identical(tmp_path):
    full, part = tmp_path / "full" / "best.json", tmp_path / "part" / "best.json"
    assert (
        run_cli(
            "--objective",
            "time",
            "--formulation",
            "exact",
            "--generations",
            "12",
            "--out",
            str(full),
        )
        == 0
    )
    assert (
        run_cli(
            "--objective",
            "time",
            "--formulation",
            "exact",
            "--generations",
            "5",
            "--out",
            str(part),
        )
        == 0
    )
    assert (
        run_cli(
            "--objective",
            "time",
            "--formulation",
            "exact",
            "--generations",
            "12",
            "--resume",
            "--out",
            str(part),
        )
        == 0
    )
    assert full.read_bytes() == part.read_bytes()
    doc = json.loads(full.read_text())
    assert doc["criteria"]["D_tr_m"] <= 0.0523 and doc["formulation"] == "exact"
    assert doc["optimizer"]["fitness"] == doc["criteria"]["T_s"]


def test_never_overwritten_by_a_worse_result(tmp_path, capsys):
    out = tmp_path / "best.json"
    assert run_cli("--objective", "angle", "--generations", "300", "--out", str(out)) == 0
    before = out.read_bytes()
    assert run_cli("--objective", "angle", "--generations", "20", "--out", str(out)) == 0
    assert out.read_bytes() == before
    assert "kept the existing" in capsys.readouterr().err


def test_time_limit_stops(tmp_path):
    out = tmp_path / "best.json"
    assert run_cli("--objective", "time", "--time-limit", "0.5", "--out", str(out)) == 0
    assert json.loads(out.read_text())["optimizer"]["stop"] == "time-limit"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--objective", "speed"], "invalid choice"),
        (["--objective", "time", "--formulation", "fast"], "invalid choice"),
        (["--objective", "time", "--generations", "0"], "positive"),
        (["--objective", "time", "--time-limit", "-1"], "positive"),
        (["--objective", "time", "--resume"], "no checkpoint"),
    ],
)
def test_bad_input_one_line_exit_2(tmp_path, capsys, args, needle):
    assert run_cli(*args, "--out", str(tmp_path / "best.json")) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
    assert not (tmp_path / "best.json").exists()


def test_unwritable_output_and_bad_checkpoints(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert (
        run_cli("--objective", "time", "--generations", "5", "--out", str(blocker / "best.json"))
        == 2
    )
    assert "cannot write" in capsys.readouterr().err
    out = tmp_path / "r" / "best.json"
    assert run_cli("--objective", "time", "--generations", "5", "--out", str(out)) == 0
    before = out.read_bytes()
    # A checkpoint from another seed is refused.
    assert (
        run_cli(
            "--objective",
            "time",
            "--generations",
            "9",
            "--seed",
            "3",
            "--resume",
            "--out",
            str(out),
        )
        == 2
    )
    assert "different run (seed differ)" in capsys.readouterr().err
    # A corrupt one too.
    ckpt = out.with_name("best.checkpoint.json")
    data = json.loads(ckpt.read_text())
    data["state"]["population"] = [[1.0]]
    ckpt.write_text(json.dumps(data))
    assert run_cli("--objective", "time", "--generations", "9", "--resume", "--out", str(out)) == 2
    assert "corrupt checkpoint" in capsys.readouterr().err
    ckpt.write_text("{not json")
    assert run_cli("--objective", "time", "--generations", "9", "--resume", "--out", str(out)) == 2
    assert "not valid JSON" in capsys.readouterr().err
    assert out.read_bytes() == before


@pytest.mark.slow
def test_ctrl_c_saves_best_so_far(tmp_path):
    out = tmp_path / "best.json"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "gaik_sim.cli.optimize",
            "--objective",
            "time",
            "--time-limit",
            "60",
            "--out",
            str(out),
        ],
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    line = proc.stderr.readline()  # first progress line: the loop is running
    assert line.startswith("gen")
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    rest = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, rest
    doc = json.loads(out.read_text())
    assert doc["optimizer"]["stop"] == "interrupted" and doc["optimizer"]["complete"] is False
    ckpt = json.loads(out.with_name("best.checkpoint.json").read_text())
    assert ckpt["state"]["generation"] == doc["optimizer"]["generations"] > 0
    load_solution(out, load_robot())
    # The interrupted run resumes from its checkpoint and completes.
    more = str(doc["optimizer"]["generations"] + 50)
    assert run_cli("--objective", "time", "--generations", more, "--resume", "--out", str(out)) == 0
    assert json.loads(out.read_text())["optimizer"]["complete"] is True


@pytest.mark.slow
@pytest.mark.parametrize(
    "settings, key",
    [
        (
            {
                "objective": "energy",
                "energy_model": "simulated",
                "formulation": "exact",
                "generations": 2,
            },
            "simulated_energy_drawn_Ws",
        ),
        (
            {
                "objective": "energy",
                "energy_model": "electrical",
                "formulation": "exact",
                "generations": 2,
            },
            "electrical_energy_Ws",
        ),
        (
            {
                "objective": "energy",
                "energy_model": "electrical",
                "uncertainty": 2,
                "formulation": "exact",
                "generations": 2,
            },
            "electrical_energy_Ws",
        ),
        (
            {"objective": "time", "time_model": "topp", "formulation": "exact", "generations": 3},
            "topp_duration_s",
        ),
        (
            {"objective": "time", "time_model": "ruckig", "formulation": "paper", "generations": 4},
            "ruckig_duration_s",
        ),
    ],
)
def test_loop_models_write_a_valid_solution(tmp_path, robot, points, settings, key):
    """A short run per in-the-loop model (the exact search without its relaxation seed: seconds, not a minute)."""
    run = RunSettings(**settings, search=SearchSettings(relaxed_directions=0))
    out = tmp_path / "best.json"
    optimize(robot, points, run, out, progress=None)
    doc = json.loads(out.read_text())
    opt = doc["optimizer"]
    sol = load_solution(out, robot)
    model = key.split("_")[0]
    assert model in (opt["settings"].get("energy_model"), opt["settings"].get("time_model"))
    if run.uncertainty:
        assert opt["settings"]["uncertainty"] == 2 and "mean over 2 parameter sets" in doc["notes"]
    if sol.formulation == "exact":
        assert opt["fitness"] == opt[key] and opt["criterion"] == f"{key} ({model})"
    else:  # FF_time = D [mm] + beta T with T the measured cycle time
        assert opt["fitness"] == pytest.approx(
            doc["criteria"]["D_tr_m"] * 1000 + doc["weights"]["beta"] * opt[key], rel=1e-12
        )
    # The recorded figure is the written cycle's, re-measured by a fresh problem.
    assert build_problem(robot, points, run).record(sol.joints_rad.reshape(-1))[key] == opt[key]
    criterion = doc["criteria"]["E_Ws"] if sol.objective == "energy" else doc["criteria"]["T_s"]
    assert opt[key] != criterion  # not eq. (4) / (5)


@pytest.mark.slow
def test_loop_model_same_seed_same_bytes_and_resume_refuses_another_model(tmp_path, capsys):
    a, b = tmp_path / "a" / "best.json", tmp_path / "b" / "best.json"
    args = ("--objective", "time", "--time-model", "ruckig", "--generations", "5")
    assert run_cli(*args, "--out", str(a)) == 0 and run_cli(*args, "--out", str(b)) == 0
    assert a.read_bytes() == b.read_bytes()
    capsys.readouterr()
    more = ("--objective", "time", "--generations", "8", "--resume")
    assert run_cli(*more, "--out", str(a)) == 2  # the output holds a ruckig-time solution
    err = capsys.readouterr().err.strip()
    assert "time_model 'ruckig'" in err and len(err.splitlines()) == 1
    a.unlink()  # the checkpoint alone refuses too
    assert run_cli(*more, "--time-model", "topp", "--out", str(a)) == 2
    assert "different run (time_model differ)" in capsys.readouterr().err
    assert not a.exists()
    assert run_cli(*more, "--time-model", "ruckig", "--out", str(a)) == 0  # the same model resumes
    assert json.loads(a.read_text())["optimizer"]["generations"] == 8


@pytest.mark.slow
def test_a_coarser_energy_grid_is_recorded_and_resumes_only_itself(tmp_path, capsys):
    out = tmp_path / "best.json"
    args = ("--objective", "energy", "--energy-model", "simulated", "--generations", "1")
    assert run_cli(*args, "--energy-interval-s", "0.04", "--out", str(out)) == 0
    doc = json.loads(out.read_text())
    assert doc["optimizer"]["settings"]["energy_interval_s"] == 0.04
    capsys.readouterr()
    more = (
        "--objective",
        "energy",
        "--energy-model",
        "simulated",
        "--generations",
        "2",
        "--resume",
    )
    assert run_cli(*more, "--out", str(out)) == 2  # the default grid is another run
    err = capsys.readouterr().err.strip()
    assert "energy_interval_s 0.04" in err and len(err.splitlines()) == 1
    assert run_cli(*more, "--energy-interval-s", "0.04", "--out", str(out)) == 0
    assert json.loads(out.read_text())["optimizer"]["generations"] == 2


@pytest.mark.parametrize(
    "args, needle",
    [
        (
            ("--objective", "energy", "--time-model", "topp"),
            "--time-model topp needs --objective time",
        ),
        (
            ("--objective", "time", "--energy-model", "simulated"),
            "--energy-model simulated needs --objective energy",
        ),
        (
            ("--objective", "time", "--energy-model", "electrical"),
            "--energy-model electrical needs --objective energy",
        ),
        (("--objective", "time", "--time-model", "fast"), "invalid choice"),
        (
            ("--objective", "energy", "--uncertainty", "3"),
            "--uncertainty needs --energy-model simulated or electrical",
        ),
        (
            ("--objective", "time", "--time-model", "ruckig", "--uncertainty", "3"),
            "--uncertainty needs",
        ),
        (
            ("--objective", "energy", "--energy-model", "simulated", "--uncertainty", "-1"),
            "integer in [0, 64]",
        ),
        (
            ("--objective", "energy", "--energy-model", "simulated", "--uncertainty", "65"),
            "integer in [0, 64]",
        ),
        (
            ("--objective", "energy", "--energy-model", "simulated", "--uncertainty", "two"),
            "invalid int",
        ),
        (("--sweep", "none.toml", "--time-model", "ruckig"), "drop --time-model"),
        (
            ("--objective", "energy", "--energy-interval-s", "0.04"),
            "--energy-interval-s needs --energy-model simulated or electrical",
        ),
        *(
            (
                ("--objective", "energy", "--energy-model", "simulated", "--energy-interval-s", v),
                "--energy-interval-s must be a number in (0, 0.05] s",
            )
            for v in ("0", "0.06", "nan", "-0.01")
        ),
        (("--sweep", "none.toml", "--energy-interval-s", "0.02"), "drop --energy-interval-s"),
    ],
)
def test_loop_model_refusals(tmp_path, capsys, args, needle):
    assert run_cli(*args, "--out", str(tmp_path / "best.json")) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err
    assert not any(tmp_path.iterdir())


@pytest.mark.slow
def test_benchmark_script_with_tiny_budgets(capsys):
    from conftest import load_script

    bench = load_script("10_bench_optimizer.py")
    res = bench.main(
        [
            "--speed-s",
            "0.2",
            "--paper-budget-s",
            "0.2",
            "--exact-budget-s",
            "0.5",
            "--seeds",
            "0",
            "--objectives",
            "time",
            "--operators-budget-s",
            "0.05",
        ]
    )
    text = capsys.readouterr().out
    assert "generations/s" in text and "the paper's own solution: FF_time" in text
    assert res["speed"]["generations_per_s"] > 0
    exact = res[("time", "exact")][0]
    assert exact["D_tr_m"] <= 0.0523 and exact["T_s"] == exact["fitness"]
    assert len([k for k in res if k[0] == "operators"]) == 6


@pytest.mark.slow
def test_ga_command_benchmark_script(capsys):
    """scripts/15_bench_ga_command.py times the whole command (here against this same tree) and finds
    the same best.json bytes; --parts times a generation's parts."""
    from conftest import load_script

    bench = load_script("15_bench_ga_command.py")
    res = bench.main(["--generations", "20", "--repeats", "1", "--old", str(bench.HERE)])
    text = capsys.readouterr().out
    assert res["same_bytes"] and "the same bytes in every run of both trees" in text
    assert all(r["rate"] > 0 for key in (("this", None), ("old", None)) for r in res[key])
    parts = bench.main(["--parts", "5"])
    assert all(parts[k] > 0 for k in ("ask", "evaluate", "tell", "step", "batch"))


def _files(folder):
    return sorted(p.name for p in folder.iterdir())


def test_negative_seed_refused_in_one_line(tmp_path, capsys):
    assert (
        run_cli(
            "--objective",
            "time",
            "--seed",
            "-1",
            "--generations",
            "3",
            "--out",
            str(tmp_path / "best.json"),
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert "seed must be an integer" in err and len(err.splitlines()) == 1
    assert _files(tmp_path) == []


def test_no_feasible_cycle_leaves_nothing(tmp_path, capsys):
    out = tmp_path / "r" / "best.json"
    assert (
        run_cli(
            "--objective",
            "time",
            "--formulation",
            "exact",
            "--time-limit",
            "1e-9",
            "--out",
            str(out),
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert "no feasible cycle" in err and len(err.splitlines()) == 1
    assert _files(out.parent) == []


def test_second_run_on_one_output_refused(tmp_path, capsys):
    from gaik_sim.jobs.output import output_lock

    out = tmp_path / "best.json"
    with output_lock(out):  # the first run, holding the output
        assert run_cli("--objective", "time", "--generations", "3", "--out", str(out)) == 2
        err = capsys.readouterr().err.strip()
        assert "another optimize-cycle run is writing it" in err and len(err.splitlines()) == 1
        assert _files(tmp_path) == ["best.lock"]
    assert _files(tmp_path) == []  # released and removed
    assert run_cli("--objective", "time", "--generations", "3", "--out", str(out)) == 0
    assert _files(tmp_path) == ["best.checkpoint.json", "best.json", "best.run.json"]


@pytest.mark.slow
def test_second_process_on_one_output_refused(tmp_path):
    out = tmp_path / "best.json"
    cmd = [
        sys.executable,
        "-m",
        "gaik_sim.cli.optimize",
        "--objective",
        "time",
        "--time-limit",
        "60",
        "--out",
        str(out),
    ]
    first = subprocess.Popen(
        cmd, stderr=subprocess.PIPE, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1")
    )
    try:
        assert first.stderr.readline().startswith("gen")  # running, and holding the lock
        second = subprocess.run(
            [*cmd, "--seed", "1", "--quiet"],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert second.returncode == 2 and len(second.stderr.strip().splitlines()) == 1, (
            second.stderr
        )
        assert "another optimize-cycle run" in second.stderr
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=60)
    assert first.returncode == 130 and json.loads(out.read_text())["optimizer"]["seed"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["paper", "exact"])
def test_forged_checkpoints_refused(tmp_path, capsys, formulation):
    out = tmp_path / "best.json"
    args = ("--objective", "time", "--formulation", formulation, "--out", str(out))
    assert run_cli(*args, "--generations", "4") == 0
    capsys.readouterr()
    ckpt = out.with_name("best.checkpoint.json")
    good = json.loads(ckpt.read_text())
    vec = "population" if formulation == "paper" else "current_x"

    def forged(edit):
        data = json.loads(json.dumps(good))
        edit(data["state"])
        return data

    def nan_gene(st):
        (st[vec][0] if formulation == "paper" else st[vec])[0] = float("nan")

    def huge_gene(st):
        (st[vec][0] if formulation == "paper" else st[vec])[0] = 10**400

    cases = {
        "NaN gene": forged(nan_gene),
        "huge integer gene": forged(huge_gene),
        "best_fitness -1": forged(lambda st: st.update(best_fitness=-1)),
        "generation 10**12": forged(
            lambda st: st.update(generation=10**12, evaluations=240 + 168 * 10**12)
        ),
        "generation float": forged(lambda st: st.update(generation=4.5)),
        "huge rng state": forged(lambda st: st["rng"]["state"].update(state=10**400)),
        "rng not a dict": forged(lambda st: st.update(rng=5)),
        "state a list": {**good, "state": [1]},
        "elapsed NaN": {**good, "elapsed_s": float("nan")},
    }
    for name, data in cases.items():
        ckpt.write_text(json.dumps(data))
        assert run_cli(*args, "--generations", "8", "--resume") == 2, name
        err = capsys.readouterr().err.strip()
        # huge integers are refused by the JSON reader itself, the rest by the checkpoint's checks
        assert ("corrupt checkpoint" in err or "digits" in err) and "best.checkpoint.json" in err, (
            name,
            err,
        )
        assert len(err.splitlines()) == 1, (name, err)
    ckpt.write_text(json.dumps(good))
    assert run_cli(*args, "--generations", "8", "--resume") == 0


@pytest.mark.parametrize("formulation", ["paper", "exact"])
def test_too_many_points_refused_before_allocating(tmp_path, capsys, formulation):
    rows = ",\n".join(f"[{1.2 + 0.0001 * i}, 0.5, 1.0]" for i in range(3000))
    points = tmp_path / "many.toml"
    points.write_text(f'format = "gaik-sim/points@1"\npoints_m = [\n{rows}\n]\n')
    out = tmp_path / "r" / "best.json"
    t0 = time.process_time()
    assert (
        run_cli(
            "--objective",
            "time",
            "--formulation",
            formulation,
            "--points",
            str(points),
            "--out",
            str(out),
        )
        == 2
    )
    # refused up front, not after the exact problem's IK of 3,000 points
    assert time.process_time() - t0 < 10
    err = capsys.readouterr().err.strip()
    assert (
        "3000 points" in err
        and "GiB" in err
        and "holds at most" in err
        and len(err.splitlines()) == 1
    )
    assert not out.parent.exists() or _files(out.parent) == []


@pytest.mark.slow
def test_failure_mid_run_saves_best_and_resumable_checkpoint(tmp_path, capsys, monkeypatch):
    from gaik_sim.search.exact import CycleSearch

    out = tmp_path / "best.json"
    args = ("--objective", "time", "--formulation", "exact", "--out", str(out))
    real_step = CycleSearch.step

    def failing_step(self, limit=1):
        if self.generation == 6:
            raise RuntimeError("injected failure\nsecond line")
        real_step(self, limit)

    monkeypatch.setattr(CycleSearch, "step", failing_step)
    assert run_cli(*args, "--generations", "20") == 1
    err = capsys.readouterr().err.strip()
    assert (
        len(err.splitlines()) == 1
        and "RuntimeError at generation 6: injected failure" in err
        and "--resume" in err
    )
    doc = json.loads(out.read_text())
    opt = doc["optimizer"]
    assert opt["stop"] == "failed" and opt["complete"] is False and opt["generations"] == 6
    assert opt["failure"] == "RuntimeError at generation 6: injected failure"
    assert doc["criteria"]["D_tr_m"] <= 0.0523 and opt["fitness"] == doc["criteria"]["T_s"]
    load_solution(out, load_robot())
    assert json.loads(out.with_name("best.run.json").read_text())["stop"] == "failed"
    monkeypatch.setattr(CycleSearch, "step", real_step)
    assert run_cli(*args, "--generations", "20", "--resume") == 0
    opt = json.loads(out.read_text())["optimizer"]
    assert (
        opt["complete"] is True
        and opt["generations"] == 20
        and opt["fitness"] <= doc["optimizer"]["fitness"]
    )


def test_failure_in_the_evaluator_of_the_ga(tmp_path, capsys, monkeypatch):
    from gaik_sim.problems.analytic import PaperProblem

    out = tmp_path / "best.json"
    real = PaperProblem.evaluate
    calls = []

    def evaluate(self, population):
        calls.append(1)
        if len(calls) == 30:
            raise FloatingPointError("injected")
        return real(self, population)

    monkeypatch.setattr(PaperProblem, "compiled", None)  # every generation through `evaluate`
    monkeypatch.setattr(PaperProblem, "evaluate", evaluate)
    assert run_cli("--objective", "angle", "--generations", "100", "--out", str(out)) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "FloatingPointError" in err
    assert json.loads(out.read_text())["optimizer"]["stop"] == "failed"
    monkeypatch.setattr(PaperProblem, "evaluate", real)
    assert (
        run_cli("--objective", "angle", "--generations", "100", "--resume", "--out", str(out)) == 0
    )


def test_failure_in_a_batch_of_generations(tmp_path, capsys, monkeypatch):
    import gaik_sim.search.ga as ga_module

    out = tmp_path / "best.json"
    real = ga_module.run_generations
    calls = []

    def run_generations(*args):
        calls.append(1)
        if len(calls) == 3:
            raise FloatingPointError("injected")
        real(*args)

    monkeypatch.setattr(ga_module, "run_generations", run_generations)
    assert run_cli("--objective", "time", "--generations", "300", "--out", str(out)) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "FloatingPointError" in err
    doc = json.loads(out.read_text())
    assert doc["optimizer"]["stop"] == "failed"
    monkeypatch.setattr(ga_module, "run_generations", real)
    assert (
        run_cli("--objective", "time", "--generations", "300", "--resume", "--out", str(out)) == 0
    )
    resumed = out.read_bytes()
    straight = tmp_path / "straight" / "best.json"
    assert run_cli("--objective", "time", "--generations", "300", "--out", str(straight)) == 0
    assert resumed == straight.read_bytes()


@pytest.mark.slow
def test_seed_sweep_script_with_a_tiny_budget(capsys):
    from conftest import load_script

    rows = load_script("12_exact_seed_sweep.py").main(
        ["--seeds", "0", "1", "--objectives", "time", "--generations", "3", "--budget-s", "60"]
    )
    out = capsys.readouterr().out
    assert [r["stop"] for r in rows] == [
        "generations",
        "generations",
    ] and "0 of 2 runs failed" in out
    assert all(r["generations"] == 3 and r["fallbacks"] == 0 for r in rows)


@pytest.mark.parametrize("formulation", ["paper", "exact"])
def test_point_at_1e300_refused_leaving_nothing(tmp_path, formulation):
    import numpy as np

    from gaik_sim.errors import InputError
    from gaik_sim.jobs.optimize import optimize
    from gaik_sim.jobs.settings import RunSettings
    from gaik_sim.model.points import load_points

    points = load_points()
    points[3] = [1e300, 0.0, 0.0]
    with pytest.raises(InputError, match="no feasible cycle|not finite"), np.errstate(all="ignore"):
        optimize(
            load_robot(),
            points,
            RunSettings("time", formulation, generations=3),
            tmp_path / "best.json",
            progress=None,
        )
    assert _files(tmp_path) == []
