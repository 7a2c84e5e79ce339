"""Wrist cells (gaik_sim.bound.wrist), on every shipped arm: the interval forward kinematics of the wrist, the
enclosure of the arm joints, the states of a point, the pair costs against true segments, and the bound
against feasible cycles and the exact search's best."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gaik_sim.bound.ring import pair_cost
from gaik_sim.bound.search import CELL_FAMILIES, BoundSearch, node_costs
from gaik_sim.bound.settings import BoundSettings, default_settings, wrist_settings
from gaik_sim.bound.wrist import (
    initial_wrist_cells,
    joint_pieces,
    moving_wrist_joints,
    reach_box,
    split_wrist_cells,
    wrist_arm_enclosure,
    wrist_point_states,
    wrist_weights,
)
from gaik_sim.cli.bound import main as bound_main
from gaik_sim.criteria.paper import evaluate_cycle, objective_value
from gaik_sim.jobs.bound import solution_file
from gaik_sim.kinematics.forward import tool_points
from gaik_sim.kinematics.inverse import arm_from_reach, reach_vector
from gaik_sim.model.points import load_points, points_path_for
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.problems.analytic import ExactProblem
from gaik_sim.report import random_feasible_cycles
from gaik_sim.solution import load_solution

ROBOTS = ("irb6400fhd", "irb2400-10", "fanuc-r2000ic-165f", "ur10e")


@pytest.fixture(scope="module", params=ROBOTS)
def arm(request):
    return load_robot(MODELS_DIR / f"{request.param}.toml")


def _configurations(robot, rng, n):
    return rng.uniform(robot.lower_rad, robot.upper_rad, (n, 6))


def _wrist_boxes(rng, q, max_width):
    w = 10 ** rng.uniform(-9, np.log10(max_width), q.shape)
    a = rng.uniform(0, 1, q.shape)
    return q - a * w, q + (1 - a) * w


def _in_pieces(q, lo, hi, robot):
    """Whether angles q (M, 3) of joints 1-3 lie in one of the pieces of the unwrapped rows lo..hi (M, 3)."""
    inside = np.ones(len(q), dtype=bool)
    for j in range(3):
        plo, phi, pok = joint_pieces(lo[:, j], hi[:, j], robot.lower_rad[j], robot.upper_rad[j])
        inside &= np.any(pok & (plo <= q[:, j, None]) & (q[:, j, None] <= phi), axis=1)
    return inside


def test_reach_box_holds_the_reach_of_every_wrist_in_the_box(arm, rng):
    q = _configurations(arm, rng, 4000)[:, 3:]
    lo, hi = _wrist_boxes(rng, q, 0.5)
    box = reach_box(arm, lo, hi)
    for _ in range(10):
        u = reach_vector(arm, rng.uniform(lo, hi))
        for k in range(3):
            assert np.all((box[k][0] <= u[:, k]) & (u[:, k] <= box[k][1]))
    flat = reach_box(arm, q, q)  # a point box: the float chain, within the outward rounding
    u = reach_vector(arm, q)
    for k in range(3):
        assert np.all(flat[k][0] <= u[:, k]) and np.all(u[:, k] <= flat[k][1])
        assert np.max(flat[k][1] - flat[k][0]) < 1e-12


def test_arm_enclosure_holds_every_configuration_in_its_branch(arm, rng):
    """For random configurations inside the ranges, wrist boxes up to 0.5 rad and tool-point boxes up to
    5 cm about their tool points: each configuration's joints 1-3 lie in the branch arm_from_reach puts
    them in (the rows of the closed form that reproduce them), among that branch's pieces; near the
    axes and singular elbows included."""
    M = 6000
    q = _configurations(arm, rng, M)
    q[: M // 10, 2] = 0.0  # some straight elbows
    p = tool_points(arm, q)
    half = 10 ** rng.uniform(-7, np.log10(0.05), (M, 1))
    lo_w, hi_w = _wrist_boxes(rng, q[:, 3:], 0.5)
    lo, hi, ok = wrist_arm_enclosure(arm, reach_box(arm, lo_w, hi_w), p - half, p + half)
    held = np.zeros(M, dtype=bool)
    for b in range(4):
        held |= ok[:, b] & _in_pieces(q[:, :3], lo[:, b], hi[:, b], arm)
    assert np.all(held)
    # and in the branch the closed form puts it in, where the float closed form reproduces it
    arm_rows, _ = arm_from_reach(arm, p, reach_vector(arm, q[:, 3:]))
    d = np.abs(np.angle(np.exp(1j * (arm_rows - q[:, None, :3])))).max(axis=2)
    rows = np.flatnonzero(np.nanmin(d, axis=1) < 1e-6)
    assert len(rows) > 0.9 * M
    branch = np.nanargmin(d[rows], axis=1)
    assert np.all(ok[rows, branch])
    assert np.all(_in_pieces(q[rows, :3], lo[rows, branch], hi[rows, branch], arm))


def test_point_states_hold_every_configuration_of_their_cells(arm, rng):
    """States of points that are tool points of random configurations, in a ball of 2e-6 m and one of 5 cm
    (cut into boxes): each configuration lies in a state of its cell, every joint inside the state's
    intervals, at a distance bound of 0."""
    cells = split_wrist_cells(initial_wrist_cells(arm, 1.0), np.ones(3))
    # a 5 cm ball: boxes no smaller than 1 cm, or every box of it would be kept (the arm reaches all of it)
    coarse = BoundSettings(cells="wrist", subcells=2, ball_subcells=2, min_p_side_m=0.01)
    for radius, settings, n in ((2e-6, wrist_settings("energy"), 20), (0.05, coarse, 5)):
        q = _configurations(arm, rng, n)
        centre = tool_points(arm, q)
        for i in range(len(q)):
            lo, hi, c, R, cell, dist = wrist_point_states(arm, cells, centre[i], radius, settings)
            assert np.all(c == 0) and np.all(R == 0) and np.all(dist >= 0)
            mine = np.flatnonzero(
                np.all((cells[:, 0::2] <= q[i, 3:]) & (q[i, 3:] <= cells[:, 1::2]), axis=1)
            )
            held = np.isin(cell, mine) & np.all((lo <= q[i]) & (q[i] <= hi), axis=1)
            assert held.any()
            assert dist[held].min() <= 1e-12


def test_pair_costs_never_exceed_the_segment_costs_of_configurations_they_hold(arm, rng):
    """The wrist cells' weights are the objectives' own segment costs: the pair cost of two states is never
    above the criterion of a segment between configurations they hold, for T, A, E and FF_combined's
    segment part (plus half of each node cost, a lower bound of D_scale * distance)."""
    q = _configurations(arm, rng, 2)
    points = tool_points(arm, q)
    for objective in ("time", "angle", "energy", "combined"):
        prob = ExactProblem(arm, points, objective)
        w, ww, mode = wrist_weights(prob)
        cells = initial_wrist_cells(arm, 0.3)
        cells = cells[rng.choice(len(cells), min(len(cells), 400), replace=False)]
        st = [
            wrist_point_states(arm, cells, points[j], 2e-6, wrist_settings(objective))
            for j in range(2)
        ]
        for _ in range(300):
            pick = [int(rng.integers(len(s[0]))) for s in st]
            x = [rng.uniform(s[0][k], s[1][k]) for s, k in zip(st, pick, strict=True)]
            d = np.abs(x[1] - x[0])
            e = arm.energy_Ws_per_deg * np.degrees(d)
            if objective == "time":
                true = np.max(d / np.radians(arm.velocity_deg_s))
            elif objective == "angle":
                true = d.sum()
            elif objective == "energy":
                true = e.sum()
            else:
                wt = prob.weights
                true = (
                    wt.combined_E * wt.E_scale * e.sum()
                    + wt.combined_T * np.max(d / np.radians(arm.velocity_deg_s))
                    + wt.combined_A * d.sum()
                )
            ends = []
            for s, k in zip(st, pick, strict=True):
                node = (node_costs(prob, s[5][k]),) if mode == 2 else ()
                ends.append((s[0][k], s[1][k], s[2][k], s[3][k], *node))
            cost = pair_cost(*ends, w, ww, mode)
            node_part = 0.0 if mode != 2 else 0.5 * (ends[0][4] + ends[1][4])
            assert cost - node_part <= true * (1 + 1e-12) + 1e-12
            # states of one configuration each cost the segment itself: the weights are the criteria's
            one = [(xi, xi, np.zeros(3), 0.0, *((0.0,) if mode == 2 else ())) for xi in x]
            assert pair_cost(*one, w, ww, mode) == pytest.approx(true, rel=1e-9)


def test_wrist_cells_split_and_start_inside_the_ranges(arm):
    cells = initial_wrist_cells(arm, 1.0)
    lo, hi = arm.lower_rad[3:], arm.upper_rad[3:]
    assert np.all(cells[:, 0::2] >= lo) and np.all(cells[:, 1::2] <= hi)
    moving = moving_wrist_joints(arm)
    width = cells[:, 1::2] - cells[:, 0::2]
    assert np.all(width[:, moving] <= 1.0 + 1e-12)
    assert np.all(width[:, ~moving] == (hi - lo)[~moving])
    # a joint left whole does not move the tool point: the tool lies on its axis
    q = _configurations(arm, np.random.default_rng(1), 200)[:, 3:]
    turned = q.copy()
    turned[:, ~moving] += 1.0
    assert np.abs(reach_vector(arm, turned) - reach_vector(arm, q)).max() < 1e-12
    assert moving[
        :2
    ].all()  # joints 4 and 5 carry the wrist; the paper's tool is off joint 6's axis
    assert moving[2] == (arm.name == "abb-irb6400fhd")
    volume = np.prod(cells[:, 1::2] - cells[:, 0::2], axis=1)
    assert volume.sum() == pytest.approx(np.prod(hi - lo), rel=1e-12)
    kids = split_wrist_cells(cells, np.array([1.0, 2.0, 0.5]))
    kv = np.prod(kids[:, 1::2] - kids[:, 0::2], axis=1).reshape(-1, 2).sum(1)
    assert kv == pytest.approx(volume, rel=1e-12)
    assert np.all(kids.reshape(-1, 2, 6)[:, :, 0::2].min(1) == cells[:, 0::2])
    assert np.all(kids.reshape(-1, 2, 6)[:, :, 1::2].max(1) == cells[:, 1::2])


@pytest.mark.parametrize("family", sorted(CELL_FAMILIES))
def test_every_cell_family_runs_the_bound_below_the_committed_cycle(family, robot, points):
    """The registry of cell families, one test over all: on the paper's arm each gives a valid, positive bound
    of the energy below the committed cycle and keeps its state (cells of its width) across a reload."""
    prob = ExactProblem(robot, points, "energy")
    sol = load_solution(MODELS_DIR / "solutions" / "gaik-energy.json", robot)
    best = float(prob.evaluate(sol.joints_rad.reshape(1, -1))[0])
    settings = wrist_settings("energy") if family == "wrist" else default_settings("energy")
    search = BoundSearch(prob, best, settings, reference=sol.joints_rad)
    for _ in range(2):
        search.step()
    assert 0 < search.bound <= best
    assert all(c.shape[1] == CELL_FAMILIES[family].width for c in search.cells)
    again = BoundSearch(prob, best, settings, reference=sol.joints_rad)
    again.load_state_dict(search.state_dict())
    again.step()
    search.step()
    assert again.bound == search.bound


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS[1:])
def test_bound_on_another_arm_never_exceeds_its_feasible_cycles(name, rng):
    """On the makers' arms (their own points): after a few iterations the bound of every objective is
    positive and below the committed best known cycles (models/solutions/<arm>/) and 300 random feasible
    cycles, near and far."""
    path = MODELS_DIR / f"{name}.toml"
    robot, points = load_robot(path), load_points(points_path_for(path))
    committed = {
        o: load_solution(solution_file(robot, o, None), robot).joints_rad
        for o in ("time", "angle", "energy", "combined")
    }
    prob = ExactProblem(robot, points, "angle")
    cycles = np.concatenate(
        [
            random_feasible_cycles(robot, points, 200, rng, fallback_rad=prob.nearest_q_rad),
            random_feasible_cycles(
                robot,
                points,
                100,
                rng,
                around_rad=committed["angle"],
                spread_rad=0.05,
                fallback_rad=committed["angle"],
            ),
            np.array(list(committed.values())),
        ]
    )
    # the UR10e's DP is slow (five joints of +-360 deg, docs/bounds.md): one objective, one iteration
    for objective in ("angle",) if name == "ur10e" else ("time", "angle", "energy", "combined"):
        prob = ExactProblem(robot, points, objective)
        best = float(prob.evaluate(committed[objective].reshape(1, -1))[0])
        search = BoundSearch(
            prob, best, default_settings(objective, robot), reference=committed[objective]
        )
        assert search.settings.cells == "wrist"
        for _ in range(1 if name == "ur10e" else 3):
            search.step()
        values = prob.evaluate(cycles.reshape(len(cycles), -1))
        feasible = np.isfinite(values)
        assert feasible.sum() >= 250
        assert 0 < search.bound <= best
        assert np.all(values[feasible] >= search.bound)
        if objective == "combined":  # FF_combined of the paper's criteria, D included
            crit = evaluate_cycle(robot, committed["combined"], points)
            assert float(objective_value(crit, "combined", prob.weights)) >= search.bound


@pytest.mark.slow
def test_cli_bounds_another_arm_and_resumes_as_a_straight_run(tmp_path, capsys):
    """bound-cycle on the IRB 2400 (its own points, a best known cycle from --solution): wrist cells, the
    settings recorded, and 1 + 1 iterations equal to 2 straight."""
    from gaik_sim.cli.optimize import main as optimize_main

    sol = tmp_path / "best.json"
    arm = str(MODELS_DIR / "irb2400-10.toml")
    assert (
        optimize_main(
            [
                "--robot",
                arm,
                "--formulation",
                "exact",
                "--objective",
                "angle",
                "--time-limit",
                "10",
                "--out",
                str(sol),
                "--quiet",
            ]
        )
        == 0
    )
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    common = ["--robot", arm, "--objective", "angle", "--solution", str(sol), "--quiet"]
    assert bound_main([*common, "--iterations", "2", "--out", str(a)]) == 0
    assert bound_main([*common, "--iterations", "1", "--out", str(b)]) == 0
    assert bound_main([*common, "--iterations", "1", "--out", str(b), "--resume"]) == 0
    da, db = json.loads(a.read_text()), json.loads(b.read_text())
    assert da["settings"]["bound"]["cells"] == "wrist"
    assert da["bound"] == db["bound"] and da["cells"] == db["cells"]
    assert len(da["cells"][0][0]) == 6
    capsys.readouterr()


def test_direction_settings_record_as_before():
    """Runs with reach-direction cells record their settings without the wrist cells' fields, so the bound
    files of earlier runs still match."""
    assert "cells" not in BoundSettings().as_dict()
    assert wrist_settings("time").as_dict()["cells"] == "wrist"
