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
    assert d["certified_tracking_bound"] > 0 and d["alpha_q"] > 0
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
