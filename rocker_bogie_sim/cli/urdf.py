"""``rocker-bogie urdf``: the rover's URDF from its config (physics/urdf.py)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..paths import check_output_file
from ..physics.params import load_params
from ..physics.urdf import MODELS, urdf_text, urdf_text3d


def add_commands(sub: Any, config: argparse.ArgumentParser) -> None:
    ur = sub.add_parser("urdf", parents=[config], help="the rover's URDF (links, joints, mass, limits) from its config",
                        description="Writes the URDF of the rover config: base_link at the body's centre of mass, "
                                    "joint names as in joint_states; planar: the mirrored side as mimic joints; "
                                    "spatial (--config a rover3d YAML): both sides and the steering uprights "
                                    "(docs/ros.md, 'URDF and TF').")
    ur.add_argument("--model", choices=MODELS, default="planar", help="robot model (default: planar)")
    ur.add_argument("-o", "--out", metavar="FILE", help="write FILE.urdf (default: standard output)")
    ur.set_defaults(func=cmd_urdf)


def cmd_urdf(args: argparse.Namespace) -> int:
    if args.out is not None:
        check_output_file(args.out, "--out", (".urdf",))
    if args.model == "spatial":
        from ..physics.spatial.params3d import load_params3d
        text = urdf_text3d(load_params3d(args.config), Path(args.config).name if args.config else "config/rover3d.yaml")
    else:
        params = load_params(args.config)
        text = urdf_text(params, args.model, Path(args.config).name if args.config else "config/rover.yaml")
    if args.out is None:
        sys.stdout.write(text)
    else:
        Path(args.out).write_text(text)
        print(f"wrote {args.out}", file=sys.stderr)
    return 0
