"""``python -m rocker_bogie_sim.cli``: the ``rocker-bogie`` command."""

import sys

from . import main

sys.exit(main())
