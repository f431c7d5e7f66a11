"""Controller health: a controller that cannot steer is an ERROR, a single fallback is not;
the status ladder of mpc_node, gravest condition first."""

from auv_domp.control.health import (controller_health, controller_status, ERROR,
                                     FAILING_STEPS, OK, WARN)


def test_healthy_and_single_fallbacks_are_not_reported():
    assert controller_health([True] * 30, [0.001] * 30, 0.2) is None
    assert controller_health([True, False, True, False], [0.001] * 4, 0.2) is None
    assert controller_health([], [], 0.2) is None


def test_a_run_of_failures_is_reported():
    message = controller_health([True] + [False] * FAILING_STEPS, [0.0] * 11, 0.2)
    assert message and f'last {FAILING_STEPS} steps failed' in message


def test_solves_slower_than_the_period_are_reported():
    message = controller_health([True] * 10, [2.0] * 10, 1.0)
    assert message and 'cannot keep its period' in message and '2000 ms' in message
    assert controller_health([True] * 3, [2.0] * 3, 1.0) is None  # too few steps to judge


def _status(**changes):
    """controller_status of a healthy step, with ``changes``."""
    state = dict(odom_stale=False, stale_command='zero', health=None,
                 step_status='Solve_Succeeded', fallback=False, infeasible=None,
                 estimate_stale=False, estimate_fallback='nominal', clamped=False,
                 rejection=None)
    return controller_status(**{**state, **changes})


def test_status_is_ok_with_the_solver_status_when_nothing_is_wrong():
    assert _status() == (OK, 'Solve_Succeeded')


def test_each_condition_gives_its_level_and_message():
    assert _status(odom_stale=True, stale_command='hold') == (ERROR, 'odometry stale: hold '
                                                              'command')
    assert _status(health='controller not steering') == (ERROR, 'controller not steering')
    assert _status(step_status=None) == (WARN, 'waiting for odometry')
    assert _status(fallback=True, step_status='time budget exceeded') == (
        WARN, 'fallback: time budget exceeded')
    assert _status(infeasible='the line cannot be held') == (WARN, 'the line cannot be held')
    assert _status(estimate_stale=True, estimate_fallback='last') == (
        WARN, 'estimate stale: last model')
    assert _status(clamped=True) == (WARN, 'disturbance estimate beyond safety.w_bound: '
                                     'clamped')
    assert _status(rejection='stamp before the last') == (
        WARN, 'odometry rejected: stamp before the last')


def test_the_gravest_condition_is_reported():
    everything = dict(health='not steering', step_status='x', fallback=True,
                      infeasible='cannot hold', estimate_stale=True, clamped=True,
                      rejection='junk')
    assert _status(odom_stale=True, **everything)[1].startswith('odometry stale')
    assert _status(**everything) == (ERROR, 'not steering')
    assert _status(**{**everything, 'health': None}) == (WARN, 'fallback: x')
    assert _status(**{**everything, 'health': None, 'fallback': False}) == (WARN, 'cannot hold')
    assert _status(clamped=True, rejection='junk', estimate_stale=True)[1].startswith(
        'estimate stale')
    assert _status(clamped=True, rejection='junk')[1].endswith('clamped')


def test_a_controller_that_is_not_active_says_so_and_an_error_is_an_error():
    assert _status(lifecycle='inactive', odom_stale=True) == (OK, 'inactive: not commanding')
    assert _status(lifecycle='unconfigured') == (OK, 'unconfigured: not commanding')
    assert _status(lifecycle='unconfigured', error='building the controller failed: x') == (
        ERROR, 'unconfigured after an error: building the controller failed: x')
