"""`biped-adrc bench`: the speed figures' JSON has the keys issue 2 names (values not judged here:
speed targets are read from a benchmark run, not asserted in tests)."""

import json


def test_bench_json_has_the_speed_figures(cli, tmp_path):
    out = tmp_path / "bench.json"
    res = cli("bench", "--repeat", "1", "--no-mujoco", "--json", out)
    assert res.returncode == 0, res.stderr
    d = json.loads(out.read_text())
    for key in ("tick_median_us", "tick_p99_us", "bare_calls_us", "tick_overhead_ratio", "paper_scenario_wall_s",
                "real_time_factor", "control_period", "physics_dt", "physics_step_us", "physics_native_step_us"):
        assert key in d, key
    assert d["control_period"] == 0.005 and d["tick_overhead_ratio"] == d["tick_median_us"] / d["bare_calls_us"]
    assert d["real_time_factor"] * d["paper_scenario_wall_s"] > 6.9      # 7 s simulated
    assert "overhead ratio" in res.stdout and "real-time factor" in res.stdout
    assert d["tick_compiled"] is True and "n=7, compiled)" in res.stdout      # gpi + adrc: the compiled tick


def test_bench_sweep_reports_overhead_and_efficiencies(cli, tmp_path):
    out = tmp_path / "sweep.json"
    res = cli("bench", "--sweep", "--repeat", "1", "--json", out)
    assert res.returncode == 0, res.stderr
    d = json.loads(out.read_text())["sweep"]
    assert set(d) == {"one run a sample", "four runs a sample"}
    for row in d.values():
        for key in ("per_sample_overhead_ratio", "local_parallel_efficiency", "machine_parallel_efficiency",
                    "dask_parallel_efficiency", "dask_cluster_start_s", "sequential_s", "one_run_s"):
            assert key in row, key
        assert row["samples"] == 16 and row["workers"] >= 1
        assert row["local_parallel_efficiency"] == row["local_parallel_efficiency"]       # a number, not NaN
    assert "overhead/run" in res.stdout and "eff.dask" in res.stdout
