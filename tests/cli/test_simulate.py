"""`simulate-cycle`: a run folder with summary.json, and one-line errors with exit 2 and nothing written."""

import json
import shutil

import pytest

from gaik_sim.cli import simulate as cli
from gaik_sim.jobs.simulate import fresh_run_dir
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.record import read_cycle

PAPER_ENERGY = MODELS_DIR / "solutions" / "paper-energy.json"


def test_writes_summary_and_prints_table(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["--solution", str(PAPER_ENERGY), "--out", str(out), "--no-mcap"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["format"] == "gaik-sim/simulation@1"
    assert summary["solution"] == str(PAPER_ENERGY)
    assert summary["settings"]["timestep_s"] == 0.001 and summary["model"]["balancing"] is True
    assert len(summary["segments"]) == len(summary["points"]) == 10
    assert {"mujoco", "ruckig", "numpy", "gaik_sim"} <= set(summary["versions"])
    text = capsys.readouterr().out
    assert (
        text.splitlines()[0].startswith("segment") and "P10->P1" in text and "summary.json" in text
    )
    # Deterministic: a second run writes the same bytes.
    again = tmp_path / "again"
    assert cli.main(["--solution", str(PAPER_ENERGY), "--out", str(again), "--no-mcap"]) == 0
    assert (again / "summary.json").read_bytes() == (out / "summary.json").read_bytes()


def test_no_balancing_switch(tmp_path):
    assert (
        cli.main(
            ["--solution", str(PAPER_ENERGY), "--out", str(tmp_path), "--no-mcap", "--no-balancing"]
        )
        == 0
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["model"]["balancing"] is False
    assert summary["model"]["balancing_stiffness_Nm_per_rad"] == 0.0


def test_fresh_run_dir_counts_up(tmp_path):
    first = fresh_run_dir(PAPER_ENERGY, tmp_path)
    assert first == tmp_path / "sim-paper-energy-001"
    first.mkdir()
    assert fresh_run_dir(PAPER_ENERGY, tmp_path).name == "sim-paper-energy-002"


@pytest.mark.parametrize(
    "args,message",
    [
        (["--solution", "absent.json"], "not found"),
        (["--solution", str(PAPER_ENERGY), "--timestep", "0.01"], "timestep 0.01 s is outside"),
        (
            ["--solution", str(PAPER_ENERGY), "--sample-rate", "300"],
            "not a multiple of the timestep",
        ),
        (
            ["--solution", str(PAPER_ENERGY), "--timestep", "-1"],
            "expected a positive finite number",
        ),
        (["--solution", str(PAPER_ENERGY), "--motion", "warp"], "invalid choice: 'warp'"),
        (
            ["--solution", str(PAPER_ENERGY), "--motion", "topp", "--no-balancing"],
            "needs 5911 N*m at rest",
        ),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, args, message):
    out = tmp_path / "run"
    try:
        code = cli.main(args + ["--out", str(out), "--no-mcap"])
    except SystemExit as exc:  # argparse usage errors exit directly
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_stale_model_is_refused(tmp_path, capsys, monkeypatch):
    models = tmp_path / "models"
    models.mkdir()
    for name in ("irb6400fhd.xml", "scene.xml"):
        shutil.copy(MODELS_DIR / name, models / name)
    xml = models / "irb6400fhd.xml"
    xml.write_text(xml.read_text().replace('mass="600.0"', 'mass="610.0"'))
    monkeypatch.setattr(cli, "MODEL_DIR", models)
    out = tmp_path / "run"
    assert cli.main(["--solution", str(PAPER_ENERGY), "--out", str(out), "--no-mcap"]) == 2
    err = capsys.readouterr().err
    assert "irb6400fhd.xml: stale" in err and "generate-model" in err
    assert not out.exists()


@pytest.mark.slow
def test_topp_run_records_each_phase_and_its_limit(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["--solution", str(PAPER_ENERGY), "--out", str(out), "--motion", "topp"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["motion"] == "topp"
    tot = summary["totals"]
    # Torque-limited: slower than eq. (5) (no acceleration there), faster than ruckig's guessed limits.
    assert tot["analytic"]["T_s"] < tot["topp"]["duration_s"] < tot["ruckig"]["duration_s"]
    assert tot["inverse_dynamics"]["peak_torque_ratio"] <= 1.0 + 1e-3
    assert tot["simulated"]["peak_torque_ratio"] <= 1.02
    # followed: ruckig's reference 0.1 mrad, this 0.5
    assert tot["simulated"]["tracking_error_max_rad"] < 2e-3
    names = summary["joint_names"]
    phases = []
    for seg in summary["segments"]:
        ph = seg["topp"]["phases"]
        assert ph[0]["start_s"] == pytest.approx(seg["start_s"]) and ph[-1][
            "end_s"
        ] == pytest.approx(seg["end_s"])
        assert all(a["end_s"] == b["start_s"] for a, b in zip(ph, ph[1:], strict=False))
        assert all(
            p["limit"] in ("torque", "velocity") and p["joint"] in names and p["ratio"] > 0.98
            for p in ph
        )
        assert seg["topp"]["duration_s"] == pytest.approx(seg["end_s"] - seg["start_s"])
        phases += ph
    assert sum(s["topp"]["duration_s"] for s in summary["segments"]) == pytest.approx(
        tot["topp"]["duration_s"]
    )
    text = capsys.readouterr().out
    assert "topp [s]" in text and "tracking error max" in text and "+torque" in text
    # The recording: the same channels, and one /events line per phase naming its joint and limit.
    rec = read_cycle(out / "cycle.mcap")
    logged = [m for _, _, m in rec.events if "-limited by" in m]
    assert len(logged) == len(phases)
    assert all(
        f"{p['limit']}-limited by {p['joint']}" in m for p, m in zip(phases, logged, strict=False)
    )
    assert rec.time_s[-1] == pytest.approx(tot["topp"]["duration_s"], abs=0.01)
