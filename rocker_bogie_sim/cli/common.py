"""What every ``rocker-bogie`` command shares: the parser class, finite numbers, ``--config``."""

from __future__ import annotations

import argparse
import math
from typing import NoReturn

PROG = "rocker-bogie"


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors are one line (no usage), status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def finite(text: str) -> float:
    """A finite float, for argparse ``type=``."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def config_parent() -> argparse.ArgumentParser:
    """The ``--config`` option every command that reads the rover takes (a parent parser)."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--config", metavar="FILE", help="rover YAML (default: the packaged config/rover.yaml)")
    return p
