"""The paper's ordering (section 8) on a shortened built-in scenario, through the CLI."""

import json

import pytest

RUN_KEYS = {"estimation_bound", "tracking_bound", "convergence_time_s", "rms_tracking", "max_abs_u", "u_total_variation"}


# The baselines as the paper runs them (its super-twisting differentiator, a PID and HOSM
# tuned for it) on the reference stepping in place: the table of docs/reproduction.md's
# "previous defaults".
PAPER_BASELINES = ("--set", "reference.speed=0.0", "--set", 'observers.st.variant="differentiator"',
                   "--set", "observers.st.lipschitz=1000.0", "--set", "controllers.pid.bandwidth=3.0",
                   "--set", "observers.hosm.lipschitz=3000.0")


def _compare(tmp_path_factory, *extra):
    import shutil
    import subprocess
    out = tmp_path_factory.mktemp("cmp") / "c.json"
    exe = shutil.which("biped-adrc")
    res = subprocess.run([exe, "compare", "--duration", "3.0", "--json", str(out), "--quiet", *extra],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def compare_json(tmp_path_factory):
    return _compare(tmp_path_factory)


@pytest.fixture(scope="module")
def differentiator_json(tmp_path_factory):
    return _compare(tmp_path_factory, *PAPER_BASELINES)


def test_compare_json_has_the_four_runs_with_their_metrics(compare_json):
    runs = compare_json["runs"]
    assert set(runs) == {"gpi+adrc", "st+adrc", "st+pid", "hosm+adrc"}
    for r in runs.values():
        assert RUN_KEYS <= set(r)


def test_gpi_adrc_tracks_at_least_3x_better_than_the_papers_st_pid(differentiator_json):
    r = differentiator_json["runs"]
    assert r["gpi+adrc"]["status"] == "completed"
    assert 3.0 * r["gpi+adrc"]["tracking_bound"] <= r["st+pid"]["tracking_bound"]


def test_gpi_adrc_tracks_best_against_the_tuned_baselines(compare_json):
    """The fair comparison (the ST observer, each baseline the best of a sweep): GPI+ADRC
    still tracks best of the four, 2.8x better than ST+PID (measured)."""
    r = compare_json["runs"]
    assert all(v["status"] == "completed" for v in r.values())
    best = r["gpi+adrc"]["tracking_bound"]
    assert all(best < v["tracking_bound"] for k, v in r.items() if k != "gpi+adrc")
    assert 2.0 * best <= r["st+pid"]["tracking_bound"]


def test_gpi_estimates_at_least_3x_better_than_the_st_differentiator(differentiator_json):
    r = differentiator_json["runs"]
    assert 3.0 * r["gpi+adrc"]["estimation_bound"] <= r["st+adrc"]["estimation_bound"]
    shared = differentiator_json["shared_trajectory_estimation"]
    assert 3.0 * shared["gpi"] <= shared["st"]


def test_the_st_observer_disturbance_estimate_makes_st_adrc_a_contender(compare_json, differentiator_json):
    """With rho0-hat from the equivalent output injection, eq. (13) cancels what the
    differentiator leaves to a PD: st+adrc tracks 10x better and within 2x of gpi+adrc."""
    obs, diff = compare_json["runs"], differentiator_json["runs"]
    assert obs["st+adrc"]["status"] == "completed"
    assert 10.0 * obs["st+adrc"]["tracking_bound"] <= diff["st+adrc"]["tracking_bound"]
    assert obs["st+adrc"]["tracking_bound"] <= 2.0 * obs["gpi+adrc"]["tracking_bound"]
    assert obs["st+adrc"]["convergence_time_s"] is not None


def test_simulate_json_and_plots(cli, tmp_path):
    res = cli("simulate", "--duration", "0.5", "--json", tmp_path / "s.json", "--plots", tmp_path / "fig")
    assert res.returncode == 0, res.stderr
    assert "virtual" in res.stdout                      # the paper mode says what it does
    run = json.loads((tmp_path / "s.json").read_text())["run"]
    assert RUN_KEYS <= set(run)
    for name in ("fig2_velocity_estimate.png", "fig3_tracking.png", "fig4_coordinates.png"):
        assert (tmp_path / "fig" / name).stat().st_size > 10_000


def test_plugins_lists_every_kind(cli):
    res = cli("plugins")
    assert res.returncode == 0
    for name in ("gpi", "st", "hosm", "adrc", "pid", "gait", "sit_stand", "sim", "ackermann"):
        assert name in res.stdout
    desc = cli("plugins", "--describe", "gpi")
    assert desc.returncode == 0 and "bandwidth" in desc.stdout and "rad/s" in desc.stdout
