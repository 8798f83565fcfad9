"""Observer plugins: the GPI observer of eq. (12), the super-twisting differentiator and
observer, and Levant's differentiator, on signals whose derivatives are known exactly."""

import numpy as np
import pytest
import scipy.signal

from biped_adrc.analysis.disturbance import lumped_disturbance
from biped_adrc.core import registry
from biped_adrc.core.context import Context
from biped_adrc.core.errors import ConfigError, DesignError
from biped_adrc.core.gains import chain
from biped_adrc.core.params import build
from biped_adrc.model.input_gain import InputGain
from biped_adrc.model.robot import Robot
from biped_adrc.plugins.observers.gpi import (PAPER_H, PAPER_L, GPIObserver, GPIParams, error_matrix,
                                              paper_observer_poles)
from biped_adrc.plugins.observers.hosm import LevantObserver, LevantParams
from biped_adrc.plugins.observers.st import SuperTwistingObserver, SuperTwistingParams
from biped_adrc.run.runner import run_scenario
from biped_adrc.run.scenario import Scenario

N = 7


@pytest.fixture(scope="module")
def biped():
    return Robot.from_urdf("urdf/planar_biped.urdf")


def context(robot, period=0.005):
    act = np.arange(robot.n)
    return Context(nominal=robot, actuated=act, input_gain=InputGain(robot, act), period=period)


def double_integrator(t, d_poly, gu):
    """q'' = gu + d(t) sampled exactly: d a polynomial (coefficients of 1, t, t^2, ...)
    integrated analytically, gu held over each period (index k acts on (t_k, t_k+1])."""
    c = np.asarray(d_poly, float)
    i = np.arange(len(c))
    q = sum(c[j] * t ** (j + 2) / ((j + 1) * (j + 2)) for j in i)
    v = sum(c[j] * t ** (j + 1) / (j + 1) for j in i)
    d = sum(c[j] * t ** j for j in i)
    T = t[1] - t[0]
    qu, vu = np.zeros_like(t), np.zeros_like(t)
    for k in range(1, len(t)):
        qu[k] = qu[k - 1] + vu[k - 1] * T + 0.5 * gu[k - 1] * T * T
        vu[k] = vu[k - 1] + gu[k - 1] * T
    return q + qu, v + vu, d


def run(observer, y, gu, t):
    """Feed samples (len(t), n) and the held command; returns (q, v, rho) histories."""
    est = observer.reset(t[0], y[0])
    Q, V, R = [est.q.copy()], [est.v.copy()], [None if est.rho is None else est.rho.copy()]
    for k in range(1, len(t)):
        est = observer.update(t[k], y[k], gu[k - 1])
        Q.append(est.q)
        V.append(est.v)
        R.append(est.rho)
    return np.array(Q), np.array(V), (None if R[-1] is None else np.array(R[1:]))


def columns(x):
    """The same signal on every coordinate, scaled by 1..n so that the coordinates differ."""
    return np.outer(x, np.arange(1, N + 1))


# --- GPI (eq. 12) -----------------------------------------------------------------------

@pytest.mark.parametrize("p", [0, 1, 2, 3])
def test_gpi_estimates_a_degree_p_disturbance_exactly(biped, p):
    T = 0.005
    t = np.arange(0.0, 3.0, T)
    gu = np.sin(3.0 * t)                                  # a known, held command
    coef = [0.7, -0.5, 0.3, -0.2][:p + 1]
    q, v, d = double_integrator(t, coef, gu)
    obs = GPIObserver(GPIParams(order=p), context(biped, T))
    Q, V, R = run(obs, columns(q), columns(gu), t)
    late = t[1:] > 2.0
    scale = np.arange(1, N + 1)
    assert np.max(np.abs(Q[1:][late] - columns(q)[1:][late])) < 1e-9
    assert np.max(np.abs(V[1:][late] - columns(v)[1:][late])) < 1e-8
    assert np.max(np.abs(R[late] - columns(d)[1:][late]) / scale) < 1e-7


@pytest.mark.parametrize("p", [0, 1, 2])
def test_gpi_is_biased_by_a_disturbance_of_degree_p_plus_1(biped, p):
    T = 0.005
    t = np.arange(0.0, 3.0, T)
    gu = np.zeros_like(t)
    coef = [0.0] * (p + 1) + [0.5]                        # d = 0.5 t^(p+1)
    q, v, d = double_integrator(t, coef, gu)
    obs = GPIObserver(GPIParams(order=p), context(biped, T))
    _, _, R = run(obs, columns(q), columns(gu), t)
    err = R[:, 0] - d[1:]
    late = t[1:] > 2.0
    # the error settles to a constant lag of the highest extended state, far from zero
    assert np.min(np.abs(err[late])) > 1e-4
    assert np.ptp(err[late]) < 1e-6 * np.max(np.abs(err[late])) + 1e-9


def test_gpi_rk4_tracks_with_a_small_error(biped):
    T = 0.005
    t = np.arange(0.0, 3.0, T)
    gu = np.sin(3.0 * t)
    q, v, d = double_integrator(t, [0.7, -0.5, 0.3], gu)
    Q, V, R = run(GPIObserver(GPIParams(order=2, discretisation="rk4"), context(biped, T)),
                  columns(q), columns(gu), t)
    late = t[1:] > 2.0
    assert np.max(np.abs(V[1:][late, 0] - v[1:][late])) < 1e-3
    assert np.max(np.abs(R[late, 0] - d[1:][late])) < 1e-2


def test_gpi_error_poles_are_the_requested_ones(biped):
    poles = [-20.0, -30.0, -45.0, -60.0, -80.0]
    T = 0.005
    obs = GPIObserver(GPIParams(order=2, poles=tuple(poles)), context(biped, T))
    A, _, c = chain(5)
    placed = scipy.signal.place_poles(A.T, c.reshape(-1, 1), poles).gain_matrix.ravel()
    np.testing.assert_allclose(obs.gains_per_coordinate, np.tile(placed, (N, 1)), rtol=1e-7)
    eig = np.sort(np.linalg.eigvals(error_matrix(obs.gains_per_coordinate[3])).real)
    np.testing.assert_allclose(eig, np.sort(poles), rtol=1e-9)
    # the sampled observer's error map has the sampled poles exp(lambda T)
    z = np.sort(np.linalg.eigvals(obs.error_transition[3]).real)
    np.testing.assert_allclose(z, np.sort(np.exp(np.array(poles) * T)), rtol=1e-9)


def test_gpi_complex_poles_from_toml_and_per_coordinate_bandwidth(biped):
    params = build(GPIParams, {"order": 1, "poles": ["-30+20j", "-30-20j", -50, -60]}, "[observer]")
    obs = GPIObserver(params, context(biped))
    eig = np.linalg.eigvals(error_matrix(obs.gains_per_coordinate[0]))
    np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex([-30 + 20j, -30 - 20j, -50, -60]), rtol=1e-9)
    bw = tuple(float(x) for x in range(20, 20 + 5 * N, 5))
    obs = GPIObserver(GPIParams(order=0, bandwidth=bw), context(biped))
    np.testing.assert_allclose(obs.error_poles.real.mean(axis=1), -np.array(bw), rtol=1e-6)


def test_gpi_non_hurwitz_gains_are_refused_with_their_eigenvalues(biped):
    with pytest.raises(DesignError, match="eigenvalues"):
        GPIObserver(GPIParams(order=2, gains=(10.0, -5.0, 1.0, 1.0, 1.0)), context(biped))


def test_gpi_rk4_refuses_a_bandwidth_beyond_its_stability_region(biped):
    # RK4's real stability limit is -2.785 / T: 600 rad/s at 5 ms is past it, zoh is not limited
    with pytest.raises(DesignError, match="spectral radius"):
        GPIObserver(GPIParams(bandwidth=600.0, discretisation="rk4"), context(biped))
    GPIObserver(GPIParams(bandwidth=600.0), context(biped))


def test_gpi_paper_preset(biped):
    obs = GPIObserver(GPIParams(preset="paper"), context(biped))
    assert obs.gains_per_coordinate.shape == (N, 5)
    for i in range(N):
        eig = np.sort(np.linalg.eigvals(error_matrix(obs.gains_per_coordinate[i])).real)
        np.testing.assert_allclose(eig, np.sort(paper_observer_poles(i)), rtol=1e-3)
        assert np.max(eig) < 0
    assert paper_observer_poles(0) == [-PAPER_H[0]] * 2 + [-PAPER_L[0]] * 3
    supported = Robot.from_urdf("urdf/planar_biped.urdf", supported=True)
    with pytest.raises(ConfigError, match="preset 'paper'"):
        GPIObserver(GPIParams(preset="paper"), context(supported))
    with pytest.raises(ConfigError, match="both fix the gains"):
        build(GPIParams, {"preset": "paper", "poles": [-1, -2, -3, -4, -5]}, "[observer]")


def test_gpi_reset_and_estimates_are_not_aliased(biped):
    obs = GPIObserver(GPIParams(), context(biped))
    y0 = np.linspace(0.1, 0.7, N)
    est = obs.reset(0.0, y0)
    np.testing.assert_array_equal(est.q, y0)
    assert not est.v.any() and not est.rho.any()
    first = obs.update(0.005, y0 + 0.01, np.ones(N))
    kept = first.v.copy()
    obs.update(0.010, y0 + 0.02, np.ones(N))
    np.testing.assert_array_equal(first.v, kept)


def test_observers_are_found_by_name():
    assert registry.load("observer", "gpi") is GPIObserver
    assert registry.load("observer", "st") is SuperTwistingObserver
    assert registry.load("observer", "hosm") is LevantObserver


# --- super-twisting differentiator ------------------------------------------------------

def st_velocity_error(biped, T, **kw):
    t = np.arange(0.0, 8.0, T)
    obs = SuperTwistingObserver(SuperTwistingParams(lipschitz=1.2, **kw), context(biped, T))
    _, V, R = run(obs, columns(np.sin(t)), np.zeros((len(t), N)), t)
    assert R is None
    return t, (V[:, 0] - np.cos(t)), V[:, 0]


def test_st_converges_in_finite_time_to_an_error_of_order_T(biped):
    settle = {}
    for T in (0.005, 0.0025):
        t, err, _ = st_velocity_error(biped, T)
        band = 1.2 * T                       # L T: the accuracy order of the sampled algorithm
        outside = np.nonzero(np.abs(err) > band)[0]
        settle[T] = t[outside[-1]]           # from here on the error stays inside the band
        assert settle[T] < 2.0
        assert np.max(np.abs(err[t > 3.0])) < 0.6 * T      # |y''| <= 1: the T/2 lag of the step
    # finite time: halving T halves the band but the error reaches it at the same time
    # (an asymptotic observer would need an extra ln(2)/rate to gain the factor 2)
    assert abs(settle[0.005] - settle[0.0025]) < 0.05


def test_st_implicit_step_does_not_chatter_where_explicit_euler_does(biped):
    T = 0.005
    t, err_i, v_i = st_velocity_error(biped, T)
    _, err_e, v_e = st_velocity_error(biped, T, discretisation="euler", substeps=1)
    late = t > 3.0
    true_tv = np.sum(np.abs(np.diff(np.cos(t[late]))))
    assert np.sum(np.abs(np.diff(v_i[late]))) < 1.01 * true_tv
    assert np.sum(np.abs(np.diff(v_e[late]))) > 1.5 * true_tv
    assert np.max(np.abs(err_e[late])) > 3.0 * np.max(np.abs(err_i[late]))


# --- super-twisting observer (Davila, Fridman & Levant 2005) ---------------------------

def st_observer_errors(biped, T, d_poly=None, L=6.0, **kw):
    """q'' = gu + d(t) with gu = 3 cos 2t known to the observer; d = 2 sin 3t unless a
    polynomial is given. Returns t, the velocity error and the disturbance error."""
    t = np.arange(0.0, 4.0, T)
    gu = 3.0 * np.cos(2.0 * t)
    if d_poly is None:
        q_u, v_u, _ = double_integrator(t, [0.0], gu)
        q, v, d = q_u - (2.0 / 9.0) * np.sin(3.0 * t), v_u - (2.0 / 3.0) * np.cos(3.0 * t), 2.0 * np.sin(3.0 * t)
    else:
        q, v, d = double_integrator(t, d_poly, gu)
        d = np.broadcast_to(d, t.shape)
    obs = SuperTwistingObserver(SuperTwistingParams(variant="observer", lipschitz=L, **kw), context(biped, T))
    _, V, R = run(obs, np.outer(q, np.ones(N)), np.outer(gu, np.ones(N)), t)
    return t[1:], V[1:, 0] - v[1:], R[:, 0] - d[1:]


def test_st_observer_identifies_a_constant_disturbance_exactly(biped):
    t, v_err, rho_err = st_observer_errors(biped, 0.005, d_poly=[0.7], L=1.0)
    late = t > 0.5
    assert np.max(np.abs(rho_err[late])) < 1e-8
    assert np.max(np.abs(v_err[late])) < 1e-9


def test_st_observer_converges_in_finite_time_under_a_bounded_disturbance(biped):
    """|d| = |2 sin 3t| <= L = 6: the error reaches a band of the order of the step at a
    time that does not depend on the step, and stays there."""
    settle = {}
    for T in (0.005, 0.0025):
        t, v_err, rho_err = st_observer_errors(biped, T)
        band = 1.2 * 6.0 * T                    # T |d'|: one period's change of the disturbance
        settle[T] = t[np.nonzero(np.abs(rho_err) > band)[0][-1]]
        assert settle[T] < 0.5
        late = t > 1.0
        assert np.max(np.abs(rho_err[late])) < 1.05 * 6.0 * T
        assert np.max(np.abs(v_err[late])) < 0.5 * 6.0 * T * T
    assert abs(settle[0.005] - settle[0.0025]) < 0.05


def test_st_observer_filter_smooths_the_injection_with_its_lag(biped):
    t, _, raw = st_observer_errors(biped, 0.005)
    _, _, filtered = st_observer_errors(biped, 0.005, filter_time=0.02)
    late = t > 1.0
    # a first-order lag of 20 ms on 2 sin 3t: |error| = 2 sin(atan(0.06)) ~ 0.12
    assert 0.09 < np.max(np.abs(filtered[late])) < 0.15
    assert np.max(np.abs(raw[late])) < 0.04


def test_st_variant_and_filter_are_validated(biped):
    with pytest.raises(ConfigError, match="'variant' = 'luenberger' is not allowed"):
        SuperTwistingObserver(SuperTwistingParams(variant="luenberger"), context(biped))
    with pytest.raises(ConfigError, match="filter_time"):
        SuperTwistingObserver(SuperTwistingParams(filter_time=-1.0), context(biped))


# --- Levant's differentiator ------------------------------------------------------------

def levant_run(biped, T, **kw):
    w = 2.0                                  # y = sin(2t)/4: |y'''| = 2 <= L
    t = np.arange(0.0, 16.0, T)
    obs = LevantObserver(LevantParams(lipschitz=12.0, **kw), context(biped, T))
    gu = np.full((len(t), N), 0.3)
    _, V, R = run(obs, columns(np.sin(w * t) / w ** 2), gu, t)
    late = t[1:] > 10.0
    v_err = V[1:, 0] - np.cos(w * t[1:]) / w
    a_err = (R[:, 0] + 0.3) + np.sin(w * t[1:])        # rho = z2 - gu, so z2 = rho + gu
    return late, v_err, a_err, V[1:, 0], R[:, 0] + 0.3, t[1:]


def test_levant_estimates_first_and_second_derivatives(biped):
    late, v_err, a_err, v, a, t = levant_run(biped, 0.005)
    assert np.max(np.abs(v_err[late])) < 2e-4           # |y'| <= 0.5
    assert np.max(np.abs(a_err[late])) < 0.05           # |y''| <= 1
    true_tv = np.sum(np.abs(np.diff(np.cos(2 * t[late]) / 2)))
    assert np.sum(np.abs(np.diff(v[late]))) < 1.01 * true_tv
    assert np.sum(np.abs(np.diff(a[late]))) < 1.1 * np.sum(np.abs(np.diff(np.sin(2 * t[late]))))


def test_levant_taylor_steps_beat_plain_euler(biped):
    late, err_taylor, *_ = levant_run(biped, 0.005)
    _, err_euler, *_ = levant_run(biped, 0.005, discretisation="euler")
    assert np.max(np.abs(err_taylor[late])) < 0.2 * np.max(np.abs(err_euler[late]))


def test_levant_order_is_validated(biped):
    for k in (1, 6):
        with pytest.raises(ConfigError, match="order"):
            LevantObserver(LevantParams(order=k), context(biped))
    with pytest.raises(ConfigError, match="order"):
        build(LevantParams, {"order": 7}, "[observer]")
    assert LevantObserver(LevantParams(order=4), context(biped)).Z.shape == (5, N)


# --- ordering ---------------------------------------------------------------------------

def test_gpi_estimates_velocity_better_than_st_under_an_unknown_disturbance(biped):
    """q'' = gu + 2 sin 3t, the disturbance unknown to both; ST's L = 6 bounds |q''| tightly."""
    T = 0.005
    t = np.arange(0.0, 4.0, T)
    gu = 3.0 * np.cos(2.0 * t)
    q_u, v_u, _ = double_integrator(t, [0.0], gu)
    q = q_u - (2.0 / 9.0) * np.sin(3.0 * t)
    v = v_u - (2.0 / 3.0) * np.cos(3.0 * t)
    late = t > 2.0
    _, V_gpi, _ = run(GPIObserver(GPIParams(), context(biped, T)), columns(q), columns(gu), t)
    _, V_st, _ = run(SuperTwistingObserver(SuperTwistingParams(lipschitz=6.0), context(biped, T)),
                     columns(q), columns(gu), t)
    _, V_sto, _ = run(SuperTwistingObserver(SuperTwistingParams(variant="observer", lipschitz=6.0),
                                            context(biped, T)), columns(q), columns(gu), t)
    e_gpi = np.max(np.abs(V_gpi[late, 0] - v[late]))
    e_st = np.max(np.abs(V_st[late, 0] - v[late]))
    e_sto = np.max(np.abs(V_sto[late, 0] - v[late]))
    assert e_gpi < 0.1 * e_st
    assert e_sto < 0.1 * e_st                    # the model and the applied input do the same for ST


@pytest.mark.parametrize("delay, command_delay", [(1, 0), (2, 0), (0, 1), (2, 1)])
def test_gpi_compensates_a_known_link_delay(delay, command_delay):
    """Samples ``delay`` periods old and commands acting ``command_delay`` periods after they
    were written: with the delays given, the GPI observer's estimate is of the state *now*
    (the Smith predictor on its own model), exact for a quadratic disturbance; without them
    it is wrong by far more."""
    robot = Robot.from_urdf("urdf/planar_biped.urdf")
    T = 0.005
    t = np.arange(0.0, 3.0, T)
    rng = np.random.default_rng(3)
    written = rng.normal(scale=4.0, size=(len(t), robot.n))      # the command written at tick j
    acting = np.vstack([np.zeros((command_delay, robot.n)), written[:len(t) - command_delay]])
    d_poly = [0.5, -0.8, 0.3]
    truth = [double_integrator(t, d_poly, acting[:, i]) for i in range(robot.n)]
    q = np.column_stack([c[0] for c in truth])
    v = np.column_stack([c[1] for c in truth])
    y = np.vstack([np.repeat(q[:1], delay, axis=0), q[:len(t) - delay]])   # y_k = q_{k - delay}
    errors = {}
    for told in (True, False):
        keys = {"order": 2, "bandwidth": 60.0}
        if told:
            keys.update(delay_ticks=delay, command_delay_ticks=command_delay)
        obs = GPIObserver(build(GPIParams, keys, "[observer]"), context(robot, T))
        Q, V, R = run(obs, y, written, t)
        late = t >= 2.0
        errors[told] = max(np.abs(Q - q)[late].max(), np.abs(V - v)[late].max() * T,
                           np.abs(R[late[1:]] - np.polyval(d_poly[::-1], t[1:][late[1:]])[:, None]).max() * T * T)
    assert errors[True] < 1e-8
    assert errors[False] > 1e4 * errors[True] and errors[False] > 1e-6
    if command_delay:
        # and the state the command written now meets when it acts, command_delay periods on
        keys = {"order": 2, "bandwidth": 60.0, "delay_ticks": delay, "command_delay_ticks": command_delay}
        obs = GPIObserver(build(GPIParams, keys, "[observer]"), context(robot, T))
        assert obs.lead_ticks == command_delay and obs.reset(t[0], y[0]).ahead is not None
        late = [k for k in range(1, len(t) - command_delay) if t[k] >= 2.0]
        ahead = {k: None for k in late}
        for k in range(1, len(t)):
            est = obs.update(t[k], y[k], written[k - 1])
            if k in ahead:
                ahead[k] = est.ahead
        assert max(max(np.abs(a.q - q[k + command_delay]).max(), np.abs(a.v - v[k + command_delay]).max() * T)
                   for k, a in ahead.items()) < 1e-8


def test_gpi_delay_keys_are_checked():
    with pytest.raises(ConfigError, match="delay_ticks: must be an integer from 0 to 100, got -1"):
        GPIObserver(build(GPIParams, {"delay_ticks": -1}, "[observer]"), context(Robot.from_urdf("urdf/planar_biped.urdf")))


def test_the_extended_state_does_not_wind_up_while_the_command_saturates():
    """The loop feeds the observer g(y) u with u the *applied* (saturated) command, so the
    extended state stays the disturbance the plant really had while the command is clipped
    (ADRC's anti-windup by construction). A paper-scenario run with a 400-N limit (clipped
    0.27 s): replaying its samples to a fresh observer with the applied command gives the
    loop's own rho-hat exactly; with the commanded one it winds up, its error against the
    measured disturbance (q'' - g u, disturbance.py) many times larger on the clipped ticks."""
    limit = 400.0
    loop_run = run_scenario(Scenario.load(None, {"actuation.limit": limit, "duration": 3.0}))
    log, exp = loop_run.log, loop_run.exp
    t, rho = lumped_disturbance(log, exp.context.input_gain)

    def replayed(column):
        obs = type(exp.observer)(exp.observer.params, exp.context)
        y = log["y"]
        obs.reset(log["t"][0], y[0])
        return np.array([obs.update(log["t"][k], y[k], exp.context.input_gain.at(y[k - 1])[0] @ log[column][k - 1]).rho
                         for k in range(1, len(y))])

    applied, commanded = replayed("u"), replayed("u_cmd")
    assert np.array_equal(applied, log["rho_hat"][1:])
    clipped = (np.abs(log["u"][:len(t)]) >= limit).any(axis=1) & (t > 0.5)
    assert clipped.sum() >= 20
    rms = lambda est: np.sqrt(np.mean((est[:len(t)][clipped] - rho[clipped]) ** 2))
    assert rms(commanded) > 5.0 * rms(applied)


def test_gpi_bandwidth_ramp_starts_slow_and_ends_at_the_full_gains():
    """ramp_s: the first ticks use the poles scaled by ramp_from^(1 - t/ramp_s) (gains
    l_i f^i), so an initial velocity error peaks less in rho-hat (the high-gain observer's
    peaking, Khalil & Praly 2014); from ramp_s on, the update is the plain one."""
    robot = Robot.from_urdf("urdf/planar_biped.urdf")
    T = 0.005
    t = np.arange(0.0, 1.0, T)
    q, v, _ = double_integrator(t, [0.0], np.zeros_like(t))
    y = np.column_stack([q + 0.5 * t] * robot.n)            # moving at 0.5 from the start, unknown to the observer
    plain = GPIObserver(build(GPIParams, {"order": 2, "bandwidth": 150.0}, "[observer]"), context(robot, T))
    ramped = GPIObserver(build(GPIParams, {"order": 2, "bandwidth": 150.0, "ramp_s": 0.1, "ramp_from": 0.2},
                               "[observer]"), context(robot, T))
    assert len(ramped._ramp) == 19
    f = 0.2 ** (1.0 - T / 0.1)
    expected = GPIObserver(build(GPIParams, {"order": 2, "bandwidth": 150.0 * f}, "[observer]"), context(robot, T))
    assert np.allclose(ramped._ramp[0], expected._M, rtol=1e-9, atol=1e-12)
    _, Vp, Rp = run(plain, y, np.zeros_like(y), t)
    _, Vr, Rr = run(ramped, y, np.zeros_like(y), t)
    assert np.abs(Rr[:, 0]).max() < 0.3 * np.abs(Rp[:, 0]).max()       # measured: 18.5 against 81.3
    assert np.allclose(Vr[t >= 0.6], 0.5, atol=1e-6) and np.allclose(Vp[t >= 0.6], 0.5, atol=1e-6)


def test_gpi_holds_the_extended_states_across_a_touchdown():
    """touchdown_hold_s: when a tip of the nominal model at the measured q comes down to
    touchdown_height, rho-hat keeps its value of that tick for the hold time, then follows
    the disturbance again; without it, rho-hat takes the impact's step at once."""
    robot = Robot.from_urdf("urdf/planar_biped.urdf")
    T = 0.005
    t = np.arange(0.0, 1.2, T)
    q0 = np.array([0.0, 1.37, 0.04, -0.11, -0.09, 0.17, 0.16])
    lowest = robot.tip_positions(q0)[:, 2].min()
    drop = np.where(t < 0.6, 0.02, -0.01)                    # the lower tip 2 cm up, then 1 cm into the floor
    step = np.where(t < 0.6, 0.0, 3.0)                       # and a disturbance step at the touchdown
    d_q = np.array([0.5 * step[k] * (t[k] - 0.6) ** 2 if t[k] >= 0.6 else 0.0 for k in range(len(t))])
    y = np.tile(q0, (len(t), 1))
    y[:, 0] += d_q
    y[:, 1] += drop - lowest
    gu = np.zeros_like(y)
    keys = {"order": 2, "bandwidth": 60.0}
    held = GPIObserver(build(GPIParams, {**keys, "touchdown_hold_s": 0.1}, "[observer]"), context(robot, T))
    free = GPIObserver(build(GPIParams, keys, "[observer]"), context(robot, T))
    _, _, Rh = run(held, y, gu, t)
    _, _, Rf = run(free, y, gu, t)
    k0 = int(round(0.6 / T))                                 # the touchdown tick (rows of R start at tick 1)
    window = slice(k0 - 1, k0 - 1 + 20)
    assert np.all(Rh[window, 0] == Rh[k0 - 1, 0])            # held for 0.1 s
    assert abs(Rf[k0 - 1 + 19, 0]) > 1.0                     # the free one follows the step meanwhile
    assert abs(Rh[-1, 0] - 3.0) < 0.05 and abs(Rf[-1, 0] - 3.0) < 0.05
