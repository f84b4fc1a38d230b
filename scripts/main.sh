#!/usr/bin/env bash
# The main job: the paper's sessile-drop experiment (Fig. 2). Installs fracsph
# (scripts/setup.sh), then runs drops of 0.005 to 2 mL on a horizontal wall at dx = 0.5 mm and
# 0.25 mm with the shipped water-on-PMMA calibration, and writes validation-out/sessile.json and
# validation-out/sessile.png (apex height against volume, the Young-Laplace reference and the
# puddle limit). Progress lines name each drop as it finishes; the largest drops at 0.25 mm take
# most of the time (2 mL: about 2.3 h of one AVX2 core). Run again, it continues: finished drops from
# DIR/sessile.partial.json, the drop in progress from its last checkpoint (DIR/drops/).
# `bash scripts/main.sh DIR --quick` runs one small drop.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
out="${1:-validation-out}"
shift || true
fracsph validate sessile --out "$out" "$@"
