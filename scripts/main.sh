#!/usr/bin/env bash
# The main job: the paper's sessile-drop experiment (Fig. 2). Installs fracsph
# (scripts/setup.sh), then runs drops of 0.005 to 2 mL on a horizontal wall at dx = 0.5 mm and
# 0.25 mm with the shipped water-on-PMMA calibration, and writes validation-out/sessile.json and
# validation-out/sessile.png (apex height against volume, the Young-Laplace reference and the
# puddle limit). Each drop runs as a quarter with two mirror planes (a quarter of the cost). The
# drops run in two processes, the costliest first (the 2 mL drop at 0.25 mm, about half of the
# work, in one; the rest in the other): about 3 h on two cores of a 2.0 GHz Skylake-SP VM, well
# under an hour on AMD EPYC Zen 3 cores (estimated; README). Progress lines name each drop as it finishes, and a drop in
# progress prints its own ETA every 5 minutes. Run again, it continues: finished drops from
# DIR/sessile.partial.json, the drops in progress from their last checkpoints (DIR/drops/).
# `bash scripts/main.sh DIR --quick` runs one small drop; `--workers 1` runs them one by one.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
out="${1:-validation-out}"
shift || true
# Two processes even on one core: the total is the same, and the big drop starts at once.
fracsph validate sessile --out "$out" --workers 2 "$@"
