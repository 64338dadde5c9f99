#!/bin/sh
# Closed-loop check of every shipped world (data/worlds, the generated gen_* ones included): one
# simulated four-minute drive each under the `real` profile (svnav-bench closed-loop --shipped,
# the same drive as svnav-drive --sim), which must end with 0 collisions, 0 falls, at least
# MIN_DISTANCE_M per 240 s and no stall (0.5 m of progress) longer than 60 s.
#
#   scripts/check-worlds.sh [BUILD_DIR] [DURATION_S] [MIN_DISTANCE_M]
#
# Defaults: build, 240, 15. Prints the table (one row per world) and the JSON totals; exit code 1
# when any world misses a target. Extra svnav-bench closed-loop options (e.g. --jobs 2,
# --seeds 3, --realism ideal) can be given in SVNAV_BENCH_ARGS.
set -eu

build=${1:-build}
duration=${2:-240}
min_distance=${3:-15}
exe="$build/apps/bench/svnav-bench"
if [ ! -x "$exe" ]; then
  echo "check-worlds: $exe not found; build it: cmake --build $build --target svnav-bench" >&2
  exit 2
fi
# shellcheck disable=SC2086
exec "$exe" closed-loop --worlds 0 --shipped --seeds 1 --sim-seed-base 1 --duration "$duration" \
  --min-distance "$min_distance" --realism real --check ${SVNAV_BENCH_ARGS:-}
