#!/usr/bin/env bash
# Install svnav's build and test dependencies from Debian 12 packages (idempotent).
#
# Usage: scripts/install-deps.sh [--minimal]
#   --minimal   only what the core library and apps need (no firmware toolchain, simavr, aarch64
#               cross toolchain and qemu,
#               test-only Python packages, opencv-doc sample data or the browser test's
#               Chromium and playwright-core)
#
# Runs apt-get only for packages that are not installed yet, so a second run is a no-op.
# Needs root or sudo for the install step. Everything comes from Debian's archive, except the
# browser test's driver, playwright-core, from the npm registry (pinned version, no browser
# download: the test runs Debian's chromium) into $SVNAV_NODE_DIR (default
# ${XDG_CACHE_HOME:-~/.cache}/svnav/node), where tests/browser/CMakeLists.txt looks for it.
set -euo pipefail

core=(
  build-essential cmake pkg-config
  libopencv-dev        # OpenCV 4.6: calib3d, imgproc, videoio, imgcodecs
  libeigen3-dev        # Eigen 3.4
  libpcl-dev           # PCL 1.13 (brings FLANN)
  libflann-dev
  libcli11-dev         # CLI11 2.1 for the apps
  nlohmann-json3-dev   # JSON reports, manifests
  zlib1g-dev           # CRC-32 of run log records
  libpng-dev           # fast lossless images in run logs
  libhwy-dev           # Google Highway: portable SIMD with runtime dispatch for the matcher
  libcpp-httplib-dev   # cpp-httplib 0.11: the live view's HTTP server (svnav-drive --serve)
)
full=(
  catch2               # Catch2 2.13
  gcc-avr binutils-avr avr-libc arduino-core-avr   # firmware toolchain
  simavr libsimavr-dev libelf-dev                  # simulated ATmega328P for firmware tests
  opencv-doc           # real chessboard pairs and the Aloe stereo pair (examples/data)
  clang libclang-rt-14-dev                         # libFuzzer target for the frame decoder
  python3 python3-numpy
  python3-camera-calibration-parsers               # ROS camera_info reader (interop test)
  python3-open3d                                   # PLY/PCD interop test
  g++-aarch64-linux-gnu qemu-user                  # matcher kernels cross-built and run on aarch64
  libhwy-dev:arm64                                 # (Highway for arm64: needs the arm64 architecture)
  chromium nodejs                                  # live view browser test (headless Chromium)
)
playwright_version=1.66.1                          # npm: drives Debian's chromium in that test

pkgs=("${core[@]}")
full_suite=0
if [[ "${1:-}" != "--minimal" ]]; then pkgs+=("${full[@]}"); full_suite=1; fi

missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# The browser test's driver from npm into a fixed directory (a no-op when that version is there).
install_playwright() {
  [[ $full_suite -eq 1 ]] || return 0
  local dir=${SVNAV_NODE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/svnav/node}
  local have
  have=$(node -p "require('$dir/node_modules/playwright-core/package.json').version" 2>/dev/null || true)
  if [[ "$have" == "$playwright_version" ]]; then return 0; fi
  command -v npm >/dev/null || { echo "install-deps: npm not found (apt install npm)" >&2; exit 1; }
  mkdir -p "$dir"
  echo "install-deps: npm: playwright-core@$playwright_version into $dir"
  PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm install --prefix "$dir" --no-audit --no-fund \
    --loglevel=error "playwright-core@$playwright_version" >/dev/null
}

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#pkgs[@]} packages already installed"
  install_playwright
  exit 0
fi

SUDO=""
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO="sudo"
fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
# libhwy-dev:arm64 is a multiarch package: apt only knows it once arm64 is a foreign architecture.
if [[ $full_suite -eq 1 ]] && ! dpkg --print-foreign-architectures | grep -qx arm64; then
  $SUDO dpkg --add-architecture arm64
fi
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
install_playwright
echo "install-deps: done"
