import numpy as np
import pytest

from biped_adrc.core.context import Context
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.params import build
from biped_adrc.core.types import Estimate, ReferenceSample
from biped_adrc.model.input_gain import InputGain
from biped_adrc.model.robot import Robot
from biped_adrc.plugins.controllers.adrc import ADRCController, ADRCParams, controller_gain_matrix
from biped_adrc.plugins.controllers.pid import PIDController, PIDParams


@pytest.fixture(scope="module")
def ctx():
    robot = Robot.from_urdf("urdf/planar_biped.urdf")
    act = robot.joint_index
    return Context(nominal=robot, actuated=act, input_gain=InputGain(robot, act), period=0.005)


def _q0():
    return np.array([0.0, 1.37, 0.04, -0.11, -0.09, 0.17, 0.16])


def test_adrc_cancels_disturbance_and_inverts_the_input_gain(ctx):
    """eq. (13): with a perfect estimate the commanded acceleration g u equals s - K sigma - rho."""
    ctl = ADRCController(build(ADRCParams, {"bandwidth": 10.0}, "[controller]"), ctx)
    q = _q0()
    rng = np.random.default_rng(0)
    est = Estimate(q=q + 0.01, v=rng.normal(size=7), rho=rng.normal(size=7))
    ref = ReferenceSample(q=q, v=np.zeros(7), a=rng.normal(size=7))
    g, g_inv = ctx.input_gain.at(q)
    u = ctl.compute(0.0, est, ref, g_inv)
    a = ctx.actuated
    expected = ref.a[a] - 100.0 * 0.01 - 20.0 * est.v[a] - est.rho[a]
    assert np.allclose((g @ u)[a], expected)


@pytest.mark.parametrize("actuated", ["joints", "all"])
def test_adrc_on_stacked_vectors_is_eq13_term_by_term(ctx, actuated):
    """The one-product form (Estimate.stacked, ReferenceSample.stacked) gives the command of
    eq. (13) written out term by term, for the joints alone and for every coordinate."""
    robot = ctx.nominal
    act = robot.joint_index if actuated == "joints" else np.arange(7)
    c = Context(nominal=robot, actuated=act, input_gain=InputGain(robot, act), period=0.005)
    ctl = ADRCController(build(ADRCParams, {"bandwidth": 12.0}, "[controller]"), c)
    rng = np.random.default_rng(1)
    x, xr = rng.normal(size=21), rng.normal(size=21)
    a = rng.normal(size=7)
    stacked = Estimate(q=x[:7], v=x[7:14], rho=x[14:], stacked=x)
    plain = Estimate(q=x[:7].copy(), v=x[7:14].copy(), rho=x[14:].copy())
    ref = ReferenceSample(q=xr[:7], v=xr[7:14], a=a, a_hold=xr[14:], stacked=xr)
    _, g_inv = c.input_gain.at(_q0())
    u = ctl.compute(0.0, stacked, ref, g_inv)
    kp, kd = 144.0, 24.0
    nu = xr[14:] - kp * (x[:7] - xr[:7]) - kd * (x[7:14] - xr[7:14]) - x[14:]
    assert np.allclose(u, g_inv @ nu[act], rtol=1e-12, atol=1e-9)
    assert np.allclose(ctl.compute(0.0, plain, ref, g_inv), u, rtol=1e-12, atol=1e-9)


def test_paper_preset_needs_seven_coordinates():
    with pytest.raises(ConfigError, match="7-coordinate"):
        controller_gain_matrix(ADRCParams(preset="paper"), 4)
    K = controller_gain_matrix(ADRCParams(preset="paper"), 7)
    assert K.shape == (7, 2) and np.all(K > 0)


def test_pid_integrator_freezes_while_saturated_against_the_error(ctx):
    pid = PIDController(PIDParams(bandwidth=10.0, model_scaling=False, feedforward="none"), ctx)
    q = _q0()
    est = Estimate(q=q + 0.5, v=np.zeros(7))
    ref = ReferenceSample(q=q, v=np.zeros(7), a=np.zeros(7))
    g_inv = np.eye(4)
    u = pid.compute(0.0, est, ref, g_inv)
    assert np.all(u < 0)
    pid.saturated(np.maximum(u, -1.0))          # clipped at -1: the integral would wind further
    before = pid.integral.copy()
    pid.compute(0.005, est, ref, g_inv)
    assert np.array_equal(pid.integral, before)
    pid.saturated(pid._u)                        # not clipped: integrates again
    pid.compute(0.01, est, ref, g_inv)
    assert np.all(pid.integral > before)


def test_adrc_limits_the_cancelled_disturbance_in_magnitude_and_rate(ctx):
    """rho_limit clips the rho0-hat that eq. (13) cancels; rho_rate_limit lets it move at most
    rate x T a period, from where it was; with both off the law is unchanged."""
    q = _q0()
    a = ctx.actuated
    ref = ReferenceSample(q=q, v=np.zeros(7), a=np.zeros(7))
    g, g_inv = ctx.input_gain.at(q)

    def cancelled(ctl, rho):        # -(g u) on the driven coordinates, with sigma = 0
        return -(g @ ctl.compute(0.0, Estimate(q=q, v=np.zeros(7), rho=rho), ref, g_inv))[a]

    big = np.full(7, 80.0)
    clipped = ADRCController(build(ADRCParams, {"rho_limit": 25.0}, "[controller]"), ctx)
    assert np.allclose(cancelled(clipped, big), 25.0) and np.allclose(cancelled(clipped, -big), -25.0)
    assert np.allclose(cancelled(clipped, np.full(7, 3.0)), 3.0)
    rated = ADRCController(build(ADRCParams, {"rho_rate_limit": 1000.0}, "[controller]"), ctx)
    assert np.allclose(cancelled(rated, np.zeros(7)), 0.0)
    steps = [cancelled(rated, big) for _ in range(3)]          # 1000 x 0.005 = 5 a period
    assert np.allclose(steps, [[5.0] * len(a), [10.0] * len(a), [15.0] * len(a)])
    rated.reset()
    assert np.allclose(cancelled(rated, big), 80.0)             # no history after a reset
    plain = ADRCController(build(ADRCParams, {}, "[controller]"), ctx)
    assert np.allclose(cancelled(plain, big), 80.0)
    with pytest.raises(ConfigError, match="rho_limit: must be >= 0"):
        ADRCController(build(ADRCParams, {"rho_limit": -1.0}, "[controller]"), ctx)
