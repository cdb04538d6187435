"""``rocker-bogie analyze`` and ``reindex``: runs recorded in bags (or simulate folders), no rclpy."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

BAG_SUFFIXES = (".mcap", ".db3")


def add_commands(sub: Any, config: argparse.ArgumentParser) -> None:
    an = sub.add_parser("analyze", parents=[config], help="plots, CSVs and summary.json of a bag or a simulate folder",
                        description="Read a rosbag2 bag (MCAP or sqlite3, a bag folder, a run folder holding one "
                                    "bag, or a .mcap/.db3 file) or a `simulate` output folder and write: plots "
                                    "(wheel and CoM paths, speed, contact forces, motor currents and voltages, "
                                    "slip), a CSV per topic and summary.json. A truncated or corrupt bag is "
                                    "analysed as far as it can be read (exit status 1).")
    an.add_argument("run", metavar="BAG_OR_RUN_DIR")
    an.add_argument("--out", metavar="DIR", help="output folder (default: RUN_DIR/analysis; for a bag folder or file: "
                                                 "beside it, NAME-analysis, or analysis/ beside a folder named bag)")
    an.add_argument("--compare", metavar="OTHER", help="another bag or simulate folder: overlaid plots")
    an.add_argument("--terrain", metavar="SPEC", help="terrain to draw (default: the one the run names, else flat)")
    an.set_defaults(func=cmd_analyze)

    ri = sub.add_parser("reindex", help="make a bag a killed recorder left (or a damaged one) readable by every tool",
                        description="Rewrite every message that can be read of a bag (a killed writer's, or one "
                                    "with damaged bytes) into whole files with one metadata.yaml (custom_data "
                                    "kept). The original files stay beside them as NAME.orig, byte for byte; a "
                                    "bag that is whole already is left as it is. BAG_DIR is a bag folder or a "
                                    "run folder holding one bag.")
    ri.add_argument("bag", metavar="BAG_DIR")
    ri.set_defaults(func=cmd_reindex)


def _load(path: str, params: Any, what: str) -> Any:
    from tqdm import tqdm

    from ..analysis.run_data import load_run

    bar = tqdm(total=0, desc=f"read {what}", unit="B", unit_scale=True, file=sys.stderr, disable=None,
               leave=False)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.n = min(done, total)
        bar.refresh()

    try:
        return load_run(path, params, progress)
    finally:
        bar.close()


def default_out(src: Path, run: Any) -> Path:
    """RUN/analysis for a run or simulate folder; beside a bag folder or file otherwise (never inside a bag)."""
    if src.is_file():
        return src.with_name(src.stem + "-analysis")
    if run.kind == "simulate" or run.source != src:
        return src / "analysis"
    return src.parent / "analysis" if src.name == "bag" else src.with_name(src.name + "-analysis")


def cmd_analyze(args: argparse.Namespace) -> int:
    from ..analysis.report import analyze
    from ..paths import check_input, check_output_dir
    from ..physics.params import load_params

    check_input(args.run, "", BAG_SUFFIXES)  # never opens it: a FIFO cannot block
    if args.compare:
        check_input(args.compare, "--compare", BAG_SUFFIXES)
    if args.out:
        check_output_dir(args.out, "--out")
    params = load_params(args.config)
    src = Path(args.run)
    run = _load(args.run, params, src.name)
    other = _load(args.compare, params, Path(args.compare).name) if args.compare else None
    if other is not None and other.name == run.name:
        run.name, other.name = f"{run.name} ({run.kind})", f"{other.name} ({other.kind})"
        if run.name == other.name:
            run.name, other.name = str(run.source), str(other.source)
    out = Path(args.out) if args.out else default_out(src, run)
    if not args.out:
        check_output_dir(out, "output folder")
    paths, summ = analyze(run, params, out, other, args.terrain)
    status = 0
    for r in (run, other):
        if r is None:
            continue
        rep = r.report
        if rep is not None:
            print(f"{r.source}: {rep.describe()}")
            if not rep.complete:
                status = 1
                print(f"rocker-bogie analyze: error: {r.source} is incomplete or corrupt: {rep.describe()}; "
                      f"what was read is analysed", file=sys.stderr)
                for p in rep.problems:
                    print(f"  {p}", file=sys.stderr)
        for n in r.notes:
            print(f"  note: {n}")
    if summ["distance_m"] is not None:
        print(f"{run.name}: {summ['duration_s']:.2f} s, distance {summ['distance_m']:.3f} m, mean speed "
              f"{100 * summ['mean_speed_m_s']:.1f} cm/s" + (f", stalled at {summ['stall_time']:.2f} s"
                                                             if summ["stalled"] else ""))
    print(f"wrote {len(paths)} files to {out}: " + ", ".join(p.name for p in paths))
    return status


def cmd_reindex(args: argparse.Namespace) -> int:
    from ..bag.repair import reindex

    res = reindex(args.bag)
    if not res.rewritten:
        print(f"{res.folder}: whole already ({res.messages} messages in {res.files} file(s); index and "
              "metadata.yaml agree with the files): nothing rewritten")
        return 0
    print(f"{res.folder}: {res.messages} messages rewritten into {res.files} whole file(s) and metadata.yaml; "
          f"the originals are kept as {', '.join(k.name for k in res.kept)}")
    for p in res.problems:
        print(f"  read: {p}")
    return 0
