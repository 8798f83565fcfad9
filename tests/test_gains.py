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
