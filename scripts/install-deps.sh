#!/usr/bin/env bash
# Installs every Debian package pmcsim needs. Idempotent: when all are present it only
# runs dpkg-query (well under a second) and touches no network.
set -euo pipefail
PKGS=(
  build-essential cmake ninja-build ccache pkg-config git
  libeigen3-dev libfftw3-dev libinsighttoolkit5-dev libhdf5-dev
  libismrmrd-dev ismrmrd-tools libboost-dev libboost-system-dev
  libtomlplusplus-dev nlohmann-json3-dev libpng-dev zlib1g-dev
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  clang libclang-rt-14-dev clang-format clang-tidy
  python3-matplotlib python3-numpy python3-nibabel python3-skimage bart elastix
)
missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}"
  SUDO=""
  if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all ${#PKGS[@]} packages present"
fi
