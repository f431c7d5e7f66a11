"""The ``main`` of every auv_domp node, in the Jazzy demo_nodes_py shape, made safe.

A configuration error is one line on stderr and exit code 2; SIGINT and SIGTERM are a normal
stop (exit 0); the node is destroyed only if it was built.

rclpy's own signal handler shuts the context down at once, which races with a subscription
being taken inside ``spin`` (seen here as a RuntimeError from ``take_message`` at shutdown).
The handlers below only set a flag; the loop leaves ``spin_once`` and then cleans up in order.
"""

from __future__ import annotations

import difflib
import faulthandler
import signal
import sys
import threading
import time
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from auv_domp.runtime.blas import single_threaded_blas
from auv_domp.config import block_names, ConfigError, load_config, NODE_GROUPS
from auv_domp.recording.writer import BagError
from auv_domp.runtime.scheduling import raise_priority

EXIT_CONFIG = 2

SPIN_PERIOD = 0.1
"""Longest wait of one spin, s: how soon a stop request is noticed."""

DRAIN_TIME = 0.2
"""Wall time spent on callbacks already due after a stop request, s."""

STOP_TIMEOUT = 4.0
"""Wall time allowed from a stop request to the end of the process, s (``auv-domp run``
escalates to SIGTERM after 5 s)."""

EXIT_DEADLINE = 6
"""Whole seconds from a stop request after which the kernel ends the process (SIGALRM)."""


def user_arguments(args: Sequence[str]) -> list[str]:
    """The arguments before ``--ros-args`` (the program name excluded)."""
    args = list(args[1:])
    return args[:args.index('--ros-args')] if '--ros-args' in args else args


def params_files(args: Sequence[str]) -> list[str]:
    """The files of every ``--params-file FILE`` inside the ROS arguments."""
    args = list(args)
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a == '--params-file'
            and '--ros-args' in args[:i]]


def check_params_files(args: Sequence[str], node_name: str) -> None:
    """Validate every ``--params-file`` as the core does before rclpy reads it, so that a
    missing, empty or invalid file, a misspelled parameter or group, and a block meant for
    this node under a near-miss name are one line naming the file, not an RCLError traceback
    or a silently ignored value.

    Raises
    ------
    ConfigError
        naming the file and what is wrong.
    """
    for path in params_files(args):
        load_config(path, node_name)
        for key in block_names(path):
            name = key.rstrip('/').rsplit('/', 1)[-1]
            if name != node_name and difflib.get_close_matches(name, [node_name], cutoff=0.8):
                raise ConfigError(f'{path}: block {key!r} is not {node_name!r} (a misspelled '
                                  'node name?); its parameters would be ignored')


def usage(node_name: str, doc: str) -> str:
    """``--help`` text of a node: how to start it, then its module docstring."""
    text = doc.strip().replace('``', '')  # the docstring's literals, as plain text
    return (f'usage: {node_name} [--help] [--ros-args --params-file FILE [-p NAME:=VALUE ...] '
            f'[-r FROM:=TO ...]]\n\n{text}\n\nParameters: the groups '
            f'{", ".join(NODE_GROUPS.get(node_name, ("all",)))} (docs/parameters.md); one '
            'params file serves every node; exit code 2 for a bad parameter or file.')


def start_managed(node) -> None:
    """Configure and activate a managed node at start (``ros.autostart``), as nav2's
    lifecycle manager does with its ``autostart``.

    Raises
    ------
    ConfigError
        naming the transition that failed and why (the node's ``last_error``).
    """
    for name, trigger in (('configure', node.trigger_configure),
                          ('activate', node.trigger_activate)):
        if trigger() != TransitionCallbackReturn.SUCCESS:
            raise ConfigError(f'{node.get_name()} could not {name}: '
                              f'{getattr(node, "last_error", "") or "the transition failed"}')


def _raise_priority(node: Node) -> None:
    """``ros.thread_priority`` for a control node (``CONTROL``), with a log line either way."""
    config = getattr(node, 'config', None)
    if config is None or not getattr(node, 'CONTROL', False):
        return  # the plant simulator and the tools run on the normal scheduler
    priority = config.ros.thread_priority
    if priority <= 0:
        return
    why_not = raise_priority(priority)
    if why_not is None:
        node.get_logger().info(f'threads at SCHED_FIFO priority {priority}')
    else:
        node.get_logger().warn(f'ros.thread_priority {priority} not applied ({why_not}); '
                               'running on the normal scheduler')


def _request_stop(stop: threading.Event) -> None:
    """Ask the spin loop to stop, and make sure the process ends even if the way out hangs.

    The faulthandler watchdog armed after the loop covers a hang in Python and in rclpy's
    teardown, but not one after the interpreter's finalization (the DDS library's static
    destructors) nor a callback that never returns to the loop. SIGALRM, left at its default
    action, is delivered by the kernel and ends the process wherever it is (exit code -14):
    after a SIGKILL of ``auv-domp run`` nobody is left to escalate."""
    if not stop.is_set():
        stop.set()
        signal.alarm(EXIT_DEADLINE)


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None,
             events: bool = True, node_name: str | None = None, doc: str = '') -> int:
    """Initialise rclpy, build the node with ``factory``, spin until stopped; exit code.

    ``events``: rclpy's EventsExecutor, which dispatches each message without rebuilding a
    wait set; the SingleThreadedExecutor took about 1.5 ms per callback here, the larger part
    of the loop's odometry-to-torque latency. The recorder keeps the SingleThreadedExecutor
    (the EventsExecutor failed with its raw subscriptions and matched events).
    ``node_name`` (the control nodes): ``--help`` prints :func:`usage` with ``doc`` and exits,
    and the params files are validated first (:func:`check_params_files`).
    """
    argv = list(sys.argv if args is None else args)
    if node_name is not None:
        if {'-h', '--help'} & set(user_arguments(argv)):
            print(usage(node_name, doc))
            return 0
        try:
            check_params_files(argv, node_name)
        except ConfigError as err:
            print(f'{node_name}: error: {err}', file=sys.stderr)
            return EXIT_CONFIG
    single_threaded_blas()
    stop = threading.Event()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: _request_stop(stop))
    node = executor = None
    try:
        node = factory()
        executor = EventsExecutor() if events else SingleThreadedExecutor()
        executor.add_node(node)
        _raise_priority(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
        _request_stop(stop)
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
        # The executor lets go of the node's entities before they are destroyed (the
        # documented order; destroying under a live EventsExecutor hung once in the suite).
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
            # The node is destroyed only when nothing uses it: an executor that still held it
            # (the EventsExecutor after shutdown, once in several full suites) blocked
            # destroy_node in destroy_when_not_in_use until the stop watchdog fired. Removed
            # from it, and the executor dropped, the node is free.
            if node is not None:
                try:
                    executor.remove_node(node)
                except Exception:  # noqa: BLE001 - already gone from a shut-down executor
                    pass
            executor = None
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
