#!/usr/bin/env bash
# The main job: the live plant demo (plant + controller + a scripted drive at 0.16 m/s over a
# slope and a step, DURATION seconds, default 30), recorded by the recorder to runs/<date-time>/bag
# and analysed into runs/<date-time>/analysis (RECORD=0: no recording), a 20 s drive of the spatial rover
# with corner steering over a rock on rough ground (scripts/demo3d.py), recorded to runs/<date-time>-3d/bag with
# its track plot and GIF made from that bag into out/demo3d, then the statics report on
# flat ground and the thesis' four runs with the bond-graph plant (results and plots in out/; the
# offline runs also as bags in out/<scenario>/bag, analysed like the live one). BACKEND=vesc or
# BACKEND=odrive runs the live demo over CAN: the plant node drives the CAN emulator's controllers.
set -euo pipefail
cd "$(dirname "$0")/.."
cli=.venv/bin/rocker-bogie
DURATION=${DURATION:-30}
echo "== live demo: plant + controller, ${DURATION} s (plots in out/demo; bag and its analysis in runs/<date-time>/) =="
if [ "$(id -u)" = 0 ] && unshare --net true 2>/dev/null; then
  scripts/netns.sh .venv/bin/python scripts/demo.py --duration "$DURATION" --out out/demo --backend "${BACKEND:-sim}" \
    $([ "${RECORD:-1}" = 0 ] && echo --no-record || echo --record "runs/$(date +%Y%m%d-%H%M%S)")
else
  echo "(skipped: DDS must run in a loopback-only network namespace, which needs root and unshare --net)"
fi
echo
echo "== spatial live demo: corner steering over a rock on rough ground, 20 s, recorded (plots from the bag: out/demo3d/) =="
if [ "$(id -u)" = 0 ] && unshare --net true 2>/dev/null; then
  scripts/netns.sh .venv/bin/python scripts/demo3d.py --out out/demo3d \
    $([ "${RECORD:-1}" = 0 ] && echo --no-record || echo --record "runs/$(date +%Y%m%d-%H%M%S)-3d")
else
  echo "(skipped: DDS must run in a loopback-only network namespace, which needs root and unshare --net)"
fi
echo
echo "== statics: flat ground, rear wheel at x = 0 =="
"$cli" statics --terrain flat --x-rear 0
echo
echo "== the thesis' four runs (bond-graph plant): out/<scenario>/ =="
for s in flat slope30 step ditch; do
  "$cli" simulate "$s" --out "out/$s" --bag
done
