"""The compiled kernel equals the numpy reference (kinematics.tool_points + criteria.evaluate_cycle)."""

import numpy as np
import pytest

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
                    for kernel, blocks in (
                        (compiled._objective, ()),
                        (compiled._objective_threads, (3,)),
                    ):
                        out = np.empty(len(q))
                        kernel(q, points, c, w, out, *blocks)
                        assert np.array_equal(out, want)


def test_thread_choice_takes_the_faster_kernel():
    """Each mode's first call untimed, then both timed; the faster kept, the other re-timed every probe."""
    from gaik_sim.kinematics.compiled import ThreadChoice

    now = [0.0]
    cost = {"serial": 1.0, "threads": 3.0}  # [s] a call, by a fake clock
    calls = []

    def kernel(name):
        def run(*blocks):
            calls.append(name)
            now[0] += cost[name]

        return run

    choice = ThreadChoice(probe=10, clock=lambda: now[0])
    choice.threads = 2
    for _ in range(30):
        upcoming = ("serial", "threads")[choice.upcoming(100)]
        choice.run(kernel("serial"), kernel("threads"), 100)
        assert calls[-1] == upcoming
    assert calls[:4] == ["serial", "serial", "threads", "threads"]
    assert choice.mode == 0 and calls[4:].count("threads") == 3  # probes at calls 10, 20, 30
    cost["threads"] = 0.5  # the cores got free: the next probe switches
    for _ in range(12):
        choice.run(kernel("serial"), kernel("threads"), 100)
    assert choice.mode == 1 and calls[-1] == "threads"
    choice.run(kernel("serial"), kernel("threads"), 10)  # below PARALLEL_MIN_CANDIDATES: serial
    assert calls[-1] == "serial"


def _scalar_reference():
    """The kernel as it was, one candidate and one joint at a time (commit 8f3a892): the reference
    `kinematics.compiled._block` keeps bit for bit."""
    import math

    import numba

    per_joint, tool = 15, 90  # the layout of robot_constants
    velocity, energy = tool + 3, tool + 9

    @numba.njit
    def kernel(q, points, c, D, T, A, E):
        P, N = q.shape[0], q.shape[1]
        deg = 180.0 / math.pi
        for p in range(P):
            for j in range(N):
                x, y, z = c[tool], c[tool + 1], c[tool + 2]
                for i in range(5, -1, -1):
                    b = i * per_joint
                    ci, si = math.cos(q[p, j, i]), c[b + 4] * math.sin(q[p, j, i])
                    axis = c[b + 3]
                    if axis == 0.0:
                        y, z = ci * y - si * z, si * y + ci * z
                    elif axis == 1.0:
                        x, z = ci * x + si * z, -si * x + ci * z
                    else:
                        x, y = ci * x - si * y, si * x + ci * y
                    if c[b + 5] != 0.0:
                        r = b + 6
                        x, y, z = (
                            c[r] * x + c[r + 1] * y + c[r + 2] * z,
                            c[r + 3] * x + c[r + 4] * y + c[r + 5] * z,
                            c[r + 6] * x + c[r + 7] * y + c[r + 8] * z,
                        )
                    if c[b] != 0.0:
                        x += c[b]
                    if c[b + 1] != 0.0:
                        y += c[b + 1]
                    if c[b + 2] != 0.0:
                        z += c[b + 2]
                dx, dy, dz = points[j, 0] - x, points[j, 1] - y, points[j, 2] - z
                D[p, j] = math.sqrt(dx * dx + dy * dy + dz * dz)
                k = j + 1 if j + 1 < N else 0
                t, a, e = 0.0, 0.0, 0.0
                for i in range(6):
                    dq = abs(q[p, k, i] - q[p, j, i]) * deg
                    t = max(t, dq / c[velocity + i])
                    a += dq / deg
                    e += dq * c[energy + i]
                T[p, j], A[p, j], E[p, j] = t, a, e

    return kernel


@pytest.mark.parametrize("name", ["irb6400fhd", "fanuc-r2000ic-165f", "irb2400-10", "ur10e"])
def test_vectorised_kernel_equals_the_scalar_one_bit_for_bit(name):
    """The chain over all candidates at once (serial, threaded, the objective's) gives the bits of the
    former one-candidate-at-a-time kernel, on every shipped robot, at the bounds and at zero."""
    from gaik_sim.kinematics import compiled

    robot = load_robot(MODELS_DIR / f"{name}.toml")
    c = robot_constants(robot)
    rng = np.random.default_rng(7)
    reference = _scalar_reference()
    for P, N in ((1, 1), (3, 2), (70, 10), (201, 13)):
        points = rng.uniform(-1.5, 2.0, (N, 3))
        q = rng.uniform(robot.lower_rad, robot.upper_rad, (P, N, 6))
        q[::3, ::2] = robot.lower_rad
        q[1::4, 1::3] = robot.upper_rad
        q[2::5, :, ::2] = 0.0
        q[2::7, :, 1::2] = -0.0
        want = [np.empty((P, N)) for _ in range(4)]
        reference(q, points, c, *want)
        for kernel, blocks in (
            (compiled._kernel, ()),
            (compiled._kernel_threads, (2,)),
            (compiled._kernel_threads, (5,)),
        ):
            got = [np.empty((P, N)) for _ in range(4)]
            kernel(q, points, c, *got, *blocks)
            assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True)), kernel


def test_objective_rows_in_any_ranges_equal_cycle_objective_bit_for_bit(robot, points):
    from gaik_sim.kinematics.compiled import cycle_objective, objective_rows, objective_weights

    c, w = robot_constants(robot), objective_weights("combined")
    q = np.random.default_rng(4).uniform(robot.lower_rad, robot.upper_rad, size=(20, 10, 6))
    out = np.empty(20)
    for p0, p1 in ((0, 7), (7, 7), (7, 20)):
        objective_rows(q, p0, p1, points, c, w, out)
    assert out.tobytes() == cycle_objective(c, q, points, w).tobytes()
