"""The plugin authoring API, exercised by the out-of-tree example package
docs/examples/biped-adrc-leso (installed by tests/run.sh): it registers through its own
entry point, is listed and described by `biped-adrc plugins`, runs in `compare`, and
imports nothing from biped_adrc but biped_adrc.api."""

import ast
import json
import math
import os
import re
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

import biped_adrc.api as api
from biped_adrc.core import toml

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "docs" / "examples" / "biped-adrc-leso"
INSTALL = "pip install ./docs/examples/biped-adrc-leso"


@pytest.fixture(scope="module")
def leso_installed():
    try:
        metadata.distribution("biped-adrc-leso")
    except metadata.PackageNotFoundError:
        message = f"the example plugin package is not installed; run `{INSTALL}` (tests/run.sh does)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)


def _json(res) -> dict:
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


# --- the API module -------------------------------------------------------------------------

def test_api_reexports_the_framework_objects_themselves():
    from biped_adrc.core import (context, controller, errors, observer, params, reference, registry, transport, tuner,
                                 types)
    assert api.Observer is observer.Observer and api.Controller is controller.Controller
    assert api.Reference is reference.Reference and api.Tuner is tuner.Tuner and api.Design is tuner.Design
    assert api.Transport is transport.Transport and api.TransportState is transport.State
    assert api.LinkLost is transport.LinkLost and api.TransportError is transport.TransportError
    assert api.Counters is transport.Counters and api.Context is context.Context
    assert (api.Measurement, api.Estimate, api.ReferenceSample) == (types.Measurement, types.Estimate, types.ReferenceSample)
    assert api.build_params is params.build and api.describe_params is params.describe
    assert api.ConfigError is errors.ConfigError and api.DesignError is errors.DesignError
    assert api.ENTRY_POINT_GROUPS == registry.KINDS


def test_every_exported_name_exists_and_is_in_the_contract():
    contract = api.__doc__
    for name in api.__all__:
        assert hasattr(api, name), name
        assert re.search(rf"``{name}(``|\()", contract), f"{name} is exported but the docstring's contract does not mention it"


# --- the example package -----------------------------------------------------------------

def _biped_adrc_imports(tree: ast.AST) -> list[str]:
    """Every module of biped_adrc that a source file imports (``from biped_adrc import x`` as biped_adrc.x)."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.split(".")[0] == "biped_adrc"]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module.split(".")[0] == "biped_adrc":
            if node.module == "biped_adrc":
                found += [f"biped_adrc.{a.name}" for a in node.names]
            else:
                found.append(node.module)
    return found


def test_the_package_imports_only_biped_adrc_api():
    sources = sorted((PACKAGE / "biped_adrc_leso").rglob("*.py"))
    assert sources, "no sources in the example package"
    used = {}
    for path in sources:
        used[path.name] = _biped_adrc_imports(ast.parse(path.read_text(), str(path)))
        bad = [m for m in used[path.name] if m != "biped_adrc.api"]
        assert not bad, f"{path.relative_to(ROOT)} imports {bad}; a plugin package may import only biped_adrc.api"
    assert "biped_adrc.api" in used["leso.py"]
    # The check itself sees the imports it must refuse.
    assert _biped_adrc_imports(ast.parse("from biped_adrc import gains\nimport biped_adrc.observer")) == \
        ["biped_adrc.gains", "biped_adrc.observer"]


def test_the_package_registers_leso_in_the_observers_group():
    text = (PACKAGE / "pyproject.toml").read_text()
    assert '[project.entry-points."biped_adrc.observers"]' in text
    assert 'leso = "biped_adrc_leso.leso:LinearESO"' in text


def test_plugins_lists_leso_but_not_among_the_builtin(cli, leso_installed):
    listing = _json(cli("plugins", "--json", "-"))
    assert listing["observer"]["leso"] == "biped_adrc_leso.leso:LinearESO"
    assert "gpi" in listing["observer"]
    builtin = _json(cli("plugins", "--builtin", "--json", "-"))
    assert "leso" not in builtin["observer"] and "gpi" in builtin["observer"]


def test_describe_shows_the_parameters_with_defaults_and_units(cli, leso_installed):
    res = cli("plugins", "--describe", "leso")
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.strip().startswith("bandwidth"))
    assert lines[at].strip().startswith("bandwidth = 150.0 rad/s") and "3w_o" in lines[at + 1]
    assert "discretisation" in res.stdout and "'zoh'" in res.stdout
    described = _json(cli("plugins", "--describe", "leso", "--json", "-"))["leso"]["observer"]
    assert described["group"] == "biped_adrc.observers"
    assert {r["name"]: r["unit"] for r in described["params"]} == {"bandwidth": "rad/s", "discretisation": ""}
    full = cli("plugins", "--reference")
    assert full.returncode == 0 and "#### leso" in full.stdout


def test_compare_runs_leso_with_adrc(cli, leso_installed):
    out = _json(cli("compare", "--observer", "leso", "--duration", "1.0", "--json", "-", "--quiet"))
    runs = out["runs"]
    assert set(runs) == {"gpi+adrc", "st+adrc", "st+pid", "hosm+adrc", "leso+adrc"}
    leso, gpi = runs["leso+adrc"], runs["gpi+adrc"]
    assert leso["status"] == "completed"
    for key in ("estimation_bound", "tracking_bound"):
        assert leso[key] is not None and math.isfinite(leso[key]), key
    # Three states per coordinate against the GPI observer's five, same bandwidth: worse, not broken.
    assert leso["estimation_bound"] < 10.0 * gpi["estimation_bound"]
    assert math.isfinite(out["shared_trajectory_estimation"]["leso"])


def test_compare_rejects_an_unknown_observer_in_one_line(cli):
    res = cli("compare", "--observer", "no_such_observer", "--duration", "0.1")
    assert res.returncode == 2
    assert res.stderr.strip().count("\n") == 0 and "installed:" in res.stderr and "Traceback" not in res.stderr


def test_unstable_euler_leso_is_a_one_line_error(cli, leso_installed):
    # 500 rad/s at T = 5 ms: w_o T = 2.5, the forward-Euler map's eigenvalue -1.5.
    res = cli("simulate", "--duration", "0.1", "--set", "observer.name=leso",
              "--set", 'observer.discretisation="euler"', "--set", "observer.bandwidth=500")
    assert res.returncode == 2
    assert "w_o T = 2.5" in res.stderr and "Traceback" not in res.stderr


def test_zoh_leso_is_the_gpi_observer_of_order_zero(leso_installed):
    """Gao's LESO is eq. (12) with p = 0: with the same poles both give the same estimates."""
    from biped_adrc.plugins.observers.gpi import GPIObserver, GPIParams
    from biped_adrc.run.scenario import Scenario, build
    from biped_adrc_leso import LinearESO, LinearESOParams

    ctx = build(Scenario.load(None, {"duration": 0.1})).context
    w = np.array([60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0])[: ctx.n]
    leso = LinearESO(LinearESOParams(bandwidth=tuple(w)), ctx)
    np.testing.assert_allclose(leso.injection_gains, [3 * w, 3 * w ** 2, w ** 3])
    gpi = GPIObserver(GPIParams(order=0, bandwidth=tuple(w)), ctx)
    rng = np.random.default_rng(3)
    y = np.cumsum(rng.normal(0.0, 0.01, (200, ctx.n)), axis=0)
    gu = rng.normal(0.0, 5.0, (200, ctx.n))
    a, b = leso.reset(0.0, y[0]), gpi.reset(0.0, y[0])
    for k in range(1, len(y)):
        a, b = leso.update(k * ctx.period, y[k], gu[k]), gpi.update(k * ctx.period, y[k], gu[k])
        for x, z in ((a.q, b.q), (a.v, b.v), (a.rho, b.rho)):
            np.testing.assert_allclose(x, z, rtol=1e-7, atol=1e-9)
    assert np.max(np.abs(a.rho)) > 1.0          # the comparison saw a disturbance estimate, not zeros


def test_tune_designs_and_writes_gains_for_the_example_observer(cli, leso_installed, tmp_path):
    """The gains contract (API 1.3): the LESO declares H, L and its poles, so Ackermann's tuner
    designs for its order (p = 0) and bandwidth, and --gains-out writes the LESO's own key;
    simulate --gains then runs exactly what the scenario with that key runs."""
    gains, tuned = tmp_path / "leso.toml", tmp_path / "tune.json"
    res = cli("tune", "--method", "ackermann", "--set", "observer.name=leso", "--set", "observer.bandwidth=120.0",
              "--gains-out", gains, "--json", tuned, "--quiet")
    assert res.returncode == 0, res.stderr
    design = json.loads(tuned.read_text())["gains"]
    assert np.shape(design["H"]) == (7, 2) and np.shape(design["L"]) == (7, 1)          # order p = 0
    np.testing.assert_allclose(design["H"][0] + design["L"][0], [360.0, 43200.0, 1728000.0])
    table = toml.read(gains)
    assert table["observer"] == {"name": "leso", "bandwidth": 120.0}
    assert table["controller"] == {"name": "adrc", "gains": [400.0, 40.0]}
    runs = [cli("simulate", *args, "--duration", "0.5", "--json", "-") for args in
            (["--gains", gains], ["--set", "observer.name=leso", "--set", "observer.bandwidth=120.0"])]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr + runs[1].stderr
    assert _json(runs[0])["run"] == _json(runs[1])["run"]
    assert _json(runs[0])["plugins"]["observer"] == "leso"


# --- the package's transports: a simulator and a device -------------------------------------

def test_the_package_registers_a_simulator_and_a_device():
    text = (PACKAGE / "pyproject.toml").read_text()
    assert '[project.entry-points."biped_adrc.transports"]' in text
    assert 'lowpass-sim = "biped_adrc_leso.lowpass_sim:LowPassSim"' in text
    assert 'udp = "biped_adrc_leso.udp_device:UdpDevice"' in text


def _run(res) -> dict:
    return _json(res)["run"]


def test_simulate_runs_the_package_simulator(cli, leso_installed):
    sim = _run(cli("simulate", "brat-hil", "--duration", "1", "--json", "-"))
    lagged = _run(cli("simulate", "brat-hil", "--set", "transport.name=lowpass-sim", "--duration", "1", "--json", "-"))
    exact = _run(cli("simulate", "brat-hil", "--set", "transport.name=lowpass-sim", "--set", "transport.time_constant=0",
                     "--duration", "1", "--json", "-"))
    assert exact == sim                                  # no lag: the built-in simulator's run, to the bit
    assert lagged["status"] == "completed" and lagged["estimation_bound"] > 5 * sim["estimation_bound"]


def test_hil_runs_the_package_device_in_lockstep(cli, leso_installed):
    argv = ("hil", "--transport", "udp", "--emulate", "--duration", "1", "--json", "-")
    first, second = _run(cli(*argv)), _run(cli(*argv))
    assert first == second and first["clock"] == "lockstep" and first["safe_stop"] is None
    sim = _run(cli("simulate", "brat-hil", "--duration", "1", "--json", "-"))
    # One period of the plant per SAMPLE under the held COMMAND: the simulator's trajectory.
    assert {k: first[k] for k in sim} == sim
    # HELLO, a SAMPLE and a COMMAND a tick, the zero COMMANDs of the close's safe stop and deactivation.
    assert first["frames_sent"] == 1 + 2 * 201 + 2 and first["timeouts"] == 0


def test_each_command_refuses_the_package_transport_of_the_other_kind(cli, leso_installed):
    for argv, words in ((["hil", "--transport", "lowpass-sim"], "'lowpass-sim' is a simulator; hil runs a device"),
                        (["simulate", "--set", "transport.name=udp"], "'udp' is a device; simulate runs a simulator")):
        res = cli(*argv, "--duration", "0.1")
        assert res.returncode == 2 and words in res.stderr and res.stderr.strip().count("\n") == 0, res.stderr


def test_bench_measures_the_package_device_on_the_wall_clock(cli, leso_installed):
    out = _json(cli("bench", "--transport", "udp", "--duration", "0.3", "--set", "transport.max_missed=100",
                    "--json", "-"))["transport"]
    assert out["backend"] == "udp" and out["status"] == "completed" and out["ticks"] == 61


def _device(**table):
    from biped_adrc.run.scenario import Scenario, build
    return build(Scenario.load("brat-hil", {"transport": {"name": "udp", "emulate": True, **table}, "duration": 1.0}))


class SilenceAt:
    """A tick hook: the emulated device of ``transport`` stops answering after tick ``k``."""

    def __init__(self, transport, k: int):
        self.transport, self.k = transport, k

    def on_tick(self, k, meas, tick):
        if k == self.k:
            self.transport.emulator.silent = True


def test_a_lost_link_is_a_safe_stop_on_the_host_and_the_device_holds_zero(leso_installed):
    from biped_adrc.core import loop
    exp = _device(max_missed=3)
    log = loop.run(exp, hooks=[SilenceAt(exp.transport, 50)])
    stop = [e for e in log.events if e["kind"] == "safe_stop"]
    assert len(stop) == 1 and stop[0]["t"] == pytest.approx(53 * 0.005) and "for 3 periods" in stop[0]["detail"]
    device = exp.transport.emulator
    assert not device.held.any() and device.watchdog_trips == 0     # the host's safe stop: a zero COMMAND


def test_the_device_watchdog_stops_its_robot_when_commands_stop(leso_installed):
    exp = _device(watchdog=0.02)
    tr = exp.transport
    with tr:
        tr.read()
        tr.write(np.full(exp.context.m, 0.1))
        for _ in range(4):
            tr.read()
            assert tr.emulator.held.any()               # 5, 10, 15, 20 ms since the COMMAND
        tr.read()
        assert not tr.emulator.held.any() and tr.emulator.watchdog_trips == 1


def test_a_device_that_does_not_answer_cannot_start_and_has_no_emulator_of_its_own(cli, leso_installed):
    res = cli("hil", "--transport", "udp", "--set", 'transport.address="127.0.0.1:9"', "--set",
              "transport.hello_timeout=0.2", "--duration", "0.1")
    assert res.returncode == 2 and "the device at udp://127.0.0.1:9" in res.stderr, res.stderr
    assert res.stderr.strip().count("\n") == 0
    with pytest.raises(api.TransportError, match="the UdpDevice backend has no emulator to start on its own"):
        _device().transport.start_emulator()


def test_the_guide_lists_exactly_what_the_api_exports():
    """docs/plugins.md's import of biped_adrc.api names every exported name and nothing else."""
    text = (ROOT / "docs" / "plugins.md").read_text()
    block = re.search(r"```python\nfrom biped_adrc\.api import \((.*?)\)\n```", text, re.S).group(1)
    listed = set(re.findall(r"\b[A-Za-z_]\w*\b", re.sub(r"#.*", "", block)))
    assert listed == set(api.__all__), (sorted(set(api.__all__) - listed), sorted(listed - set(api.__all__)))
