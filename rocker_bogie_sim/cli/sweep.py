"""``rocker-bogie sweep``: thousands of offline runs over a design, on local processes or a Dask cluster."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from ..errors import RockerBogieError
from ..paths import check_input, check_output_dir


def add_commands(sub: Any, finite: Any, config: argparse.ArgumentParser) -> None:
    sw = sub.add_parser("sweep", help="many offline runs over a design of parameters (local pool or Dask)",
                        description="Run every point of the SPEC's design (grid, random, lhs or sobol over its "
                                    "axes) and write DIR/results.parquet (one row per run), DIR/summary.json and "
                                    "figures. Rerunning with the same SPEC and --out resumes: finished runs are "
                                    "skipped. See docs/sweep.md.")
    sw.add_argument("spec", metavar="SPEC", help="the sweep's YAML file")
    _add_engine(sw)
    sw.add_argument("--out", metavar="DIR", default="out/sweep", help="output folder (default: out/sweep)")
    sw.add_argument("--limit", type=int, default=None, metavar="N",
                    help="run only the first N points of the design (the same rows as the full sweep's first N)")
    sw.set_defaults(func=cmd_sweep)

    op = sub.add_parser("optimize", help="design search over rover fields (differential evolution, local or Dask)",
                        description="Search the SPEC's axes (range bounds) for the design that scores best on its "
                                    "objective (largest_step or min_energy_per_m) with scipy's differential "
                                    "evolution, the population evaluated on local processes or a Dask cluster. "
                                    "Writes DIR/best_rover.yaml, DIR/history.parquet, DIR/convergence.png and "
                                    "DIR/optimize.json. See docs/sweep.md.")
    op.add_argument("spec", metavar="SPEC", help="the search's YAML file")
    _add_engine(op)
    op.add_argument("--out", metavar="DIR", default="out/optimize", help="output folder (default: out/optimize)")
    op.set_defaults(func=cmd_optimize)


def _add_engine(parser: argparse.ArgumentParser) -> None:
    """--workers N or --scheduler ADDRESS: where the runs go."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="local processes (default: the number of cores)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="a Dask distributed scheduler, tcp://HOST:PORT, instead of local processes")


def _checked_paths(args: argparse.Namespace) -> Path:
    """The SPEC file, the scheduler's address and the output folder, each refused in one line before any run."""
    from ..sweep.engine import check_scheduler

    check_input(args.spec, "SPEC", (".yaml", ".yml"))
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    out = Path(args.out)
    check_output_dir(out, "--out")
    return out


def cmd_sweep(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..sweep.engine import run_sweep, summary
    from ..sweep.figures import save_figures
    from ..sweep.spec import load_spec

    out = _checked_paths(args)
    spec = load_spec(args.spec)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    total = len(spec.points()) if args.limit is None else min(args.limit, len(spec.points()))
    bar = tqdm(total=total, desc="sweep", unit="run", file=sys.stderr, disable=None, smoothing=0.1)

    def progress(done: int, failed: int, skipped: int, n: int) -> None:
        bar.n = done + skipped
        bar.set_postfix_str(f"done {done + skipped}/{n}, failed {failed}", refresh=False)
        bar.refresh()

    try:
        outcome = run_sweep(spec, out, workers=workers, scheduler=args.scheduler, limit=args.limit,
                            progress=progress)
        # Ctrl-C while the parts are merged and the outputs written is the same interruption: the parts
        # stay, each output is written whole or not at all, and a rerun writes them.
        from ..sweep.engine import Store

        table = Store(out, spec).merged()
        import pyarrow.parquet as pq

        _replace(out / "results.parquet", lambda tmp: pq.write_table(table, tmp))
        info = summary(spec, table, outcome, total)
        _replace(out / "summary.json", lambda tmp: tmp.write_text(json.dumps(info, indent=2) + "\n"))
        figures = save_figures(spec, table, out)
    except KeyboardInterrupt:
        bar.close()
        print("sweep interrupted: the finished runs are kept in "
              f"{out}/parts; rerun the same command to resume", file=sys.stderr)
        return 130
    finally:
        bar.close()
    rate = info["this_call"]["runs_per_s"]
    print(f"sweep: {info['runs']} of {total} runs in {out}/results.parquet ({outcome.done} now"
          + (f", {rate:.1f} runs/s on {outcome.workers} {outcome.engine} workers" if rate else "")
          + f", {outcome.skipped} done before), {info['failed']} failed, "
          f"{info['compilations']} compilations")
    print(f"wrote {out}/summary.json and {len(figures)} figures")
    return 0


def _replace(path: Path, write: Any) -> None:
    """``write(tmp)`` to a temporary file beside ``path``, then renamed over it (whole or not at all)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def cmd_optimize(args: argparse.Namespace) -> int:
    from ..sweep.engine import connect
    from ..sweep.optimize import load_search, optimize, save_outputs

    out = _checked_paths(args)
    search = load_search(args.spec)
    if args.scheduler is not None:
        client = connect(args.scheduler)

        def mapper(func: Any, xs: Any) -> Any:
            return client.gather(client.map(func, list(xs), pure=False))

        try:
            result, history = optimize(search, mapper)
        finally:
            client.close()
    else:
        from concurrent.futures import ProcessPoolExecutor

        workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
        with ProcessPoolExecutor(max_workers=workers) as pool:
            result, history = optimize(search, lambda func, xs: list(pool.map(func, xs)))
    info = save_outputs(search, result, history, out)
    (out / "optimize.json").write_text(json.dumps(info, indent=2) + "\n")
    shown = ", ".join(f"{k} = {v:.4g}" for k, v in info["best"].items())
    print(f"optimize ({search.kind}): best {shown}: objective {info['best_objective']:.4g} "
          f"(the base design: {info['base_objective']:.4g}) after {info['evaluations']} designs")
    print(f"wrote {out}/best_rover.yaml, history.parquet, convergence.png, optimize.json")
    return 0


__all__ = ["RockerBogieError", "add_commands"]
