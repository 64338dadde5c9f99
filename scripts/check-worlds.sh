#!/bin/sh
# Closed-loop check of every shipped world: svnav-drive --sim WORLD --duration 240 (the paper's
# four-minute run) must end with 0 collisions, 0 falls and at least 15 m travelled.
#
#   scripts/check-worlds.sh [BUILD_DIR] [DURATION_S] [MIN_DISTANCE_M]
#
# Defaults: build, 240, 15. Prints one line per world and a table; exit code 1 when any world
# misses a target. Extra svnav-drive options can be given in SVNAV_DRIVE_ARGS.
set -eu

build=${1:-build}
duration=${2:-240}
min_distance=${3:-15}
exe="$build/apps/drive/svnav-drive"
if [ ! -x "$exe" ]; then
  echo "check-worlds: $exe not found; build it: cmake --build $build --target svnav-drive" >&2
  exit 2
fi
worlds=$(ls "$(dirname "$0")/../data/worlds" | sed -n 's/\.yaml$//p')
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
failed=0
printf '%-12s %10s %10s %6s %8s %7s %8s %9s %7s\n' world distance_m collisions falls frames estops p50_ms wall_s result
for w in $worlds; do
  # shellcheck disable=SC2086
  if ! "$exe" --sim "$w" --duration "$duration" --quiet --summary "$out/$w.json" \
      ${SVNAV_DRIVE_ARGS:-} > /dev/null 2> "$out/$w.err"; then
    echo "check-worlds: svnav-drive failed in $w:" >&2
    cat "$out/$w.err" >&2
    failed=1
    continue
  fi
  /usr/bin/python3 - "$out/$w.json" "$w" "$min_distance" <<'PY' || failed=1
import json, sys
s = json.load(open(sys.argv[1]))
ok = s["collisions"] == 0 and s["falls"] == 0 and s["distance_travelled_m"] >= float(sys.argv[3])
print("%-12s %10.2f %10d %6d %8d %7d %8.2f %9.1f %7s" % (
    sys.argv[2], s["distance_travelled_m"], s["collisions"], s["falls"], s["frames"],
    s["estops"], s["latency_ms"]["p50"], s["wall_s"], "ok" if ok else "FAIL"))
sys.exit(0 if ok else 1)
PY
done
exit $failed
