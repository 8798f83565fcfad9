"""Ground contact models: the [contact] table, the compliant ground's statics, lift-off,
friction cone and RK4 stability, the rigid ground's stance, impact and release."""

from __future__ import annotations

import os

import numpy as np
import pytest

from biped_adrc.core.errors import ConfigError
from biped_adrc.model.contact import CompliantContact, RigidContact, make_contact
from biped_adrc.model.contact.compliant import rk4_stable_step
from biped_adrc.model.contact.compliant_native import NativeToolchainMissing
from biped_adrc.model.fall import FallWatch
from biped_adrc.model.plant import Plant, paper_initial_state
from biped_adrc.model.robot import Robot

PERIOD = 0.005
KP, KD = 300.0, 5.0          # a joint PD that holds a posture at the 5-ms period


@pytest.fixture(scope="module")
def biped() -> Robot:
    return Robot.from_urdf("planar_biped.urdf")


def _hold(plant: Plant, q_ref: np.ndarray, extra=None):
    """u of a joint PD holding q_ref's actuated coordinates (plus an extra torque)."""
    a = plant.actuated
    u = -KP * (plant.q[a] - q_ref[a]) - KD * plant.v[a]
    return u if extra is None else u + extra


def _drop(biped, model: str, seconds: float = 2.0, **params):
    """The free biped dropped from 2 cm on straight legs spread +-0.3 rad, joints held."""
    q0 = np.array([0.0, 0.0, 0.0, 0.3, -0.3, 0.0, 0.0])
    q0[1] = 0.02 - biped.tip_positions(q0)[0, 2]
    plant = Plant(biped, make_contact({"model": model, **params}, biped), biped.joint_index)
    plant.reset(q0, np.zeros(7))
    history = []
    for _ in range(int(round(seconds / PERIOD))):
        plant.step(_hold(plant, q0), PERIOD, PERIOD)
        history.append((plant.q, plant.v, plant.tip_forces, plant.in_contact))
    return plant, history


def _pressed_legs(model: str, **params):
    """The torso held so that both tips start 2 mm in the ground, knees bent 0.3 rad."""
    full = Robot.from_urdf("planar_biped.urdf")
    q_full = np.array([0.0, 0.0, 0.0, 0.35, -0.05, 0.3, 0.3])
    q_full[1] = -full.tip_positions(q_full)[0, 2] - 0.002
    legs = Robot.from_urdf("planar_biped.urdf", supported=True, q_lock=q_full)
    plant = Plant(legs, make_contact({"model": model, **params}, legs), np.arange(4))
    plant.reset(q_full[3:], np.zeros(4))
    return legs, plant, q_full[3:]


def _cone_excess(forces: np.ndarray, mu: float) -> float:
    return float((np.hypot(forces[:, 0], forces[:, 1]) - mu * forces[:, 2]).max())


# --- the [contact] table -----------------------------------------------------------------
def test_make_contact_defaults_and_models(biped):
    assert isinstance(make_contact({}, biped), CompliantContact)
    assert isinstance(make_contact({"model": "rigid", "friction": 0.5}, biped), RigidContact)
    assert make_contact({"model": "none"}, biped).name == "none"
    c = make_contact({"stiffness": 2e4, "ground_height": 0.1}, biped)
    assert c.params.stiffness == 2e4 and c.params.ground_height == 0.1 and c.params.damping == 150.0


@pytest.mark.parametrize("table, words", [
    ({"model": "soft"}, ["[contact]", "'soft'", "compliant", "rigid", "none"]),
    ({"stifness": 1e4}, ["[contact]", "stifness", "stiffness"]),
    ({"model": "rigid", "stiffness": 1e4}, ["[contact]", "stiffness", "baumgarte_kp"]),
    ({"stiffness": -1.0}, ["[contact]", "stiffness"]),
    ({"friction": "high"}, ["[contact]", "friction", "number"]),
    ({"model": "rigid", "restitution": 1.5}, ["[contact]", "restitution"]),
    ({"name": "compliant"}, ["[contact]", "'name'", "allowed: model"]),
    ({"step": "fast"}, ["[contact] step:", "'fast'", "'python'", "'native'"]),
])
def test_make_contact_errors_name_the_table_and_key(biped, table, words):
    with pytest.raises(ConfigError) as err:
        make_contact(table, biped)
    assert all(w in str(err.value) for w in words), str(err.value)


def test_a_tip_deep_in_the_ground_is_refused(biped):
    q0, v0 = paper_initial_state(biped)
    plant = Plant(biped, make_contact({"ground_height": 0.015}, biped), biped.joint_index)
    with pytest.raises(ConfigError, match=r"\[contact\].*tip_R.*below the ground"):
        plant.reset(q0, v0)


# --- compliant ---------------------------------------------------------------------------
def test_compliant_drop_rests_at_the_static_penetration(biped):
    plant, history = _drop(biped, "compliant")
    weight = biped.total_mass() * 9.81
    k = plant.contact.params.stiffness
    depth = -biped.tip_positions(plant.q)[:, 2]
    F = plant.tip_forces
    assert plant.in_contact.all()
    assert np.abs(plant.v).max() < 1e-6                           # at rest
    assert F[:, 2].sum() == pytest.approx(weight, rel=1e-6)
    assert depth.sum() == pytest.approx(weight / k, rel=1e-3)     # 2.16 mm in all
    np.testing.assert_allclose(depth, F[:, 2] / k, rtol=1e-6)     # each tip: F_n = k_n depth
    assert max(_cone_excess(f, 0.8) for _, _, f, _ in history) <= 1e-9
    assert not history[0][3].any() and history[-1][3].all()       # fell, then landed


def test_compliant_runs_are_deterministic(biped):
    _, a = _drop(biped, "compliant", 0.5)
    _, b = _drop(biped, "compliant", 0.5)
    for x, y in zip(a, b):
        for u, w in zip(x, y):
            np.testing.assert_array_equal(u, w)


def test_compliant_lifted_tip_has_zero_force():
    legs, plant, q0 = _pressed_legs("compliant")
    assert plant.in_contact.all() and np.all(plant.tip_forces[:, 2] > 90)   # ~ k * 2 mm each
    for _ in range(40):
        plant.step(_hold(plant, q0), PERIOD, PERIOD)
    for _ in range(30):
        plant.step(_hold(plant, q0, np.array([20.0, 0, 0, 0])), PERIOD, PERIOD)   # left hip flexion
        if legs.tip_positions(plant.q)[0, 2] > 0.0:
            assert not plant.in_contact[0]
            np.testing.assert_array_equal(plant.tip_forces[0], 0.0)
    assert legs.tip_positions(plant.q)[0, 2] > 0.01                  # the left tip is up
    assert plant.contact.anchors[0] is None and plant.contact.anchors[1] is not None
    assert plant.in_contact[1] and plant.tip_forces[1, 2] > 0


def test_compliant_friction_cone_holds_while_the_tip_slides():
    legs, plant, q0 = _pressed_legs("compliant")
    for _ in range(40):
        plant.step(_hold(plant, q0), PERIOD, PERIOD)
    anchor0 = plant.contact.anchors[0]
    kt, mu = plant.contact.params.stiffness, plant.contact.params.friction
    ratios = []
    for k in range(52):
        # the left leg pushes its tip down (60 N) and back with a force ramped to 80 N
        _, _, J = legs.tip_kinematics(plant.q, plant.v)
        u = _hold(plant, q0)
        u[[0, 2]] = J[0].T[[0, 2]] @ np.array([-min(1.0, k / 40) * 80.0, 0.0, -60.0]) - 2.0 * plant.v[[0, 2]]
        plant.step(u, PERIOD, PERIOD)
        F, anchor = plant.tip_forces, plant.contact.anchors[0]
        tip = legs.tip_positions(plant.q)[0]
        assert plant.in_contact[0] and anchor is not None                   # sliding, not hopping
        assert _cone_excess(F, mu) <= 1e-9
        assert kt * np.hypot(tip[0] - anchor[0], tip[1] - anchor[1]) <= mu * F[0, 2] + 1e-6   # spring on the cone
        ratios.append(np.hypot(F[0, 0], F[0, 1]) / (mu * F[0, 2]))
    assert max(ratios) > 0.999                                          # it did reach the cone ...
    assert anchor0[0] - plant.contact.anchors[0][0] > 0.01              # ... and the anchor slid back


def test_compliant_defaults_are_rk4_stable_at_the_paper_step(biped):
    contact = make_contact({}, biped)
    rng = np.random.default_rng(5)
    limits = []
    for _ in range(100):
        q = np.array([0, 1.3, *rng.uniform(-0.3, 0.3, 3), *rng.uniform(0.0, 1.5, 2)])
        limits.append(contact.max_stable_step(biped.to_pin(q)))
    assert min(limits) > 1.2 * PERIOD                                 # 6.5 ms: a 30 % margin


@pytest.mark.parametrize("k, c", [(5e4, 150.0), (5e4, 0.0), (2e5, 600.0)])
def test_rk4_stability_limit_matches_a_simulated_tip(k, c):
    mass = 0.3                                   # the biped's lightest tip mode, kg
    limit = rk4_stable_step(1.0 / mass, k, c)

    def peak(dt: float) -> float:
        x = np.array([1e-3, 0.0])
        f = lambda s: np.array([s[1], -(k * s[0] + c * s[1]) / mass])
        for _ in range(3000):
            k1 = f(x)
            k2 = f(x + dt / 2 * k1)
            k3 = f(x + dt / 2 * k2)
            k4 = f(x + dt * k3)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return abs(x[0])
    assert peak(0.97 * limit) < 1e-3
    assert peak(1.03 * limit) > 1e-3


# --- rigid -------------------------------------------------------------------------------
def test_rigid_stance_tips_stay_on_the_ground(biped):
    plant, history = _drop(biped, "rigid", 1.0)
    landed = next(i for i, h in enumerate(history) if h[3].all())
    tips = np.array([biped.tip_positions(q) for q, *_ in history[landed:]])
    assert all(h[3].all() for h in history[landed:])                 # no bounce, no release
    # touchdown is found at a step boundary: the tips land up to |v_z| dt deep (0.63 m/s here)
    assert 0 < -tips[0, :, 2].min() < 0.63 * PERIOD
    settled = tips[20:]                                              # 0.1 s = 5 Baumgarte time constants
    assert np.abs(settled[:, :, 2]).max() < 1e-4                     # penetration
    assert np.abs(tips[:, :, 0] - tips[0, :, 0]).max() < 1e-4        # tangential drift from touchdown
    weight = biped.total_mass() * 9.81
    assert history[-1][2][:, 2].sum() == pytest.approx(weight, rel=1e-6)
    assert max(_cone_excess(f, 0.8) for _, _, f, _ in history) <= 1e-9


def test_rigid_touchdown_impact_removes_the_tip_velocity(biped):
    q0, v0 = paper_initial_state(biped)       # right tip on the ground, moving down
    contact = make_contact({"model": "rigid"}, biped)
    q, v = biped.to_pin(q0).copy(), biped.to_pin(v0).copy()
    contact.reset(q, v)
    _, before, _ = contact.tip_state(q, v)
    assert before[1, 2] < -0.01 and not contact.in_contact.any()
    after = contact.begin_step(q, v, np.zeros(7), PERIOD)
    _, vel, _ = contact.tip_state(q, after)
    assert contact.impacts == 1 and contact.stance == [1]
    assert np.abs(vel[1]).max() < 1e-8                                # plastic: normal and tangential
    assert abs(vel[0, 2] - before[0, 2]) > 1e-3                       # the rest of the robot reacts
    assert contact.last_impulse[1, 2] > 0                             # the ground pushed
    assert biped.energy(q0, biped.from_pin(after)) < biped.energy(q0, v0)


def test_rigid_restitution_bounces(biped):
    q0, v0 = paper_initial_state(biped)
    for r, bounced in ((0.0, False), (0.5, True)):
        contact = make_contact({"model": "rigid", "restitution": r}, biped)
        q, v = biped.to_pin(q0).copy(), biped.to_pin(v0).copy()
        contact.reset(q, v)
        _, before, _ = contact.tip_state(q, v)
        _, after, _ = contact.tip_state(q, contact.begin_step(q, v, np.zeros(7), PERIOD))
        assert contact.impacts == 1
        assert (contact.stance == []) is bounced
        expected = -r * before[1, 2]
        assert after[1, 2] == pytest.approx(expected, abs=1e-8)     # v_n+ = -r v_n-


def test_rigid_releases_a_tip_the_ground_would_pull():
    legs, plant, q0 = _pressed_legs("rigid")
    for _ in range(40):
        plant.step(_hold(plant, q0), PERIOD, PERIOD)
    assert plant.in_contact.all()
    assert np.abs(legs.tip_positions(plant.q)[:, 2]).max() < 1e-4     # Baumgarte lifted them out
    for _ in range(30):
        plant.step(_hold(plant, q0, np.array([20.0, 0, 0, 0])), PERIOD, PERIOD)
    assert not plant.in_contact[0] and plant.in_contact[1]
    np.testing.assert_array_equal(plant.tip_forces[0], 0.0)
    assert legs.tip_positions(plant.q)[0, 2] > 0.01


# --- none ---------------------------------------------------------------------------------
def test_no_ground_never_pushes(biped):
    q0, v0 = paper_initial_state(biped)
    plant = Plant(biped, make_contact({"model": "none"}, biped), biped.joint_index)
    plant.reset(q0, v0)
    for _ in range(40):
        plant.step(np.zeros(4), PERIOD, PERIOD)
        assert not plant.in_contact.any() and not plant.tip_forces.any()
    assert biped.tip_positions(plant.q)[:, 2].max() < -0.05           # fell through



# --- the compiled step ([contact] step = "native") ----------------------------------------------
IN_CI = os.environ.get("CI", "").lower() == "true"


@pytest.fixture(scope="module")
def native(biped):
    """Skips locally without g++ and Eigen's headers; in CI (CI=true) that is a failure."""
    try:
        make_contact({"step": "native"}, biped)
    except NativeToolchainMissing as exc:
        if IN_CI:
            pytest.fail(f"CI must build the native contact step: {exc}")
        pytest.skip(str(exc))


@pytest.mark.parametrize("substeps", [1, 5])
def test_the_native_step_is_the_python_step(biped, native, substeps):
    """From the same state, a native step gives the Python step's state, tip forces and anchors
    (each ground keeps its own events), through touchdowns, lift-offs and slips: the biped
    dropped with its legs kicked, joints held."""
    q0, _ = paper_initial_state(biped)
    v0 = np.array([0.3, 0.3, 0.0, 2.0, -1.5, 1.0, -2.0])
    plants = [Plant(biped, make_contact({"step": step}, biped), biped.joint_index, watch_fall=False)
              for step in ("python", "native")]
    for plant in plants:
        plant.reset(q0, v0)
    py, nat = plants
    worst, events, before = 0.0, 0, None
    for _ in range(400):
        nat._B[:2] = py._B[:2]
        u = _hold(py, q0)
        for plant in plants:
            plant.step(u, PERIOD, PERIOD / substeps)
        worst = max(worst, np.abs(nat.q - py.q).max(), np.abs(nat.v - py.v).max() / 100.0)
        assert np.allclose(nat.tip_forces, py.tip_forces, rtol=1e-9, atol=1e-7)
        anchors = nat.contact.anchors
        assert [a is None for a in anchors] == [a is None for a in py.contact.anchors]
        assert all(a is None or np.allclose(a, b, atol=1e-9) for a, b in zip(anchors, py.contact.anchors))
        events += before is not None and bool((py.in_contact != before).any())
        before = py.in_contact
    assert worst < 1e-10
    assert events >= 4                        # the run did touch down and lift off


def test_the_native_step_places_the_fall_watch_points_as_pinocchio_does(biped, native):
    """The heights a fall check reads from the compiled step's last placements are FallWatch's
    own (Pinocchio's frame kinematics), bit for bit, standing, kicked and sinking."""
    q0, _ = paper_initial_state(biped)
    plant = Plant(biped, make_contact({"step": "native"}, biped), biped.joint_index, watch_fall=False)
    plant.reset(q0, np.array([0.3, 0.3, 0.0, 2.0, -1.5, 1.0, -2.0]))
    watch = FallWatch(biped, 0.0, torso_min_height=0.5)
    plant.contact.native_step.watch_points(watch.point_joints, watch.point_offsets)
    for _ in range(300):
        plant.step(_hold(plant, q0), PERIOD, PERIOD)
        z = np.array(plant.contact.native_step.heights())
        assert z.tobytes() == np.array(watch.points_z(plant._rows[0])).tobytes()
    assert len(z) == len(watch.frames) + len(watch.joints) + 1


def test_the_native_step_runs_a_reduced_model_and_keeps_the_friction_cone(native):
    """The supported-torso legs (a model with locked joints) pressed into the ground and pushed
    back: the native ground slides on the cone as the Python one does."""
    results = []
    for step in ("python", "native"):
        legs, plant, q0 = _pressed_legs("compliant", step=step)
        for k in range(90):
            _, _, J = legs.tip_kinematics(plant.q, plant.v)
            u = _hold(plant, q0)
            if k >= 40:
                u[[0, 2]] = J[0].T[[0, 2]] @ np.array([-min(1.0, (k - 40) / 40) * 80.0, 0.0, -60.0]) - 2.0 * plant.v[[0, 2]]
            plant.step(u, PERIOD, PERIOD)
            assert _cone_excess(plant.tip_forces, plant.contact.params.friction) <= 1e-9
        results.append((plant.q, plant.tip_forces, plant.contact.anchors[0]))
    (q_py, f_py, a_py), (q_nat, f_nat, a_nat) = results
    assert np.allclose(q_nat, q_py, atol=1e-9) and np.allclose(f_nat, f_py, atol=1e-6)
    assert np.allclose(a_nat, a_py, atol=1e-9)


def test_the_paper_scenario_on_the_native_step_gives_the_same_run(native):
    from biped_adrc.analysis import metrics
    from biped_adrc.core import loop
    from biped_adrc.run.scenario import Scenario, build

    runs = [metrics.summarize(loop.run(build(Scenario.load(None, {"duration": 1.5, "contact.step": step}))))
            for step in ("python", "native")]
    for key in ("estimation_bound", "tracking_bound", "rms_tracking", "max_abs_u"):
        assert runs[1][key] == pytest.approx(runs[0][key], rel=1e-9), key


def test_the_native_step_without_a_compiler_names_what_to_install(monkeypatch, tmp_path):
    from biped_adrc.model import native_build
    from biped_adrc.model.contact import compliant_native

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))        # nothing built yet
    monkeypatch.setattr(native_build.shutil, "which", lambda name: None)
    with pytest.raises(NativeToolchainMissing, match="no C\\+\\+ compiler found; install g\\+\\+"):
        compliant_native.build()


def test_a_plant_on_the_native_step_crosses_to_an_emulators_process(biped, native):
    """An emulated board or actuators rebuild the scenario's plant from its pickled parts."""
    from biped_adrc.plugins.transports.emulator_process import plant_parts, rebuild_plant

    q0, _ = paper_initial_state(biped)
    plant = Plant(biped, make_contact({"step": "native"}, biped), biped.joint_index)
    plant.reset(q0, np.zeros(7))
    copy = rebuild_plant(plant_parts(plant))
    for _ in range(50):
        u = _hold(plant, q0)
        plant.step(u, PERIOD, PERIOD)
        copy.step(u, PERIOD, PERIOD)
    assert copy.contact.native_step is not None
    assert np.array_equal(copy.q, plant.q) and np.array_equal(copy.tip_forces, plant.tip_forces)


def test_auto_is_the_native_step_where_it_builds_and_says_so_else_python(monkeypatch, tmp_path, biped, native):
    from biped_adrc.model import native_build
    from biped_adrc.model.contact import compliant_native

    assert make_contact({}, biped).native_step is not None            # the default: 'auto'
    assert make_contact({}, biped).step_note == "contact step 'native' (compiled)"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))               # nothing built yet ...
    monkeypatch.setattr(compliant_native, "_library", None)
    monkeypatch.setattr(native_build.shutil, "which", lambda name: None)   # ... and no compiler
    fallback = make_contact({"step": "auto"}, biped)
    assert fallback.native_step is None
    assert fallback.step_note.startswith("contact step 'python': the compiled one cannot be built here (no C++ "
                                         "compiler found; install g++")
    with pytest.raises(NativeToolchainMissing):
        make_contact({"step": "native"}, biped)
