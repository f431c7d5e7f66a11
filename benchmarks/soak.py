#!/usr/bin/env python3
"""Soak run of the ROS loop: long sim time at high speed, memory and step time over time.

Usage: ``.venv/bin/python benchmarks/soak.py [--sim-seconds 3600] [--speed 20] [--params FILE]
[--json]``. Starts the three nodes like ``auv-domp run`` (isolated DDS: shared memory only, own
domain), samples the resident memory of every node process and the MPC's solve times from
``/diagnostics`` as the run goes, and prints the growth from the first to the last tenth of the
run. A figure-printing script, not a timed test.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys
import threading
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from auv_domp.runtime.dds import isolated_dds_environment  # noqa: E402

os.environ.update(isolated_dds_environment(os.environ))
from auv_domp.config import Config, load_config  # noqa: E402
from auv_domp.ros.loop import run_loop  # noqa: E402


def children_rss() -> dict[str, float]:
    """Resident memory (MiB) of this process's children that run auv_domp nodes."""
    out = {}
    me = str(os.getpid())
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text().split()
            if stat[3] != me:
                continue
            cmdline = (entry / 'cmdline').read_bytes().split(b'\0')
            name = next((a.decode().rsplit('.', 1)[-1] for a in cmdline
                         if a.startswith(b'auv_domp.ros.')), None)
            if name is None:
                continue
            rss = next(line for line in (entry / 'status').read_text().splitlines()
                       if line.startswith('VmRSS'))
            out[name] = int(rss.split()[1]) / 1024.0
        except (OSError, StopIteration, IndexError):
            continue
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--sim-seconds', type=float, default=3600.0)
    parser.add_argument('--speed', type=float, default=20.0)
    parser.add_argument('--params', help='params file (default: the paper scenario)')
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    config = load_config(args.params) if args.params else Config()
    samples, solves, done = [], [], threading.Event()

    def on_diagnostics(values: dict[str, str]) -> None:
        if values.get('last_solve_ms') and values.get('odom_stamp'):
            solves.append((float(values['odom_stamp']), float(values['last_solve_ms'])))

    def sample() -> None:
        while not done.wait(2.0):
            stamp = solves[-1][0] if solves else 0.0
            samples.append((stamp, children_rss()))

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    start = time.monotonic()
    trace = run_loop(config, args.sim_seconds, args.speed, on_diagnostics=on_diagnostics)
    done.set()
    wall = time.monotonic() - start
    tenth = args.sim_seconds / 10
    early = [rss for t, rss in samples if t <= tenth and rss]
    late = [rss for t, rss in samples if t >= 9 * tenth and rss]
    memory = {name: {'first_tenth_mib': early[0][name], 'last_tenth_mib': late[-1][name]}
              for name in (early[0] if early else {}) if late and name in late[-1]}
    solve_early = [s for t, s in solves if t <= tenth]
    solve_late = [s for t, s in solves if t >= 9 * tenth]
    result = {
        'sim_seconds': args.sim_seconds, 'speed': args.speed, 'wall_seconds': wall,
        'exit_codes': trace.exit_codes, 'memory': memory,
        'solve_ms_first_tenth': float(np.median(solve_early)) if solve_early else None,
        'solve_ms_last_tenth': float(np.median(solve_late)) if solve_late else None,
        'final_e': float(trace.x[-1, 0]), 'samples': len(samples),
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f'soak: {args.sim_seconds:g} s of sim time at x{args.speed:g} in {wall:.0f} s, '
              f'exit codes {trace.exit_codes}, final e {result["final_e"]:.4f} m')
        for name, m in memory.items():
            print(f'  {name:<14} RSS {m["first_tenth_mib"]:8.1f} MiB -> '
                  f'{m["last_tenth_mib"]:8.1f} MiB')
        print(f'  MPC solve (last_solve_ms, median): {result["solve_ms_first_tenth"]} ms in '
              f'the first tenth, {result["solve_ms_last_tenth"]} ms in the last')
    return 0 if all(code == 0 for code in trace.exit_codes.values()) else 1


if __name__ == '__main__':
    sys.exit(main())
