#!/usr/bin/env bash
# Installs every Debian 12 package pmon builds, tests or runs with. Idempotent: packages already
# present are skipped, and apt-get is only called when something is missing.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libfftw3-dev nettle-dev zlib1g-dev
  libboost-dev libboost-filesystem-dev
  libprotobuf-dev protobuf-compiler
  libgrpc++-dev protobuf-compiler-grpc libabsl-dev libssl-dev openssl
  libgtest-dev libgmock-dev libbenchmark-dev
  libmujoco-dev
  clang libclang-rt-14-dev
  libcli11-dev libspdlog-dev nlohmann-json3-dev libyaml-cpp-dev
  prometheus-cpp-dev libcivetweb-dev chromium-headless-shell libelf-dev libseccomp-dev
  python3-grpcio python3-grpc-tools python3-protobuf python3-numpy python3-sklearn
  python3-setuptools python3-wheel python3-venv python3-pip
)
# The Node.js client (clients/node) needs node and npm; a node installed another way (e.g. from
# NodeSource, which bundles npm) is kept.
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
