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


def test_the_recording_starts_once_it_has_the_commands_the_plant_takes():
    # The recorder is ready (and the paused plant of auv-domp run --bag starts) after a message
    # on each of these: with the fin angle as the plant's input, the angle identify reads,
    # whose command of t = 0 could otherwise be missing from the bag (a late match; seen in
    # benchmarks/remus_6dof.py, whose fits then differed from run to run); and the estimates
    # (a CI run's bag lacked those of t = 0 and 0.05 s).
    from auv_domp import topics
    estimates = (topics.CURRENT, topics.WRENCH)
    assert topics.recording_starts_after(Config()) == (
        topics.ODOM, topics.RUDDER_TORQUE, *estimates)
    fin = Config().replace(plant__input='fin', vertical__enabled=True)
    assert topics.recording_starts_after(fin) == (
        topics.ODOM, topics.RUDDER_TORQUE, topics.RUDDER_ANGLE, topics.STERN_ANGLE, *estimates)
