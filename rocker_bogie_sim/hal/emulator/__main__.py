"""``python -m rocker_bogie_sim.hal.emulator``: the same as ``rocker-bogie can-emulator``."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from ..can_cli import OneLineParser, add_arguments
from .run import run_cli


def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m rocker_bogie_sim.hal.emulator",
                           description="Emulate the rover's CAN motor controllers (see can-emulator).")
    add_arguments(parser)
    return run_cli(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
