"""The transport contract of API 1.3 (framework/core/transport.py): the base class checks the
lifecycle state, counts the reads and stamps t = k T, a backend overrides on_read/on_write;
a 1.2 transport that does all of it in its own read/write still runs, with a deprecation;
each transport has a kind; measurements carry named sensor channels, and an observer that
needs one a transport lacks is refused when the scenario is built."""

from __future__ import annotations

import ast
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import biped_adrc.api as api
from biped_adrc.core import loop
from biped_adrc.core.channels import JOINT_POSITIONS
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.transport import KINDS, Transport
from biped_adrc.plugins.observers.gpi import GPIObserver
from biped_adrc.plugins.transports.arduino.transport import SerialTransport
from biped_adrc.plugins.transports.can.transport import CanTransport
from biped_adrc.plugins.transports.sim import SimTransport
from biped_adrc.run.scenario import Scenario, build


@dataclass(frozen=True)
class NoParams:
    pass


class Recorder(Transport):
    """A device that records what its hooks are given."""

    Params = NoParams

    def __init__(self, params, context, plant=None):
        super().__init__(params, context, plant)
        self.calls = []

    def on_read(self, t, deadline):
        self.calls.append(("read", self.reads, t, deadline))
        return api.Measurement(t, np.zeros(self.context.n))

    def on_write(self, u):
        self.calls.append(("write", self.reads, np.asarray(u).tolist()))


def context():
    return build(Scenario.load(None, {"duration": 0.5})).context


def same_logs(a, b, but=()) -> None:
    for name in a.columns:
        if name not in but:
            assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_the_base_checks_the_state_counts_the_reads_and_stamps_the_time():
    ctx = context()
    tr = Recorder(NoParams(), ctx)
    for call in (lambda: tr.read(), lambda: tr.write(np.zeros(ctx.m))):
        with pytest.raises(RuntimeError, match="transport is unconfigured; read/write need it active"):
            call()
    with tr:
        for k in range(3):
            assert tr.read(123.0 + k).t == k * ctx.period
            tr.write(np.full(ctx.m, k))
    assert tr.state is api.TransportState.UNCONFIGURED and tr.reads == 3
    assert tr.calls[:3] == [("read", 0, 0.0, 123.0), ("write", 1, [0.0] * ctx.m), ("read", 1, ctx.period, 124.0)]
    with pytest.raises(RuntimeError, match="need it active"):
        tr.read()
    tr.open()
    assert tr.read().t == 0.0 and tr.reads == 1          # activation starts the count again
    tr.close()


def test_a_paced_read_waits_by_the_clock():
    tr = Recorder(NoParams(), context())
    assert tr.answer_by(2.0, None) == 2.0 and tr.answer_by(2.0, 1.5) == 1.5 and tr.answer_by(2.0, 3.0) == 2.0
    tr.clock = api.Clock.LOCKSTEP
    assert tr.answer_by(2.0, 1.5) is None                # every answer awaited


def test_a_transport_without_hooks_says_so():
    tr = type("Bare", (Transport,), {"Params": NoParams})(NoParams(), context()).open()
    with pytest.raises(NotImplementedError, match="Bare implements neither on_read nor read"):
        tr.read()


def test_every_transport_has_a_kind():
    assert (SimTransport.kind, SerialTransport.kind, CanTransport.kind) == (api.SIMULATOR, api.DEVICE, api.DEVICE)
    assert Recorder.kind == api.DEVICE and KINDS == (api.SIMULATOR, api.DEVICE)
    with pytest.raises(TypeError, match="kind = 'robot'; allowed: 'simulator', 'device'"):
        type("Odd", (Transport,), {"Params": NoParams, "kind": "robot"})


def test_start_emulator_is_in_the_contract():
    with pytest.raises(api.TransportError, match="the Recorder backend has no emulator to start on its own"):
        Recorder(NoParams(), context()).start_emulator()
    assert SerialTransport.start_emulator is not Transport.start_emulator


def old_style_simulator():
    """A simulator as API 1.2 taught it: its own read and write, checking its own state and
    stamping its own time."""
    class OldSim(api.Transport):
        Params = NoParams
        kind = api.SIMULATOR

        @classmethod
        def needs_plant(cls, params):
            return True

        def allowed_clocks(self):
            return (api.Clock.FREE,)

        def on_activate(self):
            self.k = 0

        def read(self, deadline=None):
            if self.state is not api.TransportState.ACTIVE:
                raise RuntimeError("not active")
            t, self.k = self.k * self.period, self.k + 1
            q = self.plant.q
            return api.Measurement(t, q.copy(), q, self.plant.v, self.plant.tip_forces)

        def write(self, u):
            if self.state is not api.TransportState.ACTIVE:
                raise RuntimeError("not active")
            self.plant.step(u, self.period, self.period)
    return OldSim


def test_a_1_2_transport_that_reads_and_writes_itself_still_runs_with_a_deprecation():
    with pytest.warns(DeprecationWarning, match=r"OldSim overrides read\(\) and write\(\), deprecated since API 1.3 and "
                                                 r"removed in 2.0: override on_read\(\) and on_write\(\)"):
        OldSim = old_style_simulator()
    exp = build(Scenario.load(None, {"duration": 0.5}))
    exp.transport = OldSim(NoParams(), exp.context, plant=exp.transport.plant)
    exp.transport.use_clock(None)
    old = loop.run(exp)
    assert old.size == 101 and not old.events
    new = loop.run(build(Scenario.load(None, {"duration": 0.5})))
    same_logs(old, new, but=("tip_positions",))       # which API 1.2 did not hand a simulator
    assert np.isnan(old["tip_positions"]).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        type("New", (Recorder,), {})                      # the hooks: no warning


def test_measurements_carry_their_channels_by_name_and_no_truth():
    m = api.Measurement(0.0, np.ones(2), np.zeros(2), np.zeros(2), sensors={"imu_rate": np.full(3, 2.0)})
    assert list(m.channels) == [JOINT_POSITIONS, "imu_rate"] and m.channels[JOINT_POSITIONS] is m.q
    assert list(api.Measurement(0.0, np.ones(2)).channels) == [api.JOINT_POSITIONS]
    assert SimTransport.provides == (JOINT_POSITIONS,) and GPIObserver.needs == (JOINT_POSITIONS,)


def test_an_observer_needing_a_channel_the_transport_lacks_is_refused_at_build(monkeypatch):
    monkeypatch.setattr(GPIObserver, "needs", (JOINT_POSITIONS, "imu_rate"))
    with pytest.raises(ConfigError, match=r"\[observer\]: observer 'gpi' needs the sensor channel\(s\) imu_rate, which "
                                          r"transport 'sim' does not provide \(it provides joint_positions\)"):
        build(Scenario.load(None, {"duration": 0.1}))


def test_an_observer_is_given_the_channels_it_needs_before_each_update(monkeypatch):
    reference = loop.run(build(Scenario.load(None, {"duration": 0.2})))
    sensed = []
    read = SimTransport.on_read

    def with_imu(self, t, deadline):
        meas = read(self, t, deadline)
        meas.sensors = {"imu_rate": np.full(3, t)}
        return meas
    monkeypatch.setattr(SimTransport, "provides", (JOINT_POSITIONS, "imu_rate"))
    monkeypatch.setattr(SimTransport, "on_read", with_imu)
    monkeypatch.setattr(GPIObserver, "needs", (JOINT_POSITIONS, "imu_rate"))
    monkeypatch.setattr(GPIObserver, "sense", lambda self, t, sensors: sensed.append((t, sensors["imu_rate"][0])))
    log = loop.run(build(Scenario.load(None, {"duration": 0.2})))
    assert sensed == [(t, t) for t in log["t"]]
    same_logs(log, reference)                          # the channels reached the observer, nothing else changed



def test_the_transport_plugins_import_the_api_and_say_why_they_need_more():
    """Beyond biped_adrc.api and their own package, an import carries `# beyond the API: why`."""
    root = Path(__file__).resolve().parents[1] / "plugins" / "transports"
    bare = []
    for path in sorted(root.rglob("*.py")):
        lines = path.read_text().splitlines()
        for node in ast.walk(ast.parse("\n".join(lines))):
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            beyond = [n for n in names if n.startswith("biped_adrc.") and n != "biped_adrc.api"
                      and not n.startswith("biped_adrc.plugins.transports")]
            if beyond and "# beyond the API: " not in lines[node.lineno - 1]:
                bare.append(f"{path.relative_to(root)}:{node.lineno} {beyond[0]}")
    assert not bare, bare
