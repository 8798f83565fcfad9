"""Run metrics (framework/metrics.py): the convergence time exists only for an error that
comes down into its band and stays there."""

import numpy as np

from biped_adrc.metrics import cell, convergence_time


T = np.arange(0.0, 3.0, 0.01)


def test_a_decaying_error_converges_where_it_enters_twice_its_bound_for_good():
    norm = np.exp(-3.0 * T) + 0.01
    bound = norm[T >= 2.0].max()
    t = convergence_time(T, norm, bound)
    assert norm[T >= t].max() <= 2 * bound < norm[T < t][-1]


def test_an_error_that_never_comes_down_has_no_convergence_time():
    growing = 0.1 + 0.2 * T            # at most twice its last second's bound throughout
    assert convergence_time(T, growing, growing[T >= 2.0].max()) is None
    late_burst = np.where(T > 2.99, 10.0, 0.01)      # outside its band at the end
    assert convergence_time(T, late_burst, 0.01) is None
    assert cell(None, ".3f") == "—" and cell(0.4, ".3f") == "0.400"
