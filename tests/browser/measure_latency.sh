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
echo "browser: $browser, --serve-priority $serve_priority, pin: ${pin:-none}, $repeats pairs of ${duration} s"
python3 - "$out" "$repeats" <<'PY'
import json, sys
out, n = sys.argv[1], int(sys.argv[2])
rows = {"plain": [], "serve": []}
for i in range(1, n + 1):
    for k in rows:
        s = json.load(open(f"{out}/{k}_{i}.json"))
        s["load"] = float(open(f"{out}/{k}_{i}.load").read())
        rows[k].append(s)
def cpu(s): return 1000 * s["loop_thread_cpu_s"] / s["frames"]
print("run      load  frames  wall_s  loop CPU ms/frame  latency p50   p90    p99 ms"
      "   (hand-over wall p50/p99, CPU p50/p99 ms; frames rendered)")
for i in range(n):
    for k in ("plain", "serve"):
        s = rows[k][i]; l = s["latency_ms"]; lv = s.get("live_view")
        extra = (f"  ({lv['publish_ms']['p50']:.3f}/{lv['publish_ms']['p99']:.3f}, "
                 f"{lv['publish_cpu_ms']['p50']:.3f}/{lv['publish_cpu_ms']['p99']:.3f}; "
                 f"{lv['frames_rendered']})") if lv else ""
        print(f"{k}_{i+1:<3d} {s['load']:5.1f}  {s['frames']:6d}  {s['wall_s']:6.1f}  {cpu(s):17.2f}"
              f"  {l['p50']:11.2f} {l['p90']:5.2f} {l['p99']:6.2f}{extra}")
def med(v): v = sorted(v); m = len(v) // 2; return v[m] if len(v) % 2 else 0.5 * (v[m - 1] + v[m])
print(f"load average during the runs: {min(r['load'] for k in rows for r in rows[k]):.1f}"
      f"..{max(r['load'] for k in rows for r in rows[k]):.1f}")
metrics = [("loop CPU/frame", cpu)] + [(q, lambda s, q=q: s["latency_ms"][q]) for q in ("p50", "p90", "p99")]
print("metric          plain median  serve median  ratio of medians  median of pair ratios")
for name, f in metrics:
    a = [f(r) for r in rows["plain"]]; b = [f(r) for r in rows["serve"]]
    pairs = [y / x for x, y in zip(a, b)]
    print(f"{name:15s} {med(a):12.2f}  {med(b):12.2f}  {med(b) / med(a):16.3f}  {med(pairs):21.3f}")
PY
cat "$out"/attach_*.txt 2>/dev/null || true
rm -rf "$out"
