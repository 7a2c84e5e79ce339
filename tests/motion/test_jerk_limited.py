"""Ruckig motions of the paper's cycles: within every limit at every sample, at rest on the targets."""

import numpy as np
import pytest

from gaik_sim.criteria.paper import evaluate_cycle
from gaik_sim.errors import MotionError
from gaik_sim.motion.jerk_limited import plan_cycle, plan_cycles, plan_segment, segment_label

DT = 0.001
TOL = 1e-9


@pytest.fixture(scope="module", params=["time", "angle", "energy", "combined"])
def cycle(request, robot, paper_joints):
    q = np.clip(paper_joints[request.param], robot.lower_rad, robot.upper_rad)
    return q, plan_cycle(robot, q)


def test_every_sample_respects_the_limits(robot, cycle):
    q_cycle, motion = cycle
    t = np.arange(0.0, motion.duration_s + DT, DT)
    q, qd, qdd, jerk = motion.sample(t)
    assert np.all(np.abs(qd) <= robot.velocity_rad_s * (1 + TOL))
    assert np.all(np.abs(qdd) <= robot.accel_rad_s2 * (1 + TOL))
    assert np.all(np.abs(jerk) <= robot.jerk_rad_s3 * (1 + TOL))
    # The sampled acceleration's slope (finite differences) obeys the jerk limit too.
    assert np.all(np.abs(np.diff(qdd, axis=0)) / DT <= robot.jerk_rad_s3 * (1 + 1e-6))
    assert np.all((q >= robot.lower_rad - TOL) & (q <= robot.upper_rad + TOL))
    # No overshoot: inside each segment every joint stays between its two end values.
    seg = motion.segment_of(t)
    ends = np.stack([q_cycle[seg], np.roll(q_cycle, -1, axis=0)[seg]])
    assert np.all((q >= ends.min(0) - TOL) & (q <= ends.max(0) + TOL))


def test_segments_end_at_rest_on_the_targets(robot, cycle):
    q_cycle, motion = cycle
    q, qd, qdd, _ = motion.sample(motion.end_s)
    np.testing.assert_allclose(q, np.roll(q_cycle, -1, axis=0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd, 0, atol=1e-12)
    np.testing.assert_allclose(qdd, 0, atol=1e-9)
    q0, qd0, _, _ = motion.sample(np.array([0.0]))
    np.testing.assert_array_equal(q0[0], q_cycle[0])
    assert np.all(qd0 == 0)


def test_ruckig_is_slower_than_the_analytic_time(robot, points, cycle):
    """The paper's T_p2p ignores acceleration: every ruckig segment takes longer."""
    q_cycle, motion = cycle
    analytic = evaluate_cycle(robot, q_cycle, points).T_seg_s
    moving = analytic > 0
    assert np.all(motion.duration_seg_s[moving] > analytic[moving])
    assert 1.2 < motion.duration_s / analytic.sum() < 4.0


def test_vectorised_sampling_equals_ruckig_at_time(robot, cycle):
    q_cycle, motion = cycle
    n = len(q_cycle)
    for j in (0, n // 2, n - 1):
        trajectory = plan_segment(robot, q_cycle[j], q_cycle[(j + 1) % n])
        local = np.linspace(0.0, trajectory.duration, 41)
        q, qd, qdd, _ = motion.sample(motion.start_s[j] + local)
        for k, tk in enumerate(local):
            p, v, a = trajectory.at_time(tk)
            np.testing.assert_allclose(q[k], p, rtol=0, atol=1e-12)
            np.testing.assert_allclose(qd[k], v, rtol=0, atol=1e-12)
            np.testing.assert_allclose(qdd[k], a, rtol=0, atol=1e-10)


def test_time_synchronised_and_standing_segment(robot, paper_joints):
    q = np.clip(paper_joints["energy"], robot.lower_rad, robot.upper_rad)
    q = np.concatenate([q[:2], q[1:2]])  # P2 repeated: segment P2->P3 does not move
    motion = plan_cycle(robot, q)
    assert motion.duration_seg_s[1] == 0.0
    # All joints of a segment finish together: each joint's last phase ends at the segment's duration.
    np.testing.assert_allclose(
        motion.knot_t_s[:, :, -1], motion.duration_seg_s[:, None].repeat(6, 1), atol=1e-12
    )


def test_bad_configuration_names_the_segment(robot, paper_joints):
    q = paper_joints["energy"].copy()
    q[3, 2] = np.nan
    with pytest.raises(MotionError, match=r"segment P3->P4"):
        plan_cycle(robot, q)
    assert segment_label(9, 10) == "P10->P1"


def test_batch_planning_equals_ruckig_and_single_cycles(robot, paper_joints):
    """plan_cycles: knots integrated in numpy equal ruckig's own profile values; a bad cycle is marked,
    not raised, and leaves the others as plan_cycle plans them; grid sampling equals CycleMotion.sample."""
    good = np.stack(
        [np.clip(paper_joints[k], robot.lower_rad, robot.upper_rad) for k in ("time", "energy")]
    )
    bad = good[:1].copy()
    bad[0, 4, 2] = np.nan
    batch = plan_cycles(robot, np.concatenate([good[:1], bad, good[1:]]))
    assert batch.ok.tolist() == [True, False, True]
    assert batch.error[1] == "segment P4->P5: a configuration is not finite"
    n = good.shape[1]
    for p, q in ((0, good[0]), (2, good[1])):
        single = plan_cycle(robot, q)
        for field in (
            "duration_seg_s",
            "knot_t_s",
            "knot_p_rad",
            "knot_v_rad_s",
            "knot_a_rad_s2",
            "jerk_rad_s3",
        ):
            np.testing.assert_array_equal(getattr(batch.motion(p), field), getattr(single, field))
        for j in (0, n - 1):
            for i, prof in enumerate(plan_segment(robot, q[j], q[(j + 1) % n]).profiles[0]):
                np.testing.assert_allclose(batch.knot_p_rad[p, j, i], prof.p, rtol=0, atol=1e-12)
                np.testing.assert_allclose(batch.knot_v_rad_s[p, j, i], prof.v, rtol=0, atol=1e-12)
                np.testing.assert_allclose(batch.knot_a_rad_s2[p, j, i], prof.a, rtol=0, atol=1e-12)
    cand, t, offsets = batch.grid(0.01, np.array([0, 2]))
    sampled = batch.sample(cand, t)
    for b, p in enumerate((0, 2)):
        rows = slice(offsets[b], offsets[b + 1])
        expected = np.arange(int(np.ceil(batch.duration_s[p] / 0.01 - 1e-9)) + 1) * 0.01
        np.testing.assert_array_equal(t[rows], expected)
        for got, want in zip(sampled, batch.motion(p).sample(expected), strict=False):
            np.testing.assert_array_equal(got[rows], want)
