"""`biped-adrc bench`: speed figures measured side by side in one run.

- one control tick (GPI observer + ADRC for the 7-coordinate model, with the M(q) it needs,
  the reference and the saturation), replayed on the measurements of a real run;
- the bare Pinocchio + numpy calls that tick cannot avoid, and the ratio of the two;
- the 7-s paper scenario end to end: wall time and real-time factor;
- one physics step (RK4, same dt, same model, two tip contacts), in Python and compiled
  (``[contact] step = "native"``), against MuJoCo's mj_step.

``bare_calls`` is a floor, not a model of the tick: each compiled operation the tick's
arithmetic needs, called once, with the same kernels the tick uses and no Python between
them. Counted: M(q) by CRBA with the gather that makes it full and symmetric (CRBA fills one
triangle), its inverse g = M^-1 (eq. 13), the observer's one state-update product (eq. 12),
the control law's product g^-1 nu (eq. 13) and g u for the observer, and a tick's share of
the reference's cubics (eq. 14), which the loop evaluates for a block of ticks in one batched
product (ReferenceSchedule; the tick is timed with its share of the block's evaluation too).
Not counted: element-wise vector arithmetic (the error terms of eq. 13, the saturation clip,
the hold-interval feed-forward), the reference's leg geometry for y0*, index permutations
and the allocation of result objects -- work a compiled tick would fold into the products
above.
"""

from __future__ import annotations

import platform
import time

import numpy as np
import pinocchio as pin

from biped_adrc import loop
from biped_adrc.contact.compliant_native import NativeToolchainMissing
from biped_adrc.errors import ConfigError
from biped_adrc.input_gain import inverse
from biped_adrc.reference_schedule import BLOCK_TICKS, ReferenceSchedule
from biped_adrc.scenario import build

from . import bench_pacing, bench_tuners
from .common import add_scenario_args, format_table, load_average, load_scenario, write_json


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="measure tick cost, real-time factor and physics-step speed; or a "
                                     "hardware backend's rate (--transport)",
                       description="Benchmarks of the control tick, the paper scenario and the physics step, "
                                   "measured in one run on this machine (medians of repeats). With --transport: "
                                   "the hil loop on an emulated backend instead, and its achieved rate, missed "
                                   "deadlines, period jitter, timeouts and CRC errors.")
    add_scenario_args(p)
    p.add_argument("--repeat", type=int, default=5, help="repeats of each measurement (default 5)")
    p.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo comparison")
    for _, add_args, _ in SECTIONS:
        add_args(p)
    p.set_defaults(func=main)


# --- the transport section: the hil loop on an emulated backend -------------------------------------
TRANSPORT_COLUMNS = [("rate_hz", "rate[Hz]", ".0f"), ("achieved_rate_hz", "achieved", ".1f"),
                     ("missed_deadlines", "missed", "d"), ("period_jitter_p99_ms", "p99.jit[ms]", ".3f"),
                     ("timeouts", "timeouts", "d"), ("crc_errors", "crc.err", "d"), ("steal_ms", "steal[ms]", ".0f"),
                     ("ticks", "ticks", "d")]


def add_transport_args(p) -> None:
    from .hil import add_realtime_arg
    p.add_argument("--transport", choices=["serial", "can"],
                   help="measure this backend's real-time rate, emulated: the hil loop (default scenario: the "
                        "Brat on a stand) against the Python board or the firmware on simavr (serial), or "
                        "emulated MIT actuators (can), each in a process of its own")
    p.add_argument("--firmware", choices=["python", "simavr"], default="python",
                   help="serial: the emulated board (default python)")
    p.add_argument("--baud", type=int, choices=[115200, 1000000], help="serial baud rate")
    p.add_argument("--rate", type=float, metavar="HZ", help="control rate (overrides transport.control_period)")
    p.add_argument("--sample", choices=["poll", "reply"],
                   help="sampling: transport.sample of can (docs/can.md) or serial (docs/protocol.md)")
    p.add_argument("--buses", type=int, metavar="N", help="can: spread the joints over N emulated buses")
    add_realtime_arg(p)


def transport_selected(args) -> bool:
    return args.transport is not None


def transport_bench(args) -> dict:
    """The hil loop on the emulated backend; one row of the rate table."""
    from .hil import apply_realtime, hil_scenario, run_paced, transport_overrides
    if args.scenario is None:
        args.scenario = hil_scenario()
    args.emulate = args.firmware if args.transport == "serial" else "default"
    extra = transport_overrides(args)
    if args.sample:
        extra["transport.sample"] = args.sample
    if args.transport == "can" and args.buses:
        if args.buses < 1:
            raise ConfigError(f"--buses {args.buses}: must be at least 1")
        extra["transport.channel"] = [f"bench-{i}" for i in range(args.buses)]
    priority = apply_realtime(args)
    exp, _, result = run_paced(load_scenario(args, extra), priority=priority)
    label = args.transport + ("/" + args.firmware if args.transport == "serial" else "")
    row = {"backend": label, "status": result["status"], "ended_at_s": result.get("ended_at_s", 0.0),
           **{k: result[k] for k, _, _ in TRANSPORT_COLUMNS}, "safe_stop": result["safe_stop"],
           "period_jitter_median_ms": result.get("period_jitter_median_ms"),
           "period_jitter_max_ms": result.get("period_jitter_max_ms"), "overruns": result["overruns"],
           "scenario": exp.scenario.source, "transport": exp.scenario.config.get("transport", {}),
           "load_average": load_average(),
           "realtime": bool(args.realtime)}
    if not args.quiet:
        print(format_table({label: row}, TRANSPORT_COLUMNS))
        if result["safe_stop"]:
            print(f"safe stop at t={result['safe_stop']['t']:.3f} s: {result['safe_stop']['why']}")
    return row


#: (name, add its arguments, (selected(args), run(args) -> dict)). With none selected the speed
#: figures below run; one more section is one more line here.
SECTIONS = [
    ("pacing", bench_pacing.add_args, (bench_pacing.selected, bench_pacing.run)),
    ("transport", add_transport_args, (transport_selected, transport_bench)),
    ("tuners", bench_tuners.add_args, (bench_tuners.selected, bench_tuners.run)),
]


def _percentiles(samples_ns: np.ndarray) -> tuple[float, float]:
    return float(np.median(samples_ns) / 1e3), float(np.percentile(samples_ns, 99) / 1e3)


def tick_replay(exp, log, repeat: int) -> np.ndarray:
    """Time each tick's control work on the recorded measurements (ns per tick). The
    reference comes from a ReferenceSchedule as in the loop; each block's evaluation is timed
    on its own and spread evenly over the block's ticks."""
    ctx = exp.context
    obs, ctl, gain, sat = exp.observer, exp.controller, ctx.input_gain, exp.saturation
    schedule = ReferenceSchedule(exp.reference, ctx.period, BLOCK_TICKS)
    t, y = log["t"], log["y"]
    samples = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        obs.reset(t[0], y[0])
        ctl.reset()
        gu = np.zeros(ctx.n)
        for k in range(1, len(t)):
            if (k - 1) % BLOCK_TICKS == 0:
                s = clock()
                schedule.fill(k)
                share = (clock() - s) / BLOCK_TICKS
            tk, yk = t[k], y[k]
            s = clock()
            est = obs.update(tk, yk, gu)
            r = schedule.at_tick(k)
            g, g_inv = gain.at(yk)
            u = sat.apply(ctl.compute(tk, est, r, g_inv))
            ctl.saturated(u)
            gu = g.dot(u)
            samples.append(clock() - s + share)
    return np.asarray(samples, dtype=float)


def bare_calls(exp, log, repeat: int) -> np.ndarray:
    """The floor of a tick (module docstring): CRBA and its symmetrising gather, the inverse
    g = M^-1, the observer's product, the law's g^-1 nu and g u, and a share of the
    reference's batched cubic (one product for BLOCK_TICKS ticks, spread over them)."""
    robot = exp.context.nominal
    model, data = robot.model, robot.data
    n = robot.n
    perm = robot.from_pin(np.arange(n))                 # declared -> Pinocchio index
    full = (np.minimum.outer(perm, perm) * n + np.maximum.outer(perm, perm)).astype(np.intp)
    states = (getattr(exp.observer.params, "order", 2) + 3) * n
    observer = np.full((states, states + 3 * n), 1e-3)   # eq. (12) discretised: [x; y_prev; y; gu] -> x
    w = np.zeros(states + 3 * n)
    cubics = np.full((BLOCK_TICKS + 1, 3 * n, 4), 0.1)   # (q*, v*, s(x*)) in (1, s, s^2, s^3), a block
    monomials = np.ones((BLOCK_TICKS + 1, 4, 1))
    y = log["y"]
    samples = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        for k in range(1, len(y)):
            if (k - 1) % BLOCK_TICKS == 0:
                s = clock()
                np.matmul(cubics, monomials)
                share = (clock() - s) / BLOCK_TICKS
            q = y[k]
            s = clock()
            M = pin.crba(model, data, q).ravel()[full]
            Mi = inverse(M)
            observer.dot(w)
            u = M.dot(q)
            Mi.dot(u)
            samples.append(clock() - s + share)
    return np.asarray(samples, dtype=float)


def main(args) -> int:
    chosen = [(name, run) for name, _, (selected, run) in SECTIONS if selected(args)]
    if chosen:
        results = {name: run(args) for name, run in chosen}
        write_json(args.json, results)
        return 0
    return speed(args)


def speed(args) -> int:
    """Tick cost, paper scenario real-time factor, physics step (the module docstring)."""
    scenario = load_scenario(args)
    repeat = max(1, args.repeat)
    say = (lambda *a: None) if args.quiet else print

    walls = []
    for _ in range(repeat):
        exp = build(scenario)
        s = time.perf_counter()
        log = loop.run(exp)
        walls.append(time.perf_counter() - s)
    wall = float(np.median(walls))
    sim_time = float(log["t"][-1] - log["t"][0])
    tick_med, tick_p99 = _percentiles(tick_replay(exp, log, repeat))
    bare_med, _ = _percentiles(bare_calls(exp, log, repeat))
    physics_dt = exp.transport.physics_dt if hasattr(exp.transport, "physics_dt") else exp.context.period
    result = {
        "tick_median_us": tick_med, "tick_p99_us": tick_p99, "bare_calls_us": bare_med,
        "tick_overhead_ratio": tick_med / bare_med,
        "paper_scenario_wall_s": wall, "real_time_factor": sim_time / wall,
        "control_period": exp.context.period, "physics_dt": physics_dt,
        "plugins": exp.names, "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(), "pinocchio": pin.__version__,
    }
    from biped_adrc import plant as plant_mod
    result["physics_step_us"] = plant_mod.time_plant_step(exp.plant_robot, physics_dt, 2000, repeat)
    try:
        result["physics_native_step_us"] = plant_mod.time_plant_step(exp.plant_robot, physics_dt, 2000, repeat,
                                                                     native=True)
    except NativeToolchainMissing as exc:
        result["physics_native_step_us"] = None
        say(f"(no native physics step: {exc})")
    if not args.no_mujoco:
        try:
            result["mujoco_step_us"] = plant_mod.time_mujoco_step(physics_dt, 2000, repeat)
            result["physics_vs_mujoco_ratio"] = result["physics_step_us"] / result["mujoco_step_us"]
            if result["physics_native_step_us"] is not None:
                result["physics_native_vs_mujoco_ratio"] = result["physics_native_step_us"] / result["mujoco_step_us"]
        except ImportError:
            result["mujoco_step_us"] = None
    say(f"control tick (gpi+adrc, n={exp.context.n}): median {tick_med:.1f} us, p99 {tick_p99:.1f} us")
    say(f"bare Pinocchio+numpy calls of a tick:  {bare_med:.1f} us  -> overhead ratio {tick_med / bare_med:.2f}")
    say(f"paper scenario ({sim_time:.1f} s simulated): wall {wall * 1e3:.1f} ms, real-time factor {sim_time / wall:.0f}x")
    mujoco = result.get("mujoco_step_us")
    say(f"physics step (RK4, dt={physics_dt * 1e3:g} ms): {result['physics_step_us']:.1f} us"
        + (f"; MuJoCo mj_step (RK4, same model): {mujoco:.1f} us, ratio "
           f"{result['physics_vs_mujoco_ratio']:.2f}" if mujoco else ""))
    if result["physics_native_step_us"] is not None:
        say(f"physics step, native ([contact] step = \"native\"): {result['physics_native_step_us']:.1f} us"
            + (f", ratio to MuJoCo {result['physics_native_vs_mujoco_ratio']:.2f}" if mujoco else ""))
    write_json(args.json, result)
    return 0
