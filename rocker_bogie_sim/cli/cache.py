"""``rocker-bogie cache info|clear``: the compiled-model cache."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..physics.bondgraph.native import cache_clear, cache_info


def add_commands(sub: Any) -> None:
    ca = sub.add_parser("cache", help="the compiled-model cache: its folder and size, or clear it",
                        description="Compiled models live in $ROCKER_BOGIE_CACHE (default "
                                    "$XDG_CACHE_HOME/rocker_bogie_sim or ~/.cache/rocker_bogie_sim), bounded "
                                    "by $ROCKER_BOGIE_CACHE_MAX_MB (default 256 MiB; the least recently used "
                                    "models go first).")
    ca.add_argument("action", choices=("info", "clear"), help="info: folder, models, size; clear: remove them")
    ca.add_argument("--json", action="store_true", help="info as one JSON object")
    ca.set_defaults(func=cmd_cache)


def cmd_cache(args: argparse.Namespace) -> int:
    if args.action == "clear":
        n = cache_clear()
        print(f"removed {n} compiled model(s) from {cache_info()['folder']}")
        return 0
    info = cache_info()
    if args.json:
        print(json.dumps(info))
    else:
        mib = int(info["bytes"]) / 2**20
        limit = int(info["limit_bytes"]) / 2**20
        print(f"{info['folder']}: {info['models']} compiled model(s), {mib:.1f} MiB of {limit:.0f} MiB")
    return 0
