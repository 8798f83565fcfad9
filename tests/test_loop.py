import numpy as np

from biped_adrc import loop, metrics
from biped_adrc.runlog import FLAG_NAN_MEASUREMENT
from biped_adrc.scenario import Scenario, build
from biped_adrc.types import Estimate


def _exp(**over):
    return build(Scenario.load(None, {"duration": 0.5, **over}))


def _run_with_missing(bad_ticks, coordinate=3):
    exp = _exp()
    real_read = exp.transport.read
    count = {"k": 0}

    def faulty_read():
        m = real_read()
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

    class Recorder:                       # a pacer that only notes what the loop runs with
        def __init__(self):
            self.enabled = []

        def wait(self, k):
            self.enabled.append(gc.isenabled())
            return 0.0

    assert gc.isenabled()
    pacer = Recorder()
    loop.run(_exp(duration=0.1), pacer=pacer)
    assert len(pacer.enabled) == 21 and not any(pacer.enabled)
    assert gc.isenabled()


def test_a_paced_loop_tells_the_transport_when_each_read_must_return():
    from biped_adrc.realtime import READ_SHARE, Pacer

    exp = _exp(duration=0.02)
    pacer = Pacer(exp.context.period)
    seen = []
    read = exp.transport.read

    def recording_read():
        seen.append(exp.transport.read_by)
        return read()
    exp.transport.read = recording_read
    loop.run(exp, pacer=pacer)
    T = exp.context.period
    assert len(seen) == 5
    assert np.allclose(np.array(seen) - pacer.t0, (np.arange(5) + READ_SHARE) * T, atol=1e-12)
