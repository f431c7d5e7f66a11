"""The 3-D step against the 2-D one with the machine's noise taken out: the steps of
``auv-domp bench``'s 3-D run (the paper's line, the vertical plane holding 10 m from 2 m
above) recorded once, then replayed in order on fresh controllers several times; each step's
time is its fastest replay (the warm starts are the same in every replay: the controllers are
deterministic). Prints the medians over the steps, us, and the per-step ratio
``(horizontal + vertical) / horizontal`` of ``bench --json``'s ``ratio_per_step_median`` (the
horizontal steps here are those of the same 3-D run; the bench times them in a run of their
own with the vertical plane off).

    .venv/bin/python benchmarks/step_replay.py [--repeats 15] [--json]

No ROS. About 15 s.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from auv_domp.benchmark import three_d_config
from auv_domp.config import Config
from auv_domp.control.mpc import Mpc
from auv_domp.control.vertical_mpc import VerticalMpc
from auv_domp.runtime.blas import single_threaded_blas
from auv_domp.simulator import simulate


def recorded_calls(classes: tuple, config: Config) -> list[list[tuple]]:
    """For each class of ``classes``, the arguments of every ``step`` call of one simulation
    of ``config``."""
    calls = [[] for _ in classes]
    steps = [cls.step for cls in classes]

    def recording(step, record):
        def wrapper(self, *args, **kwargs):
            record.append((args, kwargs))
            return step(self, *args, **kwargs)
        return wrapper

    for cls, step, record in zip(classes, steps, calls):
        cls.step = recording(step, record)
    try:
        simulate(config)
    finally:
        for cls, step in zip(classes, steps):
            cls.step = step
    return calls


def replayed_us(runs: list[tuple], repeats: int) -> list[float]:
    """For each ``(build, calls)`` of ``runs``, the median over the steps of each step's
    fastest replay on a controller from ``build()``, us. The runs take turns within each
    repeat, so that a slow spell of the machine falls on all of them."""
    times = [np.zeros((repeats, len(calls))) for _, calls in runs]
    for r in range(repeats):
        for (build, calls), run_times in zip(runs, times):
            controller = build()
            for k, (args, kwargs) in enumerate(calls):
                start = time.perf_counter()
                controller.step(*args, **kwargs)
                run_times[r, k] = time.perf_counter() - start
    return [float(np.median(t.min(axis=0)) * 1e6) for t in times]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=15, help='replays of each step')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    args = parser.parse_args()
    single_threaded_blas()
    rows = []
    for horizon in (10, 50):
        config = three_d_config(Config().replace(mpc__model='nonlinear'), horizon, horizon)
        horizontal_calls, vertical_calls = recorded_calls((Mpc, VerticalMpc), config)
        horizontal, vertical = replayed_us(
            [(lambda: Mpc(config.mpc, config.vehicle), horizontal_calls),
             (lambda: VerticalMpc(config.vertical, speed=config.vehicle.u), vertical_calls)],
            args.repeats)
        rows.append({'Np': horizon, 'Nc': horizon, 'step_2d_us': horizontal,
                     'vertical_us': vertical,
                     'ratio_per_step': (horizontal + vertical) / horizontal})
    if args.json:
        print(json.dumps({'repeats': args.repeats, 'rows': rows}))
        return
    for row in rows:
        print(f'Np = Nc = {row["Np"]}: 2-D step {row["step_2d_us"]:.1f} us, vertical step '
              f'{row["vertical_us"]:.1f} us, per step x{row["ratio_per_step"]:.2f}')


if __name__ == '__main__':
    main()
