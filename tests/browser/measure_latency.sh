#!/usr/bin/env bash
# Decision latency of svnav-drive with and without the live view (a headless Chromium page
# attached, niced by 10 like the encoder thread), same world, seed and duration, runs
# alternated: docs/live_view.md. Prints the loop thread's CPU time per frame (getrusage of the
# thread that ran the loop) and the decision latency percentiles of summary.json.
#   tests/browser/measure_latency.sh BUILD_DIR [REPEATS] [DURATION_S]
set -euo pipefail
build=${1:?build directory}
repeats=${2:-3}
duration=${3:-30}
here=$(cd "$(dirname "$0")" && pwd)
modules=${SVNAV_NODE_MODULES:-${SVNAV_NODE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/svnav/node}/node_modules}
out=$(mktemp -d)
drive=("$build/apps/drive/svnav-drive" --sim office --seed 1 --duration "$duration" --quiet)
for i in $(seq 1 "$repeats"); do
  "${drive[@]}" > "$out/plain_$i.json"
  "${drive[@]}" --serve 127.0.0.1:0 > "$out/serve_$i.json" 2> "$out/serve_$i.err" &
  pid=$!
  for _ in $(seq 1 100); do grep -q "live view at" "$out/serve_$i.err" && break; sleep 0.1; done
  url=$(grep -o 'http://127.0.0.1:[0-9]*/' "$out/serve_$i.err" | head -1)
  nice -n 10 node "$here/attach_page.cjs" "$url" $((duration * 10)) "$modules" > "$out/attach_$i.txt" 2>&1 &
  attach=$!
  wait "$pid"
  kill -INT "$attach" 2>/dev/null || true
  wait "$attach" 2>/dev/null || true
done
python3 - "$out" "$repeats" <<'PY'
import json, sys
out, n = sys.argv[1], int(sys.argv[2])
rows = {"plain": [], "serve": []}
for i in range(1, n + 1):
    for k in rows:
        rows[k].append(json.load(open(f"{out}/{k}_{i}.json")))
print("run      frames  wall_s  loop CPU ms/frame  latency p50   p90    p99 ms   (hand-over p50/p99 ms, frames encoded)")
for i in range(n):
    for k in ("plain", "serve"):
        s = rows[k][i]; l = s["latency_ms"]; lv = s.get("live_view")
        extra = (f"  ({lv['publish_ms']['p50']:.3f}/{lv['publish_ms']['p99']:.3f} wall, "
                 f"{lv['publish_cpu_ms']['p50']:.3f}/{lv['publish_cpu_ms']['p99']:.3f} CPU, "
                 f"{lv['frames_encoded']})") if lv else ""
        cpu = 1000 * s["loop_thread_cpu_s"] / s["frames"]
        print(f"{k}_{i+1}  {s['frames']:6d}  {s['wall_s']:6.1f}  {cpu:17.2f}  {l['p50']:11.2f} {l['p90']:5.2f} {l['p99']:6.2f}{extra}")
def med(v): v = sorted(v); return v[len(v) // 2]
ca = med([1000 * r["loop_thread_cpu_s"] / r["frames"] for r in rows["plain"]])
cb = med([1000 * r["loop_thread_cpu_s"] / r["frames"] for r in rows["serve"]])
print(f"median loop-thread CPU per frame: plain {ca:.2f} ms, serve {cb:.2f} ms, ratio {cb / ca:.3f}")
for q in ("p50", "p90", "p99"):
    a = sorted(r["latency_ms"][q] for r in rows["plain"]); b = sorted(r["latency_ms"][q] for r in rows["serve"])
    ma, mb = a[len(a) // 2], b[len(b) // 2]
    print(f"median over runs of {q}: plain {ma:.2f} ms, serve {mb:.2f} ms, ratio {mb / ma:.3f}")
PY
cat "$out"/attach_*.txt
rm -rf "$out"
