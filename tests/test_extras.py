"""The core needs pin, example-robot-data, numpy and scipy; everything else is an extra
(pyproject.toml), and a command that needs a missing one says so in one line naming it, with
exit status 2 and nothing written. Each case runs the command line in a fresh interpreter
in which the packages of every extra cannot be imported (as after `pip install .`)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from biped_adrc.core import toml
from biped_adrc.core.extras import EXTRAS

# Every optional package, as a fresh interpreter without the extras sees them: not importable.
RUN = ("import sys; sys.modules.update(dict.fromkeys({blocked!r})); "
       "from biped_adrc.apps.cli import main; sys.exit(main({args!r}))")


def without_extras(args: list[str], cwd) -> subprocess.CompletedProcess:
    code = RUN.format(blocked=sorted(EXTRAS), args=[str(a) for a in args])
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_the_paper_simulation_runs_on_the_core_alone(tmp_path):
    res = without_extras(["compare", "--duration", "0.5"], tmp_path)
    assert res.returncode == 0, res.stderr
    assert "gpi+adrc" in res.stdout and "st+pid" in res.stdout
    res = without_extras(["simulate", "--duration", "0.3", "--log", tmp_path / "run.npz", "--quiet"], tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "run.npz").is_file()
    res = without_extras(["tune", "--method", "riccati", "--quiet"], tmp_path)
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize("args, package, extra", [
    (["compare", "--plots", "figs"], "matplotlib", "view"),
    (["simulate", "--log", "run.mcap"], "mcap", "logs"),
    (["tune", "--method", "ellipsoid"], "cvxpy", "tune"),
    (["hil", "--transport", "serial", "--emulate", "--duration", "0.1"], "pyserial", "serial"),
    (["hil", "brat-hil", "--transport", "can", "--emulate", "--duration", "0.1"], "python-can", "can"),
    (["sweep", "noise", "--out", "study"], "pyarrow", "sweep"),
    (["simulate", "--meshcat"], "meshcat", "view"),
    (["report", "RUN", "--out", "report"], "matplotlib", "view"),
    (["view", "RUN"], "meshcat", "view"),
], ids=["plots", "mcap", "ellipsoid", "serial", "can", "sweep", "meshcat", "report", "view"])
def test_a_missing_extra_is_one_line_naming_it(tmp_path, args, package, extra):
    if "RUN" in args:
        made = without_extras(["simulate", "--duration", "0.2", "--log", "run.npz", "--quiet"], tmp_path)
        assert made.returncode == 0, made.stderr
        args = [a if a != "RUN" else "run.npz" for a in args]
    before = set(tmp_path.iterdir())
    res = without_extras(args, tmp_path)
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr, res.stderr
    assert f"needs the '{package}' package: pip install 'biped-adrc[{extra}]'" in res.stderr, res.stderr
    assert set(tmp_path.iterdir()) == before                  # nothing written


def test_every_extra_the_errors_name_brings_its_package():
    extras = toml.read(Path(__file__).resolve().parents[1] / "pyproject.toml")["project"]["optional-dependencies"]
    for module, (package, extra) in EXTRAS.items():
        assert any(r.startswith(package) for r in extras[extra]), (module, extra, extras.get(extra))
    assert {"tune", "view", "can", "serial", "logs", "sweep", "all", "bench", "native", "dask", "ray"} <= set(extras)
