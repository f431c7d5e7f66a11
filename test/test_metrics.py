"""Metrics of a trace against hand-computed values."""

import numpy as np
import pytest

from auv_domp.metrics import compute_metrics, percentiles_ms, settling_time


def test_metrics_of_a_known_trace():
    t = np.linspace(0.0, 10.0, 101)
    e = np.where(t < 4.0, 2.0 - 0.5 * t, 0.1)
    x = np.column_stack((e, np.zeros_like(t), np.full_like(t, 0.1), np.zeros_like(t)))
    N = np.where(t < 2.0, -10.0, -8.0)
    m = compute_metrics(t, x, N, 10.06, [0.001, 0.002, 0.003], 1)
    assert m['e_ss'] == pytest.approx(0.1)
    assert m['max_abs_e'] == pytest.approx(2.0)
    assert m['iae'] == pytest.approx(0.5 * 4.0 * 2.0 + 6.0 * 0.1, rel=1e-2)
    assert m['settling_time'] == pytest.approx(3.1)  # |e| < 0.5 from t = 3.1 on
    assert m['max_abs_N'] == 10.0 and m['final']['N'] == -8.0
    assert m['solve_ms']['median'] == pytest.approx(2.0)
    assert m['solver_failures'] == 1


def test_settling_never_and_empty_solve_times():
    assert settling_time([0.0, 1.0], [0.0, 1.0]) is None
    assert settling_time([0.0, 1.0], [0.1, 0.1]) == 0.0
    assert percentiles_ms([]) == {'median': None, 'p90': None, 'p99': None, 'max': None}
