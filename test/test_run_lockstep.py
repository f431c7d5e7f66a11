"""auv-domp run keeps its plant in step with the controller: ros.command_wait raised to a
second of the plant's ticks (auv_domp.ros.loop.lockstep_ticks)."""

from auv_domp.config import Config
from auv_domp.ros.loop import LOCKSTEP_WAIT, lockstep_ticks


def test_the_plant_of_a_run_waits_a_second_for_each_answer():
    config = Config()  # observer.rate 20 Hz, ros.command_wait 4 ticks
    tick = 1.0 / (config.observer.rate * 20.0)  # wall seconds a tick at x20
    assert lockstep_ticks(config, 20.0) * tick >= LOCKSTEP_WAIT
    assert lockstep_ticks(config, 20.0) == 400
    assert lockstep_ticks(config, 1.0) == 20
    # A longer wait configured is kept; the parameter's range bounds it.
    assert lockstep_ticks(config.replace(ros__command_wait=900), 1.0) == 900
    assert lockstep_ticks(config, 100.0) == 1000
