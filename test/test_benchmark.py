"""The benchmark runs and reports the documented fields (no timing is asserted here)."""

import json
from pathlib import Path
import subprocess
import sys

import pytest


def test_bench_quick_json_has_the_fields():
    exe = Path(sys.executable).with_name('auv-domp')
    proc = subprocess.run([str(exe), 'bench', '--quick', '--no-ros', '--json'],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout)
    assert result['sim_realtime_factor'] > 10  # 260 measured: the simulation runs at all
    assert [(p['Np'], p['Nc']) for p in result['problems']] == [(10, 10), (50, 50)]
    for problem in result['problems']:
        assert set(problem) >= {'Np', 'Nc', 'solvers', 'ratio_ipopt', 'ratio_do_mpc',
                                'max_dN', 'max_dfinal'}
        for name in ('auv_domp', 'casadi_ipopt', 'do_mpc'):
            assert set(problem['solvers'][name]) == {'median_ms', 'p90_ms', 'p99_ms', 'max_ms'}
        # The same problem: the closed loops agree to solver tolerance (1.8e-7 and 4.3e-7 N m
        # measured; the 100x100 loop, not in --quick, parts at a second minimum), on steps
        # most of which are off the torque limit (12 and 17 of 50 at it, measured), so that
        # the agreement compares answers the limit does not give away.
        assert problem['max_dN'] < 1e-4 and problem['max_dfinal'] < 1e-4
        assert problem['saturated_steps'] < problem['steps'] / 2
    assert result['native_step'] is True
    assert all(pool['threads'] == 1 for pool in result['threads'] if pool['api'] == 'blas')
    cold = {c['cached']: c for c in result['cold_process']}
    assert set(cold) == {True, False} and all(c['native'] for c in cold.values())
    # An empty cache compiles the step (gcc), a warm one loads it.
    assert cold[False]['build_s'] > cold[True]['build_s']
    for problem in result['problems']:
        # The real-time-iteration loop, timed beside, and its IAE against the converged one.
        assert set(problem['solvers']['auv_domp_rti']) == {'median_ms', 'p90_ms', 'p99_ms',
                                                           'max_ms'}
        assert problem['rti_iae'] == pytest.approx(problem['iae'], rel=1e-3)  # 1e-4 measured
    # The step under the fin rate limit, native, beside the step without, from the paper's
    # start, where the limit binds (a figure, not a target: x1.30-1.40 measured).
    assert [(s['Np'], s['Nc']) for s in result['rate_limited']] == [(10, 10), (50, 50)]
    for step in result['rate_limited']:
        assert step['native'] and step['limited_ms']['median'] > 0.0
        assert step['max_move']['limited'] <= step['move_limit'] * (1 + 1e-9)
    assert any(s['max_move']['free'] > s['move_limit'] for s in result['rate_limited'])
    # The 3-D step beside the 2-D one: the vertical steps of a horizontal period added (a
    # figure, not a target: x5.3-5.8 and x2.2-2.6 measured at 10 and 50, five vertical steps
    # per horizontal one), and the same replayed without the loop around them (per step
    # x1.78-1.85 and x1.21-1.24 measured).
    assert [(s['Np'], s['Nc']) for s in result['three_d']] == [(10, 10), (50, 50)]
    for step in result['three_d']:
        assert step['rounds'] == 2  # --quick
        assert step['step_3d_ms']['median'] > step['step_2d_ms']['median'] > 0.0
        assert step['step_3d_ms']['median'] > step['step_3d_single_ms']['median'] > 0.0
        assert step['vertical_rate_limited_ms']['median'] > 0.0
        assert step['vertical_max_move'] <= 0.05 * 0.2 * (1 + 1e-9)  # rad per vertical period
        replayed = step['replayed']
        assert replayed['repeats'] == 5  # --quick
        assert replayed['step_3d_single_us'] > replayed['step_2d_us'] > 0.0
        assert replayed['vertical_us'] > 0.0 and replayed['vertical_rate_limited_us'] > 0.0
        assert replayed['vertical_rate_ratio_on_limited_states'] > 0.0
        assert replayed['vertical_rate_ratio_on_free_states'] > 0.0


def test_the_live_figures_are_each_steps_fastest_over_loops_taken_in_turns(monkeypatch):
    # fastest_loops runs the configs in turns, round after round, and keeps each step's
    # fastest time of both planes (with the first round's calls); a loop whose steps differ
    # from the first round's is not the same closed loop, and is refused.
    from types import SimpleNamespace
    import numpy as np
    from auv_domp import benchmark
    order, times = [], iter([[3.0, 1.0], [5.0, 5.0], [2.0, 4.0], [6.0, 1.0]])

    def recorded_run(config):
        order.append(config)
        vertical = SimpleNamespace(solve_times=np.array(next(times)) * 10)
        return SimpleNamespace(iterations=np.array([3, 3]), solve_times=np.array(
            vertical.solve_times / 10), vertical=vertical), [config]

    monkeypatch.setattr(benchmark, 'recorded_run', recorded_run)
    (a, a_calls), (b, b_calls) = benchmark.fastest_loops(['a', 'b'], 2)
    assert order == ['a', 'b', 'a', 'b'] and (a_calls, b_calls) == (['a'], ['b'])
    assert list(a.solve_times) == [2.0, 1.0] and list(b.solve_times) == [5.0, 1.0]
    assert list(a.vertical.solve_times) == [20.0, 10.0]

    def another_loop(config):
        result, calls = recorded_run(config)
        result.iterations = np.array([3, len(order)])
        return result, calls

    times = iter([[1.0, 1.0]] * 4)
    monkeypatch.setattr(benchmark, 'recorded_run', another_loop)
    with pytest.raises(RuntimeError, match='not deterministic'):
        benchmark.fastest_loops(['a'], 2)


def test_the_fin_rate_rows_keep_each_steps_fastest_over_loops_taken_in_turns(monkeypatch):
    # rate_limited_step runs the free and the limited loop in turns, round after round, and
    # keeps each step's fastest time; a loop whose torques differ from the first round's is
    # not the same closed loop, and is refused.
    import numpy as np
    from auv_domp import benchmark
    from auv_domp.config import Config
    order, times = [], iter([[3.0, 1.0], [5.0, 5.0], [2.0, 4.0], [6.0, 1.0]])
    torques = {}

    def closed_loop(config, controller, steps):
        rate = config.mpc.fin_rate_limit
        order.append(rate)
        N = torques.setdefault(rate, np.array([1.0, 2.0]) + rate)
        return {'times': np.array(next(times)) * 1e-3, 'N': N.copy(), 'final': None, 'iae': 0}

    monkeypatch.setattr(benchmark, 'closed_loop', closed_loop)
    monkeypatch.setattr(benchmark, '_mpc_controller', lambda config, w: None)
    row = benchmark.rate_limited_step(Config(), 10, 10, 2, rounds=2)
    rate = benchmark.RATE_LIMIT
    assert order == [0.0, rate, 0.0, rate] and row['rounds'] == 2
    assert row['free_ms']['median'] == pytest.approx(1.5)  # steps 2.0 and 1.0
    assert row['limited_ms']['median'] == pytest.approx(3.0)  # steps 5.0 and 1.0
    times = iter([[1.0, 1.0]] * 4)

    def another_loop(config, controller, steps):
        result = closed_loop(config, controller, steps)
        result['N'] = result['N'] + len(order)
        return result

    monkeypatch.setattr(benchmark, 'closed_loop', another_loop)
    with pytest.raises(RuntimeError, match='not deterministic'):
        benchmark.rate_limited_step(Config(), 10, 10, 2, rounds=2)


def test_the_stern_rate_limit_is_also_compared_on_the_same_states(monkeypatch):
    # replayed_figures pairs each controller with each run's vertical calls: with replay
    # times that encode both (x2 for the limited controller, x3 for the limited run's
    # states), the three ratios decode to their own pairs.
    import numpy as np
    from auv_domp import benchmark
    from auv_domp.config import Config
    configs = benchmark.three_d_configs(Config(), 10, 10)

    def calls(run):
        return [(0, (run,), {}), *[(1, (run,), {}) for _ in range(5)]] * 2

    def fastest_replays(runs, repeats):
        return [np.array([(2.0 if config.vertical.stern_rate_limit > 0.0 else 1.0)
                          * (3.0 if args[0] == 'limited' else 1.0) for _, args, _ in run])
                for config, run in runs]

    monkeypatch.setattr(benchmark, 'fastest_replays', fastest_replays)
    figures = benchmark.replayed_figures(
        list(zip(configs, (calls('flat'), calls('spatial'), calls('limited')))), 1)
    assert figures['vertical_rate_ratio'] == 6.0  # each on its own run
    assert figures['vertical_rate_ratio_on_limited_states'] == 2.0
    assert figures['vertical_rate_ratio_on_free_states'] == 2.0


@pytest.mark.ros  # a ROS loop: with the other ROS tests, one after another, never beside them
def test_ros_latency_pairs_each_control_odometry_with_its_torque():
    from auv_domp.benchmark import ros_latency
    default = Path(__file__).resolve().parents[1] / 'config' / 'default.yaml'
    for priority in (0, 50):
        result = ros_latency(default, 4.0, thread_priority=priority)
        if 'error' in result:  # SCHED_FIFO refused to this user
            assert priority and 'CAP_SYS_NICE' in result['error'], result
            continue
        # 4 s at Ts = 0.2 s: about 20 control steps, every one answered, within the period
        # (the latencies are a few ms here), and never before its odometry went out.
        assert result['samples'] >= 15 and result['unanswered'] == 0, result
        assert 0.0 < result['min'] and result['max'] < result['period_ms'], result
        assert result['thread_priority'] == priority
