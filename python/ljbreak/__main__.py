"""``python -m ljbreak``: the ``ljbreak`` command (see :mod:`ljbreak.cli`)."""

import sys

from .cli import main

sys.exit(main())
