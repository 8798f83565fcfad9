"""`biped-adrc bench`: speed figures measured side by side in one run.

- one control tick (GPI observer + ADRC for the 7-coordinate model, with the M(q) it needs,
  the reference and the saturation), replayed on the measurements of a real run;
- the bare Pinocchio + numpy calls that tick cannot avoid, and the ratio of the two;
- the 7-s paper scenario end to end: wall time and real-time factor;
- one physics step (RK4, same dt, same model, two tip contacts) against MuJoCo's mj_step.
"""

from __future__ import annotations

import platform
import time

import numpy as np
import pinocchio as pin

from biped_adrc import loop
from biped_adrc.scenario import build

from .common import add_scenario_args, load_scenario, write_json


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="measure tick cost, real-time factor and physics-step speed",
                       description="Benchmarks of the control tick, the paper scenario and the physics step, "
                                   "measured in one run on this machine (medians of repeats).")
    add_scenario_args(p)
    p.add_argument("--repeat", type=int, default=5, help="repeats of each measurement (default 5)")
    p.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo comparison")
    p.set_defaults(func=main)


def _percentiles(samples_ns: np.ndarray) -> tuple[float, float]:
    return float(np.median(samples_ns) / 1e3), float(np.percentile(samples_ns, 99) / 1e3)


def tick_replay(exp, log, repeat: int) -> np.ndarray:
    """Time each tick's control work on the recorded measurements (ns per tick)."""
    ctx = exp.context
    obs, ctl, ref, gain, sat = exp.observer, exp.controller, exp.reference, ctx.input_gain, exp.saturation
    t, y = log["t"], log["y"]
    samples = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        obs.reset(t[0], y[0])
        ctl.reset()
        gu = np.zeros(ctx.n)
        for k in range(1, len(t)):
            tk, yk = t[k], y[k]
            s = clock()
            est = obs.update(tk, yk, gu)
            r = ref.at(tk)
            g, g_inv = gain.at(yk)
            u = sat.apply(ctl.compute(tk, est, r, g_inv))
            ctl.saturated(u)
            gu = g @ u
            samples.append(clock() - s)
    return np.asarray(samples, dtype=float)


def bare_calls(exp, log, repeat: int) -> np.ndarray:
    """The irreducible work of a tick: M(q) by CRBA and its inverse (g = M^-1), the observer's
    state update (one small matmul and two outer products), the control law's matvec and g u."""
    robot = exp.context.nominal
    model, data = robot.model, robot.data
    n = robot.n
    order = getattr(exp.observer.params, "order", 2) + 3
    Ad = np.eye(order) * 0.9
    Bu = np.ones(order)
    Z = np.zeros((n, order))
    y = log["y"]
    samples = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        for k in range(1, len(y)):
            q = y[k]
            s = clock()
            M = pin.crba(model, data, q)
            Mi = np.linalg.inv(M)
            Z = Z @ Ad + np.multiply.outer(q, Bu) + np.multiply.outer(q, Bu)
            u = M @ q
            gu = Mi @ u
            samples.append(clock() - s)
    return np.asarray(samples, dtype=float)


def main(args) -> int:
    scenario = load_scenario(args)
    repeat = max(1, args.repeat)
    say = (lambda *a: None) if args.quiet else print

    exp = build(scenario)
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
    if not args.no_mujoco:
        try:
            result["mujoco_step_us"] = plant_mod.time_mujoco_step(physics_dt, 2000, repeat)
            result["physics_vs_mujoco_ratio"] = result["physics_step_us"] / result["mujoco_step_us"]
        except ImportError:
            result["mujoco_step_us"] = None
    say(f"control tick (gpi+adrc, n={exp.context.n}): median {tick_med:.1f} us, p99 {tick_p99:.1f} us")
    say(f"bare Pinocchio+numpy calls of a tick:  {bare_med:.1f} us  -> overhead ratio {tick_med / bare_med:.2f}")
    say(f"paper scenario ({sim_time:.1f} s simulated): wall {wall * 1e3:.1f} ms, real-time factor {sim_time / wall:.0f}x")
    say(f"physics step (RK4, dt={physics_dt * 1e3:g} ms): {result['physics_step_us']:.1f} us"
        + (f"; MuJoCo mj_step (RK4, same model): {result['mujoco_step_us']:.1f} us, ratio "
           f"{result['physics_vs_mujoco_ratio']:.2f}" if result.get("mujoco_step_us") else ""))
    write_json(args.json, result)
    return 0
