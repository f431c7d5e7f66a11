"""Controller health: a controller that cannot steer is an ERROR, a single fallback is not."""

from auv_domp.control.health import controller_health, FAILING_STEPS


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
