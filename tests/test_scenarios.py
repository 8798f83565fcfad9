"""The same loop on other set-ups: hip/knee actuation only, rigid ground, a supported torso,
a third-party biped from example-robot-data, and the sit-stand reference."""

import numpy as np

from biped_adrc import loop, metrics
from biped_adrc.scenario import Scenario, build


def _run(over, observer=None, controller=None):
    exp = build(Scenario.load(None, over), observer=observer, controller=controller)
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
