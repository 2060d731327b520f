#!/usr/bin/env bash
# Installs the Debian 12 packages s2d needs. Idempotent: packages already
# present are skipped, and `apt-get update` runs only when something is missing.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config
  libopencv-dev libeigen3-dev libceres-dev libopengv-dev libpcl-dev
  libgtest-dev libgmock-dev libtorch-dev python3-torch
  python3-scipy python3-opencv   # scripts/train_gpu.py (Delaunay, image I/O) and its tests
  libhdf5-dev libyaml-cpp-dev libcli11-dev libdnnl-dev
  ocl-icd-opencl-dev   # dnnl-config.cmake does find_package(OpenCL REQUIRED); only a Recommends of libdnnl-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "[setup] all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "[setup] installing: ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "[setup] done"
