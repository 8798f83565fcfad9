"""biped-adrc sweep: the sweep file, its samples and seeds, the results table, the executors
(local, Dask, Ray: the same rows on each), resuming a killed sweep, and the study's report."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from biped_adrc.analysis.metrics import METRIC_KEYS
from biped_adrc.core.errors import ConfigError
from biped_adrc.sweep import results as results_mod
from biped_adrc.sweep import spec as spec_mod
from biped_adrc.sweep.drive import run_sweep
from biped_adrc.sweep.summary import summarize

IN_CI = os.environ.get("CI", "").lower() == "true"

# 8 samples: 2 grid points x 4 draws of a random axis, two runs, short runs.
SMALL = """
runs = ["gpi+adrc", "st+pid"]
samples = 4
seed = 3
[scenario]
duration = 0.6
[axes]
"plant_perturbation.mass_scale" = {uniform = [0.7, 1.3]}
"contact.stiffness" = {grid = [5000.0, 20000.0]}
"""


def write(tmp_path, text, name="s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def needs(module: str):
    """Dask and Ray are optional extras; in CI (CI=true) missing one is a failure."""
    try:
        __import__(module)
    except ImportError:
        if IN_CI:
            pytest.fail(f"CI must install {module} (tests/run.sh installs the dask and ray extras)")
        pytest.skip(f"{module} is not installed")


def comparable(rows):
    """Rows without their wall times (the only column that depends on the machine)."""
    return sorted((tuple((k, v) for k, v in r.items() if k != "wall_s") for r in rows), key=lambda r: r[0][1])


# --- the sweep file ----------------------------------------------------------------------
def test_grids_multiply_lists_go_together_and_random_axes_are_drawn(tmp_path):
    spec = spec_mod.load(write(tmp_path, SMALL + '"transport.noise_std" = {list = [0.0, 0.001]}\n'
                                                '"transport.delay_ticks" = {list = [0, 1]}\n'))
    assert spec.size == 16                                     # 2 grid values x 2 list points x 4 samples
    drawn = [spec.sample(i) for i in range(spec.size)]
    assert [s.values["contact.stiffness"] for s in drawn] == [5000.0] * 8 + [20000.0] * 8
    assert [s.values["transport.noise_std"] for s in drawn] == ([0.0] * 4 + [0.001] * 4) * 2
    assert all(s.values["transport.delay_ticks"] == (s.values["transport.noise_std"] > 0) for s in drawn)
    assert all(0.7 <= s.values["plant_perturbation.mass_scale"] <= 1.3 for s in drawn)
    assert len({s.values["plant_perturbation.mass_scale"] for s in drawn}) == 16
    assert len({s.seed for s in drawn}) == 16


def test_a_samples_seed_and_values_come_from_the_sweep_seed_and_its_index_alone(tmp_path):
    spec = spec_mod.load(write(tmp_path, SMALL))
    again = spec_mod.load(write(tmp_path, SMALL, "again.toml"))
    for i in (7, 0, 3):                                   # any order, another process's spec
        assert spec.sample(i) == again.sample(i)
    other = spec_mod.load(write(tmp_path, SMALL.replace("seed = 3", "seed = 4"), "other.toml"))
    assert other.sample(0).seed != spec.sample(0).seed
    assert spec.sample(5).seed == spec_mod.sample_seed(3, 5)


@pytest.mark.parametrize("text, words", [
    ('"plant_perturbation.mass_scal" = {grid = [1.0]}',
     ["s.toml: [axes] plant_perturbation.mass_scal = 1.0: unknown key; allowed: com_shift"]),
    ('"nosuch.key" = {grid = [1]}', ["s.toml: [axes] nosuch.key = 1: unknown key"]),
    ('"observer.bandwidth" = {uniform = [1.0]}', ["s.toml: [axes] observer.bandwidth: uniform takes 2 numbers"]),
    ('"observer.bandwidth" = {normal = [1.0, 2.0, 3.0]}', ["normal takes 2 numbers"]),
    ('"observer.bandwidth" = {grid = []}', ["s.toml: [axes] observer.bandwidth: a grid of zero values"]),
    ('"observer.bandwidth" = {loguniform = [0.0, 2.0]}', ["loguniform = [a, b] needs 0 < a"]),
    ('"observer.bandwidth" = {sobol = [1.0, 2.0]}', ["'sobol' is not allowed; allowed: grid, list, uniform"]),
    ('"observer.bandwidth" = {list = [1.0, 2.0]}\n"controller.bandwidth" = {list = [3.0]}',
     ["s.toml: [axes]: lists go together and need one length: observer.bandwidth has 2 values, "
      "controller.bandwidth 1"]),
    ('"transport.delay_ticks" = {grid = [-1, 0]}', ["[axes] transport.delay_ticks = -1:", ">= 0"]),
])
def test_bad_axes_are_one_line_errors_before_anything_is_written(cli, tmp_path, text, words):
    path = write(tmp_path, 'runs = ["gpi+adrc"]\n[axes]\n' + text + "\n")
    res = cli("sweep", path, "--out", tmp_path / "out")
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "Traceback" not in res.stderr and all(w in res.stderr for w in words), res.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("text, words", [
    ('runs = ["gpi+nosuch"]', ["s.toml: runs: 'gpi+nosuch': unknown controller 'nosuch'; installed:"]),
    ('runs = ["gpi"]', ["a run is observer+controller"]),
    ('samples = 0', ["s.toml: samples: must be a whole number >= 1"]),
    ('base = "nosuch.toml"', ["s.toml: base: nosuch.toml: scenario file not found"]),
    ('sample = 3', ["s.toml: sample: unknown key; allowed: base, runs, samples"]),
    ('[scenario]\nduration = -1.0', ["s.toml: [scenario] duration: must be a positive number"]),
    ('certify = ["lmi"]', ["s.toml: certify: unknown tuner 'lmi'; installed:", "ellipsoid"]),
    ('certify = "ellipsoid"', ["s.toml: certify: must be a list of tuner names"]),
])
def test_bad_sweep_files_are_one_line_errors(tmp_path, text, words):
    with pytest.raises(ConfigError) as err:
        spec_mod.load(write(tmp_path, text + "\n"))
    assert all(w in str(err.value) for w in words), str(err.value)


def test_certify_sets_each_runs_certificate_beside_its_measured_bound(cli, tmp_path):
    """``certify``: every completed GPI+ADRC row carries the certified bound that ``tune
    --check`` gives for the same scenario; a run without GPI gains carries none; the summary
    says how often the certificate held."""
    path = write(tmp_path, 'runs = ["gpi+adrc", "st+pid"]\ncertify = ["ellipsoid"]\n[scenario]\nduration = 1.0\n'
                           '[axes]\n"plant_perturbation.mass_scale" = {grid = [0.8, 1.2]}\n')
    res = cli("sweep", path, "--out", tmp_path / "out", "--quiet", "--json", tmp_path / "s.json")
    assert res.returncode == 0, res.stderr
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    gpi = [r for r in rows if r["run"] == "gpi+adrc"]
    assert [r["certified_bound_ellipsoid"] is None for r in rows if r["run"] == "st+pid"] == [True, True]
    assert all(r["status"] == "completed" and r["certified_bound_ellipsoid"] > 0 for r in gpi)
    check = cli("tune", "--method", "ellipsoid", "--check", "--duration", "1.0", "--quiet", "--json", "-",
                "--set", "plant_perturbation.mass_scale=1.2")
    assert check.returncode == 0, check.stderr
    c = json.loads(check.stdout)["check"]
    assert math.isclose(gpi[1]["certified_bound_ellipsoid"], c["certified_tracking_bound"], rel_tol=1e-6)
    assert math.isclose(gpi[1]["tracking_bound"], c["measured_tracking_bound"], rel_tol=1e-9)
    summary = json.loads((tmp_path / "s.json").read_text())["summary"]["runs"]
    holds = sum(r["tracking_bound"] <= r["certified_bound_ellipsoid"] for r in gpi) / 2
    assert summary["gpi+adrc"]["holds_ellipsoid"] == holds and summary["st+pid"]["holds_ellipsoid"] is None


def test_a_missing_executor_names_its_extra(tmp_path, monkeypatch, capsys):
    from biped_adrc.apps import cli as cli_module
    path = write(tmp_path, 'runs = ["gpi+adrc"]\n[scenario]\nduration = 0.1\n')
    for module, extra, package in (("dask.distributed", "dask", "dask[distributed]"), ("ray", "ray", "ray")):
        monkeypatch.setitem(sys.modules, module, None)           # as if not installed: import fails
        assert cli_module.main(["sweep", str(path), "--out", str(tmp_path / "o"), "--executor", extra]) == 2
        err = capsys.readouterr().err
        assert f"--executor {extra} needs the '{package}' package: pip install 'biped-adrc[{extra}]'" in err, err
        assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("executor, address, module", [("dask", "tcp://127.0.0.1:9", "dask"),
                                                       ("ray", "127.0.0.1:9", "ray")])
def test_an_unreachable_address_is_one_line_and_writes_nothing(cli, tmp_path, executor, address, module):
    needs(module)
    path = write(tmp_path, 'runs = ["gpi+adrc"]\n[scenario]\nduration = 0.1\n')
    res = cli("sweep", path, "--out", tmp_path / "o", "--executor", executor, "--address", address)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert res.stderr.startswith(f"biped-adrc: error: --address {address}: "), res.stderr
    assert not (tmp_path / "o").exists()


# --- samples and rows --------------------------------------------------------------------
def test_a_failing_sample_is_a_row_with_its_status_never_the_end_of_the_sweep(tmp_path):
    spec = spec_mod.load(write(tmp_path, """
runs = ["gpi+adrc"]
[scenario]
duration = 1.0
"robot.torso" = "supported"
[axes]
"controller.bandwidth" = {list = [5.0, 2000.0, 5.0]}
"transport.dropout" = {list = [0.0, 0.0, 1.5]}
"""))
    rows = {r["sample"]: r for r in run_sweep(spec, tmp_path / "o", workers=2).rows}
    assert len(rows) == 3
    assert rows[0]["status"] == "completed" and rows[0]["error"] == ""
    wild = rows[1]                                      # poles far beyond 1 / T
    assert wild["status"] == "diverged" and "blew up" in wild["error"] and math.isinf(wild["tracking_bound"])
    broken = rows[2]                                    # a sample that cannot be built
    assert broken["status"] == "error" and "dropout" in broken["error"] and "[0, 1)" in broken["error"]
    assert all(broken[m] is None for m in METRIC_KEYS)            # null: no metric exists


def test_results_table_has_the_issue_columns_typed_by_the_sweep(tmp_path):
    spec = spec_mod.load(write(tmp_path, SMALL + '"transport.delay_ticks" = {list = [0, 1]}\n'
                                                '"contact.model" = {list = ["compliant", "compliant"]}\n'))
    run_sweep(spec, tmp_path / "o", workers=2)
    table = pq.read_table(tmp_path / "o" / "results.parquet")
    assert table.column_names == ["sample", "seed", "plant_perturbation.mass_scale", "contact.stiffness",
                                  "transport.delay_ticks", "contact.model", "run", "status", "error", *METRIC_KEYS,
                                  "wall_s"]
    types = {f.name: str(f.type) for f in table.schema}
    assert types["transport.delay_ticks"] == "int64" and types["contact.model"] == "string"
    assert types["contact.stiffness"] == "double" and table.num_rows == 32       # 16 samples x 2 runs
    kept = (tmp_path / "o" / "sweep.toml").read_text()
    assert "digest = " in kept and "version = " in kept and "[resolved]" in kept and '"observer.name" = "gpi"' in kept
    assert not (tmp_path / "o" / "journal").exists()       # all in results.parquet


def test_the_summary_is_the_medians_and_quartiles_of_the_rows(tmp_path):
    spec = spec_mod.load(write(tmp_path, SMALL))
    rows = run_sweep(spec, tmp_path / "o", workers=2).rows
    summary = summarize(rows, ["contact.stiffness"])
    mine = [r["tracking_bound"] for r in rows if r["run"] == "st+pid" and r["status"] == "completed"]
    s = summary["runs"]["st+pid"]["tracking_bound"]
    assert s["median"] == pytest.approx(np.median(mine)) and s["q1"] == pytest.approx(np.percentile(mine, 25))
    assert s["p95"] == pytest.approx(np.percentile(mine, 95)) and s["n"] == len(mine)
    point = summary["axes"]["contact.stiffness"]["20000.0"]["gpi+adrc"]
    assert point["samples"] == 4 and point["completed"] == 1.0



def test_the_summary_tells_falls_as_a_fraction_of_the_samples():
    # a fallen run's flag is 1 and its status "fell": over the completed samples the flag is
    # always 0, so the summary gives the fraction of the samples that fell instead
    statuses = ("completed", "fell", "fell", "diverged")
    rows = [{"sample": i, "run": "gpi+hzd-adrc", "status": status,
             **{m: float(status == "fell") if m == "fell" else 1.0 for m in METRIC_KEYS}} for i, status in enumerate(statuses)]
    g = summarize(rows, [])["runs"]["gpi+hzd-adrc"]
    assert g["fell"] == 0.5 and g["completed"] == 0.25 and g["tracking_bound"]["n"] == 1

# --- executors ---------------------------------------------------------------------------
def test_a_local_sweep_leaves_no_thread_so_the_next_one_forks_too(tmp_path):
    """The local pool forks only a single-threaded process; a pool's manager thread left
    running once made every later sweep of the process start fresh interpreters."""
    spec = spec_mod.parse({"runs": ["gpi+adrc"], "samples": 2, "scenario": {"duration": 0.1}}, "s.toml")
    before = threading.active_count()
    for i in range(2):
        run_sweep(spec, tmp_path / f"study{i}", "local", 2)
        assert threading.active_count() == before


def test_local_dask_and_ray_give_the_same_rows(tmp_path):
    needs("dask.distributed")
    needs("ray")
    spec = spec_mod.load(write(tmp_path, SMALL))
    tables = {}
    for executor, workers in (("local", 2), ("dask", 2), ("ray", 2), ("local", 1)):
        out = tmp_path / f"{executor}{workers}"
        tables[f"{executor}{workers}"] = comparable(run_sweep(spec, out, executor, workers).rows)
    assert len(tables["local2"]) == 16
    assert tables["dask2"] == tables["local2"]
    assert tables["ray2"] == tables["local2"]
    assert tables["local1"] == tables["local2"]


def test_the_cli_writes_the_summary_json_and_prints_the_medians(cli, tmp_path):
    path = write(tmp_path, SMALL)
    res = cli("sweep", path, "--out", tmp_path / "o", "--json", tmp_path / "s.json", "--workers", "2")
    assert res.returncode == 0, res.stderr
    assert "8 samples x 2 runs, executor local" in res.stdout and "gpi+adrc" in res.stdout
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["sweep"]["runs"] == ["gpi+adrc", "st+pid"] and set(summary["summary"]["axes"]) == {
        "plant_perturbation.mass_scale", "contact.stiffness"}
    quiet = cli("sweep", path, "--out", tmp_path / "q", "--quiet", "--workers", "2")
    assert quiet.returncode == 0 and quiet.stdout == "" and quiet.stderr == ""


# --- a folder holds one sweep; resuming ---------------------------------------------------
def test_a_used_folder_is_refused_unless_resuming_the_same_sweep(cli, tmp_path):
    path = write(tmp_path, SMALL.replace("samples = 4", "samples = 1"))
    assert cli("sweep", path, "--out", tmp_path / "o", "--quiet").returncode == 0
    before = (tmp_path / "o" / "results.parquet").read_bytes()
    again = cli("sweep", path, "--out", tmp_path / "o")
    assert again.returncode == 2 and "holds this sweep already; --resume continues it" in again.stderr
    other = write(tmp_path, SMALL.replace("samples = 4", "samples = 2"), "other.toml")
    for extra in ([], ["--resume"]):
        res = cli("sweep", other, "--out", tmp_path / "o", *extra)
        assert res.returncode == 2 and "holds another sweep" in res.stderr, res.stderr
    done = cli("sweep", path, "--out", tmp_path / "o", "--resume", "--quiet")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "o" / "results.parquet").read_bytes() == before     # nothing lost, nothing redone


def test_a_killed_sweep_resumes_and_recomputes_nothing_it_wrote(tmp_path):
    # Each sample runs on the realtime clock, so it takes at least its 0.25 s of wall time:
    # a kill after the second sample lands with most of the sweep still to do, on any machine.
    path = write(tmp_path, """
runs = ["gpi+adrc"]
samples = 10
[scenario]
duration = 0.25
"transport.clock" = "realtime"
[axes]
"transport.noise_std" = {uniform = [0.0, 0.001]}
""")
    out = tmp_path / "o"
    exe = [sys.executable, "-m", "biped_adrc.apps.cli"]
    proc = subprocess.Popen([*exe, "sweep", str(path), "--out", str(out), "--workers", "1", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 300
    while len(results_mod.read_journal(out / "journal")) < 2:
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read().decode() if proc.poll() else ""
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    written, _ = results_mod.read(out)
    assert 2 <= len(written) < 10, len(written)
    res = subprocess.run([*exe, "sweep", str(path), "--out", str(out), "--resume", "--quiet"],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert sorted(r["sample"] for r in table) == list(range(10))
    kept = {r["sample"]: r for r in table}
    for row in written:                    # the same wall_s: the row was kept, not run again
        assert kept[row["sample"]] == row


# --- the study's report ------------------------------------------------------------------
def test_report_draws_the_study_with_a_heat_map_for_two_grid_axes(cli, tmp_path):
    path = write(tmp_path, """
runs = ["gpi+adrc", "st+pid"]
[scenario]
duration = 0.3
[axes]
"plant_perturbation.mass_scale" = {grid = [0.8, 1.0, 1.2]}
"contact.stiffness" = {grid = [5000.0, 20000.0]}
""")
    assert cli("sweep", path, "--out", tmp_path / "o", "--quiet", "--workers", "2").returncode == 0
    res = cli("report", tmp_path / "o", "--json", tmp_path / "r.json")
    assert res.returncode == 0, res.stderr
    folder = tmp_path / "o" / "report"
    names = {p.name for p in folder.iterdir()}
    for stem in ("axis_plant_perturbation_mass_scale", "axis_contact_stiffness", "heat_map"):
        assert {f"{stem}.png", f"{stem}.svg"} <= names, names
    page = (folder / "report.html").read_text()
    assert page.count("<svg") >= 3 and "src=\"http" not in page           # self-contained
    md = (folder / "report.md").read_text()
    assert "gpi+adrc" in md and "st+pid" in md and "heat_map.png" in md
    assert set(json.loads((tmp_path / "r.json").read_text())["files"]) == {str(folder / n) for n in names}


def test_report_of_a_folder_that_is_not_a_sweep_is_one_line(cli, tmp_path):
    (tmp_path / "empty").mkdir()
    res = cli("report", tmp_path / "empty")
    assert res.returncode == 2 and "is not a sweep's folder (no sweep.toml)" in res.stderr, res.stderr
    assert not (tmp_path / "empty" / "report").exists()


def test_the_shipped_studies_are_valid_sweeps_by_name(tmp_path):
    names = spec_mod.shipped()
    assert set(names) == {"mass-inertia", "noise", "quantization", "delay", "pushes", "ground", "observer-noise",
                          "targets", "robust-targets", "robust-mass-inertia",
                          "walk-mass-inertia", "walk-pushes", "walk-noise", "walk-ground"}
    sizes = {name: spec_mod.load(name).size for name in names}        # each builds its sample 0
    assert sizes == {"mass-inertia": 35, "noise": 24, "quantization": 5, "delay": 6, "pushes": 6, "ground": 5,
                     "observer-noise": 72, "targets": 11, "robust-targets": 11, "robust-mass-inertia": 35,
                     "walk-mass-inertia": 24, "walk-pushes": 13, "walk-noise": 20, "walk-ground": 5}
    assert spec_mod.load("robust-targets").base == "robust" and spec_mod.load("mass-inertia").certify
    assert spec_mod.load("walk-pushes").base == "planar-walk"
    with pytest.raises(ConfigError, match="sweep file not found \\(nor a shipped study: delay, ground"):
        spec_mod.load(tmp_path / "nosuch.toml")


def test_tick_labels_of_tables_keep_what_differs():
    from biped_adrc.sweep.report import short_labels
    tables = [json.dumps({"model": "compliant", "stiffness": 5000.0, "damping": 60.0}),
              json.dumps({"model": "compliant", "stiffness": 50000.0, "damping": 60.0}), json.dumps({"model": "rigid"})]
    assert short_labels(tables) == ["model compliant\nstiffness 5000\ndamping 60",
                                    "model compliant\nstiffness 50000\ndamping 60", "model rigid"]
    assert short_labels([json.dumps([50.0, 0.0, 0.0]), 0.5, "soft"]) == ["[50, 0, 0]", "0.5", "soft"]


def test_a_sweep_whose_axes_complete_its_scenario_runs(cli, tmp_path):
    """[scenario] may hold part of a table the axes fill in (a push's link and time, its force
    an axis): the base alone is not a whole scenario, and the sweep still runs and records it."""
    path = write(tmp_path, 'runs = ["gpi+adrc"]\n[scenario]\nduration = 0.2\n"push.link" = "torso"\n"push.t" = 0.05\n'
                           '"push.duration" = 0.05\n[axes]\n"push.force" = {list = [[0.0, 0.0, 0.0], [50.0, 0.0, 0.0]]}\n')
    res = cli("sweep", path, "--out", tmp_path / "o", "--quiet")
    assert res.returncode == 0, res.stderr
    assert '"push.link" = "torso"' in (tmp_path / "o" / "sweep.toml").read_text()
