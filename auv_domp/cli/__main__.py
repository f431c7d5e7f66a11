"""``python -m auv_domp.cli``: the ``auv-domp`` command."""

import sys

from auv_domp.cli.app import main

sys.exit(main())
