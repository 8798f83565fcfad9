"""Walking metrics (metrics.summarize: distance_m, steps, fell, speed_mps, cost_of_transport)
and the fall rules (fall.py: link centres of mass and joints other than the base's and the feet's
below the ground, the torso under ``[fall] torso_min_height``), on real short runs. Every
check is on simulated time: a fall is looked for every FALL_CHECK_S of it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from biped_adrc.analysis import metrics
from biped_adrc.analysis.metrics import METRIC_KEYS
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.logs.runlog import RunLog
from biped_adrc.core.outcomes import PlantFell
from biped_adrc.model.fall import FallWatch
from biped_adrc.model.plant import FALL_CHECK_S
from biped_adrc.model.robot import Robot
from biped_adrc.run.runner import run_scenario
from biped_adrc.run.scenario import Scenario
from biped_adrc.sweep.run import _number

WALKING = ("distance_m", "steps", "fell", "speed_mps", "cost_of_transport")
MASS = 11.0                 # kg: the planar biped's links, 5 + 2 x (2 + 1)


def _run(over, observer=None, controller=None):
    return run_scenario(Scenario.load(None, over), observer, controller)


def _forces_log(fz: np.ndarray, period: float = 0.005) -> RunLog:
    """A log of normal tip forces alone (N, k), every other array as a run of that length."""
    n_ticks, k = fz.shape
    log = RunLog(n_ticks, 7, 7, k, {"actuated": list(range(7)), "period": period,
                                     "coordinates": ["x0", "y0", "alpha", "beta_L", "beta_R", "gamma_L", "gamma_R"]})
    log.size = n_ticks
    log.arrays["t"][:] = np.arange(n_ticks) * period
    log.arrays["tip_forces"][:] = 0.0
    log.arrays["tip_forces"][:, :, 2] = fz
    return log


# --- the metrics ------------------------------------------------------------------------------

def test_the_paper_walk_travels_forward_at_its_speed():
    run = _run({"duration": 3.0})
    m, log = run.metrics, run.log
    assert set(WALKING) <= set(m) and m["status"] == "completed" and m["fell"] is False
    x0 = log["q_true"][:, 0]
    assert m["distance_m"] == pytest.approx(x0[-1] - x0[0]) and m["distance_m"] > 1.0
    assert m["speed_mps"] == pytest.approx(m["distance_m"] / m["duration_s"])
    # The virtual base carries the robot: past the start its feet never take 5 % of the weight
    # (the hosm run below does), so the paper walk makes no step of its own.
    assert m["steps"] == 0
    # The cost of transport by hand: the applied command times the true velocity of each
    # driven coordinate (all seven: the virtual base's work counts), held over each tick.
    power = np.abs(log["u"] * log["v_true"]).sum(axis=1)
    work = np.sum(power[:-1] * np.diff(log["t"]))
    assert m["cost_of_transport"] == pytest.approx(work / (MASS * 9.81 * m["distance_m"]))
    assert 0.0 < m["cost_of_transport"] < 100.0


def test_a_stance_a_cycle_is_one_touchdown_per_tip_and_cycle():
    # The gait reference's cycle is 1 s, each leg in stance once in it. Under the HOSM observer
    # the stance tips take about a fifth of the weight at touchdown (over the 5 % that counts)
    # and over 1 % of it through the stance, so two more seconds of the same run (same seed:
    # its first three seconds are the same) are two touchdowns per second, one a tip and cycle.
    short, long = (_run({"duration": d}, "hosm", "adrc") for d in (3.0, 5.0))
    assert short.exp.reference.cycle == 1.0
    assert long.metrics["steps"] - short.metrics["steps"] == 4
    # The same from the forces alone: in those two cycles each tip starts carrying load twice,
    # and each time for a stance (0.3 s and more; the reference's is half the cycle), not a tap.
    t, fz = long.log["t"], long.log["tip_forces"][:, :, 2]
    late = t >= 3.0
    for tip in range(2):
        loaded = np.r_[0, (fz[late, tip] > metrics.TOUCHDOWN_OFF * MASS * 9.81).astype(int), 0]
        starts, ends = np.flatnonzero(np.diff(loaded) == 1), np.flatnonzero(np.diff(loaded) == -1)
        stances = [(a, b) for a, b in zip(starts, ends) if a > 0]       # begun in the window
        assert len(stances) == 2, (tip, t[late][starts])
        assert all((b - a) * long.exp.context.period >= 0.3 for a, b in stances)


def test_touchdowns_count_with_hysteresis_and_not_a_tip_standing_from_the_start():
    weight = MASS * 9.81
    stance = np.r_[np.zeros(20), np.full(40, 0.5 * weight), np.zeros(20)]
    chatter = stance.copy()
    chatter[30:50:2] = 0.03 * weight      # dips that never unload it: between the 1 % and 5 % thresholds
    standing = np.r_[np.full(30, 0.5 * weight), np.zeros(20), np.full(30, 0.5 * weight)]
    fz = np.stack([np.tile(stance, 3), np.tile(chatter, 3), np.tile(standing, 3)], axis=1)
    # 3 stances on each of the first two tips; the third has 4 (a tile's end runs into the
    # next one's start), and the first of them stands from the first tick.
    assert metrics.steps(_forces_log(fz), MASS) == 3 + 3 + 3
    assert metrics.steps(_forces_log(fz[:, 2:]), MASS) == 3
    assert metrics.steps(_forces_log(np.zeros((10, 2))), MASS) == 0
    # Light touches (the paper walk's virtual base carries the robot: its stance tips carry
    # under 1 % of the weight) are no touchdowns.
    assert metrics.steps(_forces_log(np.tile(stance * 0.005, 3)[:, None]), MASS) == 0
    assert metrics.steps(_forces_log(np.full((5, 2), np.nan)), MASS) is None      # no forces: a real robot


def test_the_log_carries_its_mass_and_a_log_without_one_has_no_cost_of_transport():
    run = _run({"duration": 1.0})
    assert run.log.meta["mass_kg"] == run.exp.plant_robot.total_mass()
    assert metrics.summarize(run.log) == run.metrics
    del run.log.meta["mass_kg"]                       # a log from before 0.2
    m = metrics.summarize(run.log)
    assert m["cost_of_transport"] is None and m["distance_m"] == run.metrics["distance_m"]
    assert isinstance(m["steps"], int)


def test_a_held_torso_travels_nowhere():
    m = _run({"duration": 0.5, "robot.torso": "supported"}).metrics
    assert m["distance_m"] is None and m["speed_mps"] is None and m["cost_of_transport"] is None
    assert m["fell"] is False


def test_the_sweep_rows_carry_the_walking_metrics():
    assert set(WALKING) <= set(METRIC_KEYS)
    assert _number(True) == 1.0 and _number(False) == 0.0 and _number(3) == 3.0 and _number(None) is None


# --- the fall rules ---------------------------------------------------------------------------

def test_a_robot_that_walks_with_its_joints_only_falls_and_the_metrics_say_so():
    run = _run({"duration": 1.5, "actuation.mode": "joints"})
    m = run.metrics
    assert m["status"] == "fell" and m["fell"] is True and m["ended_at_s"] < 1.0
    detail = run.log.events[-1]["detail"]
    assert detail.startswith("the simulated robot fell by t = ") and "'torso'" in detail
    assert m["distance_m"] is not None and m["speed_mps"] is not None


def test_a_knee_below_the_ground_is_a_fall():
    robot = Robot.from_urdf("planar_biped.urdf")
    watch = FallWatch(robot)
    assert [watch.model.names[j] for j in watch.joints] == ["beta_L", "gamma_L", "beta_R", "gamma_R"]
    # Kneeling: thighs straight down from hips 0.48 m up, shanks folded back up. The knees
    # are 2 cm below the floor; every centre of mass and both tips are above it.
    q = np.array([0.0, 0.88, 0.0, 0.0, 0.0, 2.8, 2.8])
    pin.framesForwardKinematics(watch.model, watch.data, robot.to_pin(q))
    assert min(watch.data.oMf[f].translation[2] for f in watch.frames) > 0.1
    assert robot.tip_positions(q)[:, 2].min() > 0.1
    with pytest.raises(PlantFell, match=r"joint 'gamma_L' is 0\.020 m below the ground, which only the feet may touch"):
        watch.check(robot.to_pin(q), 0.1)
    q[1] = 0.95                                     # the knees 5 cm up: standing on them is no fall
    watch.check(robot.to_pin(q), 0.1)


def test_a_run_that_starts_on_its_knees_ends_at_the_first_check():
    q0 = [0.0, 0.88, 0.0, 0.0, 0.0, 2.8, 2.8]
    run = _run({"duration": 1.0, "robot.q0": q0, "robot.v0": [0.0] * 7, "actuation.mode": "joints"})
    assert run.metrics["status"] == "fell" and run.metrics["fell"] is True
    assert run.metrics["ended_at_s"] <= FALL_CHECK_S + 1e-9
    assert "joint 'gamma_L' is" in run.log.events[-1]["detail"]


def test_the_torso_under_its_set_height_is_a_fall():
    # The paper walk holds the torso's centre of mass between 1.31 and 1.40 m, under 1.4 m at
    # the first check (it starts at 1.375 m, falling).
    run = _run({"duration": 1.0, "fall.torso_min_height": 1.4})
    assert run.metrics["status"] == "fell" and run.metrics["ended_at_s"] <= FALL_CHECK_S + 1e-9
    detail = run.log.events[-1]["detail"]
    assert "the centre of mass of the torso 'torso' is 1.3" in detail
    assert "below [fall] torso_min_height = 1.4 m" in detail
    # Under the walk's height the rule changes nothing.
    low, none = _run({"duration": 1.0, "fall.torso_min_height": 0.5}), _run({"duration": 1.0})
    assert low.metrics == none.metrics and low.metrics["status"] == "completed"


def test_the_torso_height_catches_the_joints_only_fall_earlier():
    plain = _run({"duration": 1.5, "actuation.mode": "joints"})
    early = _run({"duration": 1.5, "actuation.mode": "joints", "fall.torso_min_height": 1.0})
    assert early.metrics["fell"] and early.metrics["ended_at_s"] < plain.metrics["ended_at_s"]
    assert "torso_min_height = 1 m" in early.log.events[-1]["detail"]



def test_an_emulators_copy_of_the_plant_keeps_the_fall_rules():
    """A board or actuators emulated in a process of their own rebuild the scenario's plant
    from its pickled parts (emulator_process.py): [fall] goes with it."""
    from biped_adrc.plugins.transports.emulator_process import plant_parts, rebuild_plant
    from biped_adrc.run.scenario import build

    exp = build(Scenario.load(None, {"fall.torso_min_height": 1.4}))
    copy = rebuild_plant(plant_parts(exp.plant))
    assert copy.fall == exp.plant.fall and copy.fall.torso_min_height == 1.4
    with pytest.raises(PlantFell, match="below \\[fall\\] torso_min_height = 1.4 m"):
        for _ in range(int(FALL_CHECK_S / 0.005) + 1):           # held still, the torso at 1.375 m
            copy.step(np.zeros(len(copy.actuated)), 0.005, 0.005)

@pytest.mark.parametrize("value, message", [
    (-1.0, "built-in paper scenario: [fall] torso_min_height: must be a positive number of metres above the "
           "ground, got -1.0"),
    ("high", "built-in paper scenario: [fall] torso_min_height: 'high' must be one of: float"),
    (float("inf"), "[fall] torso_min_height: must be a positive number of metres above the ground, got inf"),
])
def test_a_bad_torso_height_names_the_key(value, message):
    with pytest.raises(ConfigError) as err:
        _run({"duration": 0.1, "fall.torso_min_height": value})
    assert message in str(err.value) and len(str(err.value).splitlines()) == 1


def test_an_unknown_fall_key_lists_the_allowed_ones():
    with pytest.raises(ConfigError, match=r"\[fall\] torso_height: unknown key; allowed: torso_min_height"):
        _run({"duration": 0.1, "fall.torso_height": 1.0})
    with pytest.raises(ConfigError, match=r"\[fall\]: must be a table"):
        _run({"duration": 0.1, "fall": 1.0})


def test_a_bad_torso_height_on_the_command_line_is_one_line(cli):
    res = cli("simulate", "--set", "fall.torso_min_height=-0.5", "--quiet")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    err = res.stderr.strip()
    assert len(err.splitlines()) == 1 and "[fall] torso_min_height: must be a positive number" in err
