#!/usr/bin/env bash
# Installs exactly the Debian packages the toolkit needs; a no-op (one dpkg query) when all are present.
set -euo pipefail
pkgs=(cmake g++ make pkg-config
      libeigen3-dev liburdfdom-dev libassimp-dev libfcl-dev libcgal-dev libopencv-dev libsimbody-dev libmujoco-dev
      libgtest-dev libgmock-dev libcli11-dev nlohmann-json3-dev libyaml-cpp-dev zlib1g-dev
      libopenmpi-dev openmpi-bin  # mpirun: data-parallel training (docs/scaling.md)
      chromium)  # the report's 3D page is tested in headless Chromium
# `make fuzz` only (deps.sh --fuzz): clang with libFuzzer and the sanitizer runtimes, LLVM's OpenMP.
[ "${1:-}" = --fuzz ] && pkgs+=(clang libclang-rt-14-dev libomp-14-dev)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then echo "deps: all ${#pkgs[@]} packages present"; exit 0; fi
echo "deps: installing ${missing[*]}"
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
