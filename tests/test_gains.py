import numpy as np
import pytest
from scipy.signal import place_poles

from biped_adrc.core.errors import DesignError
from biped_adrc.core.gains import ackermann, chain, check_hurwitz, controller_gains, observer_ackermann, observer_gains


@pytest.mark.parametrize("poles", [[-3.0, -5.0], [-2.0, -4.0, -6.0], [-1 + 2j, -1 - 2j, -7.0, -8.0]])
def test_ackermann_places_requested_eigenvalues_like_scipy(poles):
    A, b, _ = chain(len(poles))
    k = ackermann(A, b, poles)
    got = np.sort_complex(np.linalg.eigvals(A - np.outer(b, k)))
    assert np.allclose(got, np.sort_complex(np.asarray(poles, complex)), atol=1e-8)
    ref = place_poles(A, b.reshape(-1, 1), poles).gain_matrix.ravel()
    assert np.allclose(k, ref, rtol=1e-8, atol=1e-8)


def test_ackermann_on_a_non_chain_pair_matches_scipy():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4))
    b = rng.normal(size=4)
    poles = [-1.0, -2.0, -3.0, -4.0]
    k = ackermann(A, b, poles)
    assert np.allclose(k, place_poles(A, b.reshape(-1, 1), poles).gain_matrix.ravel(), rtol=1e-6)


def test_controller_gains_are_kp_kd():
    kp, kd = controller_gains([-20.0, -20.0])
    assert (kp, kd) == pytest.approx((400.0, 40.0))


def test_observer_gains_place_dual_poles():
    poles = [-10.0, -20.0, -30.0, -40.0, -50.0]
    l = observer_gains(poles)
    A, _, c = chain(5)
    got = np.sort(np.linalg.eigvals(A - np.outer(l, c)).real)
    assert np.allclose(got, sorted(poles), atol=1e-6)


def test_uncontrollable_pair_is_a_design_error():
    with pytest.raises(DesignError, match="not controllable"):
        ackermann(np.eye(2), np.array([1.0, 1.0]), [-1.0, -2.0])


def test_unobservable_pair_is_a_design_error():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    with pytest.raises(DesignError, match="not observable"):
        observer_ackermann(A, np.array([0.0, 1.0]), [-1.0, -2.0])     # velocity only: q unseen
    l = observer_ackermann(A, np.array([1.0, 0.0]), [-1.0, -2.0])
    assert np.allclose(np.sort(np.linalg.eigvals(A - np.outer(l, [1.0, 0.0])).real), [-2.0, -1.0])


def test_check_hurwitz_names_the_eigenvalues():
    with pytest.raises(DesignError, match=r"not Hurwitz.*0\.5"):
        check_hurwitz(np.diag([-1.0, 0.5]), "test matrix")


# --- the gains a plugin declares (API 1.3) ----------------------------------------------------

def test_the_built_in_plugins_declare_their_gains_as_designed():
    from biped_adrc.core.gains import common_bandwidth, declared_gains
    from biped_adrc.run.scenario import Scenario, build

    exp = build(Scenario.load(None))
    obs, ctl = declared_gains(exp.observer), declared_gains(exp.controller)
    G = exp.observer.gains_per_coordinate
    assert np.array_equal(obs["H"], G[:, :2]) and np.array_equal(obs["L"], G[:, 2:])
    assert common_bandwidth(obs["poles"]) == 150.0 and common_bandwidth(ctl["poles"]) == 20.0
    assert np.array_equal(ctl["K"], np.tile([400.0, 40.0], (7, 1)))
    # gains_table is the way back: the tables that run with those gains.
    assert type(exp.observer).gains_table(obs) == {"order": 2, "gains": G.tolist()}
    assert type(exp.controller).gains_table(ctl) == {"gains": [400.0, 40.0]}


def test_poles_of_different_magnitudes_have_no_common_bandwidth():
    from biped_adrc.core.gains import common_bandwidth

    assert common_bandwidth([[-40.0, -40.0], [-40.0, -40.0]]) == 40.0
    assert common_bandwidth([[-40.0, -41.0]]) is None and common_bandwidth([-3 + 1j, -3 - 1j]) is None
    assert common_bandwidth(None) is None and common_bandwidth([]) is None


def test_a_plugin_of_api_1_2_keeps_its_gains_attribute_and_is_logged_by_it():
    """An observer written before gains() existed, holding an array named ``gains``, still
    runs; its log records the gain attributes it holds, as before."""
    from biped_adrc.core.gains import declared_gains
    from biped_adrc.core.logs.meta import plugin_gains

    class Old:
        params = None
        gains = np.array([1.0, 2.0])
        kp = np.array([3.0])

    assert declared_gains(Old()) == {}
    assert plugin_gains(Old())["kp"] == [3.0] and "gains" not in plugin_gains(Old())


def test_gains_for_a_plugin_that_takes_none_is_one_line(cli, tmp_path):
    res = cli("tune", "--set", "controller.name=pid", "--gains-out", tmp_path / "g.toml", "--quiet")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.count("\n") == 1 and "controller 'pid'" in res.stderr and "takes no designed gains" in res.stderr
    assert not (tmp_path / "g.toml").exists()


def test_a_certificate_needs_declared_observer_and_controller_gains():
    from biped_adrc.analysis.certificate_check import run_gains
    from biped_adrc.core.errors import ConfigError
    from biped_adrc.run.scenario import Scenario, build

    H, L, K = run_gains(build(Scenario.load(None)))
    assert H.shape == (7, 2) and L.shape == (7, 3) and K.shape == (7, 2)
    with pytest.raises(ConfigError, match="declares the gains H and L"):
        run_gains(build(Scenario.load(None, {"observer.name": "st"})))
