"""`biped-adrc report` and the figure set (framework/report/figures.py, stick_figure.py, report.py)."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from biped_adrc.analysis import metrics
from biped_adrc.apps import cli
from biped_adrc.core import loop
from biped_adrc.core.logs import open_log
from biped_adrc.core.logs.runlog import RunLog
from biped_adrc.report import figures, palette, stick_figure
from biped_adrc.report import runs as report
from biped_adrc.run.scenario import Scenario, build

RUNS = (("gpi", "adrc"), ("st", "pid"))


def short_run(observer, controller, duration=1.5):
    return loop.run(build(Scenario.load(None, {"duration": duration}), observer=observer, controller=controller))


@pytest.fixture(scope="module")
def runs():
    return report.labelled(short_run(o, c) for o, c in RUNS)


@pytest.fixture(scope="module")
def written(runs, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return out, report.write_report(runs, out)


def test_every_figure_is_written_as_png_and_svg(written):
    out, paths = written
    expected = {out / f"{name}.{fmt}" for name in figures.NAMES for fmt in ("png", "svg")}
    assert len(figures.NAMES) == 4
    assert expected | {out / "report.md", out / "report.html"} == set(paths)
    assert all(p.stat().st_size > 0 for p in paths)


def test_svgs_parse_as_xml(written):
    out, _ = written
    for name in figures.NAMES:
        root = ET.parse(out / f"{name}.svg").getroot()
        assert root.tag.endswith("svg"), name
        assert len(root.findall(".//{http://www.w3.org/2000/svg}path")) > 20, name


def test_pngs_are_not_blank(written):
    import matplotlib.image as mpimg
    out, _ = written
    for name in figures.NAMES:
        pixels = mpimg.imread(out / f"{name}.png")[..., :3]
        assert pixels.shape[0] > 300 and pixels.shape[1] > 600, name
        assert pixels.var() > 1e-3, name
        # Coloured pixels: the traces, not only black axes on white.
        spread = pixels.max(axis=2) - pixels.min(axis=2)
        assert np.count_nonzero(spread > 0.3) > 1000, name


def _table_rows(text: str) -> dict[str, dict[str, str]]:
    lines = [l for l in text.splitlines() if l.startswith("|")]
    head = [c.strip() for c in re.split(r"(?<!\\)\|", lines[0])[1:-1]]
    rows = {}
    for line in lines[2:]:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if len(cells) != len(head):
            break
        rows[cells[0]] = dict(zip(head, cells))
    return rows


def test_report_md_has_the_compare_table(runs, written):
    out, _ = written
    text = (out / "report.md").read_text()
    rows = _table_rows(text)
    assert list(rows) == ["gpi+adrc", "st+pid"]
    for label, summary in report.summaries(runs).items():
        for key, header, fmt in metrics.COLUMNS:
            assert rows[label][header.replace("|", "\\|")] == metrics.cell(summary[key], fmt), (label, key)
        assert rows[label]["status"] == "completed"
    # The two runs differ by a factor 2.8 in tracking: the table is of these runs, not a template.
    assert float(rows["st+pid"]["trk.bound"]) > 2 * float(rows["gpi+adrc"]["trk.bound"])
    for name in figures.NAMES:
        assert f"]({name}.png)" in text


def test_report_html_is_self_contained(written):
    out, _ = written
    page = (out / "report.html").read_text()
    svgs = re.findall(r"<svg.*?</svg>", page, flags=re.S)
    assert len(svgs) == len(figures.NAMES)
    for svg in svgs:
        ET.fromstring(svg)
    assert not re.search(r"""(src|href)=["'](?!#)""", page), "report.html must not reference other files"
    assert "gpi+adrc" in page and "<table>" in page


def test_repeated_labels_are_numbered(runs):
    log = runs["gpi+adrc"]
    assert list(report.labelled([log, runs["st+pid"], log])) == ["gpi+adrc", "st+pid", "gpi+adrc (2)"]


def test_figures_draw_in_the_palette_of_the_view(runs, written):
    """Reference blue, then the runs red, green in their order (biped_adrc.report.palette, as `view`)."""
    out, _ = written
    assert figures.run_colors(list(runs)) == {"gpi+adrc": palette.run_color(0), "st+pid": palette.run_color(1)}
    for name in ("fig3_tracking", "fig4_coordinates", "fig5_posture"):
        strokes = set(re.findall(r"stroke: (#[0-9a-f]{6})", (out / f"{name}.svg").read_text()))
        drawn = {palette.hex_color(c) for c in (palette.REFERENCE, palette.run_color(0), palette.run_color(1))}
        assert drawn <= strokes, name


def test_stick_figure_is_the_robots_forward_kinematics(runs):
    log = runs["gpi+adrc"]
    sketch, q_fill, index = stick_figure.figure_of_run(log.meta)
    q = np.array(q_fill)
    q[index] = log["q_true"][120]
    segs = sketch.segments(q)
    ends = segs.reshape(-1, 2)
    tips = sketch.robot.tip_positions(q)[:, [0, 2]]
    for tip in tips:
        assert np.min(np.linalg.norm(ends - tip, axis=1)) < 1e-12
    # Torso centre to each hip (l0/2), thighs and shanks (l1, l2), and the whole torso (l0).
    lengths = np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1)
    assert sorted(np.round(lengths[lengths > 1e-9], 9)) == [0.4, 0.4, 0.5, 0.5, 0.5, 0.5, 0.8]
    # The torso's segment runs along the torso angle alpha (q[2]) from the hips to the top.
    torso = segs[np.argmax(lengths)]
    top = torso[np.argmax(torso[:, 1])] - torso[np.argmin(torso[:, 1])]
    assert np.arctan2(top[0], top[1]) == pytest.approx(q[2], abs=1e-12)


def test_posture_instants_are_the_papers_when_they_fit():
    assert figures.posture_instants(7.0) == list(figures.PAPER_INSTANTS)
    short = figures.posture_instants(0.5)
    assert len(short) == 8 and short[-1] == 0.5 and short[0] > 0


def test_bad_run_path_is_one_line_and_exit_2(tmp_path, capsys):
    missing = tmp_path / "no_such_run.mcap"
    assert cli.main(["report", str(missing), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert str(missing) in err and "not found" in err
    assert not (tmp_path / "out").exists()


def test_report_command_reads_mcap_and_npz_runs(tmp_path, capsys):
    scenario = Scenario.load(None, {"duration": 1.2})
    files, summaries = [], {}
    for (obs, ctl), ext in zip(RUNS, ("mcap", "npz")):
        path = tmp_path / f"{obs}_{ctl}.{ext}"
        log = loop.run(build(scenario, observer=obs, controller=ctl), log_path=path)
        files.append(str(path))
        summaries[f"{obs}+{ctl}"] = metrics.summarize(log)
    out = tmp_path / "report"
    assert cli.main(["report", *files, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    rows = _table_rows((out / "report.md").read_text())
    assert list(rows) == list(summaries)
    for label, summary in summaries.items():
        assert rows[label]["trk.bound"] == format(summary["tracking_bound"], ".4f")
        assert format(summary["tracking_bound"], ".4f") in printed
    assert {p.name for p in out.iterdir()} == {f"{n}.{f}" for n in figures.NAMES for f in ("png", "svg")} | {
        "report.md", "report.html"}
    summary_json = tmp_path / "report.json"
    assert cli.main(["report", *files, "--out", str(out), "--json", str(summary_json), "--quiet"]) == 0
    got = json.loads(summary_json.read_text())
    assert got["runs"]["gpi+adrc"]["tracking_bound"] == summaries["gpi+adrc"]["tracking_bound"]
    assert sorted(got["sources"].values()) == sorted(files)


def test_a_file_that_is_not_a_run_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "notes.npz"
    bad.write_text("not a run\n")
    assert cli.main(["report", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and str(bad) in err


def test_a_log_without_samples_is_one_line_and_exit_2(runs, tmp_path, capsys):
    log = runs["gpi+adrc"]
    empty = tmp_path / "empty.npz"
    RunLog(1, log["q_true"].shape[1], log["u"].shape[1], log["tip_forces"].shape[1], log.meta).save(empty)
    assert cli.main(["report", str(empty), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{empty}: has no samples: the run never started" in err


def test_a_report_is_written_whole_or_not_at_all(runs, tmp_path, monkeypatch):
    """A failure half way (here the third figure) leaves the folder as it was: no figures of
    a report that was never finished, and the user's own files untouched."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    drawn = figures.fig4_coordinates

    def failing(*args, **kwargs):
        raise RuntimeError("the third figure fails")
    monkeypatch.setattr(figures, "fig4_coordinates", failing)
    with pytest.raises(RuntimeError):
        report.write_report(runs, out)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]            # nothing left beside it
    monkeypatch.setattr(figures, "fig4_coordinates", drawn)
    seen = []
    report.write_report(runs, out, progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == 1.0 and len(seen) == len(figures.NAMES) + 2
    assert (out / "report.html").is_file() and (out / "notes.txt").read_text() == "mine"


def test_compare_with_logs_names_each_runs_file_in_its_report(tmp_path):
    assert cli.main(["compare", "--duration", "0.5", "--quiet", "--plots", str(tmp_path / "plots"),
                     "--log", str(tmp_path / "logs")]) == 0
    md = (tmp_path / "plots" / "report.md").read_text()
    for label in ("gpi+adrc", "st+adrc", "st+pid", "hosm+adrc"):
        assert str(tmp_path / "logs" / f"{label}.mcap") in md, label


def test_the_report_folder_is_checked_before_any_run_is_read(tmp_path, capsys):
    (tmp_path / "a-file").write_text("")
    assert cli.main(["report", str(tmp_path / "missing.mcap"), "--out", str(tmp_path / "a-file")]) == 2
    assert "--out" in capsys.readouterr().err


def test_a_saved_run_reports_the_figures_its_run_had(tmp_path, capsys):
    """A log carries what its summary needs (the plant's mass, the tips' true positions): the
    report of a saved walk on a plant of shorter legs and heavier links gives the cost of
    transport, the steps and the stance slip `simulate` gave, not those of the nominal robot."""
    log = tmp_path / "walk.mcap"
    perturbed = ["--set", "plant_perturbation.length_scale=0.995", "--set", "plant_perturbation.mass_scale=1.2"]
    assert cli.main(["simulate", "planar-walk", "--duration", "3", "--log", str(log), "--json",
                     str(tmp_path / "sim.json"), "--quiet", *perturbed]) == 0
    assert cli.main(["report", str(log), "--out", str(tmp_path / "rep"), "--json", str(tmp_path / "rep.json"),
                     "--quiet"]) == 0
    ran = json.loads((tmp_path / "sim.json").read_text())["run"]
    reported = next(iter(json.loads((tmp_path / "rep.json").read_text())["runs"].values()))
    for key in metrics.METRIC_KEYS:
        assert reported[key] == ran[key], key
    assert ran["cost_of_transport"] is not None and ran["stance_slip_m"] is not None and ran["steps"] > 0
    # What the report would say from the scenario's nominal robot instead: another slip.
    read = open_log(log)
    read.arrays["tip_positions"][:] = np.nan
    nominal = metrics.summarize(read, tips=stick_figure.tips_of_run(read.meta))
    assert nominal["stance_slip_m"] != ran["stance_slip_m"]
