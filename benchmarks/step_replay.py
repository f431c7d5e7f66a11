"""The 3-D step against the 2-D one with the machine's noise taken out: the solver calls of
``auv-domp bench``'s 3-D run (the paper's line, the vertical plane holding 10 m from 2 m
above) and of its 2-D run recorded once, then replayed in their order on fresh controllers
several times; each call's time is its fastest replay (the warm starts are the same in every
replay: the controllers are deterministic). The order is kept, so each plane still finds
the other's data in the caches as in the loop. Prints, us, the medians of the 2-D step, of
the vertical step, of the horizontal step of the 3-D run, and of the 3-D step counted per
step as ``bench --json``'s ``ratio_per_step_median`` counts it (the horizontal solve and the
vertical step at the same instant, over the 2-D step), and the vertical step under the
bench's stern-plane rate limit.

    .venv/bin/python benchmarks/step_replay.py [--repeats 15] [--json]

No ROS. About 30 s.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Callable

import numpy as np

from auv_domp.benchmark import STERN_RATE_LIMIT, THREE_D_DURATION, three_d_config
from auv_domp.config import Config
from auv_domp.control.mpc import Mpc
from auv_domp.control.vertical_mpc import VerticalMpc
from auv_domp.runtime.blas import single_threaded_blas
from auv_domp.simulator import simulate

PLANES = (Mpc, VerticalMpc)


def recorded_calls(config: Config) -> list[tuple]:
    """The ``step`` calls of both planes' controllers in one simulation of ``config``, in
    their order: ``(plane, args, kwargs)`` with ``plane`` the index into :data:`PLANES`."""
    calls, steps = [], [cls.step for cls in PLANES]

    def recording(plane: int, step: Callable) -> Callable:
        def wrapper(self, *args, **kwargs):
            calls.append((plane, args, kwargs))
            return step(self, *args, **kwargs)
        return wrapper

    for plane, (cls, step) in enumerate(zip(PLANES, steps)):
        cls.step = recording(plane, step)
    try:
        simulate(config)
    finally:
        for cls, step in zip(PLANES, steps):
            cls.step = step
    return calls


def controllers(config: Config) -> tuple:
    """Fresh controllers of both planes for ``config``."""
    return (Mpc(config.mpc, config.vehicle),
            VerticalMpc(config.vertical, speed=config.vehicle.u))


def fastest_replays(runs: list[tuple[Config, list[tuple]]], repeats: int) -> list[np.ndarray]:
    """For each ``(config, calls)`` of ``runs``, each call's fastest time over ``repeats``
    replays in order on fresh controllers, s. The runs take turns within each repeat, so
    that a slow spell of the machine falls on all of them."""
    times = [np.full(len(calls), np.inf) for _, calls in runs]
    for _ in range(repeats):
        for (config, calls), best in zip(runs, times):
            planes = controllers(config)
            for k, (plane, args, kwargs) in enumerate(calls):
                start = time.perf_counter()
                planes[plane].step(*args, **kwargs)
                best[k] = min(best[k], time.perf_counter() - start)
    return times


def row(horizon: int, repeats: int) -> dict:
    """The figures at Np = Nc = ``horizon`` (us)."""
    flat_config = Config().replace(mpc__model='nonlinear', mpc__Np=horizon, mpc__Nc=horizon,
                                   sim__duration=THREE_D_DURATION)
    spatial_config = three_d_config(Config().replace(mpc__model='nonlinear'), horizon, horizon)
    limited_config = spatial_config.replace(vertical__stern_rate_limit=STERN_RATE_LIMIT)
    flat_calls, spatial_calls, limited_calls = (recorded_calls(c) for c in
                                                (flat_config, spatial_config, limited_config))
    flat, spatial, limited = fastest_replays([(flat_config, flat_calls),
                                              (spatial_config, spatial_calls),
                                              (limited_config, limited_calls)], repeats)
    plane = np.array([c[0] for c in spatial_calls])
    limited_vertical = limited[np.array([c[0] for c in limited_calls]) == 1]
    horizontal, vertical = spatial[plane == 0], spatial[plane == 1]
    # As the bench: the first vertical step of each horizontal period is the one at the
    # horizontal step's instant.
    per_period = round(spatial_config.mpc.Ts / spatial_config.vertical.Ts)
    steps = min(len(horizontal), len(vertical) // per_period)
    single = horizontal[:steps] + vertical[:steps * per_period:per_period]
    us = 1e6
    return {'Np': horizon, 'Nc': horizon, 'step_2d_us': float(np.median(flat) * us),
            'vertical_us': float(np.median(vertical) * us),
            'horizontal_3d_us': float(np.median(horizontal) * us),
            'step_3d_single_us': float(np.median(single) * us),
            'ratio_per_step': float(np.median(single) / np.median(flat)),
            # The vertical step under vertical.stern_rate_limit (the bench's), and its ratio.
            'vertical_rate_limited_us': float(np.median(limited_vertical) * us),
            'vertical_rate_ratio': float(np.median(limited_vertical) / np.median(vertical))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=15, help='replays of each call')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    args = parser.parse_args()
    single_threaded_blas()
    rows = [row(horizon, args.repeats) for horizon in (10, 50)]
    if args.json:
        print(json.dumps({'repeats': args.repeats, 'rows': rows}))
        return
    for r in rows:
        print(f'Np = Nc = {r["Np"]}: 2-D step {r["step_2d_us"]:.1f} us; in the 3-D run the '
              f'horizontal step {r["horizontal_3d_us"]:.1f} us, the vertical '
              f'{r["vertical_us"]:.1f} us; per step {r["step_3d_single_us"]:.1f} us, '
              f'x{r["ratio_per_step"]:.2f}; the vertical step under the stern rate limit '
              f'{r["vertical_rate_limited_us"]:.1f} us (x{r["vertical_rate_ratio"]:.2f})')


if __name__ == '__main__':
    main()
