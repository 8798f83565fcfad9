"""Reference plugins gait and sit_stand (paper section 7, eq. 14): the interpolant, its
derivatives, periodicity, the joint mapping signs and the base construction, on real models."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.interpolate import CubicSpline, PchipInterpolator

from biped_adrc.core.context import Context
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.params import build
from biped_adrc.model.input_gain import InputGain
from biped_adrc.model.robot import Robot
from biped_adrc.plugins.references._joint_mapping import SIGNALS, resolve
from biped_adrc.plugins.references._periodic_cubic import PeriodicCubic
from biped_adrc.plugins.references.gait import GaitParams, GaitReference, gait_table
from biped_adrc.plugins.references.sit_stand import SitStandParams, SitStandReference

PLANAR = "planar_biped.urdf"
BOLT = "example-robot-data:bolt"
STANDING = np.array([0.0, 1.4, 0.0, 0.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def planar():
    return Robot.from_urdf(PLANAR)


@pytest.fixture(scope="module")
def bolt():
    return Robot.from_urdf(BOLT, supported=True)


@pytest.fixture(scope="module")
def talos():
    return Robot.from_urdf("example-robot-data:talos_reduced")


def context(robot):
    return Context(robot, robot.joint_index, InputGain(robot, robot.joint_index), 0.005)


def gait(robot, **kw):
    return GaitReference(GaitParams(**kw), context(robot))


def sit_stand(robot, **kw):
    return SitStandReference(SitStandParams(**kw), context(robot))


def col(robot, name):
    return robot.names.index(name)


def table_radians():
    percent, degrees = gait_table()
    return percent, np.radians(degrees)


def off_knot_times(rng, count, period, phase, lo=-3.0, hi=3.0, margin=1e-4):
    """Random times at least ``margin`` s from a 10 %-grid knot of either leg (the cubic's
    second derivative jumps at the knots, so differences across them are not a check)."""
    t = rng.uniform(lo, hi, 4 * count)
    u = ((phase + t / period) * 10.0) % 5.0          # knots of both legs at multiples of 0.1 cycle
    dist = np.minimum(u % 1.0, 1.0 - u % 1.0) * period / 10.0
    return t[dist > margin][:count]


# --- the interpolant ---------------------------------------------------------------------

def test_table_is_the_published_one():
    percent, degrees = gait_table()
    assert np.array_equal(percent, np.arange(0, 101, 10))
    assert degrees[0].tolist() == [35.8, 32.8, 22.5, 11.4, 1.6, -5.3, -0.9, 17.9, 32.0, 36.7, 35.5]
    assert degrees[1].tolist() == [5.6, 18.6, 16.5, 10.1, 6.2, 11.6, 33.9, 58.2, 49.8, 18.7, 5.4]
    assert degrees[2].tolist() == [-2.1, -2.1, 5.2, 8.6, 11.1, 10.4, -13.8, -11.2, 1.1, 1.0, -2.3]


@pytest.mark.parametrize("period, phase", [(1.0, 0.0), (1.3, 0.2)])
def test_gait_passes_through_the_samples(planar, period, phase):
    _, rad = table_radians()
    ref = gait(planar, period=period, phase=phase)
    # Ankle on a coordinate too: map the planar biped's joints to every signal kind.
    ankle = gait(planar, period=period, phase=phase,
                 mapping=("beta_L=ankle_L:+1", "beta_R=hip_R:+1", "gamma_L=knee_L:+1", "gamma_R=knee_R:+1"))
    for k in range(11):
        t = (k / 10.0 - phase) * period
        sample = k % 10                               # 100 % is the 0 % sample again
        q = ref.at(t).q
        assert q[col(planar, "beta_L")] == pytest.approx(rad[0, sample], abs=1e-12)
        assert q[col(planar, "gamma_L")] == pytest.approx(rad[1, sample], abs=1e-12)
        assert ankle.at(t).q[col(planar, "beta_L")] == pytest.approx(rad[2, sample], abs=1e-12)


def test_periodic_pchip_is_pchip_of_the_wrapped_table():
    """Same curve as SciPy's (MATLAB-compatible) PCHIP of the table padded by whole cycles."""
    _, rad = table_radians()
    cycle = rad[:, :-1]
    curve = PeriodicCubic(cycle)
    x = np.arange(-10, 20) / 10.0
    phase = np.linspace(0.0, 1.0, 1001)
    for row in range(3):
        scipy = PchipInterpolator(x, np.tile(cycle[row], 3))
        y, dy, d2y = curve.evaluate(np.full(phase.size, row), phase)
        np.testing.assert_allclose(y, scipy(phase), atol=1e-12)
        np.testing.assert_allclose(dy, scipy(phase, 1), atol=1e-9)
        inside = np.abs(phase * 10 - np.round(phase * 10)) > 1e-9    # d2 is one-sided at knots
        np.testing.assert_allclose(d2y[inside], scipy(phase[inside], 2), atol=1e-7)


def test_periodic_spline_is_scipys_periodic_cubic_spline_and_c2():
    _, rad = table_radians()
    cycle = rad[:, :-1]
    curve = PeriodicCubic(cycle, "spline")
    phase = np.linspace(-1.0, 2.0, 3001)
    knots = np.arange(-10, 21) / 10.0
    for row in range(3):
        scipy = CubicSpline(np.arange(11) / 10.0, np.append(cycle[row], cycle[row, 0]), bc_type="periodic")
        y, dy, d2y = curve.evaluate(np.full(phase.size, row), phase)
        np.testing.assert_allclose(y, scipy(phase % 1.0), atol=1e-12)
        np.testing.assert_allclose(dy, scipy(phase % 1.0, 1), atol=1e-9)
        np.testing.assert_allclose(d2y, scipy(phase % 1.0, 2), atol=1e-7)
        # C2: the second derivative is the same on both sides of every knot, the wrap included
        _, _, before = curve.evaluate(np.full(knots.size, row), knots - 1e-12)
        _, _, after = curve.evaluate(np.full(knots.size, row), knots + 1e-12)
        np.testing.assert_allclose(before, after, atol=1e-6)
    _, _, before = PeriodicCubic(cycle).evaluate(np.ones(knots.size, int), knots - 1e-12)
    _, _, after = PeriodicCubic(cycle).evaluate(np.ones(knots.size, int), knots + 1e-12)
    assert np.abs(before - after).max() > 1.0                       # PCHIP's knee jumps there


def test_gait_is_shape_preserving():
    """Every interval stays within its two samples and is monotone; a periodic cubic spline
    of the same data overshoots, so the check can tell the two apart."""
    _, rad = table_radians()
    cycle = rad[:, :-1]
    curve = PeriodicCubic(cycle)
    s = np.linspace(0.0, 1.0, 201)
    spline_overshoots = False
    for row in range(3):
        closed = np.append(cycle[row], cycle[row, 0])
        spline = CubicSpline(np.arange(11) / 10.0, closed, bc_type="periodic")
        for k in range(10):
            phase = (k + s) / 10.0
            y, _, _ = curve.evaluate(np.full(s.size, row), phase)
            lo, hi = sorted(closed[k:k + 2])
            assert y.min() >= lo - 1e-12 and y.max() <= hi + 1e-12, (row, k)
            steps = np.diff(y)
            assert np.all(steps >= -1e-12) or np.all(steps <= 1e-12), (row, k)
            z = spline(phase)
            spline_overshoots |= bool(z.min() < lo - 1e-4 or z.max() > hi + 1e-4)
    assert spline_overshoots


# --- derivatives and periodicity --------------------------------------------------------

def assert_derivatives_match(ref, times, h=1e-5):
    for t in times:
        now, ahead, behind = ref.at(t), ref.at(t + h), ref.at(t - h)
        v_fd = (ahead.q - behind.q) / (2 * h)
        a_fd = (ahead.v - behind.v) / (2 * h)
        np.testing.assert_allclose(now.v, v_fd, rtol=1e-6, atol=1e-6, err_msg=f"v at t={t}")
        np.testing.assert_allclose(now.a, a_fd, rtol=1e-6, atol=1e-5, err_msg=f"a at t={t}")


@pytest.mark.parametrize("robot_name, speed, interpolation", [
    ("planar", 0.4, "pchip"), ("bolt", 0.4, "pchip"), ("planar", "auto", "pchip"), ("planar", "auto", "spline")])
def test_gait_v_and_a_are_the_derivatives(request, robot_name, speed, interpolation):
    robot = request.getfixturevalue(robot_name)
    params = dict(period=1.2, phase=0.3, amplitude=0.7, speed=speed, torso_pitch=0.1, interpolation=interpolation)
    ref = gait(robot, **params)
    times = off_knot_times(np.random.default_rng(1), 200, params["period"], params["phase"])
    assert len(times) == 200
    assert_derivatives_match(ref, times)


def test_gait_y0_acceleration_is_bounded_through_the_double_support_blend(planar):
    """Where the two legs' heights cross, y0* switches legs through the C2 smooth max: no
    velocity jump (a hard max would jump by the legs' relative rate, ~1 m/s) and a bounded
    acceleration (61 m/s^2 at the default 2 cm blend, ~ 1/width)."""
    ref = gait(planar)
    assert ref.params.ground_blend == 0.02
    t = np.linspace(0.0, 1.0, 20001)
    a = np.array([ref.at(x).a[col(planar, "y0")] for x in t])
    v = np.array([ref.at(x).v[col(planar, "y0")] for x in t])
    assert np.all(np.isfinite(a)) and np.abs(a).max() < 80.0
    assert np.abs(np.diff(v)).max() < 80.0 * (t[1] - t[0])      # no velocity jump anywhere


def stance_tip_velocity(robot, ref, times):
    """The lower tip's horizontal velocity at each time of single support (tip heights more
    than the smooth max's band apart), and those times' lower-tip positions."""
    vel, pos = [], []
    for t in times:
        r = ref.at(t)
        p, v, _ = robot.tip_kinematics(r.q, r.v)
        low = int(np.argmin(p[:, 2]))
        if p[:, 2].max() - p[low, 2] > ref.params.ground_blend:
            vel.append(v[low, 0])
            pos.append(p[low, 0])
    return np.array(vel), np.array(pos)


def test_gait_auto_speed_keeps_the_stance_tip_still(planar):
    times = np.linspace(0.0, 2.0, 801)
    for kw in (dict(), dict(torso_pitch=0.1, amplitude=0.8, period=1.3), dict(interpolation="spline")):
        walk = gait(planar, speed="auto", **kw)
        vel, _ = stance_tip_velocity(planar, walk, times)
        assert len(vel) > 400 and np.abs(vel).max() < 1e-9, kw
        assert walk.mean_speed > 0.5                       # it walks forward
        x0 = col(planar, "x0")
        for t in (0.13, 0.77, -0.4):                        # whole cycles move it by the stride
            stride = walk.at(t + 2 * walk.cycle).q[x0] - walk.at(t).q[x0]
            assert stride == pytest.approx(2 * walk.cycle * walk.mean_speed, rel=1e-9)
    vel, _ = stance_tip_velocity(planar, gait(planar), times)
    assert np.median(np.abs(vel)) > 0.5                     # stepping in place slides the stance tip


def test_gait_speed_and_interpolation_are_checked():
    with pytest.raises(ConfigError, match="speed"):
        build(GaitParams, {"speed": "fast"}, "[reference]")
    with pytest.raises(ConfigError, match="interpolation: 'linear' is not allowed; allowed: 'pchip', 'spline'"):
        build(GaitParams, {"interpolation": "linear"}, "[reference]")


def test_gait_is_periodic_and_continuous_at_the_cycle_boundary(planar):
    period, eps = 1.1, 1e-9
    ref = gait(planar, period=period, phase=0.0, amplitude=0.9)
    joints = planar.joint_index
    for k in range(-2, 4):
        before, after = ref.at(k * period - eps), ref.at(k * period + eps)
        np.testing.assert_allclose(after.q, before.q, atol=1e-6)
        np.testing.assert_allclose(after.v[joints], before.v[joints], atol=1e-6)
        np.testing.assert_allclose(after.v, before.v, atol=1e-6)
    for t in np.random.default_rng(2).uniform(-2.0, 2.0, 50):
        now, later = ref.at(t), ref.at(t + period)
        np.testing.assert_allclose(later.q[joints], now.q[joints], atol=1e-12)
        np.testing.assert_allclose(later.v[joints], now.v[joints], atol=1e-9)


def test_right_leg_is_the_left_half_a_period_later(planar):
    period = 0.9
    ref = gait(planar, period=period, phase=0.15, amplitude=1.2)
    pairs = [(col(planar, "beta_L"), col(planar, "beta_R")), (col(planar, "gamma_L"), col(planar, "gamma_R"))]
    for t in np.random.default_rng(3).uniform(-2.0, 2.0, 50):
        now, earlier = ref.at(t), ref.at(t - period / 2)
        for left, right in pairs:
            for field in ("q", "v", "a"):
                assert getattr(now, field)[right] == pytest.approx(getattr(earlier, field)[left], abs=1e-9)
        assert abs(now.q[pairs[0][0]] - now.q[pairs[0][1]]) > 0.0


def test_amplitude_scales_about_the_cycle_mean(planar):
    full, half = gait(planar), gait(planar, amplitude=0.5)
    b = col(planar, "beta_L")
    t = np.linspace(0.0, 1.0, 4001)[:-1]
    q_full = np.array([full.at(x).q[b] for x in t])
    q_half = np.array([half.at(x).q[b] for x in t])
    mean = q_full.mean()                              # uniform grid over one cycle
    np.testing.assert_allclose(q_half - mean, 0.5 * (q_full - mean), atol=1e-6)


# --- mapping signs and the base ------------------------------------------------------------

def signal_configuration(robot, signal, value, neutral):
    """Robot configuration with one default-mapped signal set to ``value`` (rad of flexion)."""
    jm = resolve(robot, (), "gait")
    q = neutral.copy()
    for i, kind, leg, sign in zip(jm.index, jm.kind, jm.leg, jm.sign):
        if SIGNALS[2 * kind + leg] == signal:
            q[i] = sign * value
    return q


@pytest.mark.parametrize("robot_name, neutral", [("planar", STANDING), ("bolt", np.zeros(6)), ("talos", np.zeros(32))])
def test_flexion_signs_against_the_tip_kinematics(request, robot_name, neutral):
    robot = request.getfixturevalue(robot_name)
    rest = robot.tip_positions(neutral)
    hip = robot.tip_positions(signal_configuration(robot, "hip_L", 0.3, neutral))
    assert hip[0, 0] > rest[0, 0] + 0.05              # hip flexion: the left tip moves forward
    assert hip[1] == pytest.approx(rest[1])           # the right tip does not move
    knee = robot.tip_positions(signal_configuration(robot, "knee_R", 0.3, neutral))
    assert knee[1, 0] < rest[1, 0] - 0.02             # knee flexion: the right tip moves back
    assert knee[1, 2] > rest[1, 2]                    # and up
    assert knee[0] == pytest.approx(rest[0])
    if 2 in resolve(robot, (), "gait").kind:           # a mapped ankle
        q = signal_configuration(robot, "ankle_L", 0.3, neutral)
        pin.framesForwardKinematics(robot.model, robot.data, robot.to_pin(q))
        toes = robot.data.oMf[robot.tip_frames[0]].rotation[:, 0]
        assert toes[2] > 0.2                          # dorsiflexion: the left sole's toes point up


def test_gait_y0_puts_the_lower_tip_on_the_ground(planar):
    width = 0.02
    for params in (dict(), dict(torso_pitch=0.15, amplitude=0.8, speed=0.5, phase=0.3)):
        ref = gait(planar, ground_blend=width, **params)
        exact_count = 0
        for t in np.linspace(0.0, 2.0, 801):
            q = ref.at(t).q
            z = planar.tip_positions(q)[:, 2]
            assert -1e-12 <= z.min() <= 3 * width / 16 + 1e-12, t
            if z.max() - z.min() >= width:            # outside the blend: exactly on the ground
                assert abs(z.min()) < 1e-12, t
                exact_count += 1
            assert q[col(planar, "alpha")] == params.get("torso_pitch", 0.0)
            assert q[col(planar, "x0")] == pytest.approx(params.get("speed", 0.0) * t)
        assert exact_count > 600


def test_supported_planar_biped_has_only_joint_references(planar):
    supported = Robot.from_urdf(PLANAR, supported=True, q_lock=STANDING)
    assert supported.n == 4
    small, full = gait(supported, phase=0.2), gait(planar, phase=0.2)
    for t in (0.0, 0.33, 0.71):
        s, f = small.at(t), full.at(t)
        for name in supported.names:
            assert s.q[supported.names.index(name)] == pytest.approx(f.q[col(planar, name)], abs=1e-12)
            assert s.a[supported.names.index(name)] == pytest.approx(f.a[col(planar, name)], abs=1e-12)


def test_bolt_default_mapping(bolt):
    _, rad = table_radians()
    ref = gait(bolt)
    for t in np.linspace(0.0, 1.0, 11):
        s = ref.at(t)
        assert s.q.shape == s.v.shape == s.a.shape == (6,)
        assert np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.v)) and np.all(np.isfinite(s.a))
        assert s.q[col(bolt, "FL_HAA")] == 0.0 and s.q[col(bolt, "FR_HAA")] == 0.0
    k = 3
    q = ref.at(k / 10.0).q
    assert q[col(bolt, "FL_HFE")] == pytest.approx(-rad[0, k], abs=1e-12)
    assert q[col(bolt, "FL_KFE")] == pytest.approx(rad[1, k], abs=1e-12)
    assert q[col(bolt, "FR_KFE")] == pytest.approx(rad[1, (k + 5) % 10], abs=1e-12)


# --- errors -----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    urdf = tmp_path_factory.mktemp("arm") / "arm.urdf"
    urdf.write_text("""<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="10"/></joint>
  <link name="upper"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0 0 -0.3"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="10"/></joint>
  <link name="fore"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>""")
    return Robot.from_urdf(str(urdf))


@pytest.mark.parametrize("make", [gait, sit_stand])
def test_unknown_robot_without_mapping_is_a_config_error(arm, make):
    with pytest.raises(ConfigError) as info:
        make(arm)
    message = str(info.value)
    assert "COORD=signal:sign" in message and "shoulder" in message and "elbow" in message
    assert "hip_L" in message and "\n" not in message


def test_unknown_robot_with_a_mapping_follows_it(arm):
    _, rad = table_radians()
    ref = gait(arm, mapping=("shoulder=hip_L:-1", "elbow=knee_L:1"))
    q = ref.at(0.2).q
    assert q.tolist() == pytest.approx([-rad[0, 2], rad[1, 2]], abs=1e-12)


@pytest.mark.parametrize("mapping, words", [
    (("shoulder=hip:+1",), "COORD=signal:sign"),
    (("shoulder=hip_L:2",), "COORD=signal:sign"),
    (("wrist=hip_L:+1",), "shoulder, elbow"),
    (("shoulder=hip_L:+1", "shoulder=knee_L:+1"), "more than once"),
])
def test_bad_mapping_entries(arm, mapping, words):
    with pytest.raises(ConfigError, match=words):
        gait(arm, mapping=mapping)


def test_base_coordinate_cannot_be_mapped(planar):
    with pytest.raises(ConfigError, match="base coordinates follow"):
        gait(planar, mapping=("y0=hip_L:+1",))


def test_params_from_a_table():
    params = build(GaitParams, {"period": 1.2, "mapping": ["FL_HFE=hip_L:-1"]}, "[reference]")
    assert params.mapping == ("FL_HFE=hip_L:-1",) and params.period == 1.2
    with pytest.raises(ConfigError, match="period"):
        build(GaitParams, {"period": 0.0}, "[reference]")
    with pytest.raises(ConfigError, match="no time to move"):
        build(SitStandParams, {"period": 1.0, "hold": 0.6, "stand": 0.4}, "[reference]")


# --- sit_stand ----------------------------------------------------------------------------

def test_sit_stand_starts_and_ends_standing(planar):
    ref = sit_stand(planar, cycles=2)
    period = ref.params.period
    for t in (-1.0, 0.0, period, 2 * period, 2 * period + 0.3, 10 * period):
        s = ref.at(t)
        np.testing.assert_allclose(s.q, STANDING, atol=1e-12)
        np.testing.assert_allclose(s.v, 0.0, atol=1e-12)
        np.testing.assert_allclose(s.a, 0.0, atol=1e-12)
    p = ref.params
    bottom = ref.at(p.move_time + 0.5 * p.hold).q
    assert bottom[col(planar, "gamma_L")] == pytest.approx(p.depth)
    assert bottom[col(planar, "beta_R")] == pytest.approx(p.hip)
    assert bottom[col(planar, "alpha")] > 0.05        # leans forward to keep the torso over the tips
    assert bottom[col(planar, "y0")] < 1.4 - 0.1


@pytest.mark.parametrize("robot_name, kw", [("planar", {}), ("planar", dict(balance=False, hip=0.2)),
                                            ("bolt", dict(depth=0.8))])
def test_sit_stand_v_and_a_are_the_derivatives(request, robot_name, kw):
    ref = sit_stand(request.getfixturevalue(robot_name), **kw)
    assert_derivatives_match(ref, np.random.default_rng(4).uniform(-0.5, 9.0, 150))


def test_sit_stand_is_c2(planar):
    """Velocity and acceleration are continuous at the ends of every segment."""
    ref, eps = sit_stand(planar), 1e-7
    p = ref.params
    move = p.move_time
    for t in (0.0, move, move + p.hold, 2 * move + p.hold, p.period):
        before, after = ref.at(t - eps), ref.at(t + eps)
        np.testing.assert_allclose(after.v, before.v, atol=1e-5)
        np.testing.assert_allclose(after.a, before.a, atol=1e-4)


@pytest.mark.parametrize("balance", [True, False])
def test_sit_stand_keeps_the_tips_on_the_ground(planar, balance):
    ref = sit_stand(planar, balance=balance)
    for t in np.linspace(0.0, 8.0, 161):
        q = ref.at(t).q
        tips = planar.tip_positions(q)
        np.testing.assert_allclose(tips[:, 2], 0.0, atol=1e-12)
        np.testing.assert_allclose(tips[:, 0], 0.0, atol=1e-12)
        if balance:
            assert q[col(planar, "x0")] == pytest.approx(tips[0, 0], abs=1e-12)   # torso over tips
        else:
            assert q[col(planar, "alpha")] == 0.0


# --- the loop's schedule -----------------------------------------------------------------------

@pytest.mark.parametrize("make", [gait, sit_stand], ids=["gait", "sit_stand"])
def test_the_schedule_gives_each_tick_its_reference_and_the_hold_feedforward(planar, make):
    """Block by block (gait: one batched evaluation; sit_stand: the default, at() per time),
    whatever the block size: x*(k T), s(x*(k T)), and a_hold = (v*((k+1) T) - v*(k T)) / T."""
    from biped_adrc.core.reference_schedule import ReferenceSchedule

    ref, period = make(planar), 0.005
    small, large = ReferenceSchedule(ref, period, block=3), ReferenceSchedule(ref, period, block=128)
    for k in list(range(0, 10)) + [127, 128, 129, 400]:
        now, later = ref.at(k * period), ref.at((k + 1) * period)
        for schedule in (small, large):
            got = schedule.at_tick(k)
            for field in ("q", "v", "a"):
                assert np.allclose(getattr(got, field), getattr(now, field), rtol=0, atol=1e-12), (k, field)
            assert np.allclose(got.a_hold, (later.v - now.v) / period, rtol=0, atol=1e-9), k
    with pytest.raises(ValueError, match="at least 1"):
        ReferenceSchedule(ref, period, block=0)


def test_a_batched_gait_sample_is_each_time_evaluated_alone(planar):
    ref = gait(planar, speed=0.3, torso_pitch=0.05, phase=0.37)
    times = np.random.default_rng(4).uniform(-2.0, 5.0, 200)
    q, v, a = ref.sample(times)
    for i in range(0, 200, 7):
        one = ref.sample(times[i:i + 1])
        assert np.array_equal(q[i], one[0][0]) and np.array_equal(v[i], one[1][0]) and np.array_equal(a[i], one[2][0])
