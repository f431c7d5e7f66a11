"""``auv-domp params``: the parameter schema (name, default, range, description), as a table,
as JSON, or as the Markdown of ``docs/parameters.md``; or a params file checked."""

from __future__ import annotations

import argparse

from auv_domp.cli import options


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``params`` subcommand."""
    p = sub.add_parser('params', help='list the parameters, or check a params file',
                       description='Print every parameter with its default, range and '
                       'description (the schema the YAML files, the nodes and the simulator '
                       'share); with --params, check that file and print its values.')
    options.add_params(p, 'check this params file and print its values instead of the '
                       'defaults')
    options.add_set(p)
    form = p.add_mutually_exclusive_group()
    form.add_argument('--markdown', action='store_true',
                      help='print docs/parameters.md (the reference, generated)')
    options.add_json(form)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the schema (or the checked file's values)."""
    from auv_domp.config import flatten, SPECS
    from auv_domp.config.reference import markdown

    if args.markdown:
        print(markdown(), end='')
        return 0
    values = flatten(options.config_from_args(args))
    rows = {name: {'value': values[name], 'default': spec.default, 'range': spec.range_text(),
                   'read_only': spec.read_only, 'description': spec.description}
            for name, spec in SPECS.items()}

    def show_text() -> None:
        width = max(len(name) for name in rows)
        for name, row in rows.items():
            print(f'{name:<{width}}  {row["value"]!s:<24} {row["range"]}')

    return options.emit(args, rows, show_text)
