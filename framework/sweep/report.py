"""The figures of a robustness study (``biped-adrc report DIR`` on a sweep's folder).

For each axis, one figure: every metric against the axis, a band per run (the median and the
interquartile range over the samples that completed, log scale where the values span more
than a decade), and the fractions of samples that completed and that fell. A grid axis is
drawn at its values; a drawn (random) axis in bins of equal counts. With exactly two grid
axes, a heat map of each run's median tracking bound and fraction completed. PNG and SVG, with report.md
and a self-contained report.html, written whole or not at all (report.staged).
"""

from __future__ import annotations

import html
import json
import math

import numpy as np

from ..analysis.metrics import COLUMNS
from ..report import figures, palette
from ..report.runs import inline_svg, staged, write_text
from .run import cell
from .summary import FRACTIONS, SPREAD, fraction, stats, summarize, value_order

BINS = 6
HEADERS = {key: header for key, header, _ in COLUMNS}


class Axis:
    """An axis as drawn: a grid's or list's values (as table cells, run.cell) in the file's
    order, numbers by value; or a drawn axis in bins of equal counts."""

    def __init__(self, key: str, spec: dict, rows: list[dict]):
        self.key = key
        self.kind, values = next(iter(spec.items()))
        if self.kind in ("grid", "list"):
            cells = list(dict.fromkeys(cell(v) for v in values))
            self.categorical = not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in cells)
            self.values = cells if self.categorical else sorted(cells, key=value_order)
            self.labels = short_labels(self.values)
            long = any(len(label) > 8 or "\n" in label for label in self.labels)
            self.ticks = [str(k + 1) for k in range(len(self.values))] if long else self.labels
        else:
            self.categorical, self.values = False, None

    def points(self, rows: list[dict]) -> list[tuple[float, list[dict]]]:
        """(x, rows) along the axis: a position (categories) or value, else a bin's median."""
        if self.values is not None:
            at = [(k if self.categorical else v, [r for r in rows if r[self.key] == v]) for k, v in enumerate(self.values)]
            return [(x, rs) for x, rs in at if rs]
        ordered = sorted(rows, key=lambda r: r[self.key])
        chunks = [c for c in np.array_split(np.arange(len(ordered)), min(BINS, len(ordered))) if len(c)]
        return [(float(np.median([ordered[i][self.key] for i in c])), [ordered[i] for i in c]) for c in chunks]


def short_labels(values: list) -> list[str]:
    """Tick labels: numbers as they are; a table (its JSON text) as the keys that differ from
    value to value, one a line; a list as [a, b, c]."""
    parsed = [json.loads(v) if isinstance(v, str) and v[:1] in "[{" else v for v in values]
    tables = [p for p in parsed if isinstance(p, dict)]
    keys = list(dict.fromkeys(k for t in tables for k in t))
    varying = [k for k in keys if len({json.dumps(t.get(k)) for t in tables}) > 1] or keys

    def one(p) -> str:
        if isinstance(p, dict):
            return "\n".join(f"{k} {_num(p[k])}" for k in varying if k in p)
        if isinstance(p, list):
            return "[" + ", ".join(_num(x) for x in p) + "]"
        return _num(p)
    return [one(p) for p in parsed]


def _num(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def axis_figure(plt, rows: list[dict], axis: Axis, runs: list[str]):
    panels = [*SPREAD, *FRACTIONS]
    keyed = axis.categorical and axis.ticks != axis.labels     # long values: numbered, spelled out in a slot
    columns = 5
    rows_of_panels = -(-(len(panels) + keyed) // columns)
    fig, axes = plt.subplots(rows_of_panels, columns, figsize=(18.75, 3.75 * rows_of_panels), constrained_layout=True)
    axes = axes.ravel()
    for a in axes[len(panels):]:
        a.axis("off")
    for a, metric in zip(axes, panels):
        for i, run in enumerate(runs):
            points = axis.points([r for r in rows if r["run"] == run])
            xs = [x for x, _ in points]
            color = palette.run_color(i)
            if metric in FRACTIONS:            # markers shrinking run by run: equal fractions stay visible
                ys = [fraction(rs, metric) for _, rs in points]
                a.plot(xs, ys, "o-", color=color, label=run, markersize=max(3.0, 9.0 - 2.0 * i))
                continue
            s = [stats(r[metric] for r in rs if r["status"] == "completed") for _, rs in points]
            med = np.array([np.nan if x["median"] is None else x["median"] for x in s])
            lo = np.array([np.nan if x["q1"] is None else x["q1"] for x in s])
            hi = np.array([np.nan if x["q3"] is None else x["q3"] for x in s])
            a.plot(xs, med, "o-", color=color, label=run)
            a.fill_between(xs, lo, hi, color=color, alpha=0.2, linewidth=0)
        if metric in FRACTIONS:
            a.set_ylim(-0.05, 1.05)
            a.set_title(f"fraction {metric}")
        else:
            a.set_title(HEADERS.get(metric, metric))
            _log_if_decades(a, [r[metric] for r in rows if r["status"] == "completed"])
        a.set_xlabel(axis.key)
        if axis.categorical:
            a.set_xticks(range(len(axis.labels)), axis.ticks, fontsize=7)
    axes[0].legend(fontsize=8)
    if keyed:
        key = "\n".join(f"{k + 1}:  {label.replace(chr(10), ', ')}" for k, label in enumerate(axis.labels))
        axes[-1].text(0.0, 1.0, f"{axis.key}\n\n{key}", va="top", ha="left", fontsize=8, transform=axes[-1].transAxes)
    return fig


def heat_map(plt, rows: list[dict], grid_axes: list[Axis], runs: list[str]):
    """Per run (columns): the median tracking bound (log10, one colour scale for every run, the
    value written in each cell) and the fraction completed, over the two grid axes."""
    x_axis, y_axis = (a.key for a in grid_axes)
    xs, ys = grid_axes[0].values, grid_axes[1].values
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
            a.set_xticks(range(len(xs)), grid_axes[0].labels, fontsize=7)
            a.set_yticks(range(len(ys)), grid_axes[1].labels, fontsize=7)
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
    axes = [Axis(key, spec, rows) for key, spec in record.get("axes", {}).items()]
    runs = list(dict.fromkeys(r["run"] for r in rows)) or list(record.get("runs", []))
    grid_axes = [a for a in axes if a.kind == "grid"]
    plt = figures.pyplot()
    names = []
    steps = len(axes) + (len(grid_axes) == 2) + 2
    with staged(out_dir) as (folder, written), plt.rc_context(figures.STYLE):
        for axis in axes:
            names.append((f"axis_{_slug(axis.key)}", f"Every metric against {axis.key} ({axis.kind}): median and "
                                                     f"interquartile band per run over the samples that completed; "
                                                     f"fraction completed."))
            _save(plt, axis_figure(plt, rows, axis, runs), folder, names[-1][0], written)
            if progress is not None:
                progress(len(names) / steps)
        if len(grid_axes) == 2:
            names.append(("heat_map", f"Median tracking bound (log10) and fraction completed over {grid_axes[0].key} "
                                      f"x {grid_axes[1].key}, per run."))
            _save(plt, heat_map(plt, rows, grid_axes, runs), folder, "heat_map", written)
        summary = summarize(rows, [a.key for a in axes])
        written.append(folder / "report.md")
        write_text(written[-1], _markdown(record, summary, names, axes, runs))
        written.append(folder / "report.html")
        write_text(written[-1], _html(record, summary, names, folder, axes, runs))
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
        cells = [run, f"{g['samples']}", "—" if g["completed"] is None else f"{g['completed']:.2f}"]
        for m in ("estimation_bound", "tracking_bound"):
            s = g[m]
            cells.append("—" if s["median"] is None else f"{s['median']:.4g} [{s['q1']:.3g}, {s['q3']:.3g}], "
                                                          f"p95 {s['p95']:.3g}")
        out.append(cells)
    return out


HEAD = ["run", "samples", "completed", "est.bound median [q1, q3]", "trk.bound median [q1, q3]"]


def axis_rows(summary: dict, axis: Axis, runs: list[str]) -> list[list[str]]:
    """A grid's or list's table: per value, each run's median tracking bound and, in brackets,
    the fraction completed."""
    out = []
    for value, label in zip(axis.values, axis.labels):
        groups = summary["axes"][axis.key].get(str(value), {})
        cells = [label.replace("\n", ", ")]
        for run in runs:
            g = groups.get(run)
            median = None if g is None else g["tracking_bound"]["median"]
            cells.append("—" if g is None else f"{'—' if median is None else f'{median:.3g}'} ({g['completed']:.2f})")
        out.append(cells)
    return out


def _markdown(record: dict, summary: dict, names, axes: list[Axis], runs: list[str]) -> str:
    described = "; ".join(f"`{a.key}` ({a.kind}: " + (" / ".join(label.replace("\n", ", ") for label in a.labels)
                                                      if a.values is not None else str(record["axes"][a.key][a.kind]))
                          + ")" for a in axes)
    samples = record.get("samples")
    lines = ["# Robustness study", "", f"Base scenario: `{record.get('base') or 'built-in paper scenario'}`; "
             f"{samples} sample{'s' if samples != 1 else ''} a point, seed {record.get('seed')}; axes: "
             f"{described or 'none'}.", "",
             "| " + " | ".join(HEAD) + " |", "|" + " --- |" * len(HEAD)]
    lines += ["| " + " | ".join(row) + " |" for row in summary_rows(summary)]
    for axis in axes:
        if axis.values is None:
            continue
        lines += ["", f"Median tracking bound (fraction completed) against `{axis.key}`:", "",
                  "| " + " | ".join([axis.key, *runs]) + " |", "|" + " --- |" * (len(runs) + 1)]
        lines += ["| " + " | ".join(row) + " |" for row in axis_rows(summary, axis, runs)]
    for name, caption in names:
        lines += ["", f"![{name}]({name}.png)", "", caption]
    return "\n".join(lines) + "\n"


def _html_table(head: list[str], rows: list[list[str]]) -> str:
    esc = html.escape
    return ("<table><thead><tr>" + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr></thead><tbody>"
            + "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>" for row in rows)
            + "</tbody></table>")


def _html(record: dict, summary: dict, names, folder, axes: list[Axis], runs: list[str]) -> str:
    esc = html.escape
    tables = _html_table(HEAD, summary_rows(summary)) + "".join(
        f"<p>Median tracking bound (fraction completed) against <code>{esc(a.key)}</code>:</p>"
        + _html_table([a.key, *runs], axis_rows(summary, a, runs)) for a in axes if a.values is not None)
    figures_html = "".join(f'<figure>{inline_svg((folder / f"{n}.svg").read_text())}<figcaption>{esc(c)}</figcaption>'
                           f"</figure>" for n, c in names)
    style = ("body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}"
             "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.25em .6em}"
             "figure svg{width:100%;height:auto}figcaption{font-size:.9em;color:#333}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>biped-adrc robustness study</title>"
            f"<style>{style}</style></head><body><h1>Robustness study</h1>{tables}{figures_html}</body></html>\n")
