"""The energy report: rank statistics, the static-load decomposition against MuJoCo, the candidate
cycles, the page end to end (deterministic, every figure present), the uncertainty bands and the command's
bad-input exits."""

import dataclasses
import itertools
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, load_script, mutated_robot_file

from gaik_sim.cli.report import main as report_main
from gaik_sim.cli.simulate import main as simulate_main
from gaik_sim.criteria.paper import evaluate_cycle
from gaik_sim.kinematics.forward import tool_points
from gaik_sim.motion.torque_limited import plan_topp
from gaik_sim.report import (
    FIGURE_FILES,
    build_report,
    discordant_pair_fraction,
    energy_breakdown,
    potential_energy_J,
    random_feasible_cycles,
    rank_agreement,
    spearman_interval,
    spearman_rho,
    static_torque_Nm,
)
from gaik_sim.report.document import energy_rows
from gaik_sim.report.render.uncertainty import conclusion_sentence
from gaik_sim.report.studies.ranking import energy_model_winners, robust_pair, uncertainty_of
from gaik_sim.report.studies.uncertainty import (
    CONCLUSIONS,
    chance_rho,
    influential,
    sensitivity,
    set_cycles,
    uncertainty_study,
)
from gaik_sim.sim.batch import BatchSimulator
from gaik_sim.sim.cycle import SimulationResult, simulate_cycle
from gaik_sim.sim.plant import Plant
from gaik_sim.solution import load_solution

PAPER_ENERGY = ROOT / "models" / "solutions" / "paper-energy.json"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def small_solutions(tmp_path_factory):
    """Two of the paper's solution files, so the side-by-side table stays quick."""
    d = tmp_path_factory.mktemp("solutions")
    for name in ("paper-time.json", "paper-energy.json"):
        shutil.copy(ROOT / "models" / "solutions" / name, d / name)
    return d


# --------------------------------------------------------------------------- statistics


def test_spearman_matches_the_textbook_formula_without_ties(rng):
    x, y = rng.normal(size=40), rng.normal(size=40)
    d = np.argsort(np.argsort(x)) - np.argsort(np.argsort(y))
    n = x.size
    assert spearman_rho(x, y) == pytest.approx(1 - 6 * np.sum(d**2) / (n * (n * n - 1)), abs=1e-12)
    assert spearman_rho(x, np.exp(x)) == pytest.approx(1.0)
    assert spearman_rho(x, -x) == pytest.approx(-1.0)


def test_spearman_averages_tied_ranks():
    # x ranks 1, 2.5, 2.5, 4; y ranks 1..4: Pearson of those ranks.
    rx, ry = np.array([1, 2.5, 2.5, 4]), np.arange(1, 5.0)
    rho = spearman_rho(np.array([1.0, 2.0, 2.0, 3.0]), np.array([1.0, 2.0, 3.0, 4.0]))
    assert rho == pytest.approx(np.corrcoef(rx, ry)[0, 1])
    assert np.isnan(spearman_rho(np.ones(5), np.arange(5.0)))


def test_discordant_fraction_counts_pairs_one_by_one(rng):
    x, y = rng.integers(0, 8, size=30).astype(float), rng.normal(size=30)
    y[:5] = y[5]  # ties in y too
    disc = conc = 0
    for i, j in itertools.combinations(range(30), 2):
        s = np.sign(x[i] - x[j]) * np.sign(y[i] - y[j])
        disc += s < 0
        conc += s > 0
    assert discordant_pair_fraction(x, y) == pytest.approx(disc / (disc + conc))
    assert discordant_pair_fraction(x, x) == 0.0


@pytest.mark.slow
def test_spearman_interval_brackets_the_estimate(rng):
    x = rng.normal(size=200)
    for noise, lo_min in ((0.1, 0.95), (3.0, -0.2)):
        y = x + noise * rng.normal(size=200)
        lo, hi = spearman_interval(x, y, np.random.default_rng(0))
        assert lo_min < lo <= spearman_rho(x, y) <= hi <= 1.0
    assert spearman_interval(x, x, np.random.default_rng(0)) == (1.0, 1.0)


def test_rank_agreement_names_the_analytic_pick():
    analytic = np.array([3.0, 1.0, 2.0, 4.0])
    simulated = np.array([10.0, 30.0, 20.0, 40.0])
    st = rank_agreement(analytic, simulated)
    assert st["analytic_best_index"] == 1 and st["simulated_best_index"] == 0
    assert st["analytic_best_sim_rank"] == 3
    assert st["excess_over_sim_best"] == pytest.approx(2.0)


# --------------------------------------------------------------------------- static load


@pytest.mark.parametrize("balancing", [True, False])
def test_static_torque_equals_mujoco_inverse_dynamics_at_rest(robot, rng, balancing):
    plant = Plant(robot, 0.001, balancing)
    q = rng.uniform(robot.lower_rad, robot.upper_rad, size=(50, 6))
    zero = np.zeros_like(q)
    np.testing.assert_allclose(
        static_torque_Nm(robot, q, balancing), plant.inverse_dynamics(q, zero, zero), atol=1e-8
    )


def test_static_torque_is_the_gradient_of_potential_energy(robot, rng):
    q = rng.uniform(robot.lower_rad, robot.upper_rad, size=(10, 6))
    h = 1e-6
    grad = np.stack(
        [
            (potential_energy_J(robot, q + h * e) - potential_energy_J(robot, q - h * e)) / (2 * h)
            for e in np.eye(6)
        ],
        axis=-1,
    )
    np.testing.assert_allclose(static_torque_Nm(robot, q), grad, atol=1e-4)


def test_energy_breakdown_balances_on_the_paper_energy_cycle(robot, energy_cycle):
    q, res = energy_cycle
    eb = energy_breakdown(robot, res.summary, res.trace, q)
    analytic = np.array(eb["analytic_Ws"])
    np.testing.assert_allclose(
        analytic.sum(axis=1), evaluate_cycle(robot, q, res.trace.points_m).E_seg_Ws, rtol=1e-12
    )
    drawn, net = np.array(eb["drawn_Ws"]), np.array(eb["net_Ws"])
    assert drawn.sum() == pytest.approx(res.summary["totals"]["simulated"]["energy_drawn_Ws"])
    # Work against gravity and spring, integrated along the simulated path, is the potential change between the points.
    dpe = np.array(eb["potential_Ws"])
    np.testing.assert_allclose(
        np.array(eb["static_Ws"]).sum(axis=1), dpe, atol=0.01 * np.abs(dpe).max()
    )
    # What the motors leave in the arm beyond the potential change is friction: never negative, and the closed
    # cycle's net energy is all friction.
    losses = net.sum(axis=1) - dpe
    assert np.all(losses > -0.01 * drawn.sum(axis=1).max())
    assert dpe.sum() == pytest.approx(0.0, abs=1e-6)


def test_no_ratio_of_two_near_zero_energies(robot):
    """Our energy cycle barely turns phi and epsilon (eq. (4) charges 3e-5 and 1e-5 W*s, they draw 0.04 and
    0.009 W*s): both print as 0.00 kW*s, so their drawn / eq. (4) is '-', not 1230.92 and 858.76."""
    sol = load_solution(ROOT / "models" / "solutions" / "gaik-energy.json", robot)
    q = sol.joints_clipped(robot)
    res = simulate_cycle(robot, q, sol.points_m)
    rows = energy_rows(energy_breakdown(robot, res.summary, res.trace, q))
    ratio = {r["label"]: r["ratio_drawn"] for r in rows["joints"]}
    assert ratio["phi"] is None and ratio["epsilon"] is None
    assert all(0.2 < ratio[name] < 1.0 for name in ("omega", "theta", "psi", "rho"))
    assert rows["total"]["ratio_drawn"] == pytest.approx(
        rows["total"]["drawn_Ws"] / rows["total"]["analytic_Ws"]
    )


# --------------------------------------------------------------------------- candidates


def test_random_feasible_cycles_reach_every_reachable_point(robot, points, paper_joints):
    fallback = np.clip(paper_joints["time"], robot.lower_rad, robot.upper_rad)
    a = random_feasible_cycles(robot, points, 40, np.random.default_rng(5), fallback_rad=fallback)
    b = random_feasible_cycles(robot, points, 40, np.random.default_rng(5), fallback_rad=fallback)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (40, points.shape[0], 6)
    assert np.all((a >= robot.lower_rad) & (a <= robot.upper_rad))
    d = np.linalg.norm(tool_points(robot, a) - points, axis=-1)
    reachable = np.arange(points.shape[0]) != 8  # P9 is out of reach
    assert d[:, reachable].max() < 1e-9
    np.testing.assert_array_equal(a[:, 8], np.broadcast_to(fallback[8], (40, 6)))
    assert np.unique(a[:, 0], axis=0).shape[0] == 40  # genuinely random


def test_cycles_near_a_solution_stay_near_its_wrist(robot, points, paper_joints):
    around = np.clip(paper_joints["energy"], robot.lower_rad, robot.upper_rad)
    c = random_feasible_cycles(
        robot, points, 30, np.random.default_rng(1), around_rad=around, spread_rad=0.2
    )
    moved = np.abs(c[..., 3:] - around[None, :, 3:])
    found = np.linalg.norm(tool_points(robot, c) - points, axis=-1) < 1e-9
    assert moved[found].max() <= 0.2 + 1e-12


# --------------------------------------------------------------------------- the page


@pytest.fixture(scope="module")
def report_dirs(robot, energy_cycle, small_solutions, tmp_path_factory):
    q, res = energy_cycle
    batch = BatchSimulator(robot)
    out = []
    for k in range(2):
        d = tmp_path_factory.mktemp(f"report{k}")
        doc = build_report(
            robot,
            res,
            q,
            d,
            label="paper-energy",
            solutions_dir=small_solutions,
            candidates=20,
            seed=3,
            batch=batch,
            uncertainty=3,
            uncertainty_candidates=8,
        )
        out.append((d, doc))
    return out


@pytest.mark.slow
def test_report_writes_the_page_with_every_figure(report_dirs):
    d, doc = report_dirs[0]
    assert set(doc["figures"]) == set(FIGURE_FILES)
    html = (d / "report.html").read_text()
    md = (d / "report.md").read_text()
    for name in FIGURE_FILES.values():
        assert (d / name).read_bytes()[:8] == PNG_MAGIC
        assert f'src="{name}"' in html and f"]({name})" in md
    # The verdict comes first, before any figure.
    assert html.index('class="verdict"') < html.index("<figure>")
    assert md.index("**Verdict**") < md.index("![")
    assert len(doc["verdict"]) >= 4
    # Ten candidates per group leave rho's interval too wide to grade: the verdict says so instead.
    assert any("Too few candidates" in line for line in doc["verdict"])
    assert json.loads((d / "report.json").read_text())["format"] == "gaik-sim/energy-report@1"


@pytest.mark.slow
def test_report_numbers_come_from_the_simulation(report_dirs, energy_cycle):
    _, doc = report_dirs[0]
    _, res = energy_cycle
    tot = res.summary["totals"]
    assert doc["energy"]["total"]["drawn_Ws"] == pytest.approx(tot["simulated"]["energy_drawn_Ws"])
    assert doc["energy"]["total"]["analytic_Ws"] == pytest.approx(tot["analytic"]["E_Ws"])
    assert [r["ruckig_s"] for r in doc["time"]["cycle"]["segments"]] == [
        s["ruckig"]["duration_s"] for s in res.summary["segments"]
    ]
    cand = doc["candidates"]
    assert cand["all"]["n"] == 20 == sum(g["n"] - g["failed"] for g in cand["groups"].values())
    assert -1.0 <= cand["all"]["spearman_rho"] <= 1.0
    assert {s["label"] for s in doc["solutions"]} == {"paper-time", "paper-energy"}
    # no exact-formulation energy solutions in that folder
    assert "Absent" in doc["energy_models"]["note"]


def test_report_is_byte_identical_for_the_same_seed(report_dirs):
    (a, _), (b, _) = report_dirs
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir())
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_time_section_figures_are_the_criteria_and_the_planners(
    robot, report_dirs, energy_cycle, points
):
    """Eq. (5) from the criteria, ruckig from the summary, torque-limited from the planner simulate-cycle --motion topp
    uses; the ranking study over the energy study's candidates, its marks planned like the cycle."""
    d, doc = report_dirs[0]
    q, res = energy_cycle
    tm = doc["time"]
    crit = evaluate_cycle(robot, q, points)
    topp = plan_topp(Plant(robot, 0.001, True), q)
    rows, total = tm["cycle"]["segments"], tm["cycle"]["total"]
    np.testing.assert_allclose([r["T_p2p_s"] for r in rows], crit.T_seg_s, rtol=1e-12)
    np.testing.assert_allclose([r["topp_s"] for r in rows], topp.duration_seg_s, rtol=1e-12)
    assert total["T_p2p_s"] == pytest.approx(float(crit.T_s), rel=1e-12)
    assert total["ruckig_s"] == res.summary["totals"]["ruckig"]["duration_s"]
    assert total["topp_s"] == pytest.approx(topp.duration_s, rel=1e-12)
    assert total["topp_over_T_p2p"] == pytest.approx(topp.duration_s / float(crit.T_s))
    share = sum(p.end_s - p.start_s for p in topp.phases if p.limit == "torque") / topp.duration_s
    assert total["torque_limited_share"] == pytest.approx(share)
    st = tm["study"]
    assert st["marks"]["paper-energy"]["topp_s"] == pytest.approx(topp.duration_s, rel=1e-9)
    assert st["marks"]["paper-energy"]["eq5_s"] == pytest.approx(float(crit.T_s), rel=1e-12)
    # The same candidates as the energy study, group by group.
    for label, g in st["groups"].items():
        assert g["n"] == doc["candidates"]["groups"][label]["n"]
    near = np.array(st["groups"]["feasible cycles near this one"]["eq5_s"])
    assert st["per_group"]["feasible cycles near this one"]["eq5"]["spearman_rho"] == pytest.approx(
        spearman_rho(near, np.array(st["groups"]["feasible cycles near this one"]["topp_s"]))
    )
    assert doc["time"]["verdict"][-1].startswith("Does eq. (5) pick the fastest cycles?")
    assert doc["time"]["verdict"][-1] in doc["verdict"]
    md = (d / "report.md").read_text()
    assert "## Cycle time: eq. (5), ruckig and the torque-limited motion" in md
    assert (
        f"| cycle | {total['T_p2p_s']:.3f} | {total['ruckig_s']:.3f} | {total['topp_s']:.3f} |"
        in md
    )


def test_identical_rankings_agree_perfectly():
    t = np.array([3.0, 1.0, 2.0, 5.0])
    st = rank_agreement(t, 2 * t + 1)
    assert st["spearman_rho"] == 1.0 and st["discordant_pair_fraction"] == 0.0
    assert st["analytic_best_sim_rank"] == 1 and st["excess_over_sim_best"] == 0.0


def test_report_puts_the_meter_beside_eq4_and_the_mechanical_energy(report_dirs, energy_cycle):
    d, doc = report_dirs[0]
    _, res = energy_cycle
    el, tot = doc["electrical"], res.summary["totals"]
    assert el["total"]["electrical_Ws"] == tot["electrical"]["energy_Ws"]
    assert el["total"]["analytic_Ws"] == tot["analytic"]["E_Ws"]
    assert el["total"]["drawn_Ws"] == tot["simulated"]["energy_drawn_Ws"]
    parts = (
        "mechanical_net_Ws",
        "gear_loss_Ws",
        "copper_loss_Ws",
        "drive_loss_Ws",
        "dumped_Ws",
        "standby_Ws",
    )
    for row in el["segments"] + [el["total"]]:
        assert sum(row[k] for k in parts) == pytest.approx(row["electrical_Ws"], rel=1e-9)
    assert el["annual_kWh"] == pytest.approx(tot["electrical"]["mean_power_W"] * 8.76)
    md = (d / "report.md").read_text()
    assert (
        "## What a meter would read" in md
        and "22,000 kWh a year" in md
        and f"{el['annual_kWh']:,.0f} kWh" in md
    )
    assert any(line.startswith("A meter would read") for line in doc["verdict"])
    assert doc["solutions"][0]["E_electrical_Ws"] > doc["solutions"][0]["E_drawn_Ws"]


@pytest.mark.slow
def test_report_without_an_electrical_record_says_so(robot, energy_cycle, tmp_path):
    q, res = energy_cycle
    summary = json.loads(json.dumps(res.summary))
    del summary["totals"]["electrical"]
    for seg in summary["segments"]:
        del seg["electrical"]
    empty = tmp_path / "no-solutions"
    empty.mkdir()
    doc = build_report(
        robot,
        SimulationResult(trace=res.trace, summary=summary),
        q,
        tmp_path / "rep",
        label="old",
        solutions_dir=empty,
        candidates=0,
    )
    assert doc["electrical"] is None and "electrical" not in doc["figures"]
    assert not (tmp_path / "rep" / "electrical.png").exists()
    assert "holds no electrical record" in (tmp_path / "rep" / "report.md").read_text()


# --------------------------------------------------------------------------- the command


def _exit(main, argv, capsys):
    code = main([str(a) for a in argv])
    return code, capsys.readouterr()


@pytest.mark.slow
def test_cli_reports_on_a_simulate_cycle_run(tmp_path, small_solutions, capsys):
    run = tmp_path / "run"
    code, _ = _exit(simulate_main, ["--solution", PAPER_ENERGY, "--out", run], capsys)
    assert code == 0
    code, out = _exit(
        report_main,
        [
            "--run",
            run,
            "--candidates",
            8,
            "--solutions-dir",
            small_solutions,
            "--uncertainty",
            2,
            "--uncertainty-candidates",
            4,
            "--uncertainty-seed",
            5,
        ],
        capsys,
    )
    assert code == 0, out.err
    assert (run / "report.html").is_file() and "wrote" in out.out
    doc = json.loads((run / "report.json").read_text())
    assert doc["candidates"]["all"]["n"] == 8
    assert doc["uncertainty"]["sets"]["n"] == 2 and doc["uncertainty"]["sets"]["seed"] == 5
    assert sum(doc["uncertainty"]["cycles"]["candidates"].values()) == 4
    assert "uncertainty: 2/2 parameter sets simulated" in out.out


@pytest.mark.slow
def test_cli_solution_mode_writes_a_run_folder(tmp_path, small_solutions, capsys):
    out_dir = tmp_path / "rep"
    code, out = _exit(
        report_main,
        [
            "--solution",
            PAPER_ENERGY,
            "--out",
            out_dir,
            "--candidates",
            0,
            "--solutions-dir",
            small_solutions,
        ],
        capsys,
    )
    assert code == 0, out.err
    assert (out_dir / "summary.json").is_file() and (out_dir / "report.md").is_file()
    assert "candidates" not in json.loads((out_dir / "report.json").read_text())["figures"]


def _broken_runs(tmp_path):
    """(folder, what the error line must say) for every kind of bad run folder."""
    good = tmp_path / "good"
    assert simulate_main(["--solution", str(PAPER_ENERGY), "--out", str(good)]) == 0
    cases = [(tmp_path / "missing", "no such directory")]
    empty = tmp_path / "empty"
    empty.mkdir()
    cases.append((empty, "no summary.json"))
    other = tmp_path / "other-version"
    shutil.copytree(good, other)
    doc = json.loads((other / "summary.json").read_text())
    doc["format"] = "gaik-sim/simulation@0"
    (other / "summary.json").write_text(json.dumps(doc))
    cases.append((other, "gaik-sim/simulation@0"))
    no_trace = tmp_path / "no-trace"
    shutil.copytree(good, no_trace)
    (no_trace / "cycle.mcap").unlink()
    cases.append((no_trace, "no cycle.mcap"))
    damaged = tmp_path / "damaged"
    shutil.copytree(good, damaged)
    data = (damaged / "cycle.mcap").read_bytes()
    (damaged / "cycle.mcap").write_bytes(data[: len(data) // 3])
    cases.append((damaged, "cycle.mcap"))
    gutted = tmp_path / "gutted"
    shutil.copytree(good, gutted)
    doc = json.loads((gutted / "summary.json").read_text())
    del doc["segments"]
    (gutted / "summary.json").write_text(json.dumps(doc))
    cases.append((gutted, "missing segments"))
    bad_json = tmp_path / "bad-json"
    shutil.copytree(good, bad_json)
    (bad_json / "summary.json").write_text("{")
    cases.append((bad_json, "not valid JSON"))
    return cases


@pytest.mark.slow
def test_cli_bad_run_folders_exit_2_with_one_line(tmp_path, capsys):
    cases = _broken_runs(tmp_path)
    capsys.readouterr()
    for folder, needle in cases:
        code, out = _exit(report_main, ["--run", folder, "--candidates", 0], capsys)
        assert code == 2, folder
        lines = out.err.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], (folder, out.err)
        assert "Traceback" not in out.err
        assert not (folder / "report.html").exists()


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["--run", "x", "--solution", "y"],
        ["--run", "x", "--candidates", "-1"],
        ["--run", "x", "--uncertainty", "-1"],
        ["--run", "x", "--uncertainty", "many"],
        ["--run", "x", "--uncertainty-seed", "-3"],
    ],
)
def test_cli_usage_errors(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        report_main(argv)
    assert exc.value.code == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.parametrize("extra", [["--timestep", "0.002"], ["--no-balancing"]])
def test_cli_refuses_simulation_options_with_a_run_folder(tmp_path, extra, capsys):
    code, out = _exit(report_main, ["--run", tmp_path, "--candidates", 0, *extra], capsys)
    assert (
        code == 2
        and "apply only with --solution" in out.err
        and len(out.err.strip().splitlines()) == 1
    )


@pytest.mark.slow
def test_cli_reports_on_a_topp_run_folder(tmp_path, small_solutions, capsys):
    """A --motion topp run: the time section takes its torque-limited figures from the run, the page
    names the motion."""
    run = tmp_path / "run"
    code, out = _exit(
        simulate_main, ["--solution", PAPER_ENERGY, "--out", run, "--motion", "topp"], capsys
    )
    assert code == 0, out.err
    code, out = _exit(
        report_main, ["--run", run, "--candidates", 0, "--solutions-dir", small_solutions], capsys
    )
    assert code == 0, out.err
    summary = json.loads((run / "summary.json").read_text())
    doc = json.loads((run / "report.json").read_text())
    assert (
        doc["settings"]["motion"] == "topp"
        and doc["time"]["cycle"]["source"] == "the run (--motion topp)"
    )
    assert [r["topp_s"] for r in doc["time"]["cycle"]["segments"]] == [
        s["topp"]["duration_s"] for s in summary["segments"]
    ]
    assert doc["time"]["cycle"]["total"]["topp_s"] == pytest.approx(
        summary["totals"]["topp"]["duration_s"], rel=1e-12
    )
    assert doc["energy"]["total"]["drawn_Ws"] == pytest.approx(
        summary["totals"]["simulated"]["energy_drawn_Ws"]
    )
    md = (run / "report.md").read_text()
    assert "torque-limited time-optimal motion" in md and "simulated along ruckig motions" in md
    # The re-planned motion must be the one recorded: a summary whose segments end elsewhere is refused.
    summary["segments"][2]["end_s"] += 0.01
    (run / "summary.json").write_text(json.dumps(summary))
    (run / "report.html").unlink()
    code, out = _exit(report_main, ["--run", run, "--candidates", 0], capsys)
    assert (
        code == 2 and "re-planned topp motion" in out.err and len(out.err.strip().splitlines()) == 1
    )
    assert not (run / "report.html").exists()
    # A topp run without the topp blocks the time section reads.
    del summary["segments"][4]["topp"]["phases"][0]["joint"]
    (run / "summary.json").write_text(json.dumps(summary))
    code, out = _exit(report_main, ["--run", run, "--candidates", 0], capsys)
    assert code == 2 and "missing segments[4].topp.phases[0].joint" in out.err
    assert not (run / "report.html").exists()


# --------------------------------------------------------------------------- the screenshot


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian chromium not installed")
def test_screenshot_script_renders_the_page(report_dirs, tmp_path):
    d, _ = report_dirs[0]
    shot = load_script("40_report_screenshot.py")
    png = shot.screenshot(d / "report.html", tmp_path / "page.png", width=1000, height=1400)
    data = png.read_bytes()
    assert data[:8] == PNG_MAGIC
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (width, height) == (1000, 1400)


def test_screenshot_script_fails_cleanly_on_a_missing_page(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "40_report_screenshot.py"),
            str(tmp_path / "none.html"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "not found" in proc.stderr


@pytest.mark.slow
def test_energy_study_script_times_a_small_report(tmp_path):
    script = load_script("41_energy_study.py")
    res = script.study(PAPER_ENERGY, tmp_path / "study", candidates=4)
    assert res["wall_s"] > 0 and res["doc"]["candidates"]["all"]["n"] == 4
    text = script.format_study("paper-energy", res["wall_s"], res["doc"])
    assert "rho=" in text and "4 candidates" in text and "torque-limited" in text


@pytest.mark.slow
def test_simulate_cycle_report_option_writes_the_page(tmp_path, capsys):
    run = tmp_path / "run"
    code, out = _exit(
        simulate_main,
        ["--solution", PAPER_ENERGY, "--out", run, "--report", "--report-candidates", 4],
        capsys,
    )
    assert code == 0, out.err
    assert f"wrote {run / 'report.html'}" in out.out
    doc = json.loads((run / "report.json").read_text())
    assert doc["label"] == "paper-energy" and doc["candidates"]["all"]["n"] == 4


def _numbers(doc):
    """Every number of a report.json, in document order."""
    if isinstance(doc, dict):
        return [x for v in doc.values() for x in _numbers(v)]
    if isinstance(doc, list):
        return [x for v in doc for x in _numbers(v)]
    return [float(doc)] if isinstance(doc, (int, float)) and not isinstance(doc, bool) else []


@pytest.mark.slow
def test_a_report_on_a_solution_is_the_simulate_cycle_report_and_the_recording_is_float32(
    tmp_path, capsys
):
    """energy-report --solution reports on the simulated trace, as simulate-cycle --report does (the same
    bytes); a report on the run folder reads the recording's float32 traces back: every number within
    float32's precision of the trace's, not all equal."""
    sim, rep, back = tmp_path / "sim", tmp_path / "rep", tmp_path / "back"
    code, out = _exit(
        simulate_main,
        ["--solution", PAPER_ENERGY, "--out", sim, "--report", "--report-candidates", 4],
        capsys,
    )
    assert code == 0, out.err
    for argv in (["--solution", PAPER_ENERGY, "--out", rep], ["--run", sim, "--out", back]):
        code, out = _exit(report_main, [*argv, "--candidates", 4], capsys)
        assert code == 0, out.err
    for name in ("report.json", "report.md", "summary.json"):
        assert (rep / name).read_bytes() == (sim / name).read_bytes(), name
    a = np.array(_numbers(json.loads((sim / "report.json").read_text())))
    b = np.array(_numbers(json.loads((back / "report.json").read_text())))
    assert a.shape == b.shape
    scale = np.maximum(np.abs(a), 1e-3 * np.abs(a).max())
    assert np.max(np.abs(a - b) / scale) < 1e-6
    assert not np.array_equal(a, b)


@pytest.mark.slow
def test_cli_takes_the_final_ga_population_beside_the_solution(tmp_path, small_solutions, capsys):
    from gaik_sim.cli.optimize import main as optimize_main

    best = tmp_path / "opt" / "best.json"
    code, _ = _exit(
        optimize_main,
        [
            "--objective",
            "energy",
            "--formulation",
            "paper",
            "--generations",
            2,
            "--out",
            best,
            "--quiet",
        ],
        capsys,
    )
    assert code == 0 and (tmp_path / "opt" / "best.checkpoint.json").is_file()
    code, out = _exit(
        report_main,
        [
            "--solution",
            best,
            "--out",
            tmp_path / "rep",
            "--candidates",
            12,
            "--solutions-dir",
            small_solutions,
        ],
        capsys,
    )
    assert code == 0, out.err
    doc = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert doc["settings"]["population"] == "best.checkpoint.json"
    assert doc["candidates"]["groups"]["final GA population"]["n"] == 4  # a third of the candidates
    # An explicit --population that is not a checkpoint: one line, exit 2.
    code, out = _exit(
        report_main,
        ["--solution", best, "--out", tmp_path / "rep2", "--population", best, "--candidates", 4],
        capsys,
    )
    assert (
        code == 2
        and "optimize-cycle checkpoint" in out.err
        and len(out.err.strip().splitlines()) == 1
    )
    assert not (tmp_path / "rep2").exists()  # refused before anything was simulated


@pytest.mark.slow
def test_report_compares_the_two_energy_models_winners(
    robot, energy_cycle, paper_joints, points, tmp_path
):
    """Two exact-formulation energy optima, one per energy model (as optimize-cycle records them), side by side."""
    from gaik_sim.solution import save_solution, solution_document

    d = tmp_path / "solutions"
    for name, table, model in (
        ("gaik-energy", "energy", "analytic"),
        ("gaik-energy-simulated", "combined", "simulated"),
    ):
        q = np.clip(paper_joints[table], robot.lower_rad, robot.upper_rad)
        save_solution(
            d / f"{name}.json",
            solution_document(
                robot,
                q,
                points,
                objective="energy",
                formulation="exact",
                optimizer={"energy_model": model},
            ),
        )
    q, res = energy_cycle
    doc = build_report(
        robot, res, q, tmp_path / "rep", label="paper-energy", solutions_dir=d, candidates=0
    )
    em = doc["energy_models"]
    assert (
        em["analytic"]["label"] == "gaik-energy"
        and em["simulated"]["label"] == "gaik-energy-simulated"
    )
    by_label = {s["label"]: s for s in doc["solutions"]}
    assert em["simulated"]["E_drawn_Ws"] == by_label["gaik-energy-simulated"]["E_drawn_Ws"]
    assert any(
        line.startswith("Optimising simulated energy instead of eq. (4)") for line in doc["verdict"]
    )
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "| simulated energy | gaik-energy-simulated |" in md


@pytest.mark.slow
def test_report_warns_when_the_drives_saturate(
    robot, paper_joints, points, small_solutions, tmp_path
):
    """Without the balancing unit axis 2 cannot hold the arm: the verdict must say the simulation left the path."""
    q = np.clip(paper_joints["energy"], robot.lower_rad, robot.upper_rad)
    res = simulate_cycle(robot, q, points, balancing=False)
    assert res.summary["totals"]["simulated"]["tracking_error_max_rad"] > 0.05
    doc = build_report(
        robot, res, q, tmp_path, label="paper-energy", solutions_dir=small_solutions, candidates=0
    )
    caution = [line for line in doc["verdict"] if line.startswith("Caution")]
    assert len(caution) == 1 and "different motion" in caution[0]
    assert "which is all friction" not in doc["verdict"][0]
    # Nor can any torque-limited motion: the time section says why instead of a time.
    assert (
        "no motion within the torque limits exists (segment P1->P2: theta needs"
        in doc["time"]["verdict"][0]
    )


def test_the_docs_quote_the_pages_eq4_comparison_of_the_energy_winners(robot):
    """docs/energy-report.md's '1.6 % less (28.98 against 29.46 kW*s)' is what the page computes
    from the solution files."""
    from gaik_sim.report.render.fmt import change_text as _change
    from gaik_sim.solution import load_solution

    solutions = ROOT / "models" / "solutions"
    E = {
        name: float(evaluate_cycle(robot, s.joints_rad, s.points_m).E_Ws)
        for name in ("gaik-energy", "gaik-energy-simulated")
        for s in [load_solution(solutions / f"{name}.json", robot)]
    }
    a, s = E["gaik-energy"], E["gaik-energy-simulated"]
    quoted = f"rates {_change(a, s)} ({a / 1e3:.2f} against {s / 1e3:.2f} kW*s"
    assert quoted in " ".join((ROOT / "docs" / "energy-report.md").read_text().split()), quoted


# --------------------------------------------------------------------------- uncertainty bands


def test_report_gives_every_headline_figure_as_a_band(report_dirs, energy_cycle):
    d, doc = report_dirs[0]
    _, res = energy_cycle
    u = doc["uncertainty"]
    assert u["sets"]["n"] == 3 and len(u["sets"]["values"]) == 3
    assert {
        "energy_drawn_Ws",
        "drawn_over_eq4",
        "electrical_over_eq4",
        "rho_wide",
        "rho_near",
        "eq4_pick_rank_wide",
        "ruckig_over_eq5",
        "peak_torque_ratio",
    } <= set(u["figures"])
    for name, b in u["figures"].items():
        assert b["p05"] <= b["median"] <= b["p95"] and b["sets"] == 3, name
        assert np.nanmin(u["per_set"][name]) <= b["p05"] and b["p95"] <= np.nanmax(
            u["per_set"][name]
        )
    tot = res.summary["totals"]
    # The nominal column is the batch evaluator's inverse dynamics with the nominal data: the forward run's figures
    # to the 0.12 % the two agree on a tracked cycle.
    nominal = u["figures"]
    assert nominal["drawn_over_eq4"]["nominal"] == pytest.approx(
        tot["simulated"]["energy_drawn_Ws"] / tot["analytic"]["E_Ws"], rel=5e-3
    )
    assert nominal["energy_electrical_Ws"]["nominal"] == pytest.approx(
        tot["electrical"]["energy_Ws"], rel=5e-3
    )
    assert nominal["ruckig_over_eq5"]["nominal"] == pytest.approx(
        tot["ruckig"]["duration_s"] / tot["analytic"]["T_s"], rel=1e-9
    )
    # Without the two energy-model optima among the solution files there is no saving to band, nor its conclusion.
    assert (
        "simulated_winner_saving" not in u["figures"]
        and "simulated_winner_saves" not in u["conclusions"]
    )
    assert set(u["conclusions"]) <= set(CONCLUSIONS) and all(
        0.0 <= v <= 1.0 for v in u["conclusions"].values()
    )
    peak = np.array(u["per_set"]["peak_torque_ratio"])
    assert (
        u["saturated"]["count"] == int(np.sum(peak > 1.0))
        and u["saturated"]["sets"] == np.flatnonzero(peak > 1.0).tolist()
    )
    md = (d / "report.md").read_text()
    assert "## How robust the figures are: 3 parameter sets" in md and "Saturation: in" in md
    assert any(line.startswith("Over 3 parameter sets") for line in doc["verdict"])
    # link3's centre of mass off its x axis has a zero-width range: constant, so never influential.
    for name in ("links[link3].com_m[1]", "links[link3].com_m[2]"):
        assert all(s[name] == 0.0 for s in u["sensitivity"].values())
        assert not any(name in ps for ps in u["influential"].values())


def test_bands_collapse_onto_the_nominal_figures_with_every_range_zero_width(
    robot, energy_cycle, small_solutions
):
    q, res = energy_cycle
    pinned = dataclasses.replace(
        robot,
        ranges=tuple(dataclasses.replace(r, low=r.nominal, high=r.nominal) for r in robot.ranges),
    )
    points = res.trace.points_m
    groups = {
        "random feasible cycles": random_feasible_cycles(
            robot, points, 4, np.random.default_rng(2), fallback_rad=q
        ),
        "feasible cycles near this one": random_feasible_cycles(
            robot, points, 4, np.random.default_rng(3), around_rad=q
        ),
    }
    named = {
        "paper-energy": q,
        "paper-time": load_solution(small_solutions / "paper-time.json", robot).joints_clipped(
            robot
        ),
    }
    cycles = set_cycles(points, groups, named, "paper-energy", ("paper-time", "paper-energy"), 8)
    u = uncertainty_study(pinned, cycles, 3, seed=1)
    assert u["sets"]["varied"] == 0 and len(u["figures"]) >= 10
    for name, b in u["figures"].items():
        assert b["median"] == b["p05"] == b["p95"] == b["nominal"], name
    assert all(v in (0.0, 1.0) for v in u["conclusions"].values())
    assert all(all(v == 0.0 for v in s.values()) for s in u["sensitivity"].values())
    assert all(not ps for ps in u["influential"].values())
    for r in u["named"].values():
        assert (
            r["energy_drawn_Ws"]["median"]
            == r["energy_drawn_Ws"]["nominal"]
            == r["energy_drawn_Ws"]["p95"]
        )


def test_sensitivity_names_the_parameter_that_moves_a_figure_and_never_a_constant_one(rng):
    n = 64
    values = np.column_stack([rng.random(n), np.full(n, 0.5), rng.random(n), rng.random(n)])
    widths = np.array([1.0, 0.0, 1.0, 1.0])
    # Parameter 3 copies parameter 0 in 70 % of the sets: it correlates with the figure without moving it.
    values[: int(0.7 * n), 3] = values[: int(0.7 * n), 0]
    figure = 3.0 * values[:, 0] + 0.1 * rng.random(n)
    figure[5] = np.nan  # a set without the figure is left out, not counted
    rho = sensitivity(values, widths, figure)
    assert rho[0] > 0.95 and rho[1] == 0.0 and abs(rho[2]) < 0.4 and rho[3] > chance_rho(n, 3)
    assert influential(values, widths, figure, chance_rho(n, 3)) == [0]
    assert influential(values, widths, np.full(n, 2.0), chance_rho(n, 3)) == []
    assert chance_rho(64, 65) > chance_rho(64, 1) > chance_rho(256, 1) and chance_rho(
        2, 5
    ) == float("inf")


@pytest.mark.parametrize(
    "old, new, needle",
    [
        (
            r"^mass_kg_range = \[480.0, 720.0\]$",
            "mass_kg_range = [620.0, 720.0]",
            "excludes the nominal mass_kg = 600.0",
        ),
        (
            r"^mass_kg_range = \[480.0, 720.0\]$",
            "mass_kg_range = [480.0]",
            "expected [low, high] with low <= high",
        ),
        (r"^mass_kg_range = \[480.0, 720.0\]$", 'mass_kg_range = ["a", 720.0]', "mass_kg_range"),
        (
            r"^com_m_range = .*$",
            "com_m_range = [[-0.45, -0.25]]",
            "expected a list of 3 [low, high] pairs",
        ),
    ],
)
def test_cli_uncertainty_refuses_a_bad_range_writing_nothing(tmp_path, old, new, needle, capsys):
    robot_file = mutated_robot_file(tmp_path, old, new)
    out_dir = tmp_path / "rep"
    code, out = _exit(
        report_main,
        ["--solution", PAPER_ENERGY, "--out", out_dir, "--robot", robot_file, "--uncertainty", 4],
        capsys,
    )
    lines = out.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and needle in lines[0] and "Traceback" not in out.err
    assert not out_dir.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["robot.toml"]


@pytest.mark.slow
def test_uncertainty_benchmark_script_profiles_a_parameter_set():
    parts = load_script("43_uncertainty_report.py").profile_sets(1, 4)
    assert set(parts) >= {
        "robot (parameter_sets)",
        "BatchSimulator(robot)",
        "rank statistics",
        "meter (3 cycles)",
    }
    assert all(v >= 0.0 for v in parts.values()) and any(k.startswith("evaluate (") for k in parts)


def test_an_optimum_over_parameter_sets_is_compared_with_its_nominal_twin(
    robot, energy_cycle, small_solutions
):
    q, res = energy_cycle
    row = {
        "objective": "energy",
        "formulation": "exact",
        "energy_model": "simulated",
        "uncertainty": 0,
        "E_drawn_Ws": 1.0,
        "E_analytic_Ws": 2.0,
        "peak_torque_ratio": 0.5,
    }
    solutions = [
        {**row, "label": "gaik-energy", "energy_model": "analytic"},
        {**row, "label": "gaik-energy-simulated"},
        {**row, "label": "gaik-energy-robust", "uncertainty": 8},
    ]
    assert robust_pair(solutions) == ("gaik-energy-robust", "gaik-energy-simulated")
    assert robust_pair(solutions[:2]) is None
    assert energy_model_winners(solutions, 0.001)["simulated"]["label"] == "gaik-energy-simulated"
    assert (
        uncertainty_of({"optimizer": {"settings": {"uncertainty": 8}}})
        == 8
        == uncertainty_of({"optimizer": {"uncertainty": 8}})
    )
    assert (
        uncertainty_of({"optimizer": {}})
        == 0
        == uncertainty_of({"optimizer": {"uncertainty": True}})
    )
    # The same cycle under both names saves exactly nothing in every set: the conclusion fails robustly.
    other = load_solution(small_solutions / "paper-time.json", robot).joints_clipped(robot)
    named = {"paper-energy": q, "gaik-energy-robust": other, "gaik-energy-simulated": other}
    cycles = set_cycles(
        res.trace.points_m, {}, named, "paper-energy", None, 0, robust=robust_pair(solutions)
    )
    u = uncertainty_study(robot, cycles, 2, seed=0)
    assert (
        u["figures"]["robust_winner_saving"]["p95"]
        == 0.0
        == u["figures"]["robust_winner_saving_electrical"]["p05"]
    )
    assert u["conclusions"]["robust_winner_saves"] == 0.0
    assert conclusion_sentence(u, "robust_winner_saves").startswith(
        "Robust, the other way: the energy optimum over"
    )


def test_the_energy_bound_line_reads_a_bound_file(tmp_path):
    """report.bounds: each solution's distance from a bound file's bound; none without a file; a bad file refused."""
    from gaik_sim.errors import InputError
    from gaik_sim.report.studies.bounds import energy_bound

    sols = [{"label": "a", "E_analytic_Ws": 30000.0}, {"label": "b", "E_analytic_Ws": 25000.0}]
    path = tmp_path / "energy.json"
    assert energy_bound(sols, path) is None
    doc = {
        "format": "gaik-sim/bound@1",
        "objective": "energy",
        "bound": 27000.0,
        "gap": 0.068,
        "best_known": {"value": 28982.0, "solution": "models/solutions/gaik-energy.json"},
    }
    path.write_text(json.dumps(doc))
    eb = energy_bound(sols, path)
    assert eb["bound_Ws"] == 27000.0 and eb["distance"] == {"a": 0.1, "b": -0.08}
    from gaik_sim.report.render.page import render_markdown
    from gaik_sim.report.render.sections import solution_blocks

    row = {
        "label": "a",
        "T_analytic_s": 9.7,
        "T_ruckig_s": 10.0,
        "A_rad": 28.3,
        "E_analytic_Ws": 30000.0,
        "E_drawn_Ws": 12000.0,
        "E_net_Ws": 11000.0,
        "E_electrical_Ws": None,
        "D_analytic_m": 0.052,
        "D_simulated_m": 0.052,
    }
    md = render_markdown(
        solution_blocks({"solutions": [row], "figures": {"solutions": "s.png"}, "energy_bound": eb})
    )
    assert (
        "27,000 W·s, 6.80 % below the best known 28,982 W·s" in md and "a +10.0 %; b -8.0 %" in md
    )
    for bad in ({**doc, "objective": "angle"}, {**doc, "bound": None}, {**doc, "format": "x"}):
        path.write_text(json.dumps(bad))
        with pytest.raises(InputError):
            energy_bound(sols, path)
