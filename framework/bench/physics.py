"""One physics step timed: the Plant's (Python, or compiled with ``[contact] step =
"native"``) and MuJoCo's mj_step of the same robot (mujoco_twin.py), from the same start.
Each is a timer whose every call is one repeat, so that speed.py can interleave them."""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from biped_adrc.core.extras import require
from biped_adrc.model.contact import make_contact
from biped_adrc.model.plant import Plant
from biped_adrc.model.robot import Robot

from ..model import mjcf as mujoco_twin

BIPED = ("x0", "y0", "alpha", "beta_L", "beta_R", "gamma_L", "gamma_R")
KP, KD = 300.0, 5.0          # the stand-in joint PD of the benchmark start


def benchmark_start(robot: Robot):
    """(q0, v0, actuated, law) of the benchmarks: the free biped standing on both tips
    (legs spread +-0.3 rad, tips 1 mm deep; zeros for other robots), its joints actuated and
    held by a PD (the stand-in controller). Two loaded tips: the costly case of a step."""
    q0, v0 = np.zeros(robot.n), np.zeros(robot.n)
    if robot.names == BIPED:
        q0[3], q0[4] = 0.3, -0.3
        q0[1] = -robot.tip_positions(q0)[0, 2] - 0.001
    actuated = robot.joint_index if len(robot.joint_index) else np.arange(robot.n)

    def law(q, v):
        return -KP * (q[actuated] - q0[actuated]) - KD * v[actuated]
    return q0, v0, actuated, law


def plant_step_timer(robot: Robot | None = None, dt: float = 0.005, steps: int = 2000, contact: str = "compliant",
                     duration: float | None = None, native: bool = False) -> Callable[[], float]:
    """A timer of ``Plant.step(u, duration, dt)`` (duration = dt: one RK4 step per call) of the
    planar biped (or ``robot``) standing on the given ground, its joints held by a PD: each call
    is one repeat -- a fresh plant from the benchmark start, ``steps`` steps, only the steps
    timed -- and returns their mean wall time (us). ``native``: the compliant ground's compiled
    step (``[contact] step = "native"``), else its Python one."""
    robot = robot or Robot.from_urdf("planar_biped.urdf")
    duration = dt if duration is None else duration
    q0, v0, actuated, law = benchmark_start(robot)
    table = {"model": contact, **({"step": "native" if native else "python"} if contact == "compliant" else {})}
    make_contact(table, robot)          # a missing toolchain shows now, not in the first repeat
    clock = time.perf_counter_ns

    def one() -> float:
        plant = Plant(robot, make_contact(table, robot), actuated)
        plant.reset(q0, v0)
        total = 0
        for _ in range(steps):
            u = law(plant.q, plant.v)
            s = clock()
            plant.step(u, duration, dt)
            total += clock() - s
        return total / steps / 1e3
    return one


def mujoco_step_timer(dt: float = 0.005, steps: int = 2000, robot: Robot | None = None) -> Callable[[], float]:
    """A timer of ``mujoco.mj_step`` of the twin of ``robot`` (default the planar biped),
    standing as in :func:`plant_step_timer` with the same joint PD: each call is one repeat
    from that start, only mj_step timed, the mean (us). A robot without a twin raises
    mujoco_twin.NoTwin; without MuJoCo, MissingExtra."""
    mujoco = require("mujoco", "bench's MuJoCo figures")
    robot = robot or Robot.from_urdf("planar_biped.urdf")
    model, data = mujoco_twin.load(robot, dt)
    q0, v0, actuated, law = benchmark_start(robot)
    q0p, v0p = robot.to_pin(q0), robot.to_pin(v0)
    motor_order = np.argsort(robot.from_pin(np.arange(robot.n))[actuated])   # motors in joint order
    clock = time.perf_counter_ns
    step = mujoco.mj_step

    def one() -> float:
        mujoco.mj_resetData(model, data)
        data.qpos[:] = q0p
        data.qvel[:] = v0p
        total = 0
        for _ in range(steps):
            q, v = robot.from_pin(data.qpos.copy()), robot.from_pin(data.qvel.copy())
            data.ctrl[:] = law(q, v)[motor_order]
            s = clock()
            step(model, data)
            total += clock() - s
        return total / steps / 1e3
    return one


def mujoco_figure(dt: float, steps: int) -> dict:
    """How the MuJoCo figure is taken, for the benchmark's output."""
    import mujoco

    return {"mujoco": mujoco.__version__, "call": "mujoco.mj_step", "integrator": "RK4", "timestep_s": dt,
            "model": "the same robot written as MJCF (model/mjcf.py): one motor per actuated joint, a contact "
                     "sphere at each tip over a ground plane, MuJoCo's own soft contact",
            "start": f"standing on both tips (legs spread +-0.3 rad), joints held by a PD (kp {KP:g}, kd {KD:g})",
            "timed": f"mj_step alone, the mean over {steps} steps a repeat"}
