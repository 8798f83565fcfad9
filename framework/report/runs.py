"""The report of a set of runs: the paper's Figs. 2-5 (figures.py) and the comparison table of
`compare` (metrics.summarize over metrics.COLUMNS), as report.md and report.html.

report.md links the PNG figures next to it; report.html is one self-contained file with
the SVG figures inline.
"""

from __future__ import annotations

import html
import os
import re
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..analysis import metrics
from ..core.errors import ConfigError
from ..core.logs import open_log
from ..run import runner
from . import figures, palette
from .stick_figure import tips_of_run

_REF = palette.REFERENCE_NAME
_RUNS = f"each run in its colour ({', '.join(palette.RUN_NAMES[:2])}, ... in the order of the runs)"
CAPTIONS = {
    "fig2_velocity_estimate": f"Fig. 2 — velocity of the left knee: each run's truth ({_REF}) and its "
                              "estimate (dashed, in the run's colour), whole run and zoom on the start; bottom: "
                              "norm of the whole estimation error ||Delta|| (the paper's MSE) on a log scale.",
    "fig3_tracking": f"Fig. 3 — angle of the left knee: the reference ({_REF}) and {_RUNS}, dashed, whole run "
                     "and zoom; bottom: norm of the whole tracking error ||Delta + sigma|| "
                     "(the paper's MSE_tr) on a log scale.",
    "fig4_coordinates": f"Fig. 4 — every coordinate, position and velocity: the reference ({_REF}) and {_RUNS}.",
    "fig5_posture": "Fig. 5 — postures at the paper's instants, from Pinocchio forward kinematics of the "
                    f"scenario's robot: the reference (thick, {_REF}) and {_RUNS}.",
}
METRICS_NOTE = ("Ultimate bound = max of the error norm over the last second; estimation error over all "
                "states, tracking error over the driven coordinates' positions and velocities; convergence "
                "time = first time after which the tracking norm stays within twice its ultimate bound "
                "(— when it never comes down into that band); TV(u) = total variation of the applied command (chattering).")


def run_label(meta: dict, fallback: str = "run") -> str:
    """'observer+controller' from the run's plugins ('gpi+adrc', runner.run_label);
    ``fallback`` for a run whose meta does not name both."""
    plugins = meta.get("plugins") or {}
    observer, controller = plugins.get("observer"), plugins.get("controller")
    if not (isinstance(observer, str) and observer and isinstance(controller, str) and controller):
        return fallback
    return runner.run_label(observer, controller)


def labelled(logs, fallbacks=None) -> dict:
    """Runs keyed by their label, a repeated label numbered: 'gpi+adrc', 'gpi+adrc (2)'.
    How `report` and `view` name runs; ``fallbacks`` (one per log, e.g. the file names)
    label the runs whose meta names no plugins."""
    out = {}
    logs = list(logs)
    fallbacks = list(fallbacks) if fallbacks is not None else ["run"] * len(logs)
    for log, fallback in zip(logs, fallbacks):
        base = run_label(log.meta, fallback)
        label, k = base, 1
        while label in out:
            k += 1
            label = f"{base} ({k})"
        out[label] = log
    return out


def open_runs(paths) -> tuple[dict, dict]:
    """The run logs at ``paths``, labelled (``labelled``, the file names as fallbacks), and
    each label's file. A log without samples is a one-line error naming its file."""
    paths = [str(p) for p in paths]
    logs = []
    for path in paths:
        log = open_log(path)
        if log.size == 0:
            raise ConfigError("has no samples: the run never started", path)
        logs.append(log)
    runs = labelled(logs, [Path(p).stem for p in paths])
    return runs, dict(zip(runs, paths))


def markdown_table(results: dict[str, dict]) -> str:
    head = ["run", *(h.replace("|", "\\|") for _, h, _ in metrics.COLUMNS), "status"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for label, r in results.items():
        lines.append("| " + " | ".join([label, *_cells(r), _status(r)]) + " |")
    return "\n".join(lines)


def summaries(logs: dict) -> dict[str, dict]:
    """label -> metrics.summarize of each logged run (a log from before 0.2, which has no tip
    positions, has its stance slip by the robot of its scenario)."""
    return {label: metrics.summarize(log, tips=None if np.isfinite(log["tip_positions"]).any() else
                                     tips_of_run(log.meta)) for label, log in logs.items()}


def write_report(logs: dict, out_dir, sources: dict | None = None, progress=None,
                 results: dict | None = None) -> list[Path]:
    """Figs. 2-5 (PNG and SVG), report.md and report.html of ``logs`` (label -> RunLog) in
    ``out_dir``; ``sources`` (label -> file) names where each run was read from; ``results``
    (label -> metrics) the runs' metrics when the caller has them, else :func:`summaries`.
    The paths.

    All of it or nothing: the files are written into a folder of their own beside ``out_dir``
    and moved in only once every one is complete. ``progress(fraction)`` is told after each
    figure and page."""
    steps = len(figures.NAMES) + 2
    done = (lambda k: progress(k / steps)) if progress is not None else (lambda k: None)
    with staged(out_dir) as (staging, written):
        written += figures.run_figures(logs, staging, progress=done)
        results = results if results is not None else summaries(logs)
        sources = sources or {}
        written += [staging / "report.md", staging / "report.html"]
        write_text(written[-2], _markdown(logs, results, sources))
        done(steps - 1)
        write_text(written[-1], _html(logs, results, sources, staging))
        done(steps)
    return [Path(out_dir) / p.name for p in written]


@contextmanager
def staged(out_dir):
    """``(folder, written)``: write the report's files into ``folder`` (beside ``out_dir``) and
    list them in ``written``; when the block ends without an error they are moved into
    ``out_dir``, else nothing of them stays. A report is there whole or not at all."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}-report-", dir=out.parent))
    except OSError as exc:
        raise ConfigError(f"cannot create the report's folder ({exc.strerror})", str(out)) from None
    written: list[Path] = []
    try:
        yield staging, written
        for path in written:
            os.replace(path, out / path.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _cells(r: dict) -> list[str]:
    return [metrics.cell(r[key], fmt) for key, _, fmt in metrics.COLUMNS]


def _status(r: dict) -> str:
    return r["status"] if r["status"] == "completed" else f"{r['status']} at t={r['ended_at_s']:.3f} s"


def _runs_rows(logs, sources):
    for label, log in logs.items():
        meta = log.meta
        t = log["t"]
        plugins = meta.get("plugins") or {}
        yield (label, ", ".join(f"{k} {v}" for k, v in plugins.items()), str(meta.get("scenario_source", "")),
               meta.get("actuation_mode", ""), f"{t[-1] - t[0]:.2f}" if len(t) else "0", str(sources.get(label, "")))


RUNS_HEAD = ("run", "plugins", "scenario", "actuation", "duration (s)", "file")


def _markdown(logs, results, sources) -> str:
    parts = ["# Runs compared", "", markdown_table(results), "", METRICS_NOTE, "", "## Runs", "",
             "| " + " | ".join(RUNS_HEAD) + " |", "|" + " --- |" * len(RUNS_HEAD)]
    parts += ["| " + " | ".join(row) + " |" for row in _runs_rows(logs, sources)]
    events = [(label, ev) for label, log in logs.items() for ev in log.events]
    if events:
        parts += ["", "Events:", ""] + [f"- {label}, t = {ev['t']:.3f} s: {ev['kind']} {ev['detail']}".rstrip()
                                        for label, ev in events]
    for name in figures.NAMES:
        parts += ["", f"![{CAPTIONS[name].split(' — ')[0]}]({name}.png)", "", CAPTIONS[name]]
    return "\n".join(parts) + "\n"


def _html(logs, results, sources, out: Path) -> str:
    esc = html.escape
    head = "".join(f"<th>{esc(h)}</th>" for h in ["run", *(h for _, h, _ in metrics.COLUMNS), "status"])
    rows = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in [label, *_cells(r), _status(r)]) + "</tr>"
                   for label, r in results.items())
    runs = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>" for row in _runs_rows(logs, sources))
    body = [f"<h1>Runs compared</h1><table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>",
            f"<p>{esc(METRICS_NOTE)}</p><h2>Runs</h2><table class=\"runs\"><thead><tr>"
            + "".join(f"<th>{esc(h)}</th>" for h in RUNS_HEAD) + f"</tr></thead><tbody>{runs}</tbody></table>"]
    for name in figures.NAMES:
        svg = inline_svg((out / f"{name}.svg").read_text())
        body.append(f'<figure id="{name}">{svg}<figcaption>{esc(CAPTIONS[name])}</figcaption></figure>')
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
             "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:.25em .6em;"
             "text-align:right}td:first-child,th:first-child,table.runs td,table.runs th{text-align:left}"
             "figure{margin:2em 0}figure svg{width:100%;height:auto}figcaption{font-size:.9em;color:#333}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>biped-adrc report</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def inline_svg(text: str) -> str:
    """An SVG file's <svg> element, without the XML declaration and doctype."""
    start = text.find("<svg")
    return re.sub(r"\s+$", "", text[start:])


def write_text(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot write the report ({exc.strerror})", str(path)) from None
