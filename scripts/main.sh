#!/usr/bin/env bash
# The main job: installs fracsph (scripts/setup.sh), then runs the Poiseuille validation at three
# resolutions and writes validation-out/poiseuille.json and validation-out/poiseuille.png.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
fracsph validate poiseuille --out "${1:-validation-out}"
