"""Electrical energy: copper loss of a static hold, standby, the gear's direction, the DC bus, the exact
energy balance, batch dimensions, and the records simulate_cycle writes to summary.json."""

import dataclasses

import numpy as np
import pytest
from conftest import ROOT, load_script

from gaik_sim.criteria.electrical import (
    axis_power_W,
    cycle_electrical,
    drive_parameters,
    energy_figures,
)
from gaik_sim.sim.cycle import simulate_cycle

DT_S = 0.01


def _random_motion(robot, rng, shape):
    """Torques up to the limits and velocities up to the rated speeds, both signs, (..., T, 6)."""
    return (
        rng.uniform(-1, 1, size=shape + (6,)) * robot.peak_torque_Nm,
        rng.uniform(-1, 1, size=shape + (6,)) * robot.velocity_rad_s,
    )


def test_copper_loss_of_a_static_hold(robot, rng):
    tau = rng.uniform(-1, 1, size=6) * robot.rated_torque_Nm
    T = 200
    fig = cycle_electrical(robot, np.broadcast_to(tau, (T, 6)), np.zeros((T, 6)), DT_S)
    d = drive_parameters(robot)
    # R (tau / (k_t n))^2 T
    expected = d.resistance_ohm * (tau / (d.kt_Nm_per_A * d.gear_ratio)) ** 2 * T * DT_S
    np.testing.assert_allclose(fig["copper_loss_joint_Ws"], expected, rtol=1e-12)
    assert fig["gear_loss_Ws"] == 0 and fig["mechanical_net_Ws"] == 0 and fig["dumped_Ws"] == 0
    # At rest the bus supplies the copper loss through the inverter, plus standby.
    assert fig["energy_Ws"] == pytest.approx(
        np.sum(fig["copper_loss_joint_Ws"] / d.eta_drive) + d.standby_W * T * DT_S
    )


def test_standby_is_power_times_time(robot):
    T = 1234
    fig = cycle_electrical(robot, np.zeros((T, 6)), np.zeros((T, 6)), DT_S)
    assert fig["standby_Ws"] == pytest.approx(robot.cabinet.standby_W * T * DT_S)
    assert fig["energy_Ws"] == fig["standby_Ws"] and fig["mean_power_W"] == pytest.approx(
        robot.cabinet.standby_W
    )


def test_gear_loses_in_the_direction_the_power_flows(robot):
    d = drive_parameters(robot)
    tau = np.array([[100.0, 0, 0, 0, 0, 0], [-100.0, 0, 0, 0, 0, 0]])
    p = axis_power_W(d, tau, np.full((2, 6), 1.0))
    # motor drives the joint
    assert p["gear_loss"][0, 0] == pytest.approx(100 * (1 / d.eta_motoring[0] - 1))
    # the joint drives the motor
    assert p["gear_loss"][1, 0] == pytest.approx(100 * (1 - d.eta_braking[0]))
    # Braking, the motor sees the load torque reduced by the gear: less current than when driving it.
    assert p["copper_loss"][1, 0] < p["copper_loss"][0, 0]
    assert p["bus"][1, 0] < 0 < p["bus"][0, 0]


def test_separate_buses_never_draw_less_than_a_shared_one(robot, rng):
    tau, qd = _random_motion(robot, rng, (64, 50))
    shared = cycle_electrical(robot, tau, qd, DT_S, shared_bus=True)
    separate = cycle_electrical(robot, tau, qd, DT_S, shared_bus=False)
    assert np.all(separate["energy_Ws"] >= shared["energy_Ws"] - 1e-9)
    assert np.all(separate["dumped_Ws"] >= shared["dumped_Ws"] - 1e-9)
    # the random motions do exchange energy
    assert np.any(separate["energy_Ws"] > shared["energy_Ws"] + 1.0)
    for key in ("copper_loss_Ws", "gear_loss_Ws", "drive_loss_Ws", "standby_Ws"):
        np.testing.assert_array_equal(separate[key], shared[key])


@pytest.mark.parametrize("shared_bus", [True, False])
def test_energy_balance_is_exact_and_batches_broadcast(robot, rng, shared_bus):
    tau, qd = _random_motion(robot, rng, (3, 4, 40))
    fig = cycle_electrical(robot, tau, qd, DT_S, shared_bus=shared_bus)
    assert fig["energy_Ws"].shape == (3, 4) and fig["copper_loss_joint_Ws"].shape == (3, 4, 6)
    parts = sum(
        fig[k]
        for k in (
            "mechanical_net_Ws",
            "gear_loss_Ws",
            "copper_loss_Ws",
            "drive_loss_Ws",
            "dumped_Ws",
            "standby_Ws",
        )
    )
    np.testing.assert_allclose(fig["energy_Ws"], parts, rtol=1e-12)
    one = cycle_electrical(robot, tau[2, 1], qd[2, 1], DT_S, shared_bus=shared_bus)
    for key, value in one.items():
        np.testing.assert_allclose(fig[key][2, 1], value, rtol=1e-12, atol=1e-9)
    # Per-sample weights equal to the step give the same figures.
    d = drive_parameters(robot, shared_bus=shared_bus)
    weighted = energy_figures(d, axis_power_W(d, tau, qd), np.full(tau.shape[:-1], DT_S))
    np.testing.assert_allclose(weighted["energy_Ws"], fig["energy_Ws"], rtol=1e-12)


def test_lossless_drives_on_a_shared_bus_draw_the_positive_net_power(robot, rng):
    ideal = dataclasses.replace(
        robot,
        drives=tuple(
            dataclasses.replace(
                dr,
                winding_resistance_ohm=0.0,
                gear_efficiency_motoring=1.0,
                gear_efficiency_braking=1.0,
                drive_efficiency=1.0,
            )
            for dr in robot.drives
        ),
        cabinet=dataclasses.replace(robot.cabinet, standby_W=0.0),
    )
    tau, qd = _random_motion(robot, rng, (30,))
    fig = cycle_electrical(ideal, tau, qd, DT_S)
    assert fig["energy_Ws"] == pytest.approx(np.maximum((tau * qd).sum(axis=-1), 0).sum() * DT_S)


def test_refuses_mismatched_shapes(robot):
    with pytest.raises(ValueError, match="expected two equal"):
        cycle_electrical(robot, np.zeros((5, 6)), np.zeros((5, 5)), DT_S)


def test_simulate_cycle_records_the_electrical_energy(robot, paper_joints, points):
    q = np.clip(paper_joints["energy"], robot.lower_rad, robot.upper_rad)
    summary = simulate_cycle(robot, q, points).summary
    tot = summary["totals"]["electrical"]
    segs = [s["electrical"] for s in summary["segments"]]
    for key in (
        "energy_Ws",
        "copper_loss_Ws",
        "gear_loss_Ws",
        "drive_loss_Ws",
        "dumped_Ws",
        "standby_Ws",
    ):
        assert tot[key] == pytest.approx(sum(s[key] for s in segs), rel=1e-12)
    np.testing.assert_allclose(
        tot["copper_loss_joint_Ws"], np.sum([s["copper_loss_joint_Ws"] for s in segs], axis=0)
    )
    # The mechanical part is the simulation's own net energy; standby runs over the whole simulated cycle.
    assert tot["mechanical_net_Ws"] == pytest.approx(
        summary["totals"]["simulated"]["energy_net_Ws"], rel=1e-9
    )
    assert tot["standby_Ws"] == pytest.approx(robot.cabinet.standby_W * tot["duration_s"])
    assert tot["duration_s"] == pytest.approx(summary["totals"]["ruckig"]["duration_s"], abs=0.011)
    assert tot["energy_Ws"] > summary["totals"]["simulated"]["energy_drawn_Ws"]
    assert (
        tot["mean_power_W"] == pytest.approx(tot["energy_Ws"] / tot["duration_s"])
        and tot["dc_bus"] == "shared"
    )


def test_script_prints_the_meter_beside_eq4(robot, capsys):
    script = load_script("42_electrical_energy.py")
    assert script.main([str(ROOT / "models" / "solutions" / "paper-energy.json")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:3] == ["solution", "[kW*s]", "eq4"] and out[1].startswith("paper-energy")
    values = [float(v) for v in out[1].split()[1:]]
    assert values[0] == pytest.approx(33.14, abs=0.01)  # eq. (4) of Table 7
    assert values[-1] >= values[3]  # a bus per axis never draws less than the shared one
