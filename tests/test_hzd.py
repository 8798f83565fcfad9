"""Hybrid-zero-dynamics walking on the joints alone: the gait file, the designer's
construction (invariance through the impact), the closed-form orbit against full
simulations, the HZD controllers, `gait design` and `gait check`."""

import json

import numpy as np
import pytest

from biped_adrc.core.errors import ConfigError, UserError
from biped_adrc.hzd.design import DesignSpec, GaitDesign
from biped_adrc.hzd.gait import Gait, VirtualConstraints, resolve_gait
from biped_adrc.hzd.orbit import periodic_orbit
from biped_adrc.hzd.stance import PinnedStance
from biped_adrc.model.robot import Robot
from biped_adrc.run.runner import run_scenario
from biped_adrc.run.scenario import Scenario, build


@pytest.fixture(scope="module")
def shipped():
    gait = Gait.load(resolve_gait("planar_walk"))
    robot = Robot.from_urdf(gait.urdf)
    vc = VirtualConstraints(gait, robot)
    return gait, robot, vc, PinnedStance(robot, vc)


def test_gait_file_round_trip_and_its_errors(tmp_path, shipped):
    gait = shipped[0]
    path = tmp_path / "g.toml"
    gait.save(path, "a header")
    assert Gait.load(path) == gait
    path.write_text(gait.dumps().replace("theta_minus", "theta_end"))
    with pytest.raises(ConfigError, match="needs key 'theta_minus'"):
        Gait.load(path)
    path.write_text("[robot]\n")
    with pytest.raises(ConfigError, match=r"no \[gait\] table"):
        Gait.load(path)
    with pytest.raises(ConfigError, match="gait 'nowhere' not found.*planar_walk"):
        resolve_gait("nowhere")


def test_the_gait_is_invariant_through_the_impact_by_construction(shipped):
    """The end posture relabelled is the start of the constraints, and the impact map's velocity
    lies on the constraint surface: y = 0 and y' = 0 just after touchdown."""
    gait, robot, vc, pinned = shipped
    q, dq, _ = pinned.on_gait(gait, gait.theta_minus)
    y, dy, _, _ = vc.evaluate(q, dq, 0, clip=False)
    assert np.abs(y).max() < 1e-12 and np.abs(dy).max() < 1e-12          # on the gait before
    v_plus, impulse, release = pinned.impact(q, dq, 1)
    q_r, v_r = vc.relabel(q), vc.relabel(v_plus)
    assert abs(vc.phase(q_r, 0) - gait.theta_plus) < 1e-12
    y, dy, _, _ = vc.evaluate(q_r, v_r, 0, clip=False)
    assert np.abs(y).max() < 1e-12
    assert np.abs(dy).max() < 1e-6 * np.abs(v_r).max()
    assert impulse[1] > 0 and release > 0          # pushes on the new foot; the old one leaves


def test_the_impact_map_is_the_plastic_impact_of_the_kkt_system(shipped):
    gait, robot, vc, pinned = shipped
    q, dq, _ = pinned.on_gait(gait, gait.theta_minus)
    v = 1.3 * dq
    M = robot.mass_matrix(q)
    J = robot.tip_kinematics(q)[2][vc.tips[1]][[0, 2]]
    K = np.block([[M, -J.T], [J, np.zeros((2, 2))]])
    expected = np.linalg.solve(K, np.concatenate([M @ v, np.zeros(2)]))[:robot.n]
    assert np.allclose(pinned.impact(q, v, 1)[0], expected, atol=1e-8)


def test_the_closed_form_orbit_is_what_the_robot_walks(shipped):
    """The first step of planar-walk-rigid under the classic HZD law (exact on the nominal
    model) takes the step time the zero dynamics give, to 2 %."""
    gait = shipped[0]
    run = run_scenario(Scenario.load("planar-walk-rigid", {"controller.name": "hzd-pd", "duration": 1.0}), None, None)
    right = run.log["tip_forces"][:, 1, 2]
    touchdown = run.log["t"][np.argmax(right > 1.0)]
    assert abs(touchdown - gait.orbit.step_time_s) < 0.02 * gait.orbit.step_time_s
    sol = periodic_orbit(shipped[3], gait)
    assert abs(sol.step_time - gait.orbit.step_time_s) < 1e-6 and abs(sol.slope - gait.orbit.zero_dynamics_slope) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["planar-walk", "planar-walk-rigid"])
def test_planar_walk_takes_30_steps_without_a_fall(cli, tmp_path, scenario):
    res = cli("compare", scenario, "--json", tmp_path / "c.json", "--quiet")
    assert res.returncode == 0, res.stderr
    runs = json.loads((tmp_path / "c.json").read_text())["runs"]
    assert set(runs) == {"gpi+hzd-adrc", "gpi+hzd-pd", "st+hzd-pd"}
    for label, r in runs.items():
        assert r["status"] == "completed" and r["fell"] is False, label
        assert r["steps"] >= 30, (label, r["steps"])
        assert r["distance_m"] > 10.0 and 0.4 < r["speed_mps"] < 0.8, (label, r["distance_m"])
        assert 0 < r["cost_of_transport"] < 1


def test_the_hzd_laws_need_the_hzd_reference_and_the_joints_alone(cli):
    res = cli("simulate", "--set", "controller.name=hzd-adrc", "--duration", "0.1", "--quiet")
    assert res.returncode == 2 and "needs the virtual constraints of reference.name = \"hzd\"" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    res = cli("simulate", "planar-walk", "--set", "actuation.mode=paper", "--duration", "0.1", "--quiet")
    assert res.returncode == 2 and 'set actuation.mode = "joints"' in res.stderr


def test_an_infeasible_design_is_one_line(cli, tmp_path):
    res = cli("gait", "design", "--speed", "3", "--iterations", "3", "--out", tmp_path / "g.toml")
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "no gait at 3 m/s" in res.stderr
    assert not (tmp_path / "g.toml").exists()
    with pytest.raises(UserError, match="--degree must be 3 .. 9"):
        DesignSpec(degree=12).validate()


@pytest.mark.slow
def test_gait_design_finds_a_gait_that_meets_its_constraints(tmp_path, shipped):
    spec = DesignSpec(speed=0.45, step_length=0.35)
    gait, sol = GaitDesign(shipped[3], spec).solve()
    o = gait.orbit
    assert abs(o.speed_mps - 0.45) < 1e-3 and abs(o.step_length_m - 0.35) < 1e-3
    assert o.max_torque <= spec.torque_limit and o.friction_needed <= spec.friction + 1e-3
    assert 0 < o.zero_dynamics_slope <= spec.max_slope + 1e-3 and sol.exists
    assert sol.swing[1:-1, 1].min() > 0                       # the swing foot off the ground in between


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["hzd-adrc", "hzd-pd"])
def test_gait_check_finds_the_shipped_orbit_exponentially_stable(cli, tmp_path, shipped, controller):
    res = cli("gait", "check", "planar_walk", "--set", f"controller.name={controller}",
              "--json", tmp_path / "c.json", "--quiet")
    assert res.returncode == 0, res.stderr
    out = json.loads((tmp_path / "c.json").read_text())
    assert out["stable"] is True and out["largest_modulus"] < 1.0
    assert out["residual"] < 0.01 and out["scatter"] < 0.05
    if controller == "hzd-pd":        # exact on the nominal model: the designed orbit itself
        assert abs(out["step_time_s"] - shipped[0].orbit.step_time_s) < 0.02 * shipped[0].orbit.step_time_s


def test_gait_check_of_a_scenario_that_does_not_walk_is_one_line(cli):
    res = cli("gait", "check", "planar_walk", "--set", "controller.bandwidth=0.5", "--quiet")
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and "fell" in res.stderr


def test_the_reference_starts_on_the_orbit_and_switches_legs_at_touchdown():
    exp = build(Scenario.load("planar-walk-rigid"))
    ref = exp.reference
    y, dy, _, _ = ref.constraints.evaluate(exp.q0, exp.v0, 0)
    assert np.abs(y).max() < 1e-9 and np.abs(dy).max() < 1e-9
    assert np.allclose(exp.context.nominal.tip_positions(exp.q0)[:, 2], 0.0, atol=1e-9)
    run = run_scenario(Scenario.load("planar-walk-rigid", {"duration": 2.0}), None, None)
    assert run.exp.reference.touchdowns == run.metrics["steps"] == 2      # at about 0.8 and 1.6 s
