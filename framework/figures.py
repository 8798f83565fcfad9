"""Figures in the manner of the paper's Figs. 2-4, for any set of runs (PNG, matplotlib Agg).

fig2_velocity_estimate: left-knee velocity, truth against each run's estimate, with a zoom,
                        and the estimation-error norm ||Delta|| over time.
fig3_tracking:          left-knee angle against the reference, with a zoom, and the
                        tracking-error norm ||Delta + sigma||.
fig4_coordinates:       every coordinate: reference and each run.
"""

from __future__ import annotations

from pathlib import Path


from .errors import ConfigError
from .metrics import error_norms

COLORS = {"gpi+adrc": "tab:blue", "st+adrc": "tab:red", "st+pid": "tab:orange", "hosm+adrc": "tab:purple"}
ZOOM_S = 0.6


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _knee(log) -> int:
    names = log.meta["coordinates"]
    for cand in ("gamma_L", "FL_KFE"):
        if cand in names:
            return names.index(cand)
    return len(names) - 1


def run_figures(logs: dict, out_dir) -> list[Path]:
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the figure folder ({exc.strerror})", str(out)) from None
    plt = _plt()
    first = next(iter(logs.values()))
    names = first.meta["coordinates"]
    j = _knee(first)
    t0 = first["t"]
    paths = []

    paths.append(_signal_figure(
        plt, logs, t0, first["v_true"][:, j], "biped (truth)", lambda log: log["v_hat"][:, j], 0,
        f"velocity of {names[j]}: truth and estimates", "estimation error ||x - x_hat||", "rad/s",
        out / "fig2_velocity_estimate.png"))
    paths.append(_signal_figure(
        plt, logs, t0, first["q_ref"][:, j], "reference", lambda log: log["q_true"][:, j], 1,
        f"{names[j]}: reference and closed loop", "tracking error ||x - x*|| (driven coordinates)", "rad",
        out / "fig3_tracking.png"))

    n = len(names)
    cols = 2
    rows = (n + 1) // cols
    fig, ax = plt.subplots(rows, cols, figsize=(10, 2.4 * rows), squeeze=False)
    for i, name in enumerate(names):
        a = ax[i // cols][i % cols]
        a.plot(t0, first["q_ref"][:, i], color="tab:green", lw=2, label="reference")
        for label, log in logs.items():
            a.plot(log["t"], log["q_true"][:, i], "--", color=COLORS.get(label), label=label)
        a.set_title(name, fontsize=9)
        a.grid(alpha=0.3)
    for i in range(n, rows * cols):
        ax[i // cols][i % cols].axis("off")
    ax[0][0].legend(fontsize=7)
    fig.supxlabel("time (s)")
    paths.append(_save(fig, out / "fig4_coordinates.png"))
    return paths


def _signal_figure(plt, logs, t0, target, target_label, signal, norm_index, title, norm_title, unit, path):
    """One coordinate's signal against a target, with a zoom on the start, over an error norm
    (0: estimation, 1: tracking) of every run."""
    fig, ax = plt.subplots(3, 1, figsize=(8, 9))
    for a in ax[:2]:
        a.plot(t0, target, color="tab:green", lw=2, label=target_label)
    for label, log in logs.items():
        c = COLORS.get(label)
        for a in ax[:2]:
            a.plot(log["t"], signal(log), "--", color=c, label=label)
        ax[2].plot(log["t"], error_norms(log)[norm_index], color=c, label=label)
    ax[0].set_title(title)
    ax[1].set_title("zoom")
    ax[1].set_xlim(0, ZOOM_S)
    ax[2].set_title(norm_title)
    ax[2].set_yscale("log")
    for a in ax:
        a.set_xlabel("time (s)")
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    ax[0].set_ylabel(unit)
    ax[1].set_ylabel(unit)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path
