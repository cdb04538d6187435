"""The ``rocker-bogie`` command: one parser, one registration hook per command group.

Bad input (unknown terrain, bad key or value, broken config, impossible geometry, an option out
of its range, an output path that cannot be written) prints one line naming the field or value
and exits with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ..errors import RockerBogieError
from .common import PROG, OneLineParser, config_parent, finite

GROUPS = ("statics", "sim", "climbmap", "sweep", "can", "bag", "cache", "urdf")
"""The command groups, in the order their commands are listed: each module's ``add_commands``."""


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog=PROG, description="Planar rocker-bogie rover: statics, climbing, simulation.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    config = config_parent()
    from ..hal.can_cli import add_command as add_can_emulator
    from . import bag, cache, climbmap, sim, statics, sweep, urdf

    statics.add_commands(sub, finite, config)
    sim.add_commands(sub, finite, config)
    climbmap.add_commands(sub, finite, config)
    sweep.add_commands(sub, finite, config)
    add_can_emulator(sub)
    bag.add_commands(sub, config)
    cache.add_commands(sub)
    urdf.add_commands(sub, config)
    from .ranges import document

    document(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from .ranges import check

        check(args.command, args)
        return int(args.func(args))
    except RockerBogieError as exc:
        print(f"{PROG} {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


__all__ = ["build_parser", "finite", "main"]
