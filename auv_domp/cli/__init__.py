"""The ``auv-domp`` command: one module per subcommand (its ``add_parser`` and ``run``), the
options they share in :mod:`auv_domp.cli.options`, the parser and entry point in
:mod:`auv_domp.cli.app`."""

from auv_domp.cli.app import build_parser, main

__all__ = ['build_parser', 'main']
