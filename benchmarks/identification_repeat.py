#!/usr/bin/env python3
"""The identification protocol, repeated: does the same manoeuvre give the same answer?

Usage: ``.venv/bin/python benchmarks/identification_repeat.py [--seeds 5] [--json]``. For the
plant of ``config/identification.yaml`` (quadratic yaw damping 15 kg m^2/rad) and one with the
quadratic term three times larger, each PRBS seed records 300 s (+-0.25 rad, 0.3 m/s
current) in the pure simulation, starts the recording a little late (0 to 0.55 s, as a
recorder started by hand does), identifies the model from it as ``auv-domp identify`` does,
and runs the written settings in a 0.5 m/s cross current from 10 m off at 30 deg for 300 s.
It prints each run's Ts, Np, the effective yaw time constant, the damping split with its
correlation, the actuator limit, e_ss, and the spread of Ts and of the horizon across seeds
(issue 24's acceptance: within a factor of 1.5, every e_ss below 0.05 m). A figure-printing
script, not a timed test.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from auv_domp.config import load_config  # noqa: E402
from auv_domp.identification import identify, IdentificationError, Recording  # noqa: E402
from auv_domp.simulator import simulate  # noqa: E402

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'identification.yaml'
DELAYS = (0.0, 0.55, 0.2, 0.35, 0.1)
"""Start delays of the recording per seed, s."""


def record(config, delay: float) -> Recording:
    run = simulate(config)
    keep = run.t >= delay
    twist = np.column_stack((run.u, run.x[:, 2], run.x[:, 3]))
    return Recording(t=run.t[keep], pose=run.pose[keep], twist=twist[keep],
                     command_t=run.t[keep], command=run.delta[keep], kind='fin')


def one(base, quadratic: float, seed: int, delay: float) -> dict:
    config = base.replace(excitation__seed=seed, excitation__amplitude=0.25,
                          plant__current=[0.0, 0.3], sim__duration=300.0,
                          plant_vehicle__yaw_damping_quadratic=quadratic)
    row = {'quadratic': quadratic, 'seed': seed, 'delay': delay}
    try:
        result = identify(record(config, delay), config)
    except IdentificationError as err:
        return {**row, 'error': str(err)}
    v, mpc, fit = result.config.vehicle, result.config.mpc, result.fit
    turn = fit['turn_rate_rms']
    closed = result.config.replace(plant__current=[0.0, 0.5], sim__duration=300.0,
                                   plant__initial_pose=[0.0, 10.0, 0.5236])
    metrics = simulate(closed).metrics()
    return {**row, 'Ts': mpc.Ts, 'Np': mpc.Np, 'horizon_s': mpc.Np * mpc.Ts,
            'T_yaw_eff': v.m33 / (v.d33 + v.yaw_damping_quadratic * turn),
            'T_yaw_linear': v.m33 / v.d33, 'd33_over_m33': v.d33 / v.m33,
            'd33q_over_m33': v.yaw_damping_quadratic / v.m33,
            'damping_correlation': fit['damping_correlation'], 'turn_rate_rms': turn,
            'delta_max': v.delta_max, 'limit_reached': result.actuator_limit['reached'],
            'largest_command': result.actuator_limit['largest_command'],
            'heading_median': result.validation['heading_rad']['median'],
            'e_ss': metrics['e_ss'], 'refusal': result.refusal()}


def spread(values) -> float:
    values = [v for v in values if v]
    return max(values) / min(values) if values else float('nan')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=5)
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    base = load_config(CONFIG)
    rows = [one(base, q, seed, DELAYS[seed % len(DELAYS)])
            for q in (15.0, 45.0) for seed in range(1, args.seeds + 1)]
    summary = {}
    for q in (15.0, 45.0):
        good = [r for r in rows if r['quadratic'] == q and 'error' not in r]
        summary[q] = {'files': len(good), 'runs': args.seeds,
                      'Ts_spread': spread([r['Ts'] for r in good]),
                      'horizon_spread': spread([r['horizon_s'] for r in good]),
                      'max_abs_e_ss': max((abs(r['e_ss']) for r in good), default=None)}
    if args.json:
        print(json.dumps({'runs': rows, 'summary': summary}, indent=2))
        return 0
    for r in rows:
        if 'error' in r:
            print(f"d33q {r['quadratic']:4g} seed {r['seed']} delay {r['delay']:.2f}: "
                  f"REFUSED {r['error']}")
            continue
        print(f"d33q {r['quadratic']:4g} seed {r['seed']} delay {r['delay']:.2f}: Ts "
              f"{r['Ts']:g} Np {r['Np']} T_eff {r['T_yaw_eff']:.3f} s (linear "
              f"{r['T_yaw_linear']:.2f}) d33/m33 {r['d33_over_m33']:.3f} d33q/m33 "
              f"{r['d33q_over_m33']:.3f} rho {r['damping_correlation']:+.2f} delta_max "
              f"{r['delta_max']:.4f}{' (reached)' if r['limit_reached'] else ''} heading "
              f"{r['heading_median']:.4f} e_ss {r['e_ss']:+.4f}")
    for q, s in summary.items():
        print(f"d33q {q:g}: {s['files']}/{s['runs']} files, Ts spread {s['Ts_spread']:.2f}, "
              f"horizon spread {s['horizon_spread']:.2f}, max |e_ss| {s['max_abs_e_ss']}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
