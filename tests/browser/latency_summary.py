#!/usr/bin/env python3
"""Summary of a measure_latency.sh directory: per run, the load average when it started, the
loop thread's CPU time per frame and the decision latency percentiles (summary.json); then the
medians over runs and the median of the per-pair ratios, and the frames the page showed.
   latency_summary.py DIR PAIRS"""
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
import glob
for f in sorted(glob.glob(f"{out}/attach_*.txt")):
    print(open(f).read().strip().splitlines()[-1])
