"""The criteria (eqs. 3-13): Table 11, the row shift of Tables 8/10, the energy unit, and properties."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gaik_sim.criteria.paper import Weights, evaluate_cycle, objective_value, segment_deltas
from gaik_sim.model.robot_file import load_robot

ROBOT = load_robot()
# Printed angles are rounded to 3 decimals: each segment delta is off by up to 2 x 0.0005 rad per joint.
T_TOL_S = 2 * 0.0005 / ROBOT.velocity_rad_s.min() + 0.0005
A_TOL_RAD = 6 * 2 * 0.0005 + 0.0005


@pytest.mark.parametrize("name,T_s,A_rad", [("energy", 7.592, 25.015), ("combined", 7.604, 20.974)])
def test_table11_totals_of_energy_and_combined(robot, paper_joints, points, name, T_s, A_rad):
    crit = evaluate_cycle(robot, paper_joints[name], points)
    assert crit.T_s == pytest.approx(T_s, abs=T_TOL_S)
    assert crit.A_rad == pytest.approx(A_rad, abs=A_TOL_RAD)


@pytest.mark.parametrize("name", ["energy", "combined"])
def test_tables_8_and_10_rows_are_shifted_by_one(robot, paper, paper_joints, points, name):
    """The row printed as P1->P2 holds P10->P1, the row printed as P2->P3 holds P1->P2, and so on."""
    crit = evaluate_cycle(robot, paper_joints[name], points)
    printed = paper["segments_as_printed"][name]
    shifted_T, shifted_A = np.roll(crit.T_seg_s, 1), np.roll(crit.A_seg_rad, 1)
    np.testing.assert_allclose(shifted_T, printed["T_s"], atol=T_TOL_S)
    np.testing.assert_allclose(shifted_A, printed["A_rad"], atol=A_TOL_RAD)
    assert np.abs(crit.T_seg_s - printed["T_s"]).max() > 0.5  # unshifted, they do not match


@pytest.mark.parametrize("name,T_s,A_rad", [("time", 9.385, 59.7), ("angle", 9.215, 26.7)])
def test_tables_3_to_6_do_not_give_their_printed_totals(
    robot, paper, paper_joints, points, name, T_s, A_rad
):
    crit = evaluate_cycle(robot, paper_joints[name], points)
    assert crit.T_s == pytest.approx(T_s, abs=0.001)
    assert crit.A_rad == pytest.approx(A_rad, abs=0.05)
    printed = paper["table11_totals"][name]
    assert abs(crit.T_s - printed["T_s"]) > 0.9 and abs(crit.A_rad - printed["A_rad"]) > 6


def test_eq4_energy_is_kilowatt_seconds_not_the_printed_figures(robot, paper, paper_joints, points):
    E7 = evaluate_cycle(robot, paper_joints["energy"], points).E_Ws
    E9 = evaluate_cycle(robot, paper_joints["combined"], points).E_Ws
    assert E7 == pytest.approx(33143, abs=2) and E9 == pytest.approx(31257, abs=2)
    assert E7 / 3600 == pytest.approx(9.21, abs=0.01) and E9 / 3600 == pytest.approx(8.68, abs=0.01)
    assert paper["table11_totals"]["energy"]["E_Ws"] < E7 / 1000  # printed 8.6 "Ws"


def _printed_energy_fit(paper, paper_joints, name):
    """Least-squares per-joint coefficients of the printed (shifted) energy rows on |delta| [deg]."""
    # epsilon never moves here
    X = np.roll(np.degrees(np.abs(segment_deltas(paper_joints[name]))), 1, axis=0)[:, :5]
    y = np.array(paper["segments_as_printed"][name]["E_Ws"])
    c = np.linalg.lstsq(X, y, rcond=None)[0]
    return c, np.abs(X @ c - y).max()


def test_printed_energy_rows_follow_one_linear_law_not_table1(robot, paper, paper_joints):
    """A finding: read as printed, no per-joint linear law fits the printed energy rows; with their row
    shift undone, one does.
    With the shift, the printed energy rows of Tables 6, 8 and 10 are a per-joint linear function of
    |delta| to print precision, with one coefficient vector (up to a per-table scale) that is not Table 1's."""
    fits = {
        name: _printed_energy_fit(paper, paper_joints, name)
        for name in ("angle", "energy", "combined")
    }
    for name, (_c, worst) in fits.items():
        assert worst < 0.001, name  # the rows are printed to 3 decimals
    direction = {name: c / np.linalg.norm(c) for name, (c, _) in fits.items()}
    np.testing.assert_allclose(direction["angle"], direction["energy"], atol=0.003)
    np.testing.assert_allclose(direction["combined"], direction["energy"], atol=0.003)
    table1 = robot.energy_Ws_per_deg[:5] / np.linalg.norm(robot.energy_Ws_per_deg[:5])
    assert np.abs(direction["energy"] - table1).max() > 0.3
    _, worst_time = _printed_energy_fit(paper, paper_joints, "time")
    assert worst_time > 0.5  # Table 4 follows no such law


def _static_cycle(paper_joints, n):
    return np.repeat(paper_joints["time"][:1], n, axis=0)


def test_in_metres_and_watt_seconds_not_moving_wins(robot, paper_joints, points):
    """Finding: with D in m (or E in W*s) the weights make a cycle that does not move beat the paper's own."""
    still = evaluate_cycle(robot, _static_cycle(paper_joints, len(points)), points)
    table3 = evaluate_cycle(robot, paper_joints["time"], points)
    table7 = evaluate_cycle(robot, paper_joints["energy"], points)
    si = Weights(D_unit="m", E_unit="Ws")
    assert objective_value(still, "time", si) < objective_value(table3, "time", si)
    assert objective_value(still, "energy", Weights(D_unit="mm", E_unit="Ws")) < objective_value(
        table7, "energy", Weights(D_unit="mm", E_unit="Ws")
    )
    paper_units = Weights()  # D in mm, E in W*h
    assert paper_units.D_unit == "mm" and paper_units.E_unit == "Wh"
    for objective, sol in (("time", table3), ("energy", table7)):
        assert objective_value(sol, objective, paper_units) < objective_value(
            still, objective, paper_units
        )


def test_objective_weights_are_overridable(robot, paper_joints, points):
    crit = evaluate_cycle(robot, paper_joints["combined"], points)
    w = Weights(combined_E=0, combined_T=1, combined_A=0)
    assert objective_value(crit, "combined", w) == pytest.approx(crit.D_tr_m * 1000 + crit.T_s)
    assert objective_value(crit, "angle", Weights(gamma=0, D_unit="m")) == pytest.approx(
        crit.D_tr_m
    )
    with pytest.raises(ValueError, match="expected one of"):
        objective_value(crit, "speed")
    with pytest.raises(ValueError, match="D_unit"):
        Weights(D_unit="cm")


def test_population_shape(robot, points, rng):
    q = rng.uniform(robot.lower_rad, robot.upper_rad, size=(7, len(points), 6))
    crit = evaluate_cycle(robot, q, points)
    assert crit.D_m.shape == crit.T_seg_s.shape == (7, len(points))
    assert crit.T_s.shape == (7,)
    one = evaluate_cycle(robot, q[3], points)
    assert crit.E_Ws[3] == pytest.approx(float(one.E_Ws))
    with pytest.raises(ValueError, match="expected"):
        evaluate_cycle(robot, q[:, :5], points)


cycles = arrays(
    np.float64,
    st.tuples(st.integers(2, 12), st.just(6)),
    elements=st.floats(-5.0, 5.0, allow_nan=False),
)


@settings(max_examples=60, deadline=None)
@given(cycles)
def test_properties(q):
    points = np.zeros((q.shape[0], 3))
    crit = evaluate_cycle(ROBOT, q, points)
    # T never below any single joint's time
    per_joint_s = np.abs(np.degrees(segment_deltas(q))) / ROBOT.velocity_deg_s
    assert np.all(crit.T_seg_s >= per_joint_s.max(axis=-1) - 1e-12)
    assert np.all(crit.T_seg_s[:, None] >= per_joint_s - 1e-12)
    # reversing the cycle leaves every total unchanged
    rev = evaluate_cycle(ROBOT, q[::-1], points)
    for key, value in crit.totals().items():
        assert rev.totals()[key] == pytest.approx(value, rel=1e-12, abs=1e-12)
    # a cycle that does not move costs nothing
    still = evaluate_cycle(ROBOT, np.repeat(q[:1], q.shape[0], axis=0), points)
    assert still.T_s == still.A_rad == still.E_Ws == 0.0
