#!/usr/bin/env bash
# The benchmarks (make bench): the offline integrator, the statics, whole runs and sweeps, then the plant node, the
# recorder and the CAN backends, each printing the rates it measured in this run. BENCH_S sets
# the node, recorder and CAN runs' length (default 60 s; docs/benchmarks.md used 600, 300, 30).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
S=${BENCH_S:-60}
echo "== offline integrator =="; .venv/bin/rocker-bogie bench --repeat 5
echo "== statics =="; "$PY" scripts/bench_statics.py
echo "== 2.5D terrain query =="; "$PY" scripts/bench_terrain25d.py
echo "== spatial plant =="; "$PY" scripts/bench_spatial.py; "$PY" scripts/bench_rhs3d.py
echo "== spatial whole runs' accuracy =="; "$PY" scripts/bench_accuracy3d.py --configs run
echo "== whole runs and sweeps =="; "$PY" scripts/bench_sweep.py
echo "== plant node, ${S} s =="; scripts/netns.sh "$PY" scripts/bench_plant.py --seconds "$S"
echo "== recorder, ${S} s =="; scripts/netns.sh "$PY" scripts/bench_recorder.py --duration-s "$S"
for p in vesc odrive; do
  echo "== CAN, $p, ${S} s =="; "$PY" scripts/bench_can.py --protocol "$p" --duration "$S"
done
