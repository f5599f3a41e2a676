"""``python -m ftc``: the case study's command line (see `ftc.hfv.cli`)."""

import sys

from .hfv.cli import main

sys.exit(main())
