"""The figures of a designed gait (``gait design --plots DIR``): the virtual constraints over
the phase, the limit cycle of the zero dynamics through the impact, and the friction and
normal force the stance foot needs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..report.figures import STYLE, figure_folder, pyplot, save_figure
from ..report.palette import run_color
from .gait import OUTPUTS, Gait
from .orbit import OrbitSolution

NAMES = ("gait_constraints", "gait_limit_cycle", "gait_friction")


def gait_figures(gait: Gait, sol: OrbitSolution, torso: int, weight: float, friction: float, out_dir) -> list[Path]:
    """Write the three figures to ``out_dir`` (PNG and SVG); the paths. ``torso``: the torso
    angle's index in the coordinates, ``weight`` m g, ``friction`` the design's mu."""
    out = figure_folder(out_dir)
    plt = pyplot()
    th = sol.theta
    paths = []
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(7, 4))
        for k, name in enumerate(OUTPUTS):
            ax.plot(th, [gait.desired(t)[0][k] for t in th], color=run_color(k), label=name)
        ax.plot(th, sol.q[:, torso], color="0.4", ls="--", label="torso alpha (follows)")
        ax.set(xlabel="phase theta, rad", ylabel="angle, rad",
               title="virtual constraints h_d(theta) over one step (Bezier, degree %d)" % gait.degree)
        ax.legend(fontsize=8)
        paths += save_figure(plt, fig, out, NAMES[0])

        fig, ax = plt.subplots(figsize=(6, 4.5))
        rate = sol.theta_dot
        ax.plot(th, rate, color=run_color(0), label="single support")
        ax.plot([th[-1], th[0]], [rate[-1], rate[0]], color=run_color(1), ls=":", marker="o",
                label=f"impact and relabelling: theta' x {sol.delta:.3f}")
        ax.set(xlabel="phase theta, rad", ylabel="phase rate theta', rad/s",
               title=f"limit cycle of the hybrid zero dynamics (return-map slope {sol.slope:.3f})")
        ax.legend(fontsize=8)
        paths += save_figure(plt, fig, out, NAMES[1])

        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
        need = np.abs(sol.force[:, 0]) / sol.force[:, 1]
        a1.plot(th, need, color=run_color(0), label="|F_x| / F_z needed")
        a1.axhline(friction, color="0.3", ls="--", label=f"design limit mu = {friction:g}")
        a1.set(ylabel="friction needed", title="the stance foot's force along the gait")
        a1.legend(fontsize=8)
        a2.plot(th, sol.force[:, 1] / weight, color=run_color(1))
        a2.set(xlabel="phase theta, rad", ylabel="F_z / weight")
        paths += save_figure(plt, fig, out, NAMES[2])
    return paths
