import numpy as np

from biped_adrc import loop, metrics
from biped_adrc.runlog import FLAG_NAN_MEASUREMENT
from biped_adrc.scenario import Scenario, build


def _exp(**over):
    return build(Scenario.load(None, {"duration": 0.5, **over}))


def test_nan_measurement_holds_last_safe_command_and_is_logged():
    exp = _exp()
    real_read = exp.transport.read
    bad_ticks = {40, 41, 42}
    count = {"k": 0}

    def faulty_read():
        m = real_read()
        if count["k"] in bad_ticks:
            m.q = m.q.copy()
            m.q[3] = np.nan
        count["k"] += 1
        return m

    exp.transport.read = faulty_read
    log = loop.run(exp)
    flags = log["flags"]
    assert np.flatnonzero(flags & FLAG_NAN_MEASUREMENT).tolist() == sorted(bad_ticks)
    u = log["u"]
    for k in bad_ticks:
        assert np.array_equal(u[k], u[39])          # last safe command held
    assert np.all(np.isfinite(log["q_hat"]))        # the observer never saw the NaN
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
