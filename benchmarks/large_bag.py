#!/usr/bin/env python3
"""A recording of many hours through ``auv-domp analyze`` and identify's reading.

Usage: ``.venv/bin/python benchmarks/large_bag.py [--hours 24] [--keep DIR] [--json]``. The
loop's messages of the 250 s sample run (bags/samples/paper_A_observer: odometry, torque,
estimates, truth, diagnostics at their recorded rates) are written again and again, each copy
stamped 250 s later (the header stamps rewritten in the CDR bytes), into one bag of the
given length; then ``auv-domp analyze BAG --json``, the same with ``--plot`` and identify's
reading (``read_recording``) each run in a process of their own, and the script prints the file's
size, each one's wall time and peak resident memory, and the memory beyond that of reading the
250 s sample per odometry sample. A figure-printing script, not a timed test.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import struct
import subprocess
import sys
import tempfile
import time

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from auv_domp.recording.reader import BagReader  # noqa: E402
from auv_domp.recording.writer import BagWriter  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / 'bags' / 'samples' / 'paper_A_observer'
PERIOD_S = 250
"""Length of the sample run, s: each copy is stamped this much later."""
TOPICS = {'/odom', '/rudder_torque', '/disturbance/current', '/disturbance/wrench',
          '/truth/disturbance/current', '/truth/disturbance/wrench', '/diagnostics'}


def shifted(data: bytes, seconds: int) -> bytes:
    """A payload whose header stamp (the first field of every message here) is ``seconds``
    later (little-endian CDR, as the loop writes)."""
    (sec,) = struct.unpack_from('<i', data, 4)
    return data[:4] + struct.pack('<i', sec + seconds) + data[8:]


def write(bag: Path, hours: float) -> int:
    """Write the bag; the number of odometry samples in it."""
    reader = BagReader(SAMPLE)
    messages = [m for m in reader.messages(TOPICS) if m.log_time < PERIOD_S * 10 ** 9]
    reader.read_metadata()
    custom = {k: v for k, v in reader.metadata.get('auv_domp.custom_data', {}).items()
              if k != 'auv_domp.run_duration'}
    copies = max(1, round(hours * 3600 / PERIOD_S))
    with BagWriter(bag, custom_data=custom) as writer:
        for topic in sorted(TOPICS):
            writer.add_topic(topic, reader.types[topic], [])
        for k in tqdm(range(copies), desc='writing the bag', unit='copy', file=sys.stderr):
            offset = k * PERIOD_S
            for m in messages:
                stamp = m.log_time + offset * 10 ** 9
                writer.write(m.topic, shifted(m.data, offset), stamp, stamp)
    return copies * sum(m.topic == '/odom' for m in messages)


WORK = {
    'identify_reading': "from auv_domp.analysis import read_recording\n"
                        "read_recording(BAG, kind='torque')",
    'analyze': "import io, contextlib\nfrom auv_domp.cli.app import main\n"
               "with contextlib.redirect_stdout(io.StringIO()):\n"
               "    assert main(['analyze', BAG, '--json']) == 0",
    'analyze_plot': "import io, contextlib, tempfile, os\nfrom auv_domp.cli.app import main\n"
                    "with tempfile.TemporaryDirectory() as d, "
                    "contextlib.redirect_stdout(io.StringIO()):\n"
                    "    assert main(['analyze', BAG, '--json', '--plot', "
                    "os.path.join(d, 'run.png')]) == 0",
}
"""What is measured, each in a fresh interpreter (``BAG`` is the bag's path)."""

MEASURED = """
import json, resource, sys, time
BAG = sys.argv[1]
started = time.monotonic()
{work}
print(json.dumps({{'wall_s': time.monotonic() - started,
                  'peak_rss_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""


def measure(name: str, bag: Path) -> dict:
    """Wall time (s) and peak resident memory (MB) of one kind of reading in a process of its
    own."""
    proc = subprocess.run([sys.executable, '-c', MEASURED.format(work=WORK[name]), str(bag)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        return {'error': proc.stderr.strip().splitlines()[-1:]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--hours', type=float, default=24.0, help='length of the bag, h')
    parser.add_argument('--keep', metavar='DIR', help='write the bag here and keep it')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(args.keep) if args.keep else Path(tmp) / 'large'
        started = time.monotonic()
        samples = write(bag, args.hours)
        size = sum(f.stat().st_size for f in bag.glob('*.mcap'))
        figures = {'hours': args.hours, 'odometry_samples': samples,
                   'file_mb': round(size / 2 ** 20, 1),
                   'write_s': round(time.monotonic() - started, 1)}
        for name in WORK:
            base, large = measure(name, SAMPLE), measure(name, bag)
            if 'error' in large or 'error' in base:
                figures[name] = large if 'error' in large else base
                continue
            figures[name] = {
                'wall_s': round(large['wall_s'], 1), 'peak_rss_mb': round(large['peak_rss_mb']),
                'sample_bag_peak_rss_mb': round(base['peak_rss_mb']),
                'bytes_per_odometry_sample': round(
                    (large['peak_rss_mb'] - base['peak_rss_mb']) * 2 ** 20 / samples)}
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        for key, value in figures.items():
            print(f'{key}: {value}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
