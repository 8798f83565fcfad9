"""The speed figures of ``biped-adrc bench``, each taken beside its peer with the repeats
interleaved -- one repeat of every figure in turn, then the next round -- so that a machine
that slows down or speeds up during the run moves a figure and its peer alike; each figure is
the median of its repeats:

- the paper scenario end to end, the plant's physics step (Python and compiled) and MuJoCo's
  mj_step of the same robot (physics.py; how the MuJoCo figure is taken: ``mujoco_figure``);
  the scenario against MuJoCo's physics alone is its wall time over MuJoCo's step times the
  scenario's number of physics steps;
- the control tick against its bare calls (ticks.py), replayed on the last run's log.
"""

from __future__ import annotations

import numpy as np

from biped_adrc.model.contact.compliant_native import NativeToolchainMissing
from biped_adrc.model.mjcf import NoTwin

from . import physics, ticks

STEPS = 2000        # physics steps a repeat


def _percentiles(samples_ns: np.ndarray) -> tuple[float, float]:
    return float(np.median(samples_ns) / 1e3), float(np.percentile(samples_ns, 99) / 1e3)


def _step_timers(robot, dt: float, mujoco: bool, notes: list[str]) -> dict:
    """name -> timer of the physics steps measured here (a missing one leaves a note)."""
    timers = {"physics_step_us": physics.plant_step_timer(robot, dt, STEPS)}
    try:
        timers["physics_native_step_us"] = physics.plant_step_timer(robot, dt, STEPS, native=True)
    except NativeToolchainMissing as exc:
        notes.append(f"no native physics step: {exc}")
    if mujoco:
        try:
            timers["mujoco_step_us"] = physics.mujoco_step_timer(dt, STEPS, robot)
        except ImportError:
            notes.append("no MuJoCo figure: install the 'bench' extra, pip install 'biped-adrc[bench]'")
        except NoTwin as exc:
            notes.append(f"no MuJoCo figure for this robot: {exc}")
    return timers


def measure(scenario, repeat: int, mujoco: bool = True) -> tuple[dict, list[str], object]:
    """(figures, notes, experiment): the module docstring's figures over ``repeat`` interleaved
    rounds; ``notes`` says which could not be taken here and why; the last run's experiment."""
    notes: list[str] = []
    wall, exp, log = ticks.scenario_run(scenario)         # builds the native step before any timing
    physics_dt = getattr(exp.transport, "physics_dt", exp.context.period)
    robot = exp.plant_robot
    timers = _step_timers(robot, physics_dt, mujoco, notes)
    walls, steps = [], {name: [] for name in timers}
    for _ in range(repeat):
        wall, exp, log = ticks.scenario_run(scenario)
        walls.append(wall)
        for name, timer in timers.items():
            steps[name].append(timer())
    tick_ns, bare_ns = [], []
    for _ in range(repeat):
        tick_ns.append(ticks.tick_samples(exp, log, 1))
        bare_ns.append(ticks.bare_samples(exp, log, 1))
    tick_med, tick_p99 = _percentiles(np.concatenate(tick_ns))
    bare_med, _ = _percentiles(np.concatenate(bare_ns))
    wall = float(np.median(walls))
    sim_time = float(log["t"][-1] - log["t"][0])
    out = {"tick_median_us": tick_med, "tick_p99_us": tick_p99, "bare_calls_us": bare_med,
           "tick_overhead_ratio": tick_med / bare_med, "paper_scenario_wall_s": wall,
           "real_time_factor": sim_time / wall, "simulated_s": sim_time, "control_period": exp.context.period,
           "physics_dt": physics_dt, "repeats": repeat, "physics_native_step_us": None, "mujoco_step_us": None,
           **{name: float(np.median(v)) for name, v in steps.items()}}
    mj = out["mujoco_step_us"]
    if mj is not None:
        out["mujoco_figure"] = {**physics.mujoco_figure(physics_dt, STEPS),
                                "statistic": f"median of {repeat} repeats, interleaved with the plant's steps and "
                                             "the scenario's runs"}
        out["physics_vs_mujoco_ratio"] = out["physics_step_us"] / mj
        # The whole run -- observer, controller, log, physics -- against MuJoCo stepping the
        # same robot over the same simulated time, physics alone.
        out["mujoco_scenario_physics_s"] = mj * 1e-6 * sim_time / physics_dt
        out["scenario_vs_mujoco_physics_ratio"] = wall / out["mujoco_scenario_physics_s"]
        if out["physics_native_step_us"] is not None:
            out["physics_native_vs_mujoco_ratio"] = out["physics_native_step_us"] / mj
    return out, notes, exp
