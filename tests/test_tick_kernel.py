"""The compiled tick (model/tick_kernel.py) gives the Python tick's numbers, bit for bit.

Every run below is made twice, once with the input gain's ``compiled_tick`` refused (the
Python tick, core/tick.py's ``step``) and once as the loop makes it, and the two logs must be
equal in every column: the paper scenario, one with measurement dropouts and noise (the ticks
with a NaN coordinate go back to the Python tick and the next ones forward again), and a
pair without linear forms, which never compiles.
"""

import os

import numpy as np
import pytest

from biped_adrc.core import loop
from biped_adrc.core.tick import Tick
from biped_adrc.model import input_gain, tick_kernel
from biped_adrc.run.scenario import Scenario, build

COLUMNS = ("t", "y", "q_hat", "v_hat", "rho_hat", "q_ref", "v_ref", "a_ref", "u_cmd", "u", "q_true", "v_true",
           "tip_forces", "tip_positions", "flags")


@pytest.fixture(scope="module")
def kernel_builds():
    try:
        tick_kernel.library()
        tick_kernel.numpy_blas()
    except tick_kernel.KernelUnavailable as exc:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI must build the compiled tick: {exc}")
        pytest.skip(f"the compiled tick cannot run here: {exc}")


def _runs(monkeypatch, overrides):
    """(Python tick's log, the loop's own log, whether the loop's tick was compiled)."""
    used = []
    real = Tick.__init__

    def spy(self, *args, **kwargs):
        real(self, *args, **kwargs)
        used.append(self.kernel is not None)

    with monkeypatch.context() as m:
        m.setattr(input_gain.InputGain, "compiled_tick", lambda self, *forms: None)
        python = loop.run(build(Scenario.load(None, overrides)))
    with monkeypatch.context() as m:
        m.setattr(Tick, "__init__", spy)
        compiled = loop.run(build(Scenario.load(None, overrides)))
    return python, compiled, used[-1]


def _assert_same(a, b):
    assert a.size == b.size
    for key in COLUMNS:
        assert np.array_equal(np.asarray(a[key]), np.asarray(b[key]), equal_nan=True), key


def test_the_paper_run_is_the_same_compiled(monkeypatch, kernel_builds):
    python, compiled, used = _runs(monkeypatch, {})
    assert used                                           # gpi + adrc on the paper scenario: compiled
    _assert_same(python, compiled)


def test_dropouts_go_back_to_the_python_tick_and_keep_every_figure(monkeypatch, kernel_builds):
    over = {"duration": 2.0, "transport.dropout": 0.02, "transport.noise_std": 1e-4, "seed": 1}
    python, compiled, used = _runs(monkeypatch, over)
    assert used
    assert 5 < np.count_nonzero(compiled["flags"]) < compiled.size // 2     # some ticks had a NaN coordinate
    _assert_same(python, compiled)


def test_an_observer_without_a_linear_form_is_not_compiled(monkeypatch, kernel_builds):
    python, compiled, used = _runs(monkeypatch, {"duration": 1.0, "observer.name": "st"})
    assert not used
    _assert_same(python, compiled)


def test_a_ramped_observer_or_a_limited_law_keeps_the_python_tick(monkeypatch, kernel_builds):
    for over in ({"duration": 0.5, "observer.ramp_s": 0.1}, {"duration": 0.5, "controller.rho_limit": 50.0}):
        _, _, used = _runs(monkeypatch, over)
        assert not used, over


def test_a_law_that_overrides_compute_or_a_patched_one_keeps_the_python_tick(monkeypatch, kernel_builds):
    """A form describes the methods of the class that declares it: a subclass overriding
    ``compute`` alone, or ``compute`` replaced on the instance, runs the Python tick."""
    from biped_adrc.plugins.controllers.adrc import ADRCController

    class Tweaked(ADRCController):
        def compute(self, t, estimate, ref, g_inv):
            return 0.5 * super().compute(t, estimate, ref, g_inv)

    def ticks_compiled(exp):
        return Tick(exp.context, exp.observer, exp.controller, _schedule(exp),
                    exp.saturation, read=lambda deadline: None).kernel is not None

    exp = build(Scenario.load(None, {"duration": 0.1}))
    assert ticks_compiled(exp)
    exp.controller.compute = lambda t, estimate, ref, g_inv: np.zeros(exp.context.m)
    assert not ticks_compiled(exp)
    exp = build(Scenario.load(None, {"duration": 0.1}))
    exp.controller.__class__ = Tweaked
    assert not ticks_compiled(exp)


def _schedule(exp):
    from biped_adrc.core.reference_schedule import BLOCK_TICKS, ReferenceSchedule
    return ReferenceSchedule(exp.reference, exp.context.period, BLOCK_TICKS)


def test_the_rk4_observer_which_reads_the_previous_sample_is_the_same_compiled(monkeypatch, kernel_builds):
    over = {"duration": 1.0, "observer.discretisation": "rk4"}
    assert build(Scenario.load(None, over)).observer.linear_form().y_prev is not None
    python, compiled, used = _runs(monkeypatch, over)
    assert used
    _assert_same(python, compiled)
