"""The speed figures of ``biped-adrc bench``, each taken beside its peer with the repeats
interleaved -- one repeat of every figure in turn, then the next round -- so that a machine
that slows down or speeds up during the run moves a figure and its peer alike; each figure is
the median of its repeats:

- the paper scenario end to end, MuJoCo's mj_step of the same robot and the plant's physics
  step (compiled and Python), in that order in a round (physics.py; how the MuJoCo figure is
  taken: ``mujoco_figure``); the scenario against MuJoCo's physics alone is its wall time
  over MuJoCo's step times the scenario's number of physics steps, and each ratio to MuJoCo
  the median of the rounds' own ratios;
- the control tick against its bare calls (ticks.py), replayed on the last run's log.
"""

from __future__ import annotations

import numpy as np

from biped_adrc.core.extras import MissingExtra
from biped_adrc.model.contact.compliant_native import NativeToolchainMissing
from biped_adrc.model.mjcf import NoTwin

from . import physics, ticks

STEPS = 2000        # physics steps a repeat


def _percentiles(samples_ns: np.ndarray) -> tuple[float, float]:
    return float(np.median(samples_ns) / 1e3), float(np.percentile(samples_ns, 99) / 1e3)


def _step_timers(robot, dt: float, mujoco: bool, notes: list[str]) -> dict:
    """name -> timer of the physics steps measured here, MuJoCo's first: in a round it comes
    right after the scenario's run (a missing one leaves a note)."""
    timers = {}
    if mujoco:
        try:
            timers["mujoco_step_us"] = physics.mujoco_step_timer(dt, STEPS, robot)
        except MissingExtra as exc:
            notes.append(f"no MuJoCo figure: {exc}")
        except NoTwin as exc:
            notes.append(f"no MuJoCo figure for this robot: {exc}")
    try:
        timers["physics_native_step_us"] = physics.plant_step_timer(robot, dt, STEPS, native=True)
    except NativeToolchainMissing as exc:
        notes.append(f"no native physics step: {exc}")
    timers["physics_step_us"] = physics.plant_step_timer(robot, dt, STEPS)
    return timers


def _paired(numerators, denominators, scale: float = 1.0) -> float:
    """The median over the rounds of each round's ratio: a figure over the peer taken beside it."""
    return float(np.median(np.asarray(numerators) / (scale * np.asarray(denominators))))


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
        samples, compiled = ticks.tick_samples(exp, log, 1)
        tick_ns.append(samples)
        bare_ns.append(ticks.bare_samples(exp, log, 1))
    tick_med, tick_p99 = _percentiles(np.concatenate(tick_ns))
    bare_med, _ = _percentiles(np.concatenate(bare_ns))
    wall = float(np.median(walls))
    sim_time = float(log["t"][-1] - log["t"][0])
    out = {"tick_median_us": tick_med, "tick_p99_us": tick_p99, "bare_calls_us": bare_med,
           "tick_overhead_ratio": tick_med / bare_med, "tick_compiled": compiled, "paper_scenario_wall_s": wall,
           "real_time_factor": sim_time / wall, "simulated_s": sim_time, "control_period": exp.context.period,
           "physics_dt": physics_dt, "repeats": repeat, "physics_native_step_us": None, "mujoco_step_us": None,
           **{name: float(np.median(v)) for name, v in steps.items()}}
    if out["mujoco_step_us"] is not None:
        mj = steps["mujoco_step_us"]
        out["mujoco_figure"] = {**physics.mujoco_figure(physics_dt, STEPS),
                                "statistic": f"median of {repeat} repeats, each right after a run of the scenario "
                                             "and before the plant's steps; a ratio to it is the median of the "
                                             "repeats' own ratios"}
        out["physics_vs_mujoco_ratio"] = _paired(steps["physics_step_us"], mj)
        # The whole run -- observer, controller, log, physics -- against MuJoCo stepping the
        # same robot over the same simulated time, physics alone.
        physics_steps = sim_time / physics_dt
        out["mujoco_scenario_physics_s"] = out["mujoco_step_us"] * 1e-6 * physics_steps
        out["scenario_vs_mujoco_physics_ratio"] = _paired(walls, mj, 1e-6 * physics_steps)
        if out["physics_native_step_us"] is not None:
            out["physics_native_vs_mujoco_ratio"] = _paired(steps["physics_native_step_us"], mj)
    return out, notes, exp
