"""The compiled kernel equals the numpy reference (kinematics.tool_points + criteria.evaluate_cycle)."""

import numpy as np

from gaik_sim.criteria.paper import evaluate_cycle
from gaik_sim.kinematics.compiled import cycle_criteria, robot_constants
from gaik_sim.model.points import load_points
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.solution import load_solution


def test_kernel_equals_reference_random_population():
    robot, points = load_robot(), load_points()
    q = np.random.default_rng(0).uniform(robot.lower_rad, robot.upper_rad, size=(64, 10, 6))
    fast, ref = cycle_criteria(robot_constants(robot), q, points), evaluate_cycle(robot, q, points)
    for name in ("D_m", "T_seg_s", "A_seg_rad", "E_seg_Ws"):
        np.testing.assert_allclose(
            getattr(fast, name),
            getattr(ref, name),
            rtol=0,
            atol=1e-12 * max(1.0, np.abs(getattr(ref, name)).max()),
        )


def test_kernel_equals_reference_on_paper_solutions():
    robot = load_robot()
    for objective in ("time", "angle", "energy", "combined"):
        sol = load_solution(MODELS_DIR / "solutions" / f"paper-{objective}.json", robot)
        fast = cycle_criteria(robot_constants(robot), sol.joints_rad[None], sol.points_m)
        ref = evaluate_cycle(robot, sol.joints_rad, sol.points_m)
        np.testing.assert_allclose(fast.D_m[0], ref.D_m, atol=1e-12)
        np.testing.assert_allclose(fast.T_seg_s[0], ref.T_seg_s, atol=1e-12)
        np.testing.assert_allclose(fast.E_seg_Ws[0], ref.E_seg_Ws, rtol=1e-13)


def test_threads_do_not_change_a_bit(robot, points):
    """A population past PARALLEL_MIN_CANDIDATES is split over numba's threads; one thread gives the same."""
    import numba

    from gaik_sim.kinematics.compiled import PARALLEL_MIN_CANDIDATES

    rng = np.random.default_rng(2)
    q = rng.uniform(robot.lower_rad, robot.upper_rad, (3 * PARALLEL_MIN_CANDIDATES, len(points), 6))
    c = robot_constants(robot)
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = cycle_criteria(c, q, points)
    finally:
        numba.set_num_threads(threads)
    many = cycle_criteria(c, q, points)
    for key in ("D_m", "T_seg_s", "A_seg_rad", "E_seg_Ws"):
        assert np.array_equal(getattr(one, key), getattr(many, key))


def test_objective_kernel_equals_objective_value_bit_for_bit(robot):
    """cycle_objective sums and weighs in the kernel as numpy does (pairwise sums), serial or threaded."""
    from gaik_sim.criteria.paper import OBJECTIVES, Weights, objective_value
    from gaik_sim.kinematics import compiled
    from gaik_sim.kinematics.compiled import cycle_objective, objective_weights

    c = robot_constants(robot)
    rng = np.random.default_rng(4)
    for N in (1, 2, 7, 8, 9, 10, 16, 17, 41, 128, 129, 200):
        points = rng.uniform(-1.5, 2.0, (N, 3))
        q = rng.uniform(robot.lower_rad, robot.upper_rad, (70, N, 6))
        for objective in OBJECTIVES:
            for weights in (Weights(), Weights(D_unit="m", E_unit="Ws", beta=3.3, combined_A=0.7)):
                want = objective_value(cycle_criteria(c, q, points), objective, weights)
                w = objective_weights(objective, weights)
                assert np.array_equal(cycle_objective(c, q, points, w), want)
                assert np.array_equal(cycle_objective(c, q[:5], points, w), want[:5])
                if N <= compiled.PAIRWISE_MAX:
                    for kernel in (compiled._objective, compiled._objective_threads):
                        out = np.empty(len(q))
                        kernel(q, points, c, w, out)
                        assert np.array_equal(out, want)


def test_thread_choice_takes_the_faster_kernel():
    """Each mode's first call untimed, then both timed; the faster kept, the other re-timed every probe."""
    from gaik_sim.kinematics.compiled import ThreadChoice

    now = [0.0]
    cost = {"serial": 1.0, "threads": 3.0}  # [s] a call, by a fake clock
    calls = []

    def kernel(name):
        def run():
            calls.append(name)
            now[0] += cost[name]

        return run

    choice = ThreadChoice(probe=10, clock=lambda: now[0])
    choice.threads = 2
    for _ in range(30):
        choice.run(kernel("serial"), kernel("threads"), 100)
    assert calls[:4] == ["serial", "serial", "threads", "threads"]
    assert choice.mode == 0 and calls[4:].count("threads") == 3  # probes at calls 10, 20, 30
    cost["threads"] = 0.5  # the cores got free: the next probe switches
    for _ in range(12):
        choice.run(kernel("serial"), kernel("threads"), 100)
    assert choice.mode == 1 and calls[-1] == "threads"
    choice.run(kernel("serial"), kernel("threads"), 10)  # below PARALLEL_MIN_CANDIDATES: serial
    assert calls[-1] == "serial"
