"""The noise arm of the high-gain observer trade-off (framework/analysis/noise_floor.py): the GPI
observer's estimation error from measurement noise grows as noise times bandwidth."""

import numpy as np
import pytest

from biped_adrc.analysis.noise_floor import noise_floor
from biped_adrc.core.context import Context
from biped_adrc.core.gains import bandwidth_poles, observer_gains
from biped_adrc.model.input_gain import InputGain
from biped_adrc.model.robot import Robot
from biped_adrc.plugins.observers.gpi import GPIObserver, GPIParams, sampled_design


@pytest.fixture(scope="module")
def context():
    robot = Robot.from_urdf("urdf/planar_biped.urdf")
    act = np.arange(robot.n)
    return Context(nominal=robot, actuated=act, input_gain=InputGain(robot, act), period=0.005)


def floor(context, w, mu):
    return noise_floor(lambda: GPIObserver(GPIParams(bandwidth=w), context), context, mu, duration=3.0)


def test_the_noise_floor_is_linear_in_the_noise(context):
    assert floor(context, 150.0, 0.001) == pytest.approx(2.0 * floor(context, 150.0, 0.0005), rel=1e-9)


def test_the_noise_floor_grows_as_the_bandwidth_and_matches_the_observers_noise_gain(context):
    """mu omega (Khalil & Praly 2014) within 20 % from 100 to 300 rad/s; and the velocity
    part is the observer's own H2 gain from y to v-hat (its impulse response), times chi_7's
    spread: the bound over 200 samples of 7 coordinates lies at 3-5 sigma_v."""
    per = {w: floor(context, w, 0.001) / (0.001 * w) for w in (100.0, 150.0, 300.0)}
    assert max(per.values()) < 1.2 * min(per.values())
    l = observer_gains(bandwidth_poles(150.0, 5))
    F, gy, _ = sampled_design(l, 0.005)
    x, h = gy.copy(), []
    for _ in range(2000):
        h.append(x[1])
        x = F @ x
    sigma_v = 0.001 * np.sqrt(np.sum(np.square(h)))
    assert 3.0 * sigma_v < floor(context, 150.0, 0.001) < 5.0 * sigma_v
