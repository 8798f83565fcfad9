"""The simulated plant: rigid-body terms against hand derivations, RK4, the paper's initial
state, the MuJoCo twin, and the sim transport's measurement path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_adrc.core.context import Context
from biped_adrc.core.transport import TransportError
from biped_adrc.model.contact import make_contact
from biped_adrc.model.input_gain import InputGain
from biped_adrc.model.plant import Plant, PlantDiverged, paper_initial_state
from biped_adrc.model.robot import Robot

G = 9.81
# The paper's link data (section 8): thigh and shank masses, lengths, COM at half length.
M1, M2, L1, L2 = 2.0, 1.0, 0.5, 0.5
R1, R2 = L1 / 2, L2 / 2
I1, I2 = M1 * L1 ** 2 / 12, M2 * L2 ** 2 / 12


@pytest.fixture(scope="module")
def biped() -> Robot:
    return Robot.from_urdf("planar_biped.urdf")


@pytest.fixture(scope="module")
def paper_state(biped):
    return paper_initial_state(biped)


def random_q(rng, robot: Robot) -> np.ndarray:
    q = rng.uniform(-1.0, 1.0, robot.n)
    if "y0" in robot.names:
        q[robot.names.index("y0")] = 1.3
    return q


# --- rigid-body terms ------------------------------------------------------------------
@pytest.mark.parametrize("spec", ["planar_biped.urdf", "example-robot-data:bolt"])
def test_mass_matrix_symmetric_positive_definite(spec):
    robot = Robot.from_urdf(spec, supported=spec.startswith("example"))
    rng = np.random.default_rng(3)
    for _ in range(20):
        M = robot.mass_matrix(random_q(rng, robot))
        assert np.allclose(M, M.T, atol=0.0)
        assert np.linalg.eigvalsh(M).min() > 1e-4


def _leg_terms(alpha0, beta, gamma, dbeta, dgamma):
    """Mass matrix and bias of one leg (thigh + shank) hanging from a fixed torso, derived
    by hand. Absolute angles from the downward vertical about +y: theta1 = alpha0 - beta
    (the hip axis is -y), theta2 = theta1 + gamma, so theta = T (beta, gamma) + const with
    T = [[-1, 0], [-1, 1]]; M = T^T M_abs T and bias = T^T (c_abs + G_abs)."""
    th1, th2 = alpha0 - beta, alpha0 - beta + gamma
    T = np.array([[-1.0, 0.0], [-1.0, 1.0]])
    w1, w2 = T @ np.array([dbeta, dgamma])
    cos12, sin12 = math.cos(th2 - th1), math.sin(th2 - th1)
    M_abs = np.array([[I1 + M1 * R1 ** 2 + M2 * L1 ** 2, M2 * L1 * R2 * cos12],
                      [M2 * L1 * R2 * cos12, I2 + M2 * R2 ** 2]])
    coriolis = M2 * L1 * R2 * sin12 * np.array([-w2 ** 2, w1 ** 2])
    gravity = G * np.array([(M1 * R1 + M2 * L1) * math.sin(th1), M2 * R2 * math.sin(th2)])
    return T.T @ M_abs @ T, T.T @ (coriolis + gravity)


def test_mass_matrix_and_bias_match_hand_derived_two_link_leg(biped, paper_state):
    q0, _ = paper_state
    alpha0 = q0[biped.names.index("alpha")]
    legs = Robot.from_urdf("planar_biped.urdf", supported=True, q_lock=q0)
    assert legs.names == ("beta_L", "beta_R", "gamma_L", "gamma_R")
    rng = np.random.default_rng(7)
    for _ in range(10):
        q, v = rng.uniform(-1.2, 1.2, 4), rng.uniform(-3.0, 3.0, 4)
        M, b = legs.mass_matrix(q), legs.bias(q, v)
        for hip, knee in ((0, 2), (1, 3)):
            M_leg, b_leg = _leg_terms(alpha0, q[hip], q[knee], v[hip], v[knee])
            idx = [hip, knee]
            np.testing.assert_allclose(M[np.ix_(idx, idx)], M_leg, rtol=0, atol=1e-9)
            np.testing.assert_allclose(b[idx], b_leg, rtol=0, atol=1e-9)
        assert M[0, 1] == M[0, 3] == M[2, 1] == M[2, 3] == 0.0     # a held torso decouples the legs
        gravity_only = legs.bias(q, np.zeros(4))
        np.testing.assert_allclose(gravity_only, legs.gravity_forces(q), atol=1e-12)
        np.testing.assert_allclose(gravity_only[[0, 2]], _leg_terms(alpha0, q[0], q[2], 0, 0)[1], atol=1e-9)


def test_state_derivative_is_aba_with_selected_inputs(biped, paper_state):
    q0, v0 = paper_state
    plant = Plant(biped, make_contact({"model": "none"}, biped), biped.joint_index)
    plant.reset(q0, v0)
    u = np.array([3.0, -2.0, 1.5, 0.5])          # beta_L, beta_R, gamma_L, gamma_R
    qd, a = plant.state_derivative(q0, v0, u)
    tau = np.zeros(7)
    tau[biped.joint_index] = u
    np.testing.assert_array_equal(qd, v0)
    expected = np.linalg.solve(biped.mass_matrix(q0), tau - biped.bias(q0, v0))
    np.testing.assert_allclose(a, expected, atol=1e-10)
    assert abs(a[biped.names.index("x0")]) > 1e-3     # the free torso reacts to the hip torques


# --- integration -----------------------------------------------------------------------
def _free_flight(robot, q0, v0, dt, duration):
    plant = Plant(robot, make_contact({"model": "none"}, robot), robot.joint_index)
    plant.reset(q0, v0)
    energies = [plant.energy()]
    u = np.zeros(len(robot.joint_index))
    for _ in range(int(round(duration / 0.005))):
        plant.step(u, 0.005, dt)
        energies.append(plant.energy())
    return plant, np.array(energies)


@pytest.mark.parametrize("supported", [False, True])
def test_energy_conserved_without_ground_and_input(biped, paper_state, supported):
    q0, v0 = paper_state
    v0 = v0 + np.array([0, 0, 0, 2.0, -3.0, 4.0, -2.0])       # swing the legs hard
    robot = Robot.from_urdf("planar_biped.urdf", supported=True, q_lock=q0) if supported else biped
    keep = [biped.names.index(c) for c in robot.names]
    q0, v0 = q0[keep], v0[keep]
    kinetic0 = robot.energy(q0, v0) - robot.energy(q0, 0 * v0)    # free of the potential's zero
    plant, E = _free_flight(robot, q0, v0, 0.001, 1.0)
    assert np.abs(E - E[0]).max() / kinetic0 < 1e-9      # measured 8e-12 (free) / 9e-12 (held)
    assert np.ptp(plant.q - q0) > 1.0                    # the run really moved
    _, E = _free_flight(robot, q0, v0, 0.005, 1.0)
    assert np.abs(E - E[0]).max() / kinetic0 < 1e-7      # the paper's 5 ms: measured 5e-9 / 9e-9


def test_rk4_is_fourth_order(biped, paper_state):
    q0, v0 = paper_state
    v0 = v0 + np.array([0, 0, 0, 2.0, -3.0, 4.0, -2.0])
    ref, _ = _free_flight(biped, q0, v0, 0.005 / 32, 0.2)
    errors = [np.abs(_free_flight(biped, q0, v0, dt, 0.2)[0].q - ref.q).max() for dt in (0.005, 0.0025)]
    assert 12.0 < errors[0] / errors[1] < 20.0           # 2^4 = 16 for a fourth-order method


def test_substeps_are_duration_over_rounded_ratio(biped, paper_state):
    q0, v0 = paper_state
    runs = []
    for dt in (0.0025, 0.0027, 0.0023):                   # round(0.005 / dt) = 2 for all three
        plant = Plant(biped, make_contact({}, biped), biped.joint_index)
        plant.reset(q0, v0)
        for _ in range(20):
            plant.step(np.zeros(4), 0.005, dt)
        runs.append(plant.q)
    assert abs(plant.t - 0.1) < 1e-12
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])


def test_too_stiff_ground_diverges_with_a_clear_error(biped, paper_state):
    q0, v0 = paper_state
    plant = Plant(biped, make_contact({"stiffness": 1e8, "damping": 0.0}, biped), biped.joint_index)
    plant.reset(q0, v0)
    assert plant.max_stable_step() < 0.0005
    with pytest.raises(PlantDiverged, match="physics_dt"):
        for _ in range(400):
            plant.step(np.zeros(4), 0.005, 0.005)


def test_supported_example_robot_data_robot_runs():
    bolt = Robot.from_urdf("example-robot-data:bolt", supported=True)
    assert bolt.n == 6 and bolt.tip_names == ("FL_FOOT", "FR_FOOT")
    q0 = np.zeros(6)
    q0[[1, 4]], q0[[2, 5]] = 0.3, -0.6
    feet = bolt.tip_positions(q0)[:, 2].min()
    plant = Plant(bolt, make_contact({"ground_height": float(feet) + 0.003}, bolt), bolt.joint_index)
    plant.reset(q0, np.zeros(6))
    assert plant.max_stable_step() < 0.001               # light feet: needs a finer physics step
    for _ in range(100):
        plant.step(-5.0 * (plant.q - q0) - 0.05 * plant.v, 0.005, 0.00025)
    assert plant.in_contact.all()
    assert np.all(plant.tip_forces[:, 2] > 0)


# --- the paper's initial state ---------------------------------------------------------
def test_paper_initial_state(biped, paper_state):
    q0, v0 = paper_state
    assert q0[biped.names.index("beta_R")] == pytest.approx(-0.0874, abs=5e-4)
    tips = biped.tip_positions(q0)
    assert abs(tips[1, 2]) < 1e-12                        # right tip on the ground
    assert 0.005 < tips[0, 2] < 0.007                     # left tip ~6 mm above
    np.testing.assert_array_equal(q0[[0, 1, 2, 3, 5, 6]], [0.0, 1.3749, 0.04, -0.11, 0.1696, 0.1616])
    np.testing.assert_array_equal(v0, [0.1, -0.05, -0.06, -0.6, 0.0, -0.06, 0.0])


# --- the MuJoCo twin -------------------------------------------------------------------
def test_mujoco_twin_has_the_same_rigid_body_dynamics(biped):
    import mujoco  # installed by tests/run.sh (the bench extra); a missing one is a failure

    from biped_adrc.model import mjcf as mujoco_twin

    model, data = mujoco_twin.load(biped, 0.005)
    assert [model.joint(i).name for i in range(model.njnt)] == [biped.model.names[j] for j in range(1, 8)]
    rng = np.random.default_rng(11)
    q, v = random_q(rng, biped), rng.normal(size=7)
    q[1] = 5.0                                            # far above the ground: no contact
    data.qpos[:], data.qvel[:] = biped.to_pin(q), biped.to_pin(v)
    mujoco.mj_forward(model, data)
    M = np.zeros((7, 7))
    mujoco.mj_fullM(model, data, M)
    perm = biped.from_pin(np.arange(7))                   # declared -> joint order
    np.testing.assert_allclose(M[np.ix_(perm, perm)], biped.mass_matrix(q), atol=1e-12)
    np.testing.assert_allclose(biped.from_pin(data.qfrc_bias), biped.bias(q, v), atol=1e-10)
    # one RK4 step of each, no input, no contact: the same numbers
    mujoco.mj_step(model, data)
    plant = Plant(biped, make_contact({"model": "none"}, biped), biped.joint_index)
    plant.reset(q, v)
    plant.step(np.zeros(4), 0.005, 0.005)
    np.testing.assert_allclose(biped.from_pin(data.qpos), plant.q, atol=1e-12)
    np.testing.assert_allclose(biped.from_pin(data.qvel), plant.v, atol=1e-10)


# --- the sim transport -----------------------------------------------------------------
def _sim(biped, paper_state, seed=0, contact=None, **params):
    from biped_adrc.core.params import build
    from biped_adrc.plugins.transports.sim import SimTransport

    q0, v0 = paper_state
    plant = Plant(biped, make_contact(contact or {}, biped), np.arange(7))
    plant.reset(q0, v0)
    ctx = Context(nominal=biped, actuated=np.arange(7), input_gain=InputGain(biped, np.arange(7)),
                  period=0.005, seed=seed)
    return SimTransport(build(SimTransport.Params, params, "[transport]"), ctx, plant=plant)


def _readings(transport, ticks=5):
    out = []
    with transport:
        for _ in range(ticks):
            out.append(transport.read())
            transport.write(np.zeros(7))
    return out


def test_sim_noise_is_seeded(biped, paper_state):
    a = _readings(_sim(biped, paper_state, seed=1, noise_std=1e-3))
    b = _readings(_sim(biped, paper_state, seed=1, noise_std=1e-3))
    c = _readings(_sim(biped, paper_state, seed=2, noise_std=1e-3))
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.q, y.q)
    assert not np.array_equal(a[0].q, c[0].q)
    noise = np.array([m.q - m.true_q for m in a])
    assert 2e-4 < noise.std() < 5e-3                      # about noise_std, not zero
    assert all(m.t == pytest.approx(k * 0.005) for k, m in enumerate(a))


def test_sim_without_noise_measures_the_true_state(biped, paper_state):
    for m in _readings(_sim(biped, paper_state)):
        np.testing.assert_array_equal(m.q, m.true_q)
        assert m.true_v.shape == (7,) and m.tip_forces.shape == (2, 3)


def test_sim_quantisation_rounds(biped, paper_state):
    step = 0.01
    for m in _readings(_sim(biped, paper_state, quantization=step)):
        np.testing.assert_allclose(m.q / step, np.round(m.true_q / step), atol=1e-9)
        assert np.abs(m.q - m.true_q).max() <= step / 2 + 1e-12
        assert np.any(m.q != m.true_q)


def test_sim_lifecycle(biped, paper_state):
    transport = _sim(biped, paper_state)
    with pytest.raises(RuntimeError, match="active"):
        transport.read()
    transport.configure()
    with pytest.raises(RuntimeError, match="active"):
        transport.write(np.zeros(7))
    transport.activate()
    transport.read()
    transport.write(np.zeros(7))
    assert transport.counters.frames_sent == 1 and transport.counters.frames_received == 1
    transport.close()
    with pytest.raises(RuntimeError):
        transport.read()


def test_sim_physics_dt(biped, paper_state):
    transport = _sim(biped, paper_state)
    assert transport.physics_dt == 0.005                  # none: one RK4 step per period
    assert _sim(biped, paper_state, physics_dt=0.001).physics_dt == 0.001
    with pytest.raises(TransportError, match="longer than the control period"):
        _sim(biped, paper_state, physics_dt=0.01).configure()
    with pytest.raises(TransportError, match="stable RK4 step"):
        _sim(biped, paper_state, contact={"stiffness": 1e6}).configure()
    _sim(biped, paper_state, contact={"stiffness": 1e6}, physics_dt=0.001).configure()


@pytest.mark.parametrize("contact", [{"model": "compliant", "step": "python"}, {"model": "compliant", "step": "native"},
                                     {"model": "rigid"}, {"model": "none"}])
def test_the_tips_positions_are_the_plants_forward_kinematics(biped, paper_state, contact):
    """What a run logs of its tips (the truth its slip and footprints are of) is the plant's own
    forward kinematics at the end of each step, bit for bit, on every ground."""
    q0, v0 = paper_state
    plant = Plant(biped, make_contact(contact, biped), np.arange(biped.n))
    plant.reset(q0, v0)
    assert np.array_equal(plant.tip_positions, biped.tip_positions(plant.q))
    rng = np.random.default_rng(3)
    for _ in range(40):
        plant.step(rng.normal(0.0, 20.0, biped.n), 0.005, 0.0025)
        assert np.array_equal(plant.tip_positions, biped.tip_positions(plant.q))
