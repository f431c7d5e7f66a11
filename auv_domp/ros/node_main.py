"""The ``main`` of every auv_domp node, in the Jazzy demo_nodes_py shape, made safe.

A configuration error is one line on stderr and exit code 2; SIGINT and SIGTERM are a normal
stop (exit 0); the node is destroyed only if it was built.

rclpy's own signal handler shuts the context down at once, which races with a subscription
being taken inside ``spin`` (seen here as a RuntimeError from ``take_message`` at shutdown).
The handlers below only set a flag; the loop leaves ``spin_once`` and then cleans up in order.
"""

from __future__ import annotations

import faulthandler
import signal
import sys
import threading
import time
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from auv_domp.params import ConfigError
from auv_domp.recording.writer import BagError

EXIT_CONFIG = 2

SPIN_PERIOD = 0.1
"""Longest wait of one spin, s: how soon a stop request is noticed."""

DRAIN_TIME = 0.2
"""Wall time spent on callbacks already due after a stop request, s."""

STOP_TIMEOUT = 4.0
"""Wall time allowed from a stop request to the end of the process, s (``auv-domp run``
escalates to SIGTERM after 5 s)."""


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None,
             events: bool = True) -> int:
    """Initialise rclpy, build the node with ``factory``, spin until stopped; exit code.

    ``events``: rclpy's EventsExecutor, which dispatches each message without rebuilding a
    wait set; the SingleThreadedExecutor took about 1.5 ms per callback here, the larger part
    of the loop's odometry-to-torque latency. The recorder keeps the SingleThreadedExecutor
    (the EventsExecutor failed with its raw subscriptions and matched events).
    """
    stop = threading.Event()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = None
    try:
        node = factory()
        executor = EventsExecutor() if events else SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
        # A stop that hangs (seen once in the suite, cause unknown) prints every thread's
        # stack to the log and exits, instead of waiting for SIGKILL without a trace.
        faulthandler.dump_traceback_later(STOP_TIMEOUT, exit=True)
        # Take what has already arrived (a recorder must not drop its queue on the way out).
        deadline = time.monotonic() + DRAIN_TIME
        while rclpy.ok() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.0)
    except (ConfigError, BagError) as err:
        print(f'{getattr(factory, "__name__", "node")}: error: {err}', file=sys.stderr)
        return EXIT_CONFIG
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
