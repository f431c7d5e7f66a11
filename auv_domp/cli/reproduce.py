"""``auv-domp reproduce``: the paper's runs A and B, their figures and the steady-state
table."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Any

from auv_domp.cli import options


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``reproduce`` subcommand."""
    p = sub.add_parser('reproduce', help="run the paper's experiments A and B",
                       description="Run the paper's runs A and B, write figures and a table.")
    options.add_params(p)
    p.add_argument('--out', default='out/reproduce', metavar='DIR',
                   help='output folder (default: out/reproduce)')
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run A and B with a progress bar each; print the table and the files written."""
    from tqdm import tqdm

    from auv_domp.reproduce import reproduce

    config = options.config_from_args(args)
    bars: dict[str, Any] = {}

    def progress(name: str, fraction: float) -> None:
        bar = bars.get(name)
        if bar is None:
            bar = bars[name] = tqdm(total=100, desc=name, unit='%', file=sys.stderr)
        bar.update(round(100 * fraction) - bar.n)
        if fraction >= 1.0:
            bar.close()

    summary = reproduce(config, Path(args.out), progress=progress)

    def show_text() -> None:
        print((Path(args.out) / 'steady_state.md').read_text(), end='')
        print('written: ' + ', '.join(summary['files']))

    return options.emit(args, summary, show_text)
