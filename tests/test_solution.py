"""Solution files: the paper's four load (with their stated rounding tolerance), bad files are refused in one line."""

import copy
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaik_sim.errors import InputError
from gaik_sim.model.points import load_points
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.solution import (
    PAPER_ROUNDING_TOL_RAD,
    load_solution,
    save_solution,
    solution_document,
)

ROBOT = load_robot()
SOLUTIONS = MODELS_DIR / "solutions"
ENERGY_DOC = json.loads((SOLUTIONS / "paper-energy.json").read_text())


@pytest.mark.parametrize("name", ["time", "angle", "energy", "combined"])
def test_paper_solutions_are_the_printed_tables(paper, name):
    sol = load_solution(SOLUTIONS / f"paper-{name}.json", ROBOT)
    np.testing.assert_array_equal(sol.joints_rad, paper["solutions"][name]["joints_rad"])
    np.testing.assert_array_equal(sol.points_m, paper["operating_points"])
    assert sol.joint_range_tolerance_rad == PAPER_ROUNDING_TOL_RAD
    assert sol.objective == name and sol.formulation == "printed"
    clipped = sol.joints_clipped(ROBOT)
    assert np.abs(clipped - sol.joints_rad).max() <= PAPER_ROUNDING_TOL_RAD


def test_rounding_tolerance_is_needed_for_psi_at_its_limit(tmp_path):
    """Finding: the printed -0.489 lies 0.0003 rad below psi's -28 deg limit; without the tolerance it is refused."""
    doc = copy.deepcopy(ENERGY_DOC)
    del doc["joint_range_tolerance_rad"]
    path = tmp_path / "strict.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"P3 joint psi = -0.489 rad is outside its range"):
        load_solution(path, ROBOT)
    assert math.radians(-28) - (-0.489) == pytest.approx(0.0003, abs=0.00005)


def test_round_trip_is_deterministic(tmp_path, paper_joints, points):
    doc = solution_document(
        ROBOT,
        paper_joints["combined"],
        points,
        objective="combined",
        formulation="printed",
        joint_range_tolerance_rad=PAPER_ROUNDING_TOL_RAD,
    )
    a, b = save_solution(tmp_path / "a.json", doc), save_solution(tmp_path / "b.json", doc)
    assert a.read_bytes() == b.read_bytes()
    assert load_solution(a, ROBOT).document["criteria"]["T_s"] == pytest.approx(7.604, abs=0.002)
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize(
    "mutate,message",
    [
        (lambda d: d.update(format="gaik-sim/solution@2"), "format must be"),
        (lambda d: d["joints_rad"].pop(), "joints_rad has 9 points, points_m has 10"),
        (lambda d: d["joints_rad"][4].pop(), "joints_rad P5 has 5 values, expected 6"),
        (lambda d: d["joints_rad"][1].__setitem__(2, float("nan")), "joints_rad P2 psi is nan"),
        (lambda d: d["joints_rad"][6].__setitem__(1, float("inf")), "joints_rad P7 theta is inf"),
        (
            lambda d: d["joints_rad"][7].__setitem__(4, 2.5),
            "P8 joint rho = 2.5 rad is outside its range",
        ),
        (lambda d: d["points_m"][0].__setitem__(0, "x"), "points_m P1 x is 'x'"),
        (lambda d: d.update(robot="kuka"), "robot is 'kuka'"),
        (
            lambda d: d.update(joint_range_tolerance_rad=0.1),
            "joint_range_tolerance_rad must be within",
        ),
        (lambda d: d.update(objective="speed"), "objective is 'speed'"),
    ],
)
def test_bad_files_name_file_point_and_joint(tmp_path, mutate, message):
    doc = copy.deepcopy(ENERGY_DOC)
    mutate(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError) as info:
        load_solution(path, ROBOT)
    assert (
        message in str(info.value) and str(path) in str(info.value) and "\n" not in str(info.value)
    )


def test_missing_and_not_json(tmp_path):
    with pytest.raises(InputError, match="solution file not found"):
        load_solution(tmp_path / "absent.json", ROBOT)
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        load_solution(tmp_path / "x.json", ROBOT)


def test_points_file(tmp_path, paper):
    np.testing.assert_array_equal(load_points(), paper["operating_points"])
    (tmp_path / "p.json").write_text(
        json.dumps({"format": "gaik-sim/points@1", "points_m": [[0, 0, 1]]})
    )
    with pytest.raises(InputError, match="at least 2 points"):
        load_points(tmp_path / "p.json")


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-10, 10)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=5),
    lambda children: (
        st.lists(children, max_size=7) | st.dictionaries(st.text(max_size=8), children, max_size=5)
    ),
    max_leaves=30,
)


@st.composite
def mutated_documents(draw):
    doc = copy.deepcopy(ENERGY_DOC)
    for _ in range(draw(st.integers(1, 4))):
        key = draw(st.sampled_from(sorted(doc) + ["joints_rad", "joints_rad", "points_m"]))
        action = draw(st.sampled_from(["delete", "replace", "cell", "row"]))
        if action == "delete":
            doc.pop(key, None)
        elif action == "replace":
            doc[key] = draw(json_values)
        elif isinstance(doc.get(key), list) and doc[key]:
            rows = doc[key]
            r = draw(st.integers(0, len(rows) - 1))
            if action == "row":
                rows.pop(r) if draw(st.booleans()) else rows.insert(r, draw(json_values))
            elif isinstance(rows[r], list) and rows[r]:
                rows[r][draw(st.integers(0, len(rows[r]) - 1))] = draw(
                    json_values | st.floats(-7, 7)
                )
    return doc


def _assert_accepted_or_refused_in_one_line(path):
    try:
        load_solution(path, ROBOT)
    except InputError as exc:
        text = str(exc)
        assert "\n" not in text and text.startswith(str(path)), text


@pytest.mark.slow
@settings(
    max_examples=250, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(doc=mutated_documents())
def test_mutated_files_are_accepted_or_refused_cleanly(tmp_path, doc):
    path = tmp_path / "mutated.json"
    path.write_text(json.dumps(doc, allow_nan=True))
    _assert_accepted_or_refused_in_one_line(path)


@pytest.mark.slow
@settings(
    max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.binary(max_size=200) | json_values.map(lambda v: json.dumps(v).encode()))
def test_random_files_are_refused_cleanly(tmp_path, data):
    path = tmp_path / "random.json"
    path.write_bytes(data)
    _assert_accepted_or_refused_in_one_line(path)
