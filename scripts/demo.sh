#!/usr/bin/env bash
# Install dependencies, build svnav and run the main job on the built-in default.
# Outputs go to out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${JOBS:-$(nproc)}
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build --parallel "$jobs"
mkdir -p out/demo
# The demo grows with the project; for now it shows the tools that exist.
for app in svnav-calibrate svnav-drive svnav-reconstruct svnav-bench; do
  build/apps/*/"$app" --help > "out/demo/$app.help.txt"
done
echo "demo: wrote out/demo/*.help.txt"
