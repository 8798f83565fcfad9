"""The shipped scenario `robust` (docs/robustness.md, "Making the controller robust"): what it
was made for, on the full 7-s runs the studies use."""

from __future__ import annotations

import pytest

from biped_adrc.run.runner import run_scenario
from biped_adrc.run.scenario import Scenario


def bound(overrides=None, observer=None, controller=None, scenario="robust"):
    run = run_scenario(Scenario.load(scenario, overrides or {}), observer, controller)
    return run.metrics["status"], run.metrics["tracking_bound"]


@pytest.fixture(scope="module")
def matched():
    status, value = bound()
    assert status == "completed"
    return value


def test_robust_tracks_the_paper_scenario_better_and_holds_on_the_rigid_floor(matched):
    """Better than the paper scenario's own bound, and on the rigid floor within 3x of it
    and ahead of ST+ADRC there."""
    assert matched < 0.5 * bound(scenario=None)[1]
    status, rigid = bound({"contact.model": "rigid"})
    assert status == "completed" and rigid <= 3.0 * matched
    assert rigid < bound({"contact.model": "rigid"}, "st", "adrc")[1]


def test_robust_takes_a_period_of_measurement_delay_when_told(matched):
    """Untold, the delay costs over 10x (the rate limit keeps the loop from falling); told
    (the observer's Smith predictor), within 3x."""
    status, untold = bound({"transport.delay_ticks": 1})
    assert status != "completed" or untold > 10.0 * matched
    status, late = bound({"transport.delay_ticks": 1, "observer.delay_ticks": 1})
    assert status == "completed" and late <= 3.0 * matched


def test_robust_keeps_noise_out_of_the_command_through_the_rate_limit():
    """1 mrad of encoder noise: the rate limit on rho0-hat keeps the tracking bound several
    times lower than without it."""
    noisy = {"transport.noise_std": 0.001}
    assert 3.0 * bound(noisy)[1] < bound({**noisy, "controller.rho_rate_limit": 0.0})[1]


def test_robust_takes_a_period_of_command_delay_when_told(matched):
    """A command acting one period late, told to the observer: the law gets the state and
    the reference of the time it acts (Estimate.ahead), and the bound stays within 3x."""
    status, late = bound({"transport.command_delay_ticks": 1, "observer.command_delay_ticks": 1})
    assert status == "completed" and late <= 3.0 * matched
