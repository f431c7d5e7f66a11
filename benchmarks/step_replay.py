"""The 3-D step against the 2-D one with the machine's noise taken out, alone (about 30 s):
the ``replayed`` figures of ``auv-domp bench``'s ``three_d`` rows
(:func:`auv_domp.benchmark.replayed_three_d`), the paper's line at Np = Nc = 10 and 50.

    .venv/bin/python benchmarks/step_replay.py [--repeats 15] [--json]

No ROS.
"""

from __future__ import annotations

import argparse
import json

from auv_domp.benchmark import REPLAYS, replayed_three_d
from auv_domp.config import Config
from auv_domp.runtime.blas import single_threaded_blas


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=REPLAYS, help='replays of each call')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    args = parser.parse_args()
    single_threaded_blas()
    base = Config().replace(mpc__model='nonlinear')  # as auv-domp bench
    rows = {horizon: replayed_three_d(base, horizon, horizon, args.repeats)
            for horizon in (10, 50)}
    if args.json:
        print(json.dumps({f'Np=Nc={h}': r for h, r in rows.items()}))
        return
    for horizon, r in rows.items():
        print(f'Np = Nc = {horizon}: 2-D step {r["step_2d_us"]:.1f} us; in the 3-D run the '
              f'horizontal step {r["horizontal_3d_us"]:.1f} us, the vertical '
              f'{r["vertical_us"]:.1f} us; per step {r["step_3d_single_us"]:.1f} us, '
              f'x{r["ratio_per_step"]:.2f}; the vertical step under the stern rate limit '
              f'{r["vertical_rate_limited_us"]:.1f} us (x{r["vertical_rate_ratio"]:.2f}; on the '
              f'same states x{r["vertical_rate_ratio_on_limited_states"]:.2f} on the limited '
              f'run\'s, x{r["vertical_rate_ratio_on_free_states"]:.2f} on the free run\'s)')


if __name__ == '__main__':
    main()
