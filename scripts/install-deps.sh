#!/usr/bin/env bash
# Install svnav's build and test dependencies from Debian 12 packages (idempotent).
#
# Usage: scripts/install-deps.sh [--minimal]
#   --minimal   only what the core library and apps need (no firmware toolchain, simavr, aarch64
#               cross toolchain and qemu,
#               test-only Python packages or opencv-doc sample data)
#
# Runs apt-get only for packages that are not installed yet, so a second run is a no-op.
# Needs root or sudo for the install step. Nothing is downloaded from outside Debian's archive.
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
)

pkgs=("${core[@]}")
full_suite=0
if [[ "${1:-}" != "--minimal" ]]; then pkgs+=("${full[@]}"); full_suite=1; fi

missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#pkgs[@]} packages already installed"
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
echo "install-deps: done"
