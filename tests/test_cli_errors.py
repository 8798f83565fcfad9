"""Bad input: one line on stderr naming the file/key/value, exit status 2, no traceback."""

import os
import shutil
import subprocess
import sys

import pytest


def _scenario(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _assert_one_line_error(res, *needles):
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    err = res.stderr.strip()
    assert "Traceback" not in res.stderr
    assert len(err.splitlines()) == 1, err
    for n in needles:
        assert n in err, (n, err)


CASES = {
    "missing_urdf": ('[robot]\nurdf = "nowhere/robot.urdf"\n', ["nowhere/robot.urdf", "not found"]),
    "toml_syntax": ('duration = \n[robot\n', ["s.toml", "TOML syntax error"]),
    "unknown_top_key": ('durashun = 3.0\n', ["s.toml", "durashun", "allowed"]),
    "unknown_table_key": ('[robot]\nurdff = "x"\n', ["[robot]", "urdff", "allowed:", "initial", "q0"]),
    "unknown_plugin_key": ('[observer]\nname = "gpi"\nbandwith = 3.0\n', ["[observer]", "bandwith", "allowed"]),
    "unknown_observer": ('[observer]\nname = "kalman"\n', ["kalman", "installed", "gpi", "hosm", "st"]),
    "unknown_controller": ('[controller]\nname = "mpc"\n', ["mpc", "installed", "adrc", "pid"]),
    "zero_period": ('[transport]\ncontrol_period = 0.0\n', ["control_period", "positive"]),
    "negative_period": ('[transport]\ncontrol_period = -0.005\n', ["control_period", "positive"]),
    "nan_initial_state": ('[robot]\nq0 = [0.0, 1.37, nan, 0.0, 0.0, 0.0, 0.0]\n', ["[robot] q0", "NaN"]),
    "short_initial_state": ('[robot]\nq0 = [0.0, 1.37]\n', ["[robot] q0", "7 numbers"]),
    "bad_mode": ('[actuation]\nmode = "all"\n', ["[actuation] mode", "'paper', 'joints'"]),
    "non_hurwitz_gains": ('[observer]\nname = "gpi"\ngains = [1.0, -1.0, 1.0, 1.0, 1.0]\n', ["Hurwitz", "eigenvalues"]),
    "negative_duration": ('duration = -1.0\n', ["duration", "positive"]),
    "wrong_type_limit": ('[actuation]\nlimit = "high"\n', ["[actuation] limit", "'high' must be one of: float"]),
    "wrong_type_urdf": ('[robot]\nurdf = 3\n', ["[robot] urdf", "must be a string, got 3"]),
    "contact_not_a_table": ('contact = 3\n', ["s.toml: [contact]", "must be a table"]),
    "perturbation_not_a_table": ('plant_perturbation = 3\n', ["s.toml: [plant_perturbation]", "must be a table"]),
    "observer_not_a_table": ('observer = 3\n', ["s.toml: [observer]", "must be a table"]),
    "contact_model_a_list": ('[contact]\nmodel = ["rigid"]\n', ["[contact]", "['rigid'] is not allowed", "'compliant'"]),
    "observer_name_a_list": ('[observer]\nname = ["st"]\n', ["[observer] name", "must be one of: str"]),
    "other_observer_not_a_table": ('[observers]\nst = 3\n', ["s.toml: [observers.st]", "must be a table"]),
    "two_values_in_two_places": ('[controller]\nbandwidth = 20.0\n[controllers.adrc]\nbandwidth = 10.0\n',
                                 ["[controllers.adrc] bandwidth", "10.0 here and 20.0 in [controller]",
                                  "give it once"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scenario_is_a_one_line_error(cli, tmp_path, case):
    text, needles = CASES[case]
    if not text.startswith("duration"):
        text = "duration = 0.05\n" + text
    res = cli("simulate", _scenario(tmp_path, text), "--quiet")
    _assert_one_line_error(res, *needles)


def test_malformed_urdf(cli, tmp_path):
    (tmp_path / "bad.urdf").write_text("<robot name='x'><link name='a'>")
    res = cli("simulate", _scenario(tmp_path, '[robot]\nurdf = "bad.urdf"\n'), "--quiet")
    _assert_one_line_error(res, "bad.urdf")


def test_missing_scenario_file(cli, tmp_path):
    _assert_one_line_error(cli("simulate", tmp_path / "nope.toml"), "nope.toml", "not found")


def test_unknown_observer_flag_lists_installed(cli):
    _assert_one_line_error(cli("simulate", "--observer", "luenberger", "--quiet"), "luenberger", "installed: gpi")


def test_bad_override_syntax(cli):
    _assert_one_line_error(cli("simulate", "--set", "observer.bandwidth", "--quiet"), "KEY=VALUE")


def test_a_warning_is_one_line_without_a_source_location(tmp_path):
    """E.g. a CAN bus the configured rate overloads: said as the tool's own words (run without
    the fixture's PYTHONWARNINGS=ignore, as a user would)."""
    exe = shutil.which("biped-adrc")
    base = [exe] if exe else [sys.executable, "-m", "biped_adrc.apps.cli"]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    res = subprocess.run([*base, "hil", "--transport", "can", "--emulate", "--rate", "500", "--duration", "0.05",
                          "--quiet"], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert "biped-adrc: warning: CAN bus overloaded" in res.stderr, res.stderr
    assert ".py:" not in res.stderr and "Traceback" not in res.stderr
