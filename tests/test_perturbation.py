"""What a robustness study varies, on the plant only: [plant_perturbation], [[push]], the
simulated sensor (delay, dropouts) and the initial spread. The nominal model -- and with it
every observer, controller and tuner -- never sees any of it."""

from __future__ import annotations

import numpy as np
import pytest

from biped_adrc.core import loop
from biped_adrc.core.errors import ConfigError
from biped_adrc.run.scenario import Scenario, build


def exp_of(**over):
    return build(Scenario.load(None, {"duration": 0.5, **over}))


def masses(robot):
    return np.array([robot.model.inertias[j].mass for j in range(robot.model.njoints)])


def test_mass_and_inertia_scale_the_plant_and_not_the_nominal_model():
    plain, heavy = exp_of(), exp_of(**{"plant_perturbation.mass_scale": 1.3, "plant_perturbation.inertia_scale": 2.0})
    np.testing.assert_allclose(masses(heavy.plant.robot), 1.3 * masses(plain.plant.robot))
    np.testing.assert_array_equal(masses(heavy.context.nominal), masses(plain.context.nominal))
    j = heavy.plant.robot.model.getJointId("beta_L")
    np.testing.assert_allclose(np.array(heavy.plant.robot.model.inertias[j].inertia),
                               2.6 * np.array(plain.plant.robot.model.inertias[j].inertia))
    one = exp_of(**{"plant_perturbation.mass_scale": {"thigh_L": 2.0}})
    ratio = masses(one.plant.robot)[1:] / np.where(masses(plain.plant.robot)[1:] > 0, masses(plain.plant.robot)[1:], 1)
    assert ratio[j - 1] == 2.0 and np.count_nonzero(ratio == 2.0) == 1


def test_length_and_centre_of_mass_move_the_plants_geometry():
    plain = exp_of()
    longer = exp_of(**{"plant_perturbation.length_scale": 1.1})
    shifted = exp_of(**{"plant_perturbation.com_shift": {"shank_L": 0.05}})
    q = plain.q0
    tips, tips_long = plain.plant.robot.tip_positions(q), longer.plant.robot.tip_positions(q)
    assert abs(tips_long[1, 2]) > abs(tips[1, 2]) + 0.01              # the right tip further below the hips
    assert abs(longer.plant.robot.tip_positions(longer.q0)[1, 2]) < 1e-9   # ... and the robot stands on it
    j = shifted.plant.robot.model.getJointId("gamma_L")
    np.testing.assert_allclose(shifted.plant.robot.model.inertias[j].lever, [0.0, 0.0, -0.30])   # 0.25 m + 5 cm
    np.testing.assert_array_equal(shifted.context.nominal.model.inertias[j].lever, [0.0, 0.0, -0.25])


def test_friction_scale_changes_the_grounds_coefficient():
    plain, slippery = exp_of(), exp_of(**{"plant_perturbation.friction_scale": 0.25})
    assert slippery.plant.contact.params.friction == pytest.approx(0.25 * plain.plant.contact.params.friction)


@pytest.mark.parametrize("over, words", [
    ({"plant_perturbation.mass_scale": 0.0}, ["[plant_perturbation] mass_scale", "positive"]),
    ({"plant_perturbation.mass_scale": {"wing": 1.2}}, ["mass_scale", "no link 'wing'", "thigh_L"]),
    ({"plant_perturbation.inertia": 1.2}, ["[plant_perturbation] inertia", "unknown key"]),
    ({"push": [{"link": "tail", "t": 0.1, "duration": 0.1, "force": [1, 0, 0]}]}, ["[[push]][0] link", "'tail'"]),
    ({"push": [{"link": "torso", "t": 0.1, "duration": 0.1, "force": [1, 0]}]}, ["[[push]][0] force", "3 numbers"]),
    ({"transport.dropout": 1.0}, ["[transport] dropout", "probability"]),
    ({"transport.delay_ticks": -1}, ["[transport] delay_ticks", ">= 0"]),
    ({"robot.q0_spread": [0.1, 0.2]}, ["[robot] q0_spread", "7 numbers"]),
])
def test_bad_perturbations_are_one_line_errors(over, words):
    with pytest.raises(ConfigError) as err:
        exp_of(**over)
    assert all(w in str(err.value) for w in words), str(err.value)


def test_a_push_acts_from_its_time_on():
    plain = loop.run(exp_of())
    pushed = loop.run(exp_of(push=[{"link": "torso", "t": 0.2, "duration": 0.1, "force": [80.0, 0.0, 0.0]}]))
    before = plain["t"] <= 0.2 + 1e-9
    np.testing.assert_array_equal(plain["q_true"][before], pushed["q_true"][before])
    forward = pushed["q_true"][:, 0] - plain["q_true"][:, 0]              # x of the hip
    peak = forward.max()
    assert peak > 5e-4                                                     # pushed forward ...
    assert abs(forward[-1]) < peak / 3                                     # ... and brought back by the ADRC


def test_a_delayed_sensor_reads_the_state_of_ticks_ago():
    log = loop.run(exp_of(**{"transport.delay_ticks": 2}))
    np.testing.assert_array_equal(log["y"][10:], log["q_true"][8:-2])
    np.testing.assert_array_equal(log["y"][:2], np.tile(log["q_true"][0], (2, 1)))


def test_a_delayed_command_acts_ticks_later():
    plain = loop.run(exp_of())
    late = loop.run(exp_of(**{"transport.command_delay_ticks": 1}))
    np.testing.assert_array_equal(plain["q_true"][0], late["q_true"][0])
    assert not np.array_equal(plain["q_true"][2], late["q_true"][2])       # the first command came a tick late


def test_dropouts_are_seeded_and_predicted_through():
    a, b = (loop.run(exp_of(**{"transport.dropout": 0.05})) for _ in range(2))
    lost = np.isnan(a["y"])
    assert 0.02 < lost.mean() < 0.08 and np.array_equal(lost, np.isnan(b["y"]))
    assert np.all(np.isfinite(a["q_hat"]))                                  # predicted from the estimate
    other = loop.run(exp_of(**{"transport.dropout": 0.05, "seed": 1}))
    assert not np.array_equal(lost, np.isnan(other["y"]))


def test_the_initial_spread_is_drawn_from_the_seed():
    plain = exp_of()
    spread = [exp_of(**{"robot.q0_spread": 0.01, "robot.v0_spread": [0.0] * 7, "seed": s}) for s in (0, 0, 1)]
    assert np.array_equal(spread[0].q0, spread[1].q0) and not np.array_equal(spread[0].q0, spread[2].q0)
    assert 0 < np.abs(spread[0].q0 - plain.q0).max() < 0.05
    np.testing.assert_array_equal(spread[0].v0, plain.v0)
