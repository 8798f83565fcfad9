"""What a new user meets on the command line: odd input, runs that end early, output paths,
progress, help and error wording (each behaviour as the user sees it)."""

from __future__ import annotations

import fcntl
import json
import os
import pty
import struct
import termios

import numpy as np
import pytest

from biped_adrc.analysis.metrics import COLUMNS, summarize
from biped_adrc.apps import cli as cli_module
from biped_adrc.apps.common import format_table
from biped_adrc.core import loop
from biped_adrc.core.outcomes import LinkLost
from biped_adrc.plugins.transports.sim import SimTransport
from biped_adrc.run.scenario import Scenario, build


def one_line(res, *needles, code=2):
    assert res.returncode == code, (res.returncode, res.stdout, res.stderr)
    assert "Traceback" not in res.stderr
    err = res.stderr.strip()
    assert len(err.splitlines()) == 1, err
    for n in needles:
        assert n in err, (n, err)
    return err


# --- odd input ----------------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [("simulate", "--seed", "-1"), ("simulate", "--set", "seed=-1"),
                                  ("compare", "--seed", "-1"), ("tune", "--set", "seed=-1")])
def test_a_negative_seed_is_a_one_line_error(cli, argv):
    one_line(cli(*argv, "--quiet"), "seed", "non-negative integer")


def test_a_broken_toml_value_is_called_a_syntax_error(cli):
    one_line(cli("simulate", "--set", "observer.bandwidth=[1,2", "--quiet"), "--set observer.bandwidth",
             "TOML syntax error")


def test_a_plugin_key_is_named_as_every_other_place(cli):
    err = one_line(cli("simulate", "--set", "reference.period=0.0", "--quiet"))
    assert "built-in paper scenario: [reference] period: must be a positive number" in err
    err = one_line(cli("simulate", "--set", "observer.order=9", "--quiet"))
    assert "[observer] order: must be an integer from 0 to 6, got 9" in err


def test_a_long_period_names_what_the_user_set(cli):
    err = one_line(cli("simulate", "--set", "transport.control_period=1", "--quiet"), "control_period = 1 s")
    assert "physics_dt =" not in err                      # the user never set physics_dt


def test_a_missing_urdf_lists_each_folder_once(cli):
    err = one_line(cli("simulate", "--set", 'robot.urdf="nowhere.urdf"', "--quiet"), "nowhere.urdf", "not found")
    folders = err.split("looked in ")[1].rstrip(")").split(", ")
    assert len(folders) == len(set(folders))


def test_a_serial_run_without_a_port_says_what_to_give(cli):
    one_line(cli("hil", "--transport", "serial", "--quiet"), "[transport] port", "--port", "--emulate")


# --- runs that end early, and what is kept -----------------------------------------------------

def test_a_run_that_never_started_leaves_no_log(cli, tmp_path):
    log = tmp_path / "bad.mcap"
    one_line(cli("simulate", "--set", "transport.control_period=1", "--log", log, "--quiet"))
    assert not log.exists()


def test_a_diverged_run_exits_3_and_keeps_its_json(cli, tmp_path):
    out = tmp_path / "d.json"
    res = cli("simulate", "--set", "controller.bandwidth=2000", "--set", 'robot.torso="supported"',  # poles far
              "--json", out)                                                  # beyond 1 / T, on a stand: no fall
    assert res.returncode == 3, res.stderr
    run = json.loads(out.read_text())["run"]
    assert run["status"] == "diverged"
    line = [ln for ln in res.stderr.splitlines() if "diverged" in ln][0]
    assert line.startswith(f"at t={run['ended_at_s']:.3f} s: diverged: the simulated robot blew up in the step from "
                           f"t = {run['ended_at_s']:.3f} s"), line
    assert f"diverged at t={run['ended_at_s']:.3f} s" in res.stdout      # the table says the same time


def test_a_fallen_robot_exits_5_and_a_held_one_does_not_fall(cli, tmp_path):
    out = tmp_path / "f.json"
    res = cli("simulate", "--duration", "2", "--set", "actuation.limit=0.001", "--json", out)   # nothing holds it up
    assert res.returncode == 5, res.stderr
    run = json.loads(out.read_text())["run"]
    assert run["status"] == "fell" and run["ended_at_s"] < 1.0
    assert "fell: the simulated robot fell by t = " in res.stderr and "below the ground" in res.stderr
    held = cli("simulate", "--duration", "2", "--set", "actuation.limit=0.001", "--set", 'robot.torso="supported"',
               "--json", out)
    assert held.returncode == 0 and json.loads(out.read_text())["run"]["status"] == "completed", held.stderr



@pytest.mark.parametrize("transport, argv, code, status", [
    ("can", ["paper", "--set", "fall.torso_min_height=1.4"], 5, "fell"),     # under 1.4 m at the first check
    ("serial", ["--set", "robot.armature=0.0"], 3, "diverged"),               # the Brat's stiff motors, no rotor
])
def test_an_emulated_robot_that_falls_or_blows_up_ends_the_hil_run_so(cli, tmp_path, transport, argv, code, status):
    # Its emulator goes silent with it: the host asks why (emulator_process.Truth.ended)
    # instead of calling it a lost link after the liveness timeout.
    out = tmp_path / "h.json"
    res = cli("hil", *argv, "--transport", transport, "--emulate", "--duration", "1", "--json", out)
    assert res.returncode == code, res.stderr
    run = json.loads(out.read_text())["run"]
    assert run["status"] == status and run["ended_at_s"] < 0.1 and run["safe_stop"] is None
    assert f"{status}: the simulated robot " in res.stderr and "not answered" not in res.stderr

def test_a_safe_stop_exits_4(monkeypatch, tmp_path, capsys):
    read = SimTransport.read

    def losing(self, deadline=None):
        if self.reads == 40:
            raise LinkLost("the robot stopped answering")
        return read(self, deadline)
    monkeypatch.setattr(SimTransport, "read", losing)
    assert cli_module.main(["simulate", "--duration", "0.5", "--json", str(tmp_path / "s.json")]) == 4
    assert json.loads((tmp_path / "s.json").read_text())["run"]["status"] == "safe_stop"
    assert "at t=0.200 s: safe_stop: the robot stopped answering" in capsys.readouterr().err


def test_the_exit_statuses_are_documented(cli):
    res = cli("--help")
    for line in ("0  success", "2  bad input", "3  the run diverged", "4  the run ended in a safe stop", "5  the simulated robot fell", "130"):
        assert line in res.stdout, line
    assert "even if some diverged" in cli("compare", "--help").stdout.replace("\n", " ").replace("  ", " ")


def test_output_paths_are_checked_before_the_run(cli, tmp_path):
    res = cli("compare", "--json", tmp_path)                      # a folder where a file is wanted
    one_line(res, "--json", "is a folder")
    assert res.stdout == ""                                        # nothing ran
    res = cli("simulate", "--json", f"{tmp_path}/new/", "--quiet")  # a folder that does not exist yet
    one_line(res, "--json", "is a folder")
    assert not (tmp_path / "new").exists()
    (tmp_path / "a-file").write_text("")
    one_line(cli("simulate", "--plots", tmp_path / "a-file", "--quiet"), "--plots", "is a file")
    one_line(cli("simulate", "--log", tmp_path / "run.txt", "--quiet"), "run.txt", ".mcap, .npz")
    res = cli("tune", "--gains-out", tmp_path / "new" / "deep" / "g.toml")
    assert res.returncode == 0 and (tmp_path / "new" / "deep" / "g.toml").is_file(), res.stderr
    assert f"wrote the gains to {tmp_path / 'new' / 'deep' / 'g.toml'}" in res.stdout


# --- the quick start's examples -------------------------------------------------------------------

@pytest.mark.parametrize("transport", ["serial", "can"])
def test_an_emulated_hil_run_completes(cli, tmp_path, transport):
    out = tmp_path / "h.json"
    res = cli("hil", "--transport", transport, "--emulate", "--duration", "3", "--quiet", "--json", out)
    assert res.returncode == 0, res.stderr
    run = json.loads(out.read_text())["run"]
    assert run["status"] == "completed" and run["clock"] == "lockstep" and run["safe_stop"] is None
    assert run["against"] == "true state"


def test_simulate_reproduces_compares_rows(cli, tmp_path):
    rows = json.loads(cli("compare", "--duration", "2", "--json", "-").stdout)["runs"]
    for argv, label in ((("--observer", "st"), "st+adrc"), (("--set", "observer.name=st"), "st+adrc"),
                        (("--observer", "st", "--controller", "pid"), "st+pid"), (("--observer", "hosm"), "hosm+adrc")):
        run = json.loads(cli("simulate", "--duration", "2", *argv, "--json", "-").stdout)["run"]
        for key in ("estimation_bound", "tracking_bound", "u_total_variation"):
            assert run[key] == rows[label][key], (argv, key)


def test_metrics_say_what_they_are_against():
    exp = build(Scenario.load(None, {"duration": 0.2}))
    log = loop.run(exp)
    assert summarize(log)["against"] == "true state"
    log.arrays["q_true"][:] = np.nan                      # a real robot: no true state
    log.arrays["v_true"][:] = np.nan
    assert summarize(log)["against"] == "measured positions"


# --- help and output ------------------------------------------------------------------------------

def test_the_help_says_which_scenario_each_command_runs(cli):
    top = " ".join(cli("--help").stdout.split())
    assert "simulate, compare, tune and bench run the built-in paper scenario" in top and "brat-hil" in top
    hil = " ".join(cli("hil", "--help").stdout.split())
    assert "(default: the Brat on a stand)" in hil and "the built-in paper scenario" not in hil
    assert "length of the run, s" in hil and "simulated time" not in hil
    assert "{default," not in hil and "default,python" not in hil     # no undocumented choice


def test_hils_header_names_its_scenario_as_simulate_does(cli):
    res = cli("hil", "--transport", "serial", "--emulate", "--duration", "0.1")
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("# built-in scenario 'brat-hil'; transport serial")
    assert "/scenarios/" not in res.stdout


def test_tune_says_what_its_bound_assumes(cli):
    res = cli("tune", "--method", "ellipsoid")
    assert res.returncode == 0, res.stderr
    line = [ln for ln in res.stdout.splitlines() if ln.startswith("certified ultimate bound")][0]
    assert "assuming ||f~||^2 <= f0 + f1 ||x||^2 with f0 = 1, f1 = 0" in line


def test_a_table_aligns_whatever_the_names():
    row = {key: 1.0 for key, _, _ in COLUMNS}
    lines = format_table({"gpi+adrc": row, "gpi+adrc (2)": row}, COLUMNS).splitlines()
    assert len({len(line) for line in lines}) == 1, lines


def test_plugins_describe_wraps_and_shows_plain_text(cli):
    res = cli("plugins", "--describe", "gpi")
    assert res.returncode == 0, res.stderr
    assert "``" not in res.stdout
    assert max(len(line) for line in res.stdout.splitlines()[1:]) <= 100
    assert "  gains = []    (tuple[float, ...] | tuple[tuple[float, ...], ...])" in res.stdout


# --- progress -------------------------------------------------------------------------------------

def on_a_terminal(argv, cwd) -> str:
    """What ``biped-adrc argv`` shows on a 100-column terminal, as the terminal shows it."""
    pid, fd = pty.fork()
    if pid == 0:
        os.chdir(cwd)
        os.execvp("biped-adrc", ["biped-adrc", *map(str, argv)])
    fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))
    out = b""
    while True:
        try:
            data = os.read(fd, 4096)
        except OSError:
            break
        if not data:
            break
        out += data
    os.waitpid(pid, 0)
    return "\n".join(raw.split("\r")[-1] for raw in out.decode(errors="replace").replace("\r\n", "\n").split("\n"))


def test_each_run_draws_one_bar_that_ends_at_100(tmp_path):
    shown = on_a_terminal(["compare", "--duration", "0.3"], tmp_path)
    bars = [line for line in shown.splitlines() if "%" in line and "[" in line]
    assert [b.split()[0] for b in bars] == ["gpi+adrc", "st+adrc", "st+pid", "hosm+adrc"], shown
    assert all("100.0%" in b for b in bars)


class Bar:
    """A progress callback that notes what the loop tells it."""

    def __init__(self, interrupt_after: float | None = None):
        self.seen, self.closed, self.interrupt_after = [], False, interrupt_after

    def __call__(self, fraction):
        self.seen.append(fraction)
        if self.interrupt_after is not None and fraction > self.interrupt_after:
            raise KeyboardInterrupt

    def close(self):
        self.closed = True


def test_a_run_that_ends_early_leaves_its_bar_where_it_stopped():
    exp = build(Scenario.load(None, {"duration": 1.0}))
    read = exp.transport.read

    def losing(deadline=None):
        if exp.transport.reads == 30:
            raise LinkLost("gone")
        return read(deadline)
    exp.transport.read = losing
    bar = Bar()
    loop.run(exp, progress=bar)
    assert bar.seen[-1] == pytest.approx(30 / 201) and bar.closed        # 15 %, not 100 %
    bar = Bar(interrupt_after=0.3)
    with pytest.raises(KeyboardInterrupt):
        loop.run(build(Scenario.load(None, {"duration": 1.0})), progress=bar)
    assert bar.closed                                # its line ends before "interrupted" is printed


def test_report_and_a_view_page_show_their_progress(cli, tmp_path):
    assert cli("simulate", "--duration", "0.3", "--quiet", "--log", tmp_path / "run.npz").returncode == 0
    for argv, name in ((["report", "run.npz", "--out", "out"], "report"), (["view", "run.npz", "--html", "v.html"], "view")):
        bars = [line for line in on_a_terminal(argv, tmp_path).splitlines() if line.startswith(name) and "%" in line]
        assert len(bars) == 1 and "100.0%" in bars[0], bars
