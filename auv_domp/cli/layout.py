"""``auv-domp layout``: the Foxglove layout and the RViz2 configuration for a loop in a
namespace (the committed ``config/foxglove_layout.json`` and ``config/auv_domp.rviz`` name
the root's topics, so under ``__ns:=/auv1`` they show nothing)."""

from __future__ import annotations

import argparse
from pathlib import Path

from auv_domp.cli import options

FILES = ('foxglove_layout.json', 'auv_domp.rviz')
"""The files written, by their committed names."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``layout`` subcommand."""
    p = sub.add_parser('layout', help='write the Foxglove layout and RViz config for a namespace',
                       description='Write foxglove_layout.json and auv_domp.rviz showing the '
                       'topics of the loop in NS (every topic under it but the global '
                       '/diagnostics).')
    options.add_namespace(p, 'namespace of the loop, for example /auv1 (default: the root)')
    p.add_argument('--out', metavar='DIR', default='.',
                   help='folder to write them into (default: the current one)')
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write both files and say where."""
    from auv_domp.config import ConfigError
    from auv_domp.view.foxglove_layout import layout_json
    from auv_domp.view.rviz_config import rviz_config

    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        paths = [out / name for name in FILES]
        for path, text in zip(paths, (layout_json(args.namespace),
                                      rviz_config(args.namespace))):
            path.write_text(text)
    except OSError as err:
        raise ConfigError(f'{out}: cannot write the files ({err.strerror})') from None
    written = {'namespace': args.namespace or '/', 'files': [str(p) for p in paths]}

    def show_text() -> None:
        for path in paths:
            print(f'{path} (topics under {written["namespace"]})')
        print(f'  foxglove: open {paths[0]} as the layout; rviz2 -d {paths[1]}')

    return options.emit(args, written, show_text)
