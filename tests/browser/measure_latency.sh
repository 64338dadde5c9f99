#!/usr/bin/env bash
# Decision latency of svnav-drive with and without the live view (a headless Chromium page
# attached), same world, seed and duration, runs alternated (the order swaps every repeat):
# docs/live_view.md "Loop latency with and without the live view". Prints, per run, the load
# average when it started, the loop thread's CPU time per frame (getrusage of the thread that ran
# the loop) and the decision latency percentiles of summary.json; then the medians over runs and
# the median of the per-pair ratios (each --serve run against the plain run next to it).
#   tests/browser/measure_latency.sh BUILD_DIR [REPEATS] [DURATION_S]
# Environment:
#   BROWSER         scheduling of the attached Chromium: idle (SCHED_IDLE, default), nice (nice
#                   10), normal, or none (--serve without a page)
#   SERVE_PRIORITY  svnav-drive --serve-priority: idle (default), nice or normal
#   PIN             CPU list for taskset -c around every svnav-drive run (e.g. 0,1); empty: none
#   BROWSER_PIN     CPU list for taskset -c around the browser (e.g. 1); empty: none
set -euo pipefail
build=${1:?build directory}
repeats=${2:-5}
duration=${3:-20}
browser=${BROWSER:-idle}
serve_priority=${SERVE_PRIORITY:-idle}
pin=${PIN:-}
here=$(cd "$(dirname "$0")" && pwd)
modules=${SVNAV_NODE_MODULES:-${SVNAV_NODE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/svnav/node}/node_modules}
out=$(mktemp -d)
drive=("$build/apps/drive/svnav-drive" --sim office --seed 1 --duration "$duration" --quiet)
if [[ -n "$pin" ]]; then drive=(taskset -c "$pin" "${drive[@]}"); fi
case "$browser" in
  idle) browser_cmd=(chrt -i 0 node) ;;
  nice) browser_cmd=(nice -n 10 node) ;;
  normal) browser_cmd=(node) ;;
  none) browser_cmd=() ;;
  *) echo "BROWSER must be idle, nice, normal or none" >&2; exit 2 ;;
esac
if [[ -n "${BROWSER_PIN:-}" && ${#browser_cmd[@]} -gt 0 ]]; then
  browser_cmd=(taskset -c "$BROWSER_PIN" "${browser_cmd[@]}")
fi
load() { cut -d' ' -f1 /proc/loadavg; }

plain_run() {
  load > "$out/plain_$1.load"
  "${drive[@]}" > "$out/plain_$1.json"
}
serve_run() {
  local attach="" err="$out/serve_$1.err"
  : > "$err"
  if [[ ${#browser_cmd[@]} -gt 0 ]]; then  # the browser first: its start is not measured
    "${browser_cmd[@]}" "$here/attach_page.cjs" "$err" $((duration * 10)) "$modules" \
      > "$out/attach_$1.txt" 2>&1 &
    attach=$!
    for _ in $(seq 1 600); do grep -q "attach_page: ready" "$out/attach_$1.txt" && break; sleep 0.1; done
  fi
  load > "$out/serve_$1.load"
  "${drive[@]}" --serve 127.0.0.1:0 --serve-priority "$serve_priority" \
    > "$out/serve_$1.json" 2>> "$err"
  if [[ -n "$attach" ]]; then
    kill -INT "$attach" 2>/dev/null || true
    wait "$attach" 2>/dev/null || true
  fi
}

for i in $(seq 1 "$repeats"); do
  if (( i % 2 )); then plain_run "$i"; serve_run "$i"; else serve_run "$i"; plain_run "$i"; fi
done
echo "browser: $browser (pin: ${BROWSER_PIN:-none}), --serve-priority $serve_priority, drive pin: ${pin:-none}, $repeats pairs of ${duration} s"
python3 "$here/latency_summary.py" "$out" "$repeats"
rm -rf "$out"
