"""Benchmark of the spatial plant: python scripts/bench_spatial.py [--repeat N] [--integrator rodas4]

The same as ``rocker-bogie bench --model spatial`` (rocker_bogie_sim/cli/bench3d.py), from this
source tree: the real-time factor (simulated s / wall s, measured in this run) of the offline C
integrator on flat ground, the slope30 and step scenarios and a turn over a rough field with a
rock, and of the fixed-step stepper at 1 kHz in C (the real-time plant's loop).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this source tree, not an installed copy

import argparse

from rocker_bogie_sim.cli.bench3d import run_bench3d
from rocker_bogie_sim.physics.spatial.run3d import RUN_RTOL, SPATIAL_METHODS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--stepper-seconds", type=float, default=5.0)
    ap.add_argument("--integrator", choices=SPATIAL_METHODS, default=SPATIAL_METHODS[0])
    ap.add_argument("--rtol", type=float, default=RUN_RTOL, help=f"default {RUN_RTOL:g}, as simulate --model spatial")
    args = ap.parse_args()
    run_bench3d(repeat=args.repeat, stepper_seconds=args.stepper_seconds, method=args.integrator, rtol=args.rtol)


if __name__ == "__main__":
    main()
