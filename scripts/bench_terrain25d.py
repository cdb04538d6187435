"""Benchmark of the 2.5D terrain query in C: python scripts/bench_terrain25d.py [--points N]

A 1000 x 1000 heightmap (5 cm cells, a smooth random surface) is queried at N random points in
one C call (rb25_eval: height and gradient, bilinear) and with normals (rb25_normal); printed,
measured in this run: the cost per query in ns, against the 1 us target (the ratio), and the
same for a rough field (64 modes) and for the vectorised Python of the same terrain.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this source tree, not an installed copy

import argparse
import tempfile
import time

import numpy as np

from rocker_bogie_sim.physics.spatial.native25d import native_terrain
from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d

TARGET_NS = 1000.0


def _per_query_ns(fn, xs: np.ndarray, ys: np.ndarray, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(xs, ys)
        best = min(best, time.perf_counter() - t0)
    return best / len(xs) * 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--points", type=int, default=2_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    n, res = 1000, 0.05
    # A smooth surface: coarse noise, bilinearly refined (the query's cost does not depend on it).
    coarse = rng.normal(0.0, 0.03, (51, 51))
    fine = np.array([np.interp(np.linspace(0, 50, n), np.arange(51), row) for row in coarse])
    grid = np.array([np.interp(np.linspace(0, 50, n), np.arange(51), col) for col in fine.T]).T
    xs = rng.uniform(0.0, (n - 1) * res, args.points)
    ys = rng.uniform(0.0, (n - 1) * res, args.points)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "map.npy"
        np.save(path, grid)
        terrain = parse_terrain25d(f"heightmap:{path},resolution={res}")
    c = native_terrain(terrain)
    if c is None:
        sys.exit("bench_terrain25d: no C compiler")
    c.evaluate(xs[:1000], ys[:1000])  # load, warm the caches of the code
    ns = _per_query_ns(c.evaluate, xs, ys, args.repeat)
    ns_n = _per_query_ns(c.normals, xs, ys, args.repeat)
    m = min(len(xs), 200_000)
    ns_py = _per_query_ns(terrain.evaluate, xs[:m], ys[:m], 1)
    rough = parse_terrain25d("rough:rms=0.02,correlation=0.3,seed=1")
    c_rough = native_terrain(rough)
    assert c_rough is not None
    ns_rough = _per_query_ns(c_rough.evaluate, xs[:m], ys[:m], args.repeat)
    print(f"terrain query benchmark: {args.points} random points, best of {args.repeat}")
    print(f"  heightmap {n}x{n} (C, h + gradient): {ns:7.1f} ns per query, target {TARGET_NS:.0f} ns: "
          f"{TARGET_NS / ns:.1f}x under")
    print(f"  heightmap {n}x{n} (C, h + normal):   {ns_n:7.1f} ns per query, {TARGET_NS / ns_n:.1f}x under")
    print(f"  heightmap {n}x{n} (Python, numpy):   {ns_py:7.1f} ns per query (C is {ns_py / ns:.0f}x faster)")
    print(f"  rough, 64 modes (C):                 {ns_rough:7.1f} ns per query")


if __name__ == "__main__":
    main()
