"""The same loop on other set-ups: hip/knee actuation only, rigid ground, a supported torso,
third-party robots from example-robot-data (shipped scenarios, by name), and the sit-stand
reference."""

import json

import numpy as np
import pytest

from biped_adrc.analysis import metrics
from biped_adrc.core import loop
from biped_adrc.run.scenario import Scenario, build


def _run(over, observer=None, controller=None):
    return _run_named(None, over, observer, controller)


def _run_named(name, over, observer=None, controller=None):
    exp = build(Scenario.load(name, over), observer=observer, controller=controller)
    return exp, loop.run(exp)


def test_joints_mode_drives_only_hips_and_knees_and_the_paper_gait_falls():
    exp, log = _run({"duration": 1.5, "actuation.mode": "joints"})
    assert exp.context.actuated.tolist() == [3, 4, 5, 6]
    assert log["u"].shape[1] == 4
    r = metrics.summarize(log)
    # Without the paper's virtual base actuation nothing holds the torso up: it falls
    # (measured: the torso's centre of mass through the floor by t = 0.8 s).
    assert r["status"] == "fell" and 0.3 < r["ended_at_s"] < 1.5
    assert "'torso'" in log.events[-1]["detail"]


def test_rigid_contact_runs_the_paper_loop():
    exp, log = _run({"duration": 0.5, "contact": {"model": "rigid"}})
    assert metrics.summarize(log)["status"] in ("completed", "diverged")
    assert log.size > 10


def test_supported_torso_planar_biped_tracks_the_gait_in_the_air():
    exp, log = _run({"duration": 2.0, "robot.torso": "supported", "contact.model": "none"})
    assert exp.context.nominal.names == ("beta_L", "beta_R", "gamma_L", "gamma_R")
    r = metrics.summarize(log)
    assert r["status"] == "completed"
    assert r["tracking_bound"] < 0.3 and r["estimation_bound"] < 0.05


def test_supported_torso_on_the_ground_completes():
    exp, log = _run({"duration": 1.0, "robot.torso": "supported"})
    assert metrics.summarize(log)["status"] == "completed"
    assert np.nanmax(log["tip_forces"][:, :, 2]) > 0.0          # the swinging legs do touch the floor


def test_example_robot_data_bolt_supported_gpi_adrc():
    over = {"duration": 2.0, "robot": {"urdf": "example-robot-data:bolt", "torso": "supported"},
            "contact": {"model": "none"}}
    exp, log = _run(over)
    assert exp.context.nominal.names[:3] == ("FL_HAA", "FL_HFE", "FL_KFE")
    assert exp.names["observer"] == "gpi" and exp.names["controller"] == "adrc"
    r = metrics.summarize(log)
    assert r["status"] == "completed"
    # the joints follow the gait mapped onto bolt's hip/knee: tracking error well below the motion
    act = exp.context.actuated
    motion = np.ptp(log["q_ref"][:, act], axis=0).max()
    err = np.abs(log["q_true"] - log["q_ref"])[log["t"] > 1.0][:, act].max()
    assert err < 0.02 * motion
    assert r["estimation_bound"] < 0.1


def test_sit_stand_reference_runs():
    exp, log = _run({"duration": 2.0, "reference": {"name": "sit_stand"}})
    assert metrics.summarize(log)["status"] == "completed"


# --- robots from example-robot-data, shipped by name ---------------------------------------

ERD_SCENARIOS = ("bolt-stand", "bolt-ground", "talos-legs-stand")


def test_scenarios_lists_every_shipped_scenario_with_its_robot(cli):
    res = cli("scenarios", "--json", "-")
    assert res.returncode == 0, res.stderr
    rows = {r["name"]: r for r in json.loads(res.stdout)}
    assert set(ERD_SCENARIOS) | {"paper", "brat-hil"} <= set(rows)
    assert rows["bolt-ground"]["robot"] == "example-robot-data:bolt"
    assert rows["talos-legs-stand"]["robot"] == "example-robot-data:talos_reduced"
    assert all(r["description"] and "\n" not in r["description"] for r in rows.values())
    text = cli("scenarios").stdout.splitlines()
    assert len(text) == len(rows) and all(line.split()[0] in rows for line in text)


@pytest.mark.parametrize("name", ERD_SCENARIOS)
def test_a_shipped_robot_scenario_runs_by_name_with_no_overrides(cli, tmp_path, name):
    res = cli("simulate", name, "--duration", "2.0", "--json", tmp_path / "r.json", "--quiet")
    assert res.returncode == 0, res.stderr
    out = json.loads((tmp_path / "r.json").read_text())
    run = out["run"]
    assert run["status"] == "completed"                          # not diverged, fallen or stopped
    assert not [e for e in out["events"] if e["kind"] == "safe_stop"]
    assert all(np.isfinite(run[k]) for k in ("estimation_bound", "tracking_bound", "max_abs_u"))
    assert run["tracking_bound"] < 0.5 and run["estimation_bound"] < 0.1


def test_bolt_on_the_ground_starts_on_its_feet_and_walks_forward_without_sliding():
    exp, log = _run_named("bolt-ground", {"duration": 2.0})
    robot = exp.plant_robot
    assert robot.names[:6] == ("base_x", "base_y", "base_z", "base_yaw", "base_pitch", "base_roll")
    start = robot.tip_positions(log["q_true"][0])
    assert start[:, 2].min() == pytest.approx(0.0, abs=1e-9)   # the lower foot on the floor, not a set height
    r = metrics.summarize(log, tips=robot.tip_positions)
    assert r["status"] == "completed"
    x = log["q_true"][:, robot.names.index("base_x")]
    assert x[-1] > 0.5                                         # it walks
    assert r["stance_slip_m"] < 0.002                          # on its stance foot


def test_a_file_named_like_a_shipped_scenario_wins(cli, tmp_path, monkeypatch):
    (tmp_path / "bolt-stand").write_text("duration = 0.2\n[observer]\nbandwidth = 90.0\n")
    monkeypatch.chdir(tmp_path)
    res = cli("simulate", "bolt-stand", "--json", "-", "--quiet")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["scenario"] == "bolt-stand" and out["run"]["duration_s"] < 0.3
