"""The figures of a robustness study (``biped-adrc report DIR`` on a sweep's folder).

For each axis, one figure: every metric against the axis, a band per run (the median and the
interquartile range over the samples that completed, log scale where the values span more
than a decade), and the fraction of samples that completed. A grid axis is drawn at its
values; a drawn (random) axis in bins of equal counts. With exactly two grid axes, a heat
map of each run's median tracking bound and fraction completed. PNG and SVG, with report.md
and a self-contained report.html, written whole or not at all (report.staged).
"""

from __future__ import annotations

import html
import math

import numpy as np

from .. import figures, palette
from ..metrics import COLUMNS
from ..report import inline_svg, staged, write_text
from .run import METRICS
from .summary import stats, summarize, value_order

BINS = 6
HEADERS = {key: header for key, header, _ in COLUMNS}


def axis_points(rows: list[dict], axis: str, kind: str) -> list[tuple[float | str, list[dict]]]:
    """(x, rows) along an axis: each value of a grid or list, else bins of equal counts
    (x the bin's median)."""
    if kind in ("grid", "list"):
        values = sorted({r[axis] for r in rows}, key=value_order)
        return [(v, [r for r in rows if r[axis] == v]) for v in values]
    ordered = sorted(rows, key=lambda r: r[axis])
    chunks = [c for c in np.array_split(np.arange(len(ordered)), min(BINS, len(ordered))) if len(c)]
    return [(float(np.median([ordered[i][axis] for i in c])), [ordered[i] for i in c]) for c in chunks]


def axis_figure(plt, rows: list[dict], axis: str, kind: str, runs: list[str]):
    panels = [*METRICS, "completed"]
    fig, axes = plt.subplots(2, 4, figsize=(15, 7), constrained_layout=True)
    axes = axes.ravel()
    for a, metric in zip(axes, panels):
        for i, run in enumerate(runs):
            points = axis_points([r for r in rows if r["run"] == run], axis, kind)
            xs = list(range(len(points))) if any(isinstance(x, str) for x, _ in points) else [x for x, _ in points]
            color = palette.run_color(i)
            if metric == "completed":          # markers shrinking run by run: equal fractions stay visible
                ys = [sum(r["status"] == "completed" for r in rs) / len(rs) for _, rs in points]
                a.plot(xs, ys, "o-", color=color, label=run, markersize=max(3.0, 9.0 - 2.0 * i))
                continue
            s = [stats(r[metric] for r in rs if r["status"] == "completed") for _, rs in points]
            med = np.array([np.nan if x["median"] is None else x["median"] for x in s])
            lo = np.array([np.nan if x["q1"] is None else x["q1"] for x in s])
            hi = np.array([np.nan if x["q3"] is None else x["q3"] for x in s])
            a.plot(xs, med, "o-", color=color, label=run)
            a.fill_between(xs, lo, hi, color=color, alpha=0.2, linewidth=0)
        if metric == "completed":
            a.set_ylim(-0.05, 1.05)
            a.set_title("fraction completed")
        else:
            a.set_title(HEADERS.get(metric, metric))
            _log_if_decades(a, [r[metric] for r in rows if r["status"] == "completed"])
        a.set_xlabel(axis)
        if any(isinstance(x, str) for x, _ in axis_points(rows, axis, kind)):
            labels = [str(x) for x, _ in axis_points(rows, axis, kind)]
            a.set_xticks(range(len(labels)), labels, rotation=30)
    axes[0].legend(fontsize=8)
    axes[-1].axis("off")
    return fig


def heat_map(plt, rows: list[dict], grid_axes: list[str], runs: list[str]):
    """Per run (columns): the median tracking bound (log10, one colour scale for every run, the
    value written in each cell) and the fraction completed, over the two grid axes."""
    x_axis, y_axis = grid_axes
    xs = sorted({r[x_axis] for r in rows}, key=value_order)
    ys = sorted({r[y_axis] for r in rows}, key=value_order)
    cells = {}
    for run in runs:
        mine = [r for r in rows if r["run"] == run]
        bound, done = np.full((len(ys), len(xs)), np.nan), np.full((len(ys), len(xs)), np.nan)
        for yi, yv in enumerate(ys):
            for xi, xv in enumerate(xs):
                here = [r for r in mine if r[x_axis] == xv and r[y_axis] == yv]
                if here:
                    done[yi, xi] = np.mean([r["status"] == "completed" for r in here])
                m = stats(r["tracking_bound"] for r in here if r["status"] == "completed")["median"]
                bound[yi, xi] = np.nan if m is None else math.log10(max(m, 1e-12))
        cells[run] = (bound, done)
    finite = np.concatenate([b[np.isfinite(b)] for b, _ in cells.values()] + [np.zeros(0)])
    scale = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
    fig, axes = plt.subplots(2, len(runs), figsize=(4 * len(runs) + 1, 7), squeeze=False, constrained_layout=True)
    for j, run in enumerate(runs):
        for k, (grid, (lo, hi), label) in enumerate(((cells[run][0], scale, "log10 median trk.bound"),
                                                     (cells[run][1], (0.0, 1.0), "fraction completed"))):
            a = axes[k, j]
            a.grid(False)
            image = a.imshow(grid, origin="lower", aspect="auto", vmin=lo, vmax=hi)
            fig.colorbar(image, ax=a, label=label)
            for (yi, xi), value in np.ndenumerate(grid):
                if np.isfinite(value):
                    text = f"{10 ** value:.3g}" if k == 0 else f"{value:.2f}"
                    a.text(xi, yi, text, ha="center", va="center", fontsize=7,
                           color="white" if (value - lo) < 0.5 * (hi - lo) else "black")
            a.set_xticks(range(len(xs)), [str(x) for x in xs], rotation=30)
            a.set_yticks(range(len(ys)), [str(y) for y in ys])
            a.set_xlabel(x_axis)
            a.set_ylabel(y_axis)
            a.set_title(run)
    return fig


def _log_if_decades(a, values) -> None:
    finite = [v for v in values if v is not None and math.isfinite(v) and v > 0]
    if finite and max(finite) / min(finite) > 10.0:
        a.set_yscale("log")


def write_study_report(rows: list[dict], record: dict, out_dir, progress=None) -> list:
    """The study's figures, report.md and report.html in ``out_dir``; the paths."""
    axes = record.get("axes", {})
    kinds = {key: next(iter(spec)) for key, spec in axes.items()}
    runs = list(dict.fromkeys(r["run"] for r in rows)) or list(record.get("runs", []))
    grid_axes = [k for k, kind in kinds.items() if kind == "grid"]
    plt = figures.pyplot()
    names = []
    steps = len(kinds) + (len(grid_axes) == 2) + 2
    with staged(out_dir) as (folder, written), plt.rc_context(figures.STYLE):
        for key, kind in kinds.items():
            names.append((f"axis_{_slug(key)}", f"Every metric against {key} ({kind}): median and interquartile band "
                                                f"per run over the samples that completed; fraction completed."))
            _save(plt, axis_figure(plt, rows, key, kind, runs), folder, names[-1][0], written)
            if progress is not None:
                progress(len(names) / steps)
        if len(grid_axes) == 2:
            names.append(("heat_map", f"Median tracking bound (log10) and fraction completed over {grid_axes[0]} "
                                      f"x {grid_axes[1]}, per run."))
            _save(plt, heat_map(plt, rows, grid_axes, runs), folder, "heat_map", written)
        summary = summarize(rows, list(kinds))
        written.append(folder / "report.md")
        write_text(written[-1], _markdown(record, summary, names))
        written.append(folder / "report.html")
        write_text(written[-1], _html(record, summary, names, folder))
        if progress is not None:
            progress(1.0)
    return [p.name for p in written]


def _save(plt, fig, folder, name: str, written: list) -> None:
    for fmt in figures.FORMATS:
        path = folder / f"{name}.{fmt}"
        figures.save_png(fig, path) if fmt == "png" else fig.savefig(path, metadata={"Date": None})
        written.append(path)
    plt.close(fig)


def _slug(key: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in key).strip("_")


def summary_rows(summary: dict) -> list[list[str]]:
    out = []
    for run, g in summary["runs"].items():
        cells = [run, f"{g['samples']}", "--" if g["completed"] is None else f"{g['completed']:.2f}"]
        for m in ("estimation_bound", "tracking_bound"):
            s = g[m]
            cells.append("--" if s["median"] is None else f"{s['median']:.4g} [{s['q1']:.3g}, {s['q3']:.3g}], "
                                                          f"p95 {s['p95']:.3g}")
        out.append(cells)
    return out


HEAD = ["run", "samples", "completed", "est.bound median [q1, q3]", "trk.bound median [q1, q3]"]


def _markdown(record: dict, summary: dict, names) -> str:
    axes = ", ".join(f"`{k}` ({next(iter(v))} {list(v.values())[0]})" for k, v in record.get("axes", {}).items())
    lines = ["# Robustness study", "", f"Base scenario: `{record.get('base') or 'built-in paper scenario'}`; "
             f"{record.get('samples')} samples a grid point, seed {record.get('seed')}; axes: {axes or 'none'}.", "",
             "| " + " | ".join(HEAD) + " |", "|" + " --- |" * len(HEAD)]
    lines += ["| " + " | ".join(row) + " |" for row in summary_rows(summary)]
    for name, caption in names:
        lines += ["", f"![{name}]({name}.png)", "", caption]
    return "\n".join(lines) + "\n"


def _html(record: dict, summary: dict, names, folder) -> str:
    esc = html.escape
    head = "".join(f"<th>{esc(h)}</th>" for h in HEAD)
    body = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>" for row in summary_rows(summary))
    figures_html = "".join(f'<figure>{inline_svg((folder / f"{n}.svg").read_text())}<figcaption>{esc(c)}</figcaption>'
                           f"</figure>" for n, c in names)
    style = ("body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}"
             "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.25em .6em}"
             "figure svg{width:100%;height:auto}figcaption{font-size:.9em;color:#333}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>biped-adrc robustness study</title>"
            f"<style>{style}</style></head><body><h1>Robustness study</h1><table><thead><tr>{head}</tr></thead>"
            f"<tbody>{body}</tbody></table>{figures_html}</body></html>\n")
