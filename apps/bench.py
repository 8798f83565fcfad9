"""`biped-adrc bench`: speed figures measured side by side in one run (framework/bench/).

With no section chosen: the control tick against its bare calls, the paper scenario's
real-time factor, one physics step (Python and compiled) against MuJoCo's. ``--pacing``:
the machine's pacing floor. ``--transport``: the hil loop on an emulated backend in real
time (after the floor, when --pacing is given too). ``--tuners``: the certificates' solve
times. ``--sweep``: a sweep's machinery against the runs it makes.
"""

from __future__ import annotations

import platform

import numpy as np
import pinocchio as pin

from biped_adrc.bench import pacing, sweeps, tuners
from biped_adrc.bench import speed as speed_figures
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.extras import MissingExtra, require
from biped_adrc.core.transport import DEVICE
from biped_adrc.run import transports
from biped_adrc.run.runner import physics_note, run_scenario, take_realtime_priority

from .common import (Progress, add_device_args, add_realtime_arg, add_scenario_args, add_transport_arg, check_outputs,
                     format_table, hil_scenario, load_average, load_scenario, transport_overrides, write_json)

PACING_RATE_HZ = 1000.0
PACING_DURATION_S = 10.0
PACING_COLUMNS = [("rate_hz", "rate[Hz]", ".0f"), ("achieved_rate_hz", "achieved", ".1f"),
                  ("missed_deadlines", "missed", "d"), ("period_jitter_p99_ms", "p99.jit[ms]", ".3f"),
                  ("late_over_0_2ms", "late>0.2ms", "d"), ("max_lateness_ms", "latest[ms]", ".3f"),
                  ("steal_ms", "steal[ms]", ".0f"), ("ticks", "ticks", "d")]
TRANSPORT_COLUMNS = [("rate_hz", "rate[Hz]", ".0f"), ("achieved_rate_hz", "achieved", ".1f"),
                     ("missed_deadlines", "missed", "d"), ("period_jitter_p99_ms", "p99.jit[ms]", ".3f"),
                     ("timeouts", "timeouts", "d"), ("crc_errors", "crc.err", "d"), ("steal_ms", "steal[ms]", ".0f"),
                     ("ticks", "ticks", "d")]


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="measure tick cost, real-time factor and physics-step speed; or the machine's "
                                     "pacing floor (--pacing), a hardware backend's real-time rate (--transport), "
                                     "the tuners' solve times (--tuners)",
                       description="Benchmarks measured in one run on this machine (medians of repeats), each "
                                   "beside its peer: the control tick and its bare calls, the paper scenario's "
                                   "real-time factor, the physics step and MuJoCo's. With --pacing: the realtime "
                                   "Pacer with empty ticks (the machine's floor). With --transport: the hil loop "
                                   "on an emulated backend in real time, its achieved rate, missed deadlines, "
                                   "period jitter, timeouts and CRC errors. With --tuners: the certificates' "
                                   "solve times.",
                       epilog="The physics step is timed in Python and compiled ([contact] step = \"native\"; skipped "
                              "with a note when g++ or Eigen's headers are missing) against MuJoCo's mj_step of the "
                              "same robot (a note instead for a robot MuJoCo's twin cannot copy). --transport runs "
                              "its backend on the realtime clock. See docs/reproduction.md and docs/backends.md.")
    add_scenario_args(p)
    p.add_argument("--repeat", type=int, default=5, help="repeats of each measurement (default 5)")
    p.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo comparison")
    p.add_argument("--pacing", action="store_true",
                   help="measure the pacing floor: the realtime Pacer with empty ticks at --rate (default "
                        f"{PACING_RATE_HZ:g} Hz) for --duration (default {PACING_DURATION_S:g} s), with --realtime if "
                        "given")
    add_transport_arg(p, "measure this device's real-time rate, emulated: the hil loop (default scenario: the "
                         "Brat on a stand) against its emulator, on the realtime clock")
    p.add_argument("--firmware", metavar="NAME",
                   help="the emulator, for a device with several ([transport] emulate, e.g. python or simavr)")
    add_device_args(p, ("baud", "sample"))
    p.add_argument("--rate", type=float, metavar="HZ", help="control rate (overrides transport.control_period)")
    p.add_argument("--buses", type=int, metavar="N", help="spread the joints over N emulated buses ([transport] "
                                                          "channel: N names)")
    add_realtime_arg(p)
    p.add_argument("--tuners", action="store_true",
                   help="measure the tuners instead: Riccati (18) for the coupled system, the decoupled and "
                        "the coupled invariant-ellipsoid SDPs with their line searches")
    p.add_argument("--sweep", action="store_true",
                   help=f"measure a sweep's machinery instead: {sweeps.SAMPLES} samples of the paper scenario (one run "
                        "each, then compare's four runs each) run one after the other, as a sweep on one local "
                        "worker (the overhead a sample, against one run), on the local pool and on a Dask "
                        "LocalCluster with every core (parallel efficiency), beside the machine's own efficiency")
    p.set_defaults(func=main)


def main(args) -> int:
    if args.repeat < 1:
        raise ConfigError(f"--repeat {args.repeat}: must be at least 1")
    check_outputs({"--json": args.json})
    say = (lambda *a: None) if args.quiet else print
    results = {}
    if args.pacing:
        results["pacing"] = pacing_floor(args, say)
    if args.transport:
        results["transport"] = transport_rate(args, say)
    if args.tuners:
        results["tuners"] = tuner_times(args, say)
    if args.sweep:
        results["sweep"] = sweep_costs(args, say)
    if not results:
        results = speed(args, say)
    write_json(args.json, results)
    return 0


def pacing_floor(args, say) -> dict:
    rate = PACING_RATE_HZ if args.rate is None else args.rate
    duration = PACING_DURATION_S if args.duration is None else args.duration
    if not (rate > 0 and np.isfinite(rate)):
        raise ConfigError(f"--rate {rate}: must be a positive number of Hz")
    if not (duration > 0 and np.isfinite(duration)):
        raise ConfigError(f"--duration {duration}: must be a positive number of seconds")
    row = pacing.measure(rate, duration, take_realtime_priority() if args.realtime else None)
    row.update(realtime=bool(args.realtime), load_average=load_average())
    say(format_table({"pacing": row}, PACING_COLUMNS))
    return row


def transport_rate(args, say) -> dict:
    """The hil loop on the emulated backend, on the realtime clock; one row of the rate table."""
    if args.scenario is None:
        args.scenario = hil_scenario()
    args.emulate = args.firmware or True
    args.clock = "realtime"
    if args.buses is not None and args.buses < 1:
        raise ConfigError(f"--buses {args.buses}: must be at least 1")
    buses = [f"bench-{i}" for i in range(args.buses)] if args.buses is not None else None
    extra = transport_overrides(args, "bench --transport", [("--buses", "channel", buses)])
    scenario = load_scenario(args, extra)
    transports.require(scenario, DEVICE, "bench --transport")
    run = run_scenario(scenario, realtime=args.realtime)
    result = run.result
    emulator = extra["transport.emulate"]
    label = args.transport + (f"/{emulator}" if isinstance(emulator, str) else "")
    row = {"backend": label, "status": result["status"], "ended_at_s": result.get("ended_at_s", 0.0),
           **{k: result[k] for k, _, _ in TRANSPORT_COLUMNS}, "safe_stop": result["safe_stop"],
           "period_jitter_median_ms": result.get("period_jitter_median_ms"),
           "period_jitter_max_ms": result.get("period_jitter_max_ms"), "overruns": result["overruns"],
           "scenario": run.exp.scenario.source, "transport": run.exp.scenario.config.get("transport", {}),
           "load_average": load_average(), "realtime": bool(args.realtime)}
    say(format_table({label: row}, TRANSPORT_COLUMNS))
    if result["safe_stop"]:
        say(f"safe stop at t={result['safe_stop']['t']:.3f} s: {result['safe_stop']['why']}")
    return row


def tuner_times(args, say) -> dict:
    out = tuners.measure(load_scenario(args), args.repeat)
    say(f"Riccati (18), coupled N={out['N']}: {out['riccati_coupled_ms']:.1f} ms a solve (target <= 50 ms), "
        f"{out['riccati_coupled_lambda_search_ms']:.0f} ms with the lambda search")
    say(f"ellipsoid SDPs (Lemma 3), {out['n']} decoupled with alpha searches: {out['ellipsoid_decoupled_s']:.2f} s "
        f"({out['ellipsoid_decoupled_solves']} solves; target <= 2 s)")
    say(f"ellipsoid SDP (Lemma 3), coupled N={out['N']} with its alpha search: {out['ellipsoid_coupled_s']:.2f} s "
        f"({out['ellipsoid_coupled_solves']} block solves; target <= 20 s)")
    return out


SWEEP_COLUMNS = [("per_sample_overhead_ratio", "overhead/run", ".3f"), ("local_parallel_efficiency", "eff.local", ".3f"),
                 ("dask_parallel_efficiency", "eff.dask", ".3f"), ("machine_parallel_efficiency", "eff.machine", ".3f"),
                 ("one_run_s", "run[s]", ".3f"), ("sequential_s", "seq[s]", ".2f")]
SWEEP_RUNS = {"one run a sample": ["gpi+adrc"], "four runs a sample": ["gpi+adrc", "st+adrc", "st+pid", "hosm+adrc"]}


def sweep_costs(args, say) -> dict:
    try:
        require("dask.distributed", "bench --sweep's Dask figure")
        dask = True
    except MissingExtra as exc:
        dask = False
        say(f"(no Dask figure: {exc})")
    rows = {}
    for label, runs in SWEEP_RUNS.items():        # every local figure before Dask starts a thread here
        bar = Progress(f"sweep bench, {label}, local", not args.quiet)
        try:
            rows[label] = sweeps.measure_local(runs, args.repeat, progress=bar)
        finally:
            bar.close()
    if dask:
        with sweeps.DaskBench() as dask_bench:
            for label, runs in SWEEP_RUNS.items():
                bar = Progress(f"sweep bench, {label}, dask", not args.quiet)
                try:
                    rows[label].update(dask_bench.measure(runs, args.repeat, progress=bar))
                finally:
                    bar.close()
    say(f"{sweeps.SAMPLES} samples of the paper scenario, {rows[label]['workers']} workers; overhead/run: what a "
        "sample costs outside its runs, over one run (target <= 0.05); eff.: sequential time over workers x the "
        "sweep's (target >= 0.85); eff.machine: the same runs split over forked processes, no sweep machinery")
    say(format_table(rows, SWEEP_COLUMNS))
    return rows


def speed(args, say) -> dict:
    """Tick cost, paper scenario real-time factor, physics step (framework/bench/speed.py)."""
    result, notes, exp = speed_figures.measure(load_scenario(args), args.repeat, mujoco=not args.no_mujoco)
    for note in notes:
        say(f"({note})")
    robot = exp.plant_robot
    result.update(plugins=exp.names, robot=list(robot.names),
                  machine=f"{platform.machine()} {platform.processor() or ''}".strip(),
                  python=platform.python_version(), pinocchio=pin.__version__)
    r = result
    sim_time, physics_dt, mujoco = r["simulated_s"], r["physics_dt"], r["mujoco_step_us"]
    how = "compiled" if r["tick_compiled"] else "Python"
    say(f"control tick ({exp.names['observer']}+{exp.names['controller']}, n={exp.context.n}, {how}): "
        f"median {r['tick_median_us']:.1f} us, p99 {r['tick_p99_us']:.1f} us")
    say(f"bare Pinocchio+numpy calls of a tick:  {r['bare_calls_us']:.1f} us  -> overhead ratio "
        f"{r['tick_overhead_ratio']:.2f}")
    say(f"scenario ({sim_time:.1f} s simulated): wall {r['paper_scenario_wall_s'] * 1e3:.1f} ms, real-time factor "
        f"{r['real_time_factor']:.0f}x")
    say(f"physics step (RK4, dt={physics_dt * 1e3:g} ms): {r['physics_step_us']:.1f} us"
        + (f"; MuJoCo mj_step: {mujoco:.1f} us, ratio {r['physics_vs_mujoco_ratio']:.2f}" if mujoco else ""))
    if r["physics_native_step_us"] is not None:
        say(f"physics step, native ([contact] step = \"native\"): {r['physics_native_step_us']:.1f} us"
            + (f", ratio to MuJoCo {r['physics_native_vs_mujoco_ratio']:.2f}" if mujoco else ""))
    if mujoco:
        say(f"scenario end to end ({physics_note(exp) or 'its physics'}) against MuJoCo's physics alone for the same "
            f"{sim_time:.1f} s ({r['mujoco_scenario_physics_s'] * 1e3:.1f} ms): ratio "
            f"{r['scenario_vs_mujoco_physics_ratio']:.2f}")
        fig = r["mujoco_figure"]
        say(f"MuJoCo figure: MuJoCo {fig['mujoco']} {fig['call']}, {fig['integrator']} at "
            f"{fig['timestep_s'] * 1e3:g} ms, {fig['model']}; {fig['start']}; {fig['timed']}, {fig['statistic']}")
    return result
