"""The one energy integral (gaik_sim.criteria.energy): its three forms agree on the same samples, and the
recording's closing event prints the summary's own figures."""

import re

import numpy as np
import pytest

from gaik_sim.criteria.energy import energy_totals, running_energy_Ws, sample_energy, segment_energy


@pytest.mark.slow
def test_summary_batch_and_running_forms_agree_to_1e12(rng):
    """Per segment (summary.json), per candidate in one compiled pass (batch evaluator) and as a running
    series (recording): one left-Riemann sum of tau * qd * dt, drawn counting positive power only."""
    T = 400
    tau, qd = rng.normal(0.0, 300.0, (2, T, 6))
    dt = np.full(T, 0.001)
    seg = np.repeat(np.arange(4), T // 4)
    limit = np.full(6, 2000.0)
    totals = energy_totals(segment_energy(tau, qd, dt, seg, 4, limit), limit)
    drawn, net, peak, finite = sample_energy(tau, qd, dt, np.array([0, T]), limit)
    power = tau * qd
    run_drawn = running_energy_Ws(np.maximum(power, 0.0), 0.001)
    run_net = running_energy_Ws(power, 0.001)
    # the running series ends before the last sample's interval
    last = (np.maximum(power[-1], 0.0) * 0.001).sum()
    for value in (drawn[0], run_drawn[-1].sum() + last):
        assert value == pytest.approx(totals["energy_drawn_Ws"], rel=1e-12)
    assert net[0] == pytest.approx(totals["energy_net_Ws"], rel=1e-12)
    assert run_net[-1].sum() + (power[-1] * 0.001).sum() == pytest.approx(
        totals["energy_net_Ws"], rel=1e-12
    )
    assert peak[0] == pytest.approx(totals["peak_torque_ratio"], rel=1e-12) and finite[0]
    assert run_drawn[0].tolist() == [0.0] * 6 and np.all(np.diff(run_drawn, axis=0) >= 0)


@pytest.mark.slow
def test_the_recording_closes_with_the_summarys_energy(tmp_path, robot):
    from gaik_sim.jobs.simulate import simulate_run
    from gaik_sim.model.robot import MODELS_DIR
    from gaik_sim.record import read_cycle
    from gaik_sim.solution import load_solution

    path = MODELS_DIR / "solutions" / "paper-energy.json"
    result, _ = simulate_run(robot, load_solution(path, robot), path, tmp_path)
    final = next(
        msg
        for _, _, msg in read_cycle(tmp_path / "cycle.mcap").events
        if msg.startswith("cycle time")
    )
    drawn, net = (
        float(x) for x in re.search(r"energy drawn (\S+) W\*s \(net (\S+) W\*s\)", final).groups()
    )
    sim = result.summary["totals"]["simulated"]
    assert (drawn, net) == (round(sim["energy_drawn_Ws"]), round(sim["energy_net_Ws"]))
