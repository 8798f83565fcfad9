"""The paper's Figs. 2-5 for any set of runs, as PNG and SVG (matplotlib, Agg).

fig2_velocity_estimate: left-knee velocity, each run's truth against its estimate, over the
                        run and zoomed on the start, and the estimation-error norm ||Delta||.
fig3_tracking:          left-knee angle against the reference, over the run and zoomed, and
                        the tracking-error norm ||Delta + sigma|| (driven coordinates).
fig4_coordinates:       every coordinate's position and velocity: reference and each run.
fig5_posture:           stick-figure postures at the paper's instants, reference and each run
                        (framework/report/stick_figure.py: Pinocchio forward kinematics).

Colours are biped_adrc.report.palette's, as in the meshcat view: the reference (in Fig. 2, the
truth) blue, the runs red, green, orange, ... in their order. In Fig. 2 each run is drawn
against its own truth: in a comparison every closed loop moves the robot differently, so
there is no one true velocity to draw the estimates against.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..analysis.metrics import error_norms, ultimate_bound
from ..core.errors import ConfigError
from ..core.extras import require
from . import palette, stick_figure

REFERENCE_COLOR = palette.REFERENCE
ZOOM_S = 0.6                                                   # the paper's zoom window
PAPER_INSTANTS = (0.17, 0.41, 0.65, 1.05, 2.01, 2.97, 3.29, 3.53)  # Fig. 5's snapshots, s
NAMES = ("fig2_velocity_estimate", "fig3_tracking", "fig4_coordinates", "fig5_posture")
FORMATS = ("png", "svg")
PNG_DPI = 100
PNG_COLORS = 96
STYLE = {"svg.fonttype": "none", "svg.hashsalt": "biped-adrc", "axes.grid": True, "grid.alpha": 0.3,
         "legend.fontsize": 8, "axes.titlesize": 10}


def run_figures(logs: dict, out_dir, progress=None) -> list[Path]:
    """Write Figs. 2-5 of ``logs`` (label -> RunLog) to ``out_dir`` as PNG and SVG; the paths.
    ``progress(k)`` is called after the k-th figure."""
    if not logs:
        raise ConfigError("no runs to draw")
    out = figure_folder(out_dir)
    plt = pyplot()
    first = next(iter(logs.values()))
    sketch, q_fill, index = stick_figure.figure_of_run(first.meta)
    units = coordinate_units(sketch.robot, first.meta["coordinates"])
    colors = run_colors(list(logs))
    draw = (lambda: fig2_velocity_estimate(plt, logs, colors, units),
            lambda: fig3_tracking(plt, logs, colors, units),
            lambda: fig4_coordinates(plt, logs, colors, units),
            lambda: fig5_posture(plt, logs, colors, sketch, q_fill, index, stick_figure.ground_height(first.meta)))
    paths = []
    with plt.rc_context(STYLE):
        for name, make in zip(NAMES, draw):
            paths += save_figure(plt, make(), out, name)
            if progress is not None:
                progress(len(paths) // len(FORMATS))
    return paths


def figure_folder(out_dir) -> Path:
    """``out_dir``, made if missing; a one-line error when it cannot be."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the figure folder ({exc.strerror})", str(out)) from None
    return out


def save_figure(plt, fig, out: Path, name: str) -> list[Path]:
    """``fig`` as out/name.png and .svg (closed after); the paths."""
    paths = []
    for fmt in FORMATS:
        path = out / f"{name}.{fmt}"
        try:
            if fmt == "png":
                save_png(fig, path)
            else:
                fig.savefig(path, metadata={"Date": None})
        except OSError as exc:
            raise ConfigError(f"cannot write the figure ({exc.strerror})", str(path)) from None
        paths.append(path)
    plt.close(fig)
    return paths


def save_png(fig, path: Path) -> None:
    """PNG with a palette of PNG_COLORS: line plots look the same at a quarter of the size."""
    from PIL import Image
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=PNG_DPI)
    image = Image.open(buffer).convert("RGB")
    image.quantize(colors=PNG_COLORS, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)


def pyplot():
    """matplotlib's pyplot on the Agg backend (no screen), or the one-line error of the
    [view] extra."""
    require("matplotlib", "figures (--plots, report)").use("Agg")
    return require("matplotlib.pyplot", "figures (--plots, report)")


def run_colors(labels: list[str]) -> dict[str, tuple[float, float, float]]:
    """Each run's colour: the palette's, by its place among the runs (as in the view)."""
    return {label: palette.run_color(i) for i, label in enumerate(labels)}


def coordinate_units(robot, names) -> list[str]:
    """'m' for a prismatic coordinate (the base x0, y0), 'rad' otherwise."""
    model = robot.model
    kinds = {model.names[j]: model.joints[j].shortname() for j in range(1, model.njoints)}
    return ["m" if "JointModelP" in kinds.get(c, "") else "rad" for c in names]


def left_knee(names) -> int:
    for cand in ("gamma_L", "knee_L", "FL_KFE"):
        if cand in names:
            return list(names).index(cand)
    knees = [i for i, c in enumerate(names) if "knee" in c.lower()]
    return knees[0] if knees else len(names) - 1


def fig2_velocity_estimate(plt, logs, colors, units):
    """Fig. 2: the left knee's velocity and its estimate, whole run and zoom; ||Delta|| (eq. 12's error)."""
    names = next(iter(logs.values())).meta["coordinates"]
    j = left_knee(names)
    unit = f"{units[j]}/s"
    rows = len(logs)
    fig = plt.figure(figsize=(10, 2.1 * rows + 3.2))
    grid = fig.add_gridspec(rows + 1, 2, width_ratios=(2.2, 1), height_ratios=(1,) * rows + (1.5,))
    for r, (label, log) in enumerate(logs.items()):
        t, truth, est = log["t"], log["v_true"][:, j], log["v_hat"][:, j]
        for c, zoom in enumerate((False, True)):
            a = fig.add_subplot(grid[r, c])
            a.plot(t, truth, color=REFERENCE_COLOR, lw=1.8, label="biped (truth)")
            a.plot(t, est, "--", color=colors[label], lw=1.1, label=f"{label} estimate")
            a.set_ylabel(f"{names[j]}' ({unit})")
            if zoom:
                _zoom(a, [(t, truth), (t, est)])
                a.set_title(f"{label}: zoom on the first {ZOOM_S:g} s")
            else:
                a.set_title(f"{label}: velocity of the left knee ({names[j]}), truth and estimate")
                a.legend(loc="upper right")
            if r == rows - 1:
                a.set_xlabel("time (s)")
    a = fig.add_subplot(grid[rows, :])
    _norm_panel(a, logs, colors, 0, "estimation error ||x - x_hat|| over all states (SI: m, rad, m/s, rad/s)")
    fig.tight_layout()
    return fig


def fig3_tracking(plt, logs, colors, units):
    """Fig. 3: the left knee against its reference, whole run and zoom; ||Delta + sigma||."""
    first = next(iter(logs.values()))
    names = first.meta["coordinates"]
    j = left_knee(names)
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), gridspec_kw={"height_ratios": (1.2, 1, 1.2)})
    for a in ax[:2]:
        a.plot(first["t"], first["q_ref"][:, j], color=REFERENCE_COLOR, lw=2, label="reference")
        for label, log in logs.items():
            a.plot(log["t"], log["q_true"][:, j], "--", color=colors[label], lw=1.1, label=label)
        a.set_ylabel(f"{names[j]} ({units[j]})")
        a.set_xlabel("time (s)")
    diverged = _diverged(logs)
    _keep_readable(ax[0], first["q_ref"][:, j], [log["q_true"][:, j] for log in logs.values()], diverged)
    ax[0].set_title(f"left knee ({names[j]}): reference and closed loop")
    ax[0].legend(loc="upper right", ncol=len(logs) + 1)
    ax[1].set_title(f"zoom on the first {ZOOM_S:g} s")
    _zoom(ax[1], [(first["t"], first["q_ref"][:, j])] + [(log["t"], log["q_true"][:, j]) for log in logs.values()],
          [True] + [not gone for gone in diverged])
    _norm_panel(ax[2], logs, colors, 1, "tracking error ||x - x*|| over the driven coordinates (SI: m, rad, m/s, rad/s)")
    fig.tight_layout()
    return fig


def fig4_coordinates(plt, logs, colors, units):
    """Fig. 4: every coordinate, position and velocity, reference and each run."""
    first = next(iter(logs.values()))
    names = first.meta["coordinates"]
    n = len(names)
    diverged = _diverged(logs)
    fig, ax = plt.subplots(n, 2, figsize=(10, 1.55 * n + 1.2), sharex=True, squeeze=False)
    for i, name in enumerate(names):
        for c, (key_ref, key, symbol, unit, what) in enumerate((("q_ref", "q_true", name, units[i], "position"),
                                                                ("v_ref", "v_true", f"{name}'", f"{units[i]}/s", "velocity"))):
            a = ax[i][c]
            ref = first[key_ref][:, i]
            a.plot(first["t"], ref, color=REFERENCE_COLOR, lw=1.8, label="reference")
            for label, log in logs.items():
                a.plot(log["t"], log[key][:, i], "--", color=colors[label], lw=1.0, label=label)
            a.set_ylabel(f"{symbol} ({unit})", fontsize=8)
            _keep_readable(a, ref, [log[key][:, i] for log in logs.values()], diverged)
            if i == 0:
                a.set_title(what)
    for a in ax[-1]:
        a.set_xlabel("time (s)")
    handles, labels = ax[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), bbox_to_anchor=(0.5, 0.0))
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return fig


def fig5_posture(plt, logs, colors, sketch, q_fill, index, ground):
    """Fig. 5: postures at the paper's instants, one row per run, each drawn over the
    reference's posture (thick, translucent) at the same instant."""
    first = next(iter(logs.values()))
    t = first["t"]
    instants = posture_instants(float(t[-1]) if len(t) else 0.0)
    reference = [sketch.segments(_config(q_fill, index, first["q_ref"], t, when)) for when in instants]
    postures = {}
    for label, log in logs.items():
        qs = [_config(q_fill, index, log["q_true"], log["t"], when) for when in instants]
        postures[label] = [None if q is None else sketch.segments(q) for q in qs]
    lo, hi = _posture_limits(reference, [s for shapes in postures.values() for s in shapes if s is not None], ground)
    rows, cols = len(logs), len(instants)
    panel_w = 1.5
    panel_h = panel_w * (hi[1] - lo[1]) / (hi[0] - lo[0])
    fig, ax = plt.subplots(rows, cols, figsize=(0.9 + panel_w * cols, 0.9 + (panel_h + 0.25) * rows),
                           squeeze=False, sharex=True, sharey=True)
    for r, (label, shapes) in enumerate(postures.items()):
        for c, (when, ref, run) in enumerate(zip(instants, reference, shapes)):
            a = ax[r][c]
            if ground is not None:
                a.axhline(ground, color="0.4", lw=1)
            for k, seg in enumerate(ref):
                a.plot(seg[:, 0], seg[:, 1], color=REFERENCE_COLOR, lw=5, alpha=palette.GHOST_OPACITY,
                       solid_capstyle="round", label="reference" if k == 0 else None)
            if run is None:
                a.text(0.5, 0.5, "run ended", transform=a.transAxes, ha="center", fontsize=8, color="0.3")
            else:
                for k, seg in enumerate(run):
                    a.plot(seg[:, 0], seg[:, 1], color=colors[label], lw=1.6, label=label if k == 0 else None)
            a.set_xlim(lo[0], hi[0])
            a.set_ylim(lo[1], hi[1])
            a.set_aspect("equal")
            a.tick_params(labelsize=7)
            if r == 0:
                a.set_title(f"t = {when:.2f} s", fontsize=9)
            if r == rows - 1:
                a.set_xlabel("x (m)", fontsize=8)
        ax[r][0].set_ylabel(f"{label}\nz (m)", fontsize=8, color=colors[label])
    entries = {}
    for a in ax.flat:
        for handle, name in zip(*a.get_legend_handles_labels()):
            entries.setdefault(name, handle)
    fig.legend(list(entries.values()), list(entries), loc="lower center", ncol=len(entries))
    fig.tight_layout(rect=(0, 0.5 / (0.9 + (panel_h + 0.25) * rows), 1, 1), w_pad=0.2, h_pad=0.4)
    return fig


def _posture_limits(reference, runs, ground):
    """Axis limits holding the reference and every run, a run that flew off excepted."""
    ref = np.concatenate([s.reshape(-1, 2) for s in reference])
    lo, hi = ref.min(axis=0), ref.max(axis=0)
    size = float(max(hi - lo))
    allowed_lo, allowed_hi = lo - 0.5 * size, hi + 0.5 * size
    for segs in runs:
        pts = segs.reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts):
            lo = np.minimum(lo, np.maximum(pts.min(axis=0), allowed_lo))
            hi = np.maximum(hi, np.minimum(pts.max(axis=0), allowed_hi))
    if ground is not None:
        lo[1] = min(lo[1], ground)
    margin = 0.06 * float(max(hi - lo))
    return lo - margin, hi + margin


def posture_instants(t_end: float) -> list[float]:
    """The paper's Fig. 5 instants within the run; eight evenly spaced ones for a short run."""
    inside = [t for t in PAPER_INSTANTS if t <= t_end]
    return inside if len(inside) >= 4 else [float(x) for x in np.linspace(0.0, t_end, 9)[1:]]


def _config(q_fill, index, q, t, when):
    """The full configuration at the sample nearest to ``when``; None once the run has ended
    (a diverged run) or where its sample is not finite."""
    if not len(t) or when > t[-1] + 0.5 * (t[-1] - t[0]) / max(len(t) - 1, 1):
        return None
    i = int(np.clip(np.searchsorted(t, when), 0, len(t) - 1))
    if i > 0 and abs(t[i - 1] - when) < abs(t[i] - when):
        i -= 1
    if not np.all(np.isfinite(q[i])):
        return None
    q_full = np.array(q_fill, dtype=float)
    q_full[index] = q[i]
    return q_full


def _norm_panel(a, logs, colors, which, title):
    """An error norm of every run on a log scale, the legend giving its ultimate bound."""
    for label, log in logs.items():
        t = log["t"]
        norm = error_norms(log)[which]
        if log.status() == "diverged":
            note = f"diverged at {t[-1]:.2f} s" if len(t) else "diverged"
        else:
            note = f"bound {ultimate_bound(t, norm):.3g}"
        a.plot(t, np.where((norm > 0) & np.isfinite(norm), norm, np.nan), color=colors[label], lw=1.1,
               label=f"{label} ({note})")
    a.set_yscale("log")
    a.set_title(title)
    a.set_xlabel("time (s)")
    a.set_ylabel("norm")
    a.legend(loc="upper right", ncol=2)


def _zoom(a, series, kept=None):
    """Limit the axes to the first ZOOM_S seconds of ``series`` ((t, y) pairs), the y range
    from the ``kept`` ones (default: all)."""
    a.set_xlim(0.0, ZOOM_S)
    kept = [True] * len(series) if kept is None else kept
    _fit_y(a, np.concatenate([np.asarray(y)[np.asarray(t) <= ZOOM_S] for (t, y), k in zip(series, kept) if k]), 0.06)
    a.set_xlabel("time (s)")


def _keep_readable(a, ref, series, diverged):
    """Leave a diverged run out of the y limits (its blow-up would flatten every other trace);
    its trace leaves the panel."""
    if not any(diverged):
        return
    _fit_y(a, np.concatenate([s for s, gone in zip(series, diverged) if not gone] + [ref]), 0.05)


def _fit_y(a, values: np.ndarray, pad: float) -> None:
    """y limits around the finite ``values``, widened by ``pad`` of their range each side."""
    values = values[np.isfinite(values)]
    if len(values):
        lo, hi = float(values.min()), float(values.max())
        margin = pad * (hi - lo) + 1e-9
        a.set_ylim(lo - margin, hi + margin)


def _diverged(logs) -> list[bool]:
    """For each run: whether it ended as 'diverged' (its blow-up is kept out of the y limits)."""
    return [log.status() == "diverged" for log in logs.values()]
