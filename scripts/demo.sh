#!/usr/bin/env bash
# The main job on the built-in default: install dependencies, build, let the simulated rover
# explore the default world (office) by itself (frontier exploration, until no reachable
# frontier is left or ten simulated minutes) with a run log and the annotated decision view,
# then rebuild the 3D cloud and the 2D map of the whole room offline from that log and score
# them against the simulator's ground truth.
#
#   scripts/demo.sh            outputs in out/demo/ (replaced on every run)
#   JOBS=1 scripts/demo.sh     build with one job
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${JOBS:-$(nproc)}
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build --parallel "$jobs"

out=out/demo
rm -rf "$out"
mkdir -p "$out"

echo "demo: svnav-drive --sim --explore (office world, at most 600 simulated seconds)"
build/apps/drive/svnav-drive --sim --explore --duration 600 --log "$out/run" \
  --annotate "$out/annotated" --annotate-every 10 --summary "$out/summary.json" --quiet \
  > /dev/null

echo "demo: svnav-reconstruct $out/run -o $out/map"
build/apps/reconstruct/svnav-reconstruct "$out/run" -o "$out/map"

echo "demo: svnav-bench map (scores against the simulator's ground truth)"
build/apps/bench/svnav-bench map "$out/run" "$out/map" --comparison-png "$out/score.png" > "$out/score.json"

cat <<EOF
demo: done. Open:
  $out/summary.json          frames, decisions, distance, collisions, falls, latency, coverage
  $out/annotated/*.png       the decision view (disparity, blobs, boxes, centres, decision)
  $out/map/cloud.png         top and perspective views of the 3D cloud (cloud.ply, cloud.pcd)
  $out/map/map.png           2D map: sonar occupancy, stereo obstacles, trajectory (map.pgm/yaml)
  $out/run/map.png           the online planning map the exploration built, with its last goal
  $out/map/report.json       points per filter, ms per frame
  $out/score.json            3D surface error and 2D IoU against the true world (score.png)
EOF
