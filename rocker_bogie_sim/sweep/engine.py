"""Running a sweep: the design's points in batches on an executor, the rows kept as they come.

* **Batches.** Runs are grouped into tasks of about :data:`TASK_S` seconds (from the run's
  simulated duration and :data:`REAL_TIME_FACTOR`), and at least four tasks per worker, so that the
  scheduler's overhead per task stays small against the work and the workers stay busy to the end.
* **Executors.** The same :func:`.run.run_batch` runs on a local process pool (``workers``) or on a
  Dask distributed cluster (``scheduler``, ``tcp://HOST:PORT``): only the executor changes. Every
  worker process builds the model from the compiled library in its cache (compiled once per
  machine, before the first task, when the cache does not have it).
* **Rows as they come.** Each finished task is written at once as a Parquet part file
  (``DIR/parts/``, written to a temporary name and renamed), so a killed sweep loses only the tasks
  in flight. Rerunning with the same SPEC and ``--out`` skips the points already done;
  ``DIR/sweep.json`` holds the SPEC's digest, and another SPEC is refused. At the end the parts are
  merged into ``DIR/results.parquet``, one row per run sorted by the design's order.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .run import run_batch
from .spec import METRICS, SweepError, SweepSpec

TASK_S = 1.0
"""Target wall time of one task (s)."""
REAL_TIME_FACTOR = 300.0
"""Simulated seconds per wall second of one run, for sizing tasks (measured: docs/sweep.md)."""
TASKS_PER_WORKER = 4
SCHEDULER = re.compile(r"^(tcp|tls)://(?P<host>[A-Za-z0-9._-]+|\[[0-9A-Fa-f:]+\]):(?P<port>[0-9]{1,5})$")


def check_scheduler(address: str) -> str:
    """``tcp://HOST:PORT`` (or ``tls://``), with a port 1 ... 65535; else one line naming it."""
    m = SCHEDULER.match(address)
    if m is None or not 1 <= int(m.group("port")) <= 65535:
        raise SweepError(f"--scheduler '{address[:200]}' is not a scheduler address: use tcp://HOST:PORT")
    return address


def _schema(spec: SweepSpec) -> Any:
    import pyarrow as pa

    fields = [pa.field("index", pa.int64())] + [pa.field(a.name, pa.float64()) for a in spec.axes]
    types = {"crossed": pa.bool_(), "stalled": pa.bool_(), "stalled_wheel": pa.string(), "error": pa.string()}
    fields += [pa.field(m, types.get(m, pa.float64())) for m in METRICS if m in spec.metrics]
    fields += [pa.field("wall_s", pa.float64()), pa.field("cpu_s", pa.float64()), pa.field("worker", pa.string()),
               pa.field("compiles", pa.int64())]
    return pa.schema(fields)


class Store:
    """The rows of a sweep in ``DIR``: part files as tasks finish, merged at the end."""

    def __init__(self, out: Path, spec: SweepSpec) -> None:
        self.out = out
        self.parts = out / "parts"
        self.spec = spec
        self.schema = _schema(spec)
        ident = out / "sweep.json"
        if ident.exists():
            try:
                old = json.loads(ident.read_text()).get("digest")
            except (OSError, ValueError):
                old = None
            if old != spec.digest:
                raise SweepError(f"--out {out} holds the rows of another sweep (spec digest {old}, this one "
                                 f"{spec.digest}: another SPEC, or one run by a version with other integrator "
                                 f"settings); give another --out, or delete {out} to run this sweep there anew")
        self.parts.mkdir(parents=True, exist_ok=True)
        ident.write_text(json.dumps({"digest": spec.digest}) + "\n")

    def done(self) -> set[int]:
        import pyarrow.parquet as pq

        out: set[int] = set()
        for part in sorted(self.parts.glob("part-*.parquet")):
            out.update(pq.read_table(part, columns=["index"]).column("index").to_pylist())
        return out

    def write(self, rows: list[dict[str, Any]]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        names = self.schema.names
        table = pa.Table.from_pylist([{k: r.get(k) for k in names} for r in rows], schema=self.schema)
        first = min(r["index"] for r in rows)
        final = self.parts / f"part-{first:09d}-{os.getpid()}-{time.monotonic_ns()}.parquet"
        tmp = final.with_suffix(".tmp")
        pq.write_table(table, tmp)
        tmp.replace(final)

    def merged(self) -> Any:
        """Every row so far, one per index (the first written wins), in the design's order."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        tables = [pq.read_table(p, schema=self.schema) for p in sorted(self.parts.glob("part-*.parquet"))]
        if not tables:
            return self.schema.empty_table()
        table = pa.concat_tables(tables).sort_by("index")
        idx = table.column("index").to_pylist()
        keep = [k for k in range(len(idx)) if k == 0 or idx[k] != idx[k - 1]]
        return table.take(keep)


def batch_size(spec: SweepSpec, n_todo: int, workers: int, task_s: float = TASK_S) -> int:
    """Runs per task: about ``task_s`` of work, and at least TASKS_PER_WORKER tasks per worker."""
    duration = spec.base.duration_s or 10.0
    per_run = max(duration / REAL_TIME_FACTOR, 1e-3)
    by_time = max(1, round(task_s / per_run))
    by_workers = max(1, math.ceil(n_todo / (TASKS_PER_WORKER * max(workers, 1))))
    return max(1, min(by_time, by_workers))


def batches(todo: Sequence[tuple[int, dict[str, float]]], size: int) -> Iterator[list[tuple[int, dict[str, float]]]]:
    for k in range(0, len(todo), size):
        yield list(todo[k:k + size])


@dataclass
class Outcome:
    done: int  # runs finished in this call
    failed: int  # of them with an error
    skipped: int  # finished before (resumed)
    wall_s: float  # the whole call, start-up included
    workers: int
    engine: str
    startup_s: float = 0.0  # of it, starting the local pool this call started (processes, imports, model)


def _warm_up(spec: SweepSpec) -> None:
    """Compile the model here (once per machine and cache) before the workers load it."""
    from ..physics.params import params_from_dict
    from ..physics.rover_model import build_model
    from ..physics.terrain import flat

    build_model(params_from_dict(dict(spec.base.rover)), flat())


PRELOAD = ("numpy", "rocker_bogie_sim.sweep.run", "rocker_bogie_sim.physics.simulate",
           "rocker_bogie_sim.physics.rover_model", "rocker_bogie_sim.physics.climbmap")
"""Modules the local pool's fork server imports once: each worker forks with them loaded."""
LOCAL_TASK_S = 0.25
"""Target wall time of a local task at the start of a sweep (a local task costs well under a millisecond
of overhead); later tasks shrink (:func:`guided_batches`), so the workers finish together."""


def _ping(delay_s: float) -> int:
    time.sleep(delay_s)
    return os.getpid()


def _worker_ready(base: Any) -> None:
    """A worker's warm-up (the pool's initializer): the model loaded from the cache and its integrator's
    indices built, before the worker takes its first task."""
    from ..physics.params import params_from_dict
    from ..physics.rover_model import build_model
    from ..physics.simulate import _native_indices
    from ..physics.terrain import flat

    model = build_model(params_from_dict(dict(base.rover)), flat())
    if model.native is not None:
        _native_indices(model)


class LocalPool:
    """A local pool of ``workers`` processes (fork server with :data:`PRELOAD`), warmed up on a base.

    ``with LocalPool(n, base) as pool:`` starts the processes and loads the model in each before
    it returns (``startup_s``), so a sweep given the pool (``run_sweep(..., pool=pool)``) measures
    runs only; without one, :func:`run_sweep` starts its own.
    """

    def __init__(self, workers: int, base: Any) -> None:
        import multiprocessing

        t0 = time.perf_counter()
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))
        self.workers = workers
        self.executor = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_ready,
                                            initargs=(base,))
        try:
            # Ready when every process has answered (each answers after its warm-up); the short naps spread
            # the pings over the processes.
            pids: set[int] = set()
            for _ in range(50):
                pids |= {f.result() for f in [self.executor.submit(_ping, 0.02) for _ in range(workers)]}
                if len(pids) >= workers:
                    break
        except BaseException:
            self.executor.shutdown(wait=True, cancel_futures=True)
            raise
        self.startup_s = time.perf_counter() - t0

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.executor.shutdown(wait=True, cancel_futures=True)


def guided_batches(todo: Sequence[tuple[int, dict[str, float]]], first_size: int, workers: int
                   ) -> Iterator[list[tuple[int, dict[str, float]]]]:
    """Tasks in the design's order, of ``first_size`` runs at most and shrinking towards the end
    (each at most the runs left / (2 workers), at least one): the last tasks are short, so no
    worker idles long while another finishes a big one."""
    k = 0
    while k < len(todo):
        size = max(1, min(first_size, (len(todo) - k) // (2 * max(workers, 1))))
        yield list(todo[k:k + size])
        k += size


def _local(spec: SweepSpec, tasks: list[list[tuple[int, dict[str, float]]]], workers: int,
           on_rows: Callable[[list[dict[str, Any]]], None], pool: LocalPool | None = None) -> None:
    if workers <= 1 and pool is None:
        for task in tasks:
            on_rows(run_batch(spec.base, task))
        return
    own = pool is None
    pool = pool or LocalPool(workers, spec.base)
    try:
        pending: set[Future[list[dict[str, Any]]]] = set()
        queue = list(tasks)
        while queue or pending:
            while queue and len(pending) < 2 * pool.workers:
                pending.add(pool.executor.submit(run_batch, spec.base, queue.pop(0)))
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                on_rows(fut.result())
    finally:
        if own:
            pool.__exit__()


def connect(address: str, timeout_s: float = 10.0) -> Any:
    """A Dask client of the scheduler at ``address`` (one line naming it when it cannot be reached)."""
    check_scheduler(address)
    from distributed import Client

    try:
        return Client(address, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError) as exc:
        raise SweepError(f"--scheduler {address}: no Dask scheduler answers there ({type(exc).__name__})") from None


def _dask(spec: SweepSpec, tasks: list[list[tuple[int, dict[str, float]]]], client: Any,
          on_rows: Callable[[list[dict[str, Any]]], None]) -> None:
    from distributed import as_completed

    base = client.scatter(spec.base, broadcast=True)
    futures = [client.submit(run_batch, base, task, pure=False, retries=2,
                             key=f"sweep-{spec.digest}-{task[0][0]}-{time.monotonic_ns()}") for task in tasks]
    try:
        for fut in as_completed(futures):
            on_rows(fut.result())
    finally:
        for fut in futures:
            fut.cancel()


def run_sweep(spec: SweepSpec, out: Path, workers: int = 1, scheduler: str | None = None,
              limit: int | None = None, progress: Callable[[int, int, int, int], None] | None = None,
              pool: LocalPool | None = None) -> Outcome:
    """Run the sweep's points (the first ``limit``) not yet in ``out``; see the module docstring.

    ``progress(done, failed, skipped, total)`` after every task. ``pool``: a started :class:`LocalPool`
    to run on (its workers, instead of ``workers``); ``Outcome.startup_s`` is the time the pool this
    call started took to be ready (0 with ``pool`` or one worker)."""
    points = spec.points()
    if limit is not None:
        points = points[:limit]
    client = connect(scheduler) if scheduler is not None else None
    store = Store(out, spec)
    finished = store.done()
    todo = [(k, p) for k, p in enumerate(points) if k not in finished]
    skipped = len(points) - len(todo)
    n_workers = pool.workers if pool is not None else workers
    if client is not None:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        tasks = list(batches(todo, batch_size(spec, len(todo), n_workers)))
    else:
        tasks = list(guided_batches(todo, batch_size(spec, len(todo), n_workers, LOCAL_TASK_S), n_workers))
    done, failed = 0, 0
    t0 = time.perf_counter()
    startup = [0.0]
    if progress is not None:
        progress(0, 0, skipped, len(points))

    def on_rows(rows: list[dict[str, Any]]) -> None:
        nonlocal done, failed
        store.write(rows)
        done += len(rows)
        failed += sum(1 for r in rows if r.get("error"))
        if progress is not None:
            progress(done, failed, skipped, len(points))

    try:
        if todo:
            _warm_up(spec)
        if client is not None:
            _dask(spec, tasks, client, on_rows)
        elif pool is None and workers > 1 and todo:
            with LocalPool(workers, spec.base) as own:
                startup[0] = own.startup_s
                _local(spec, tasks, workers, on_rows, own)
        else:
            _local(spec, tasks, workers, on_rows, pool)
    finally:
        if client is not None:
            client.close()
    return Outcome(done=done, failed=failed, skipped=skipped, wall_s=time.perf_counter() - t0, workers=n_workers,
                   engine="dask" if client is not None else "local", startup_s=startup[0])


def summary(spec: SweepSpec, table: Any, outcome: Outcome, total: int) -> dict[str, Any]:
    """summary.json: the sweep, the counts, each metric's range and the cost."""
    rows = table.to_pylist()
    errors = [r for r in rows if r.get("error")]
    stats: dict[str, Any] = {}
    for m in spec.metrics:
        if m in ("error", "stalled_wheel"):
            continue
        vals = [float(r[m]) for r in rows if r.get(m) is not None and math.isfinite(float(r[m]))]
        if m in ("crossed", "stalled"):
            stats[m] = {"count": int(sum(vals)), "fraction": sum(vals) / len(rows) if rows else None}
        elif vals:
            stats[m] = {"min": min(vals), "mean": sum(vals) / len(vals), "max": max(vals)}
    walls = [float(r["wall_s"]) for r in rows]
    cpus = [float(r["cpu_s"]) for r in rows]
    return {
        "digest": spec.digest, "design": spec.design, "axes": [a.name for a in spec.axes],
        "runs": len(rows), "design_points": total, "failed": len(errors),
        "first_errors": [{"index": r["index"], "error": r["error"]} for r in errors[:5]],
        "metrics": stats,
        "stalled_wheel": {w: sum(1 for r in rows if r.get("stalled_wheel") == w) for w in ("front", "middle", "rear")}
        if "stalled_wheel" in spec.metrics else None,
        "compilations": int(sum(int(r["compiles"]) for r in rows)),
        "workers_seen": len({r["worker"] for r in rows}),
        "run_wall_s": {"mean": sum(walls) / len(walls), "max": max(walls)} if walls else None,
        "run_cpu_s": {"mean": sum(cpus) / len(cpus), "max": max(cpus)} if cpus else None,
        "this_call": {"engine": outcome.engine, "workers": outcome.workers, "runs": outcome.done,
                      "resumed_from": outcome.skipped, "wall_s": outcome.wall_s, "startup_s": outcome.startup_s,
                      "runs_per_s": outcome.done / outcome.wall_s if outcome.wall_s > 0 else None},
    }


def eprint(*args: object) -> None:
    print(*args, file=sys.stderr)
