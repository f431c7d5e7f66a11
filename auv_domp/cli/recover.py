"""``auv-domp recover``: summary and metadata rebuilt for a recording whose recorder died."""

from __future__ import annotations

import argparse

from auv_domp.cli import options


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``recover`` subcommand."""
    p = sub.add_parser('recover', help='rebuild summary and metadata of a killed recording',
                       description='Rewrite a bag whose recorder died: keeps every complete '
                       'chunk, writes summary, embedded metadata and metadata.yaml.')
    p.add_argument('bag', help='bag directory or .mcap file')
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Recover and say what was done."""
    from auv_domp.recording.recover import recover

    result = recover(args.bag)

    def show_text() -> None:
        if not result['changed']:
            print(f'{result["path"]}: the bag is complete ({result["messages"]} messages, '
                  'summary and metadata.yaml present): nothing to recover')
            return
        print(f'recovered {result["messages"]} messages into {result["path"]}'
              + (' (the file had been cut; its last, incomplete chunk is lost; the cut file '
                 'is kept as .mcap.damaged)' if result['truncated']
                 else ' (the file was complete; metadata.yaml was missing and is rewritten)'))

    return options.emit(args, result, show_text)
