import numpy as np
import pytest

from biped_adrc.analysis import metrics
from biped_adrc.core import loop
from biped_adrc.core.logs.runlog import FLAG_NAN_MEASUREMENT
from biped_adrc.core.types import Estimate
from biped_adrc.run.scenario import Scenario, build


def _exp(**over):
    return build(Scenario.load(None, {"duration": 0.5, **over}))


def _run_with_missing(bad_ticks, coordinate=3):
    exp = _exp()
    real_read = exp.transport.read
    count = {"k": 0}

    def faulty_read(deadline=None):
        m = real_read(deadline)
        if count["k"] in bad_ticks:
            m.q = m.q.copy()
            m.q[coordinate] = np.nan
        count["k"] += 1
        return m

    exp.transport.read = faulty_read
    return exp, loop.run(exp)


def test_a_missing_measurement_is_predicted_from_the_estimate_and_logged():
    bad_ticks = {40, 41, 42}
    _, clean = _run_with_missing(set())
    exp, log = _run_with_missing(bad_ticks)
    flags = log["flags"]
    assert np.flatnonzero(flags & FLAG_NAN_MEASUREMENT).tolist() == sorted(bad_ticks)
    assert np.isnan(log["y"][sorted(bad_ticks), 3]).all()          # the log keeps what was read
    assert np.all(np.isfinite(log["q_hat"]))                         # the observer never saw the NaN
    k = min(bad_ticks)
    before = Estimate(log["q_hat"][k - 1], log["v_hat"][k - 1], log["rho_hat"][k - 1])
    gu = exp.context.input_gain.at(log["y"][k - 1])[0].dot(log["u"][k - 1])
    expected = loop.predicted(before, gu, log["t"][k] - log["t"][k - 1])
    assert abs(expected[3] - log["q_hat"][k, 3]) < 1e-3              # it was fed the prediction
    # Three periods without one joint's position cost nearly nothing: a held sample instead
    # (the robot seen as stopped) moves the robot 0.047 rad away from the clean run.
    assert np.max(np.abs(log["q_true"] - clean["q_true"])) < 0.005
    assert [e["kind"] for e in log.events].count("nan_measurement") == len(bad_ticks)
    assert metrics.summarize(log)["nan_measurements"] == 3


def test_saturation_is_always_applied_and_the_observer_sees_it():
    exp = _exp(**{"actuation.limit": 5.0})
    log = loop.run(exp)
    assert np.max(np.abs(log["u"])) <= 5.0 + 1e-12
    assert np.max(np.abs(log["u_cmd"])) > 5.0        # the controller asked for more


def test_runs_are_deterministic():
    a = loop.run(_exp(**{"transport.noise_std": 1e-4}))
    b = loop.run(_exp(**{"transport.noise_std": 1e-4}))
    assert np.array_equal(a["q_true"], b["q_true"]) and np.array_equal(a["u"], b["u"])


def test_a_paced_run_keeps_the_cyclic_garbage_collector_off_and_restores_it():
    import gc

    from biped_adrc.core.realtime import Pacer

    class Recorder(Pacer):                # the loop's Pacer, noting what the loop runs with
        def __init__(self, period):
            super().__init__(period)
            self.enabled = []

        def wait(self, k):
            self.enabled.append(gc.isenabled())
            return super().wait(k)

    assert gc.isenabled()
    exp = _exp(duration=0.1, **{"transport.clock": "realtime"})
    pacer = Recorder(exp.context.period)
    loop.run(exp, pacer=pacer)
    assert len(pacer.enabled) == 21 and not any(pacer.enabled)
    assert gc.isenabled()


def test_a_paced_loop_gives_each_read_its_deadline():
    from biped_adrc.core.realtime import READ_SHARE, Pacer

    exp = _exp(duration=0.02, **{"transport.clock": "realtime"})
    pacer = Pacer(exp.context.period)
    seen = []
    read = exp.transport.read

    def recording_read(deadline=None):
        seen.append(deadline)
        return read(deadline)
    exp.transport.read = recording_read
    loop.run(exp, pacer=pacer)
    T = exp.context.period
    assert len(seen) == 5
    assert np.allclose(np.array(seen) - pacer.t0, (np.arange(5) + READ_SHARE) * T, atol=1e-12)


def test_the_loop_paces_a_realtime_transport_and_only_that():
    """Nothing can run a realtime transport unpaced: unpaced, the loop makes its own Pacer;
    a pacer given for a free transport is refused."""
    import time

    from biped_adrc.core.clock import Clock
    from biped_adrc.core.realtime import Pacer

    exp = _exp(duration=0.1, **{"transport.clock": "realtime"})
    assert exp.transport.clock is Clock.REALTIME
    start = time.perf_counter()
    loop.run(exp)
    assert time.perf_counter() - start >= 0.1 - 1e-3          # 21 ticks 5 ms apart: at least 100 ms
    free = _exp(duration=0.1)
    assert free.transport.clock is Clock.FREE
    with pytest.raises(ValueError, match="free transport is not paced"):
        loop.run(free, pacer=Pacer(free.context.period))


def test_a_transport_says_its_clock_and_refuses_another():
    from biped_adrc.core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"\[transport\] clock: 'lockstep' is not allowed for this backend .*allowed: "
                                          r"'free', 'realtime'"):
        _exp(**{"transport.clock": "lockstep"})
    with pytest.raises(ConfigError, match=r"'fast' is not allowed; allowed: 'free', 'realtime'"):
        _exp(**{"transport.clock": "fast"})


def test_replay_predicts_a_missing_sample_as_the_loop_did():
    """The one Tick: replaying a run that had NaN measurements through the same observer
    gives back the loop's own estimates, NaN ticks included."""
    from biped_adrc.analysis import replay

    exp, log = _run_with_missing({40, 41, 42})
    fresh = build(Scenario.load(None, {"duration": 0.5}))
    q_hat, v_hat = replay.replay(fresh.observer, log, fresh.context)
    assert np.isnan(log["y"][40:43, 3]).all()
    np.testing.assert_array_equal(q_hat, log["q_hat"])
    np.testing.assert_array_equal(v_hat, log["v_hat"])
