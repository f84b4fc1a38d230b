#!/usr/bin/env bash
# Installs what fracsph needs on Debian 12 (system packages via apt-get when missing, Python
# packages into .venv via pip) and builds and installs fracsph itself into .venv.
set -euo pipefail
cd "$(dirname "$0")/.."
packages=(g++ cmake ninja-build pkg-config libeigen3-dev catch2 libhdf5-dev nlohmann-json3-dev libopenmpi-dev openmpi-bin
          libcli11-dev python3-venv python3-dev)
missing=()
for p in "${packages[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""; [ "$(id -u)" -ne 0 ] && sudo="sudo"
  echo "fracsph setup: installing ${missing[*]}" >&2
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
[ -x .venv/bin/python ] || python3 -m venv .venv
. .venv/bin/activate
pip install -q --disable-pip-version-check ".[test]"
