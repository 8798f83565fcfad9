"""Riccati (Theorem 1) and invariant-ellipsoid (Lemma 3) certificates of the error system (25)."""

import numpy as np
import pytest
import scipy.linalg

from biped_adrc.core.errors import DesignError
from biped_adrc.plugins.tuning._error_system import error_systems, state_major
from biped_adrc.plugins.tuning.ellipsoid import (EllipsoidParams, coupled_invariant_ellipsoid, disturbance_bound,
                                                 invariant_ellipsoid, synthesized_gains)
from biped_adrc.plugins.tuning.ellipsoid import certify as ellipsoid_certify
from biped_adrc.plugins.tuning.riccati import RiccatiParams, ackermann_gains, certify, solve_riccati

GAINS = ackermann_gains(2, 40.0, 20.0, 7)


def test_riccati_solution_solves_eq18_and_is_positive_definite():
    for form in ("decoupled", "coupled"):
        cert = certify(*GAINS, RiccatiParams(form=form, lambda_scale=1.0))
        for c in cert["systems"]:
            P, R, Q = (np.array(c[k]) for k in ("P", "R", "Q"))
            Pi = error_systems(*GAINS, form)[0].Pi
            res = P @ Pi + Pi.T @ P + P @ R @ P + Q
            terms = np.linalg.norm(Q) + 2 * np.linalg.norm(P @ Pi) + np.linalg.norm(P @ R @ P)
            assert np.linalg.norm(res) < 1e-6 * terms          # relative residual of eq. (18)
            assert np.allclose(P, P.T)
            assert np.linalg.eigvalsh(P)[0] > 0
            assert c["alpha_Q"] > 0 and c["beta"] > 0


def test_coupled_riccati_is_the_decoupled_one_restacked():
    dec = certify(*GAINS, RiccatiParams(lambda_scale=1.0))["systems"]
    cou = np.array(certify(*GAINS, RiccatiParams(form="coupled", lambda_scale=1.0))["systems"][0]["P"])
    blocks = scipy.linalg.block_diag(*[np.array(c["P"]) for c in dec])
    perm = state_major(7, 2)
    assert np.allclose(cou, blocks[perm][:, perm], rtol=1e-6, atol=1e-6 * np.abs(cou).max())


def test_coordinates_with_the_same_gains_share_one_certificate_of_the_same_figures():
    """The decoupled search solved once for coordinates with the same error system gives each
    the certificate it gets alone; other gains get their own."""
    H, L, K = (g[:3].copy() for g in GAINS)
    K[2] = [100.0, 20.0]
    names = ["x0", "y0", "alpha"]
    together = certify(H, L, K, RiccatiParams(), names)["systems"]
    for i, cert in enumerate(together):
        alone = certify(H[i:i + 1], L[i:i + 1], K[i:i + 1], RiccatiParams(), [names[i]])["systems"][0]
        assert cert == alone
    assert together[0]["P"] == together[1]["P"] != together[2]["P"]


def test_non_hurwitz_error_system_is_a_design_error_with_eigenvalues():
    H, L, K = (g.copy() for g in GAINS)
    K[3] = [-4.0, 1.0]                         # sigma'' = 4 sigma - sigma': unstable
    with pytest.raises(DesignError, match=r"not Hurwitz: eigenvalues.*j"):
        certify(H, L, K, RiccatiParams(lambda_scale=1.0))


def test_riccati_without_solution_says_hamiltonian_on_the_axis():
    s = error_systems(*GAINS)[0]
    with pytest.raises(DesignError, match="imaginary axis"):
        solve_riccati(s.Pi, 1e3 * s.D @ s.D.T, np.eye(s.N))


def _simulate(system, V, w_of, z0, T=1.5, dt=1e-4):
    """Exact ZOH discretisation of z' = Pi z + D w, w held over each step; V(z) along it."""
    N, m = system.D.shape
    M = np.zeros((N + m, N + m))
    M[:N, :N], M[:N, N:] = system.Pi, system.D
    E = scipy.linalg.expm(M * dt)
    Phi, Gam = E[:N, :N], E[:N, N:]
    z, out = z0.copy(), []
    for k in range(int(T / dt)):
        out.append(V(z))
        z = Phi @ z + Gam @ w_of(k, z)
    return np.arange(len(out)) * dt, np.array(out)


def _disturbances(system, P, c0, seed):
    """Worst case (pushes V up at every instant) and random piecewise-constant, |w| <= sqrt(c0)."""
    rng = np.random.default_rng(seed)
    levels = rng.uniform(-1.0, 1.0, 2000)
    hold = int(rng.integers(20, 400))
    worst = lambda k, z: np.sqrt(c0) * np.sign(system.D.T @ P @ z + 1e-300)
    random = lambda k, z: np.sqrt(c0) * np.array([levels[(k // hold) % len(levels)]])
    return worst, random


def _boundary_point(P, rng, level):
    z = rng.normal(size=P.shape[0])
    return z * np.sqrt(level / (z @ P @ z))


@pytest.mark.parametrize("which", ["ellipsoid", "riccati"])
def test_certified_ellipsoid_is_invariant_and_attracting(which):
    system = error_systems(*GAINS)[3]
    c0 = 1.0
    if which == "ellipsoid":
        cert = invariant_ellipsoid(system, c0, 0.0)
        P, rate = np.array(cert["P"]), cert["alpha"]
    else:
        cert = certify(*[g[3:4] for g in GAINS], RiccatiParams(f0=c0, x_star_max=0.0, lambda_scale=1.0))["systems"][0]
        P, rate = np.array(cert["P_alpha"]), cert["alpha_Q"]
    V = lambda z: z @ P @ z
    peak = 0.0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        for w in _disturbances(system, P, c0, seed):
            _, v_in = _simulate(system, V, w, _boundary_point(P, rng, 0.99), T=0.6)
            assert v_in.max() <= 1.0 + 1e-9
            peak = max(peak, v_in.max())
            t, v_out = _simulate(system, V, w, _boundary_point(P, rng, 50.0), T=0.6)
            assert np.all(v_out - 1.0 <= (50.0 - 1.0) * np.exp(-rate * t) + 1e-9)
    assert peak > 0.9            # the worst case reaches the boundary: the test can fail


def test_ellipsoid_with_state_dependent_bound_stays_invariant():
    system = error_systems(*GAINS)[0]
    c0, c1 = disturbance_bound(1.0, 25.0, 0.0, 1.0)
    cert = invariant_ellipsoid(system, c0, c1)
    P = np.array(cert["P"])
    free = invariant_ellipsoid(system, c0, 0.0)
    assert cert["tracking_bound"] > free["tracking_bound"]        # the f1 term costs
    E = system.E
    amp = lambda z: 0.999 * np.sqrt(c0 + c1 * np.sum((E @ z) ** 2))
    worst = lambda k, z: amp(z) * np.sign(system.D.T @ P @ z + 1e-300)
    rng = np.random.default_rng(7)
    for _ in range(4):
        _, v = _simulate(system, lambda z: z @ P @ z, worst, _boundary_point(P, rng, 0.99), T=0.5)
        assert v.max() <= 1.0 + 1e-9


def test_ellipsoid_is_tighter_than_theorem1_and_reports_semi_axes():
    system = error_systems(*GAINS)[0]
    ell = invariant_ellipsoid(system, 1.0, 0.0)
    ric = certify(*[g[:1] for g in GAINS], RiccatiParams(lambda_scale=0.0))
    assert ell["status"] == "optimal" and 0 < ell["alpha"] < ell["alpha_range"][1]
    assert len(ell["tracking_semi_axes"]) == 2
    assert ell["tracking_bound"] == pytest.approx(max(ell["tracking_semi_axes"]))
    assert ell["tracking_bound"] < ric["tracking_bound"]


def test_ellipsoid_params_validate():
    with pytest.raises(ValueError, match="form"):
        EllipsoidParams(form="both").validate()


@pytest.mark.parametrize("c1", [0.0, 2.0])
def test_coupled_ellipsoid_by_blocks_is_the_dense_sdp(c1):
    """The block-structured coupled solve (n SDPs sharing alpha) reaches the optimum of the
    one dense SDP of size 4n + n(p+1), here for two coordinates with different gains."""
    H, L, K = ackermann_gains(1, 40.0, 20.0, 2)
    H2, L2, K2 = ackermann_gains(1, 25.0, 10.0, 1)
    H[1], L[1], K[1] = H2[0], L2[0], K2[0]
    blocks, coupled = error_systems(H, L, K, "decoupled"), error_systems(H, L, K, "coupled")[0]
    dense = invariant_ellipsoid(coupled, 1.0, c1)
    split = coupled_invariant_ellipsoid(blocks, coupled, 1.0, c1)
    assert split["objective"] == pytest.approx(dense["objective"], rel=1e-5)
    assert split["tracking_bound"] == pytest.approx(dense["tracking_bound"], rel=1e-5)
    X = np.array(split["X"])
    assert np.allclose(X, X.T) and np.linalg.eigvalsh(X)[0] > 0
    # the assembled X satisfies the dense LMI at its alpha (Lemma 3, c1 = 0 form checked)
    if c1 == 0.0:
        a, Pi, D = split["alpha"], coupled.Pi, coupled.D
        lmi = np.block([[Pi @ X + X @ Pi.T + a * X, D], [D.T, -a * np.eye(D.shape[1])]])
        assert np.linalg.eigvalsh(lmi)[-1] <= 1e-7 * np.abs(lmi).max()


def test_synthesised_controller_gain_certifies_a_smaller_bound_than_ackermann():
    H, L, K = ackermann_gains(2, 150.0, 20.0, 1)
    params = EllipsoidParams(observer_bandwidth=150.0, synthesize=True)
    K_new, info = synthesized_gains(H, L, K, params)
    lmi = info[0]["lmi"]
    assert max(abs(p) for p in lmi["controller_poles"]) <= 150.0 * (1 + 1e-6)   # the LMI's disk
    assert all(complex(p).real < 0 for p in lmi["controller_poles"])
    default = ellipsoid_certify(H, L, K, EllipsoidParams(observer_bandwidth=150.0))["tracking_bound"]
    tuned = ellipsoid_certify(H, L, K_new, EllipsoidParams(observer_bandwidth=150.0))["tracking_bound"]
    assert tuned == pytest.approx(info[0]["refined"]["tracking_bound"], rel=1e-3)
    assert tuned < 0.95 * default
    assert K_new[0, 0] <= 150.0 ** 2 * (1 + 1e-9) and K_new[0, 1] <= 300.0 * (1 + 1e-9)
