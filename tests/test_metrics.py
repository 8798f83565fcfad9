"""Run metrics (framework/analysis/metrics.py): the convergence time exists only for an error that
comes down into its band and stays there; the stance slip counts what loaded tips slide."""

import numpy as np
import pytest

from biped_adrc.analysis.metrics import cell, convergence_time
from biped_adrc.analysis.slip import stance_slip
from biped_adrc.run.runner import run_scenario
from biped_adrc.run.scenario import Scenario

T = np.arange(0.0, 3.0, 0.01)


def test_a_decaying_error_converges_where_it_enters_twice_its_bound_for_good():
    norm = np.exp(-3.0 * T) + 0.01
    bound = norm[T >= 2.0].max()
    t = convergence_time(T, norm, bound)
    assert norm[T >= t].max() <= 2 * bound < norm[T < t][-1]


def test_an_error_that_never_comes_down_has_no_convergence_time():
    growing = 0.1 + 0.2 * T            # at most twice its last second's bound throughout
    assert convergence_time(T, growing, growing[T >= 2.0].max()) is None
    late_burst = np.where(T > 2.99, 10.0, 0.01)      # outside its band at the end
    assert convergence_time(T, late_burst, 0.01) is None
    assert cell(None, ".3f") == "—" and cell(0.4, ".3f") == "0.400"


def test_stance_slip_counts_the_travel_of_loaded_tips_only():
    t = np.arange(0.0, 1.0, 0.01)
    pos = np.zeros((len(t), 2, 3))
    pos[:, 0, 0] = 0.3 * t                     # tip 0 slides 0.3 m in x while loaded
    pos[:, 1, 1] = 2.0 * t                     # tip 1 swings 2 m in y, unloaded but for a brush
    forces = np.zeros((len(t), 2, 3))
    forces[:, 0, 2] = 100.0
    forces[:, 1, 2] = 1.0                      # 1 % of the load: not a stance tip
    assert stance_slip(pos, forces) == pytest.approx(0.3 * t[-1])
    forces[:, 1, 2] = 50.0
    assert stance_slip(pos, forces) == pytest.approx(2.3 * t[-1])
    assert stance_slip(pos, np.zeros_like(forces)) == 0.0


@pytest.mark.parametrize("speed, most", [("auto", 0.002), (0.0, None)])
def test_the_walking_reference_keeps_the_stance_foot_where_stepping_in_place_slides_it(speed, most):
    run = run_scenario(Scenario.load(None, {"duration": 2.0, "reference.speed": speed}))
    slip = run.metrics["stance_slip_m"]
    assert run.metrics["status"] == "completed"
    if most is not None:
        assert slip < most
    else:
        assert slip > 0.1                      # half a metre a cycle, measured


def test_saturation_time_counts_the_ticks_the_command_was_clipped():
    held = run_scenario(Scenario.load(None, {"duration": 0.5, "robot.torso": "supported",
                                             "actuation.limit": 0.001})).metrics
    assert held["saturation_s"] == pytest.approx(0.5 + 0.005)      # every tick, t = 0 included
    free = run_scenario(Scenario.load(None, {"duration": 0.5})).metrics
    assert free["saturation_s"] == 0.0 and free["max_abs_u"] < 1000.0
