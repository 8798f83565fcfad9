"""`biped-adrc tune`: JSON keys, gains round trip into simulate, one-line errors."""

import json


def test_tune_riccati_json_and_gains_round_trip(cli, tmp_path):
    out, gains = tmp_path / "t.json", tmp_path / "g.toml"
    res = cli("tune", "--method", "riccati", "--json", out, "--gains-out", gains, "--quiet")
    assert res.returncode == 0, res.stderr
    d = json.loads(out.read_text())
    for key in ("method", "gains", "certified_tracking_bound", "alpha_q", "beta", "solver_status", "solve_time_s"):
        assert key in d
    assert set(d["gains"]) == {"H", "L", "K"} and len(d["gains"]["H"]) == 7
    assert d["certified_tracking_bound"] > 0 and d["alpha_q"] > 0 and d["solve_time_s"] > 0
    # the scenario's own GPI bandwidth (150 rad/s, p = 2) is what was certified: h1 = 5 * 150
    assert abs(d["gains"]["H"][0][0] - 750.0) < 1e-6
    sim = cli("simulate", "--gains", gains, "--duration", "0.5", "--json", tmp_path / "s.json", "--quiet")
    assert sim.returncode == 0, sim.stderr
    assert json.loads((tmp_path / "s.json").read_text())["run"]["status"] == "completed"


def test_tune_ellipsoid_reports_solver_status(cli, tmp_path):
    out = tmp_path / "e.json"
    res = cli("tune", "--method", "ellipsoid", "--json", out, "--quiet")
    assert res.returncode == 0, res.stderr
    d = json.loads(out.read_text())
    assert d["solver_status"] == "optimal" and d["solve_time_s"] > 0
    assert d["certified_tracking_bound"] > 0


def test_tune_bad_input(cli, tmp_path):
    res = cli("tune", "--method", "kalman")
    assert res.returncode == 2 and "installed: ackermann" in res.stderr and "Traceback" not in res.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[observer]\ngains = 3\n[extra]\n")
    res = cli("simulate", "--gains", bad, "--quiet")
    assert res.returncode == 2 and "bad.toml" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    # no stabilising Riccati solution: says why (the Hamiltonian's eigenvalues on the axis)
    res = cli("tune", "--method", "riccati", "--set", "tuning.f1=1e9", "--quiet")
    assert res.returncode == 2 and "imaginary axis" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    # an infeasible LMI: the solver's status and the multipliers tried
    res = cli("tune", "--method", "ellipsoid", "--set", "tuning.f1=1e9", "--set", "tuning.x_star_max=0.0", "--quiet")
    assert res.returncode == 2 and "infeasible" in res.stderr and "alpha" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    # Pi not Hurwitz: an unstable controller pair, the eigenvalues shown
    res = cli("tune", "--method", "ellipsoid", "--set", "controller.poles=[1.0, -2.0]", "--quiet")
    assert res.returncode == 2 and "Hurwitz" in res.stderr and "Traceback" not in res.stderr


def _check(cli, tmp_path, name, *extra):
    out = tmp_path / f"{name}.json"
    res = cli("tune", "--method", "ellipsoid", "--check", "--json", out, "--quiet", *extra)
    assert res.returncode == 0, res.stderr
    return json.loads(out.read_text())


def test_tune_check_and_synthesised_gains_on_the_paper_scenario(cli, tmp_path):
    """tune --check compares the measured ultimate bound with the certificate for the run's
    own disturbance; LMI-synthesised gains certify a smaller bound than Ackermann's and
    track the paper scenario no worse."""
    default = _check(cli, tmp_path, "default")
    synth = _check(cli, tmp_path, "synth", "--set", "tuning.synthesize=true")
    for d in (default, synth):
        c = d["check"]
        assert c["status"] == "completed" and len(c["f0"]) == 7 and min(c["f0"]) > 0
        assert c["ratio"] == c["measured_tracking_bound"] / c["certified_tracking_bound"]
        assert c["holds"] and c["ratio"] < 1.0
    assert synth["certified_tracking_bound"] < default["certified_tracking_bound"]
    assert synth["check"]["measured_tracking_bound"] <= default["check"]["measured_tracking_bound"]
    # the check simulated the designed gains: the default design is the scenario's own
    assert cli("simulate", "--json", tmp_path / "s.json", "--quiet").returncode == 0
    assert json.loads((tmp_path / "s.json").read_text())["run"]["tracking_bound"] == default["check"]["measured_tracking_bound"]
    res = cli("tune", "--method", "ackermann", "--check", "--quiet")
    assert res.returncode == 2 and "no certificate" in res.stderr and "Traceback" not in res.stderr


def test_bench_tuners_reports_the_three_solve_times(cli, tmp_path):
    out = tmp_path / "b.json"
    res = cli("bench", "--tuners", "--repeat", "1", "--json", out, "--quiet")
    assert res.returncode == 0, res.stderr
    d = json.loads(out.read_text())["tuners"]
    assert d["N"] == 49 and d["order"] == 2
    for key in ("riccati_coupled_ms", "ellipsoid_decoupled_s", "ellipsoid_coupled_s"):
        assert d[key] > 0 and key in d["targets"]
    # the coupled certificate bounds the whole tracking error with one disturbance budget:
    # it is the decoupled per-coordinate bound, not their root sum of squares
    assert d["ellipsoid_coupled_bound"] < d["ellipsoid_decoupled_bound"]
