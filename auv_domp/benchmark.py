"""Benchmark: per-step solve time of auv_domp's NMPC against CasADi+IPOPT and do-mpc.

All three solve the identical problem: the paper's model discretised by the same RK4
``F(x, N, w)``, the same cost, bounds, ``Np``, ``Ts``, the same closed-loop run from the paper's
initial state on the same plant, with the disturbance known to the controller. Times are wall
time per controller call as a user sees it (``Mpc.step``, ``do_mpc`` ``make_step``), measured in
one process run. ``auv-domp bench`` prints a table or, with ``--json``, one object
(docs/performance.md). do-mpc is a benchmark-only dependency (``pip install -e
'.[bench]'``); without it its column is null.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Any, Callable, Sequence

import numpy as np

from auv_domp.geometry import Line
from auv_domp.metrics import percentiles_ms
from auv_domp.control.mpc import Mpc
from auv_domp.config import Config, dump_config, load_config
from auv_domp.plant import lumped_disturbance, Plant

HORIZONS = ((10, 10), (20, 20), (50, 50), (100, 100), (20, 10), (50, 10), (100, 10))
QUICK_HORIZONS = ((10, 10), (50, 50))
SOLVERS = ('auv_domp', 'casadi_ipopt', 'do_mpc')
RTI = 'auv_domp_rti'
"""The optional real-time-iteration mode (``mpc.rti``), timed beside the converged step."""
FIFO_PRIORITY = 50
"""``ros.thread_priority`` of the second latency run (ros2_control's default for its loop)."""

Controller = Callable[[np.ndarray], float]


def _do_mpc_controller(config: Config, w: np.ndarray) -> Controller | None:
    """do-mpc set up as its documentation suggests, on a discrete model with our RK4 step."""
    try:
        import do_mpc
    except ImportError:
        return None
    import casadi as ca
    import warnings

    from auv_domp.model import discrete_model, steady_state
    prm, vehicle = config.mpc, config.vehicle
    F = discrete_model(vehicle, prm.Ts, prm.substeps, prm.model)
    x_t, N_t = steady_state(w, vehicle) if prm.offset_free else (np.zeros(4), 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        model = do_mpc.model.Model('discrete')
        x = model.set_variable('_x', 'x', shape=(4, 1))
        u = model.set_variable('_u', 'N')
        model.set_rhs('x', F(x, u, ca.DM(w), vehicle.u))
        model.setup()
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = prm.Np
        mpc.settings.t_step = prm.Ts
        mpc.settings.store_full_solution = False
        mpc.settings.nlpsol_opts = {'ipopt.print_level': 0, 'ipopt.sb': 'yes', 'print_time': 0,
                                    'ipopt.tol': 1e-8}
        Q = ca.diag(ca.DM(prm.Q))
        dx = x - ca.DM(x_t)
        # do-mpc sums lterm over x_0..x_{N-1} and adds mterm(x_N): with mterm = lterm's state
        # part this is our sum over x_1..x_N plus the constant |x_0|^2.
        mpc.set_objective(lterm=ca.bilin(Q, dx, dx) + prm.R * (u - N_t) ** 2,
                          mterm=ca.bilin(Q, dx, dx))
        mpc.set_rterm(N=0.0)
        mpc.bounds['lower', '_u', 'N'] = -vehicle.N_max
        mpc.bounds['upper', '_u', 'N'] = vehicle.N_max
        mpc.setup()
    state = {'first': True}

    def step(x_now: np.ndarray) -> float:
        if state['first']:
            mpc.x0 = x_now.reshape(4, 1)
            mpc.set_initial_guess()
            state['first'] = False
        return float(np.asarray(mpc.make_step(x_now.reshape(4, 1))).ravel()[0])

    return step


def _mpc_controller(config: Config, w: np.ndarray) -> Controller:
    mpc = Mpc(config.mpc, config.vehicle)
    return lambda x: mpc.step(x, w).N


def closed_loop(config: Config, controller: Controller, steps: int) -> dict[str, Any]:
    """Run ``steps`` control periods; returns per-step times (s), torques and final state."""
    line = Line(tuple(config.line.start), tuple(config.line.end))
    plant = Plant(config, period=config.mpc.Ts)
    times, torques, iae = [], [], 0.0
    for _ in range(steps):
        x = plant.path_state(line)
        iae += abs(x[0]) * config.mpc.Ts
        start = time.perf_counter()
        N = controller(x)
        times.append(time.perf_counter() - start)
        torques.append(N)
        plant.advance(N)
    return {'times': np.array(times), 'N': np.array(torques), 'final': plant.path_state(line),
            'iae': iae}


QUICK_START_OFFSET = 2.0
"""Cross-track offset of the quick benchmark's start, m, heading along the line: its 50 steps
are then off the torque limit, so the agreement with IPOPT compares unconstrained answers
(from the paper's 10 m at 30 deg every one of them sat at -N_max, and agreed trivially)."""


def near_the_line(config: Config) -> Config:
    """``config`` started :data:`QUICK_START_OFFSET` m off its line, heading along it."""
    (x0, y0), (x1, y1) = config.line.start, config.line.end
    heading = float(np.arctan2(y1 - y0, x1 - x0))
    return config.replace(plant__initial_pose=[
        x0 - np.sin(heading) * QUICK_START_OFFSET, y0 + np.cos(heading) * QUICK_START_OFFSET,
        heading], plant__initial_twist=[0.0, 0.0])


def horizon_problem(base: Config, Np: int, Nc: int, steps: int) -> dict[str, Any]:
    """The three solvers on one horizon setting; ratios and agreement as in docs/performance.md."""
    config = base.replace(mpc__Np=Np, mpc__Nc=Nc)
    line = Line(tuple(config.line.start), tuple(config.line.end))
    w = lumped_disturbance(config, line)
    builders = {
        'auv_domp': lambda: _mpc_controller(config, w),
        RTI: lambda: _mpc_controller(config.replace(mpc__rti=True), w),
        'casadi_ipopt': lambda: _mpc_controller(config.replace(mpc__solver='ipopt'), w),
        # do-mpc has no control horizon: it is measured where Nc = Np only.
        'do_mpc': (lambda: _do_mpc_controller(config, w)) if Nc == Np else (lambda: None),
    }
    runs: dict[str, dict[str, Any] | None] = {}
    for name, build in builders.items():
        controller = build()
        runs[name] = None if controller is None else closed_loop(config, controller, steps)
    solvers = {name: None if run is None else {f'{k}_ms': v for k, v in
                                               percentiles_ms(run['times']).items()}
               for name, run in runs.items()}
    ours, ipopt = runs['auv_domp'], runs['casadi_ipopt']

    def ratio(name: str) -> float | None:
        peer = solvers[name]
        return None if peer is None else peer['median_ms'] / solvers['auv_domp']['median_ms']

    limit = config.vehicle.N_max * (1.0 - 1e-6)
    return {
        'Np': Np, 'Nc': Nc, 'steps': steps, 'solvers': solvers,
        # Steps whose IPOPT answer sits at the torque limit: there the agreement is trivial.
        'saturated_steps': int(np.sum(np.abs(ipopt['N']) >= limit)),
        'ratio_ipopt': ratio('casadi_ipopt'), 'ratio_do_mpc': ratio('do_mpc'),
        'max_dN': float(np.max(np.abs(ours['N'] - ipopt['N']))),
        # IAE of e (m s, per control period) of the RTI loop against the converged loop.
        'iae': ours['iae'], 'rti_iae': runs[RTI]['iae'],
        'max_dfinal': float(np.max(np.abs(ours['final'] - ipopt['final']))),
        'do_mpc_max_dN': (None if runs['do_mpc'] is None
                          else float(np.max(np.abs(runs['do_mpc']['N'] - ipopt['N'])))),
    }


LIVE_ROUNDS = 3
"""Closed loops of each run of :func:`three_d_step` and :func:`rate_limited_step`, taken in
turns (2 with ``--quick``)."""


RATE_LIMIT = 0.01
"""Fin rate limit of the rate-limited horizontal step, rad/s (0.384 N m of rudder torque per
1 s period of the paper's MPC at 2.5 m/s: what 0.05 rad/s allows per 0.2 s period)."""

STERN_RATE_LIMIT = 0.05
"""Stern-plane rate limit of the rate-limited vertical solves, rad/s (0.01 rad per 0.2 s
vertical period, as in docs/vertical.md)."""


def rate_limited_step(base: Config, Np: int, Nc: int, steps: int,
                      rounds: int = LIVE_ROUNDS) -> dict[str, Any]:
    """The step under ``mpc.fin_rate_limit`` (:data:`RATE_LIMIT`) against the step without,
    each on its own closed loop from the same start (ms, median and p99 of each step's
    fastest over ``rounds`` loops taken in turns, as :func:`fastest_loops`), with the largest
    move either loop commanded and the move the limit allows (N m)."""
    config = base.replace(mpc__Np=Np, mpc__Nc=Nc)
    line = Line(tuple(config.line.start), tuple(config.line.end))
    w = lumped_disturbance(config, line)
    rates = (0.0, RATE_LIMIT)

    def loop(rate: float) -> dict[str, Any]:
        limited = config.replace(mpc__fin_rate_limit=rate)
        return closed_loop(limited, _mpc_controller(limited, w), steps)

    def fastest(first: dict[str, Any], again: dict[str, Any]) -> None:
        if not np.array_equal(first['N'], again['N']):
            raise RuntimeError('the closed loop of the fin-rate bench is not deterministic')
        np.minimum(first['times'], again['times'], out=first['times'])

    runs = dict(zip(rates, in_turns([lambda r=rate: loop(r) for rate in rates], rounds,
                                    fastest)))
    free, limited = (percentiles_ms(runs[rate]['times']) for rate in rates)
    vehicle = config.vehicle
    return {'Np': Np, 'Nc': Nc, 'rate_limit': RATE_LIMIT, 'rounds': rounds,
            'native': Mpc(config.replace(mpc__fin_rate_limit=RATE_LIMIT).mpc,
                          vehicle).uses_native,
            'free_ms': free, 'limited_ms': limited,
            'ratio_median': limited['median'] / free['median'],
            'max_move': {'free': float(np.max(np.abs(np.diff(runs[0.0]['N'])))),
                         'limited': float(np.max(np.abs(np.diff(runs[RATE_LIMIT]['N']))))},
            'move_limit': vehicle.rudder_gain * vehicle.u ** 2 * RATE_LIMIT * config.mpc.Ts}


THREE_D_DURATION = 60.0
"""Simulated seconds of each run of :func:`three_d_step`."""


def three_d_config(base: Config, Np: int, Nc: int, duration: float = THREE_D_DURATION
                   ) -> Config:
    """The run of :func:`three_d_step`: ``base`` at the horizontal horizon ``Np``, ``Nc``
    for ``duration`` s, with the vertical plane holding 10 m from 2 m above in a vertical
    current of 0.1 m/s and a pitch moment of 1.5 N m."""
    return base.replace(mpc__Np=Np, mpc__Nc=Nc, sim__duration=duration, vertical__enabled=True,
                        vertical__current=0.1, vertical__pitch_moment=1.5,
                        vertical__initial_state=[8.0, 0.0, 0.0, 0.0])


REPLAYS = 15
"""Replays of each solver call in :func:`replayed_three_d` (5 with ``--quick``)."""


def recorded_run(config: Config) -> tuple[Any, list[tuple]]:
    """The simulation of ``config`` and the ``step`` calls of both planes' controllers
    (:class:`Mpc`, ``VerticalMpc``) in it, in their order: ``(plane, args, kwargs)``, plane 0
    the horizontal one."""
    from auv_domp.control.vertical_mpc import VerticalMpc
    from auv_domp.simulator import simulate

    planes, calls = (Mpc, VerticalMpc), []
    steps = [cls.step for cls in planes]

    def recording(plane: int, step: Callable) -> Callable:
        def wrapper(self, *args, **kwargs):
            calls.append((plane, args, kwargs))
            return step(self, *args, **kwargs)
        return wrapper

    for plane, (cls, step) in enumerate(zip(planes, steps)):
        cls.step = recording(plane, step)
    try:
        result = simulate(config)
    finally:
        for cls, step in zip(planes, steps):
            cls.step = step
    return result, calls


def fastest_replays(runs: list[tuple[Config, list[tuple]]], repeats: int) -> list[np.ndarray]:
    """For each ``(config, calls)`` of ``runs`` (:func:`recorded_run`), each call's fastest
    time over ``repeats`` replays in order on fresh controllers, s (the controllers are
    deterministic: every replay has the same warm starts). The runs take turns within each
    repeat, so that a slow spell of the machine falls on all of them."""
    from auv_domp.control.vertical_mpc import VerticalMpc

    builders = (lambda c: Mpc(c.mpc, c.vehicle),
                lambda c: VerticalMpc(c.vertical, speed=c.vehicle.u))
    times = [np.full(len(calls), np.inf) for _, calls in runs]
    for _ in range(repeats):
        for (config, calls), best in zip(runs, times):
            planes: dict[int, Any] = {}  # built when first called: a 2-D run has no vertical
            for k, (plane, args, kwargs) in enumerate(calls):
                if plane not in planes:
                    planes[plane] = builders[plane](config)
                start = time.perf_counter()
                planes[plane].step(*args, **kwargs)
                best[k] = min(best[k], time.perf_counter() - start)
    return times


def three_d_configs(base: Config, Np: int, Nc: int, duration: float = THREE_D_DURATION
                    ) -> tuple[Config, Config, Config]:
    """The runs of :func:`three_d_step`: 2-D (``base`` at ``Np``, ``Nc`` for ``duration``
    s), 3-D (:func:`three_d_config`) and 3-D under the stern rate limit."""
    spatial = three_d_config(base, Np, Nc, duration)
    return (base.replace(mpc__Np=Np, mpc__Nc=Nc, sim__duration=duration), spatial,
            spatial.replace(vertical__stern_rate_limit=STERN_RATE_LIMIT))


def replayed_figures(runs: list[tuple[Config, list[tuple]]], repeats: int) -> dict[str, float]:
    """:func:`three_d_step`'s figures with the machine's noise taken out, from the recorded
    calls of its three runs (:func:`three_d_configs` order): replayed in their order (each
    plane still finds the other's data in the caches), each call's fastest replay kept;
    medians over the steps, us, and the per-step ratio as ``ratio_per_step_median``.

    The stern rate limit's cost twice: ``vertical_rate_ratio`` as the live figure (each
    controller on its own closed loop), and on the same states, each run's vertical calls
    replayed on the other run's controller too (``..._on_limited_states``: the limited
    run's states, ``..._on_free_states``: the free run's). The limited loop flies harder
    states (measured at Np = Nc = 10: the free controller 31 us on them, 22 us on its own)."""
    (spatial_config, spatial_calls), (limited_config, limited_calls) = runs[1:]
    vertical_calls = [[c for c in calls if c[0] == 1]
                      for calls in (spatial_calls, limited_calls)]
    crossed = [(spatial_config, vertical_calls[1]), (limited_config, vertical_calls[0])]
    flat_s, spatial_s, limited_s, free_on_limited, limited_on_free = fastest_replays(
        [*runs, *crossed], repeats)
    plane = np.array([c[0] for c in spatial_calls])
    horizontal, vertical = spatial_s[plane == 0], spatial_s[plane == 1]
    limited_vertical = limited_s[np.array([c[0] for c in limited_calls]) == 1]
    # As three_d_step: the first vertical step of each horizontal period is the one at the
    # horizontal step's instant.
    per_period = round(spatial_config.mpc.Ts / spatial_config.vertical.Ts)
    steps = min(len(horizontal), len(vertical) // per_period)
    single = horizontal[:steps] + vertical[:steps * per_period:per_period]
    return {'repeats': repeats, 'step_2d_us': float(np.median(flat_s) * 1e6),
            'horizontal_3d_us': float(np.median(horizontal) * 1e6),
            'vertical_us': float(np.median(vertical) * 1e6),
            'step_3d_single_us': float(np.median(single) * 1e6),
            'ratio_per_step': float(np.median(single) / np.median(flat_s)),
            'vertical_rate_limited_us': float(np.median(limited_vertical) * 1e6),
            'vertical_rate_ratio': float(np.median(limited_vertical) / np.median(vertical)),
            'vertical_rate_ratio_on_limited_states': float(
                np.median(limited_vertical) / np.median(free_on_limited)),
            'vertical_rate_ratio_on_free_states': float(
                np.median(limited_on_free) / np.median(vertical))}


def replayed_three_d(base: Config, Np: int, Nc: int, repeats: int = REPLAYS,
                     duration: float = THREE_D_DURATION) -> dict[str, float]:
    """:func:`replayed_figures` of :func:`three_d_step`'s runs alone (without the live
    timings): ``benchmarks/step_replay.py``."""
    configs = three_d_configs(base, Np, Nc, duration)
    return replayed_figures([(c, recorded_run(c)[1]) for c in configs], repeats)


def fastest_loops(configs: Sequence[Config], rounds: int) -> list[tuple[Any, list[tuple]]]:
    """Each of ``configs`` simulated ``rounds`` times, the runs taking turns within each
    round: per run, the first round's result with each solve time (both planes') replaced by
    its fastest over the rounds, s, and the first round's calls (:func:`recorded_run`). The
    closed loops are deterministic, so every round solves the same steps; taking turns puts
    a slow spell of the machine on all the runs, and the fastest of each step leaves it out
    (one loop of each gave the per-step ratio at Np = Nc = 10 as x1.31 to x2.97 from one
    bench to the next: the same 2-D loop took 45-53 us a step in some, 30-32 in others)."""
    def fastest(first: tuple[Any, list[tuple]], again: tuple[Any, list[tuple]]) -> None:
        (kept, _), (result, _) = first, again
        if not np.array_equal(kept.iterations, result.iterations):
            raise RuntimeError('the closed loop of the 3-D step bench is not deterministic')
        np.minimum(kept.solve_times, result.solve_times, out=kept.solve_times)
        if kept.vertical is not None:
            np.minimum(kept.vertical.solve_times, result.vertical.solve_times,
                       out=kept.vertical.solve_times)

    return in_turns([lambda c=config: recorded_run(c) for config in configs], rounds, fastest)


def in_turns(runs: Sequence[Callable[[], Any]], rounds: int,
             merge: Callable[[Any, Any], None]) -> list[Any]:
    """Each of ``runs`` called ``rounds`` times, taking turns within each round: the first
    round's results, each merged in place with its run's later ones by ``merge(first,
    again)`` (the bench's loops keep each step's fastest time so)."""
    results = [run() for run in runs]
    for _ in range(rounds - 1):
        for first, run in zip(results, runs):
            merge(first, run())
    return results


def three_d_step(base: Config, Np: int, Nc: int, duration: float = THREE_D_DURATION,
                 repeats: int = REPLAYS, rounds: int = LIVE_ROUNDS) -> dict[str, Any]:
    """The control step with the vertical plane against the horizontal one alone, at the
    horizontal horizon ``Np``, ``Nc`` (the vertical MPC at its own ``vertical.Np``, ``Nc``):
    the paper's line with the vertical plane holding 10 m from 2 m above in a vertical current
    and a pitch moment, simulated for ``duration`` s, ``rounds`` times in turns (each step's
    fastest: :func:`fastest_loops`). A 3-D step is the horizontal solve plus the vertical
    steps of its control period (ms, median and p99 over the steps); counted per step
    (``step_3d_single_ms``) it is the horizontal solve and the one vertical step at the same
    instant. ``replayed``: the same figures replayed without the loop around them
    (:func:`replayed_figures` of the same runs' calls, ``repeats`` replays)."""
    configs = three_d_configs(base, Np, Nc, duration)
    (flat, flat_calls), (spatial, spatial_calls), (limited_run, limited_calls) = \
        fastest_loops(configs, rounds)
    config = configs[0]
    per_period = round(config.mpc.Ts / config.vertical.Ts)
    vertical = spatial.vertical.solve_times
    usable = len(vertical) // per_period * per_period
    steps = min(len(spatial.solve_times), usable // per_period)
    periods = vertical[:usable].reshape(-1, per_period)[:steps]
    three = spatial.solve_times[:steps] + periods.sum(1)
    two, three_ms = percentiles_ms(flat.solve_times), percentiles_ms(three)
    single_ms = percentiles_ms(spatial.solve_times[:steps] + periods[:, 0])
    limited = limited_run.vertical
    free_ms, limited_ms = percentiles_ms(vertical), percentiles_ms(limited.solve_times)
    replayed = replayed_figures(list(zip(configs, (flat_calls, spatial_calls, limited_calls))),
                                repeats)
    return {'Np': Np, 'Nc': Nc, 'rounds': rounds, 'vertical_Np': config.vertical.Np,
            'vertical_Nc': config.vertical.Nc, 'step_2d_ms': two, 'step_3d_ms': three_ms,
            'ratio_median': three_ms['median'] / two['median'],
            'step_3d_single_ms': single_ms,
            'ratio_per_step_median': single_ms['median'] / two['median'],
            # The vertical solve alone, without and under vertical.stern_rate_limit.
            'vertical_ms': free_ms, 'vertical_rate_limited_ms': limited_ms,
            'vertical_rate_ratio': limited_ms['median'] / free_ms['median'],
            'vertical_max_move': float(np.max(np.abs(np.diff(limited.delta)))),
            'replayed': replayed}


def realtime_factor(config: Config) -> float:
    """Simulated seconds per wall second of the pure simulation of ``config`` (500 s)."""
    from auv_domp.simulator import simulate
    simulate(config.replace(sim__duration=config.mpc.Ts))  # build and cache the solver first
    start = time.perf_counter()
    simulate(config)
    return config.sim.duration / (time.perf_counter() - start)


def ros_latency(params: Path, duration: float, thread_priority: int = 0
                ) -> dict[str, Any] | None:
    """Odometry publication to the torque it causes, from a recorded ROS loop (ms).

    Runs ``auv-domp run`` at real time with a bag and pairs each control-step odometry with
    the first torque stamped the same; times are the DDS source timestamps of both.
    ``thread_priority``: ``ros.thread_priority`` for the run (0: as the file says).
    """
    from auv_domp.recording.reader import BagReader
    from auv_domp.runtime.scheduling import fifo_refused
    exe = Path(sys.executable).with_name('auv-domp')
    refused = thread_priority and fifo_refused(thread_priority)
    if refused:
        return {'error': refused}
    with tempfile.TemporaryDirectory() as tmp:
        if thread_priority:
            config = load_config(params).replace(ros__thread_priority=thread_priority)
            params = dump_config(config, Path(tmp) / 'params.yaml')
        bag = Path(tmp) / 'latency'
        proc = subprocess.run([str(exe), 'run', '--params', str(params), '--duration',
                               str(duration), '--speed', '1', '--bag', str(bag), '--json'],
                              capture_output=True, text=True, env=dict(os.environ))
        if proc.returncode != 0:
            return {'error': proc.stderr.strip().splitlines()[-1:] or ['run failed']}
        reader = BagReader(bag)
        odom, torque = {}, {}
        for message in reader.messages({'/odom', '/rudder_torque'}):
            msg = reader.decode(message)
            stamp = round(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, 6)
            table = odom if message.topic == '/odom' else torque
            table.setdefault(stamp, message.publish_time)
        solve = json.loads(proc.stdout)['solve_ms']
        Ts = load_config(params).mpc.Ts  # inside: params may be in tmp
    control = [t for t in sorted(odom) if t > 0 and abs(t / Ts - round(t / Ts)) < 1e-6]
    instants = [t for t in control if t in torque]
    latency = np.array([torque[t] - odom[t] for t in instants]) * 1e-9
    figures = percentiles_ms(latency)
    return {'median': figures['median'], 'p99': figures['p99'], 'max': figures['max'],
            'min': float(np.min(latency)) * 1e3 if latency.size else None,
            'samples': len(instants), 'unanswered': len(control) - len(instants),
            'period_ms': Ts * 1e3, 'solve_median_ms': solve['median'],
            'thread_priority': thread_priority}


COLD_PROCESS = """
import json, sys, time
start = time.perf_counter()
import numpy as np
from auv_domp.runtime.blas import single_threaded_blas
from auv_domp.control.mpc import Mpc
from auv_domp.config import Config
single_threaded_blas()
config = Config().replace(mpc__Np=int(sys.argv[1]), mpc__Nc=int(sys.argv[2]))
imported = time.perf_counter()
mpc = Mpc(config.mpc, config.vehicle)
built = time.perf_counter()
step = mpc.step(np.array([10.0, 0.5236, 0.0, 0.0]), np.zeros(4))
first = time.perf_counter()
mpc.step(step.x_pred[1], np.zeros(4))
second = time.perf_counter()
print(json.dumps({'import_s': imported - start, 'build_s': built - imported,
                  'first_step_ms': 1e3 * (first - built), 'second_step_ms': 1e3 * (second - first),
                  'native': mpc.uses_native}))
"""


def cold_process(Np: int, Nc: int, cached: bool) -> dict[str, Any]:
    """A fresh process: import, build (from the compile cache, or with an empty one: gcc),
    the first step (cold start from three guesses) and the second (warm), as a node starting
    on a vehicle sees them."""
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        if not cached:
            env['AUV_DOMP_CACHE'] = cache
        proc = subprocess.run([sys.executable, '-c', COLD_PROCESS, str(Np), str(Nc)],
                              capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        return {'error': proc.stderr.strip().splitlines()[-1:]}
    return {'Np': Np, 'Nc': Nc, 'cached': cached, **json.loads(proc.stdout)}


def threads() -> list[dict[str, Any]]:
    """The thread pools of this process's native libraries (BLAS, OpenMP) and their sizes:
    the benchmark limits BLAS to one thread itself
    (:func:`auv_domp.runtime.blas.single_threaded_blas`)."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return []  # not installed (the blas extra): nothing to report
    return [{'api': pool.get('internal_api'), 'library': Path(pool.get('filepath', '')).name,
             'threads': pool.get('num_threads')} for pool in threadpool_info()]


def run(quick: bool = False, progress: Callable[[str], None] | None = None,
        params: Path | None = None, with_ros: bool = True) -> dict[str, Any]:
    """The whole benchmark as the JSON object of ``auv-domp bench --json``."""
    from auv_domp.runtime.blas import single_threaded_blas
    single_threaded_blas()
    base = load_config(params) if params else Config()
    base = base.replace(mpc__model='nonlinear')
    steps = 50 if quick else 250
    problems = []
    for Np, Nc in QUICK_HORIZONS if quick else HORIZONS:
        if progress:
            progress(f'Np = {Np}, Nc = {Nc}')
        problems.append(horizon_problem(near_the_line(base) if quick else base, Np, Nc, steps))
    if progress:
        progress('pure simulation, 500 s')
    result: dict[str, Any] = {'problems': problems,
                              'sim_realtime_factor': realtime_factor(base),
                              'threads': threads(),
                              'native_step': Mpc(base.mpc, base.vehicle).uses_native}
    for Np, Nc in QUICK_HORIZONS:
        if progress:
            progress(f'fin rate limit, Np = {Np}, Nc = {Nc}')
        # From the paper's start over 250 steps (also with --quick): the first 50 sit at
        # -N_max, the limit binds in the turn onto the line.
        result.setdefault('rate_limited', []).append(
            rate_limited_step(base, Np, Nc, 250, rounds=2 if quick else LIVE_ROUNDS))
    for Np, Nc in QUICK_HORIZONS:
        if progress:
            progress(f'3-D step, Np = {Np}, Nc = {Nc}')
        result.setdefault('three_d', []).append(
            three_d_step(base, Np, Nc, repeats=5 if quick else REPLAYS,
                         rounds=2 if quick else LIVE_ROUNDS))
    if progress:
        progress('cold process, Np = Nc = 10')
    result['cold_process'] = [cold_process(10, 10, cached) for cached in (True, False)]
    if with_ros:
        if progress:
            progress('ROS loop latency at config/default.yaml')
        default = Path(__file__).resolve().parents[1] / 'config' / 'default.yaml'
        if not default.is_file():
            with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as handle:
                default = dump_config(Config(), handle.name)
        seconds = 10.0 if quick else 30.0
        result['ros_latency_ms'] = ros_latency(default, seconds)
        if progress:
            progress(f'ROS loop latency, control nodes at SCHED_FIFO {FIFO_PRIORITY}')
        result['ros_latency_fifo_ms'] = ros_latency(default, seconds,
                                                    thread_priority=FIFO_PRIORITY)
    return result


def format_table(result: dict[str, Any]) -> str:
    """The benchmark result as a text table."""
    def ms(entry: dict | None, key: str) -> str:
        return 'n/a' if entry is None else f'{entry[key]:.3f}'

    lines = [f'{"Np":>4} {"Nc":>4} | {"auv_domp med/p99":>17} | {"IPOPT med/p99":>15} | '
             f'{"do-mpc med/p99":>15} | {"xIPOPT":>6} {"xdo-mpc":>7} | {"max dN":>8} '
             f'{"max dfinal":>10} {"at limit":>8} | {"RTI med/p99":>13} '
             f'{"IAE RTI/conv":>12}']
    for p in result['problems']:
        s = p['solvers']
        cells = [f'{ms(s[n], "median_ms")}/{ms(s[n], "p99_ms")}' for n in SOLVERS]
        ratio_do = 'n/a' if p['ratio_do_mpc'] is None else f'{p["ratio_do_mpc"]:.1f}'
        lines.append(f'{p["Np"]:>4} {p["Nc"]:>4} | {cells[0]:>17} | {cells[1]:>15} | '
                     f'{cells[2]:>15} | {p["ratio_ipopt"]:>6.1f} {ratio_do:>7} | '
                     f'{p["max_dN"]:>8.1e} {p["max_dfinal"]:>10.1e} '
                     f'{p["saturated_steps"]:>3}/{p["steps"]:<4} | '
                     f'{ms(s[RTI], "median_ms")}/{ms(s[RTI], "p99_ms"):<6} '
                     f'{p["rti_iae"] / p["iae"]:>12.4f}')
    lines.append(f'pure simulation: {result["sim_realtime_factor"]:.0f} x real time (500 s '
                 'paper scenario)')
    pools = ', '.join(f'{t["library"]} ({t["api"]}) {t["threads"]}' for t in result['threads'])
    lines.append(f'native step: {result["native_step"]}; threads: {pools or "none reported"}')
    for step in result.get('rate_limited', []):
        lines.append(f'fin rate limit {step["rate_limit"]} rad/s at Np = {step["Np"]}, Nc = '
                     f'{step["Nc"]} ({"native" if step["native"] else "Python"} step; each '
                     f'step\'s fastest of {step["rounds"]} closed loops): median '
                     f'{step["limited_ms"]["median"]:.3f} ms against '
                     f'{step["free_ms"]["median"]:.3f} ms without (x{step["ratio_median"]:.2f}), '
                     f'p99 {step["limited_ms"]["p99"]:.3f} against {step["free_ms"]["p99"]:.3f}'
                     f' ms; largest move {step["max_move"]["limited"]:.3f} N m (limit '
                     f'{step["move_limit"]:.3f}, {step["max_move"]["free"]:.3f} without)')
    for step in result.get('three_d', []):
        lines.append(f'3-D step at Np = {step["Np"]}, Nc = {step["Nc"]} (vertical Np = '
                     f'{step["vertical_Np"]}, Nc = {step["vertical_Nc"]}; each step\'s fastest '
                     f'of {step["rounds"]} closed loops): median '
                     f'{step["step_3d_ms"]["median"]:.3f} ms against '
                     f'{step["step_2d_ms"]["median"]:.3f} ms in 2-D '
                     f'(x{step["ratio_median"]:.2f}), p99 {step["step_3d_ms"]["p99"]:.3f} '
                     f'against {step["step_2d_ms"]["p99"]:.3f} ms (per step, the horizontal '
                     f'solve and one vertical step, x{step["ratio_per_step_median"]:.2f}); the '
                     f'vertical solve under the stern rate limit '
                     f'{step["vertical_rate_limited_ms"]["median"]:.3f} ms against '
                     f'{step["vertical_ms"]["median"]:.3f} (x{step["vertical_rate_ratio"]:.2f})')
        replayed = step['replayed']
        lines.append(f'  replayed ({replayed["repeats"]} times, the fastest of each call): '
                     f'2-D step {replayed["step_2d_us"]:.1f} us, vertical step '
                     f'{replayed["vertical_us"]:.1f} us, per step '
                     f'{replayed["step_3d_single_us"]:.1f} us '
                     f'(x{replayed["ratio_per_step"]:.2f}); '
                     f'under the stern rate limit {replayed["vertical_rate_limited_us"]:.1f} us '
                     f'(x{replayed["vertical_rate_ratio"]:.2f}; on the same states '
                     f'x{replayed["vertical_rate_ratio_on_limited_states"]:.2f} on the limited '
                     f'run\'s, x{replayed["vertical_rate_ratio_on_free_states"]:.2f} on the '
                     'free run\'s)')
    for cold in result.get('cold_process', []):
        if 'error' in cold:
            lines.append(f'cold process: {cold["error"]}')
            continue
        lines.append(f'cold process Np = Nc = {cold["Np"]}, compile cache '
                     f'{"warm" if cold["cached"] else "empty"}: import {cold["import_s"]:.2f} s, '
                     f'build {cold["build_s"]:.2f} s, first step {cold["first_step_ms"]:.3f} ms, '
                     f'second {cold["second_step_ms"]:.3f} ms')
    for key, how in (('ros_latency_ms', 'normal scheduler'),
                     ('ros_latency_fifo_ms', f'control nodes at SCHED_FIFO {FIFO_PRIORITY}')):
        latency = result.get(key)
        if latency and 'median' in latency:
            lines.append(f'ROS loop latency odom -> torque ({how}): median '
                         f'{latency["median"]:.3f} ms, p99 {latency["p99"]:.3f} ms '
                         f'({latency["samples"]} control steps; solve median '
                         f'{latency["solve_median_ms"]:.3f} ms)')
        elif latency:
            lines.append(f'ROS loop latency ({how}): not measured ({latency})')
    return '\n'.join(lines)
