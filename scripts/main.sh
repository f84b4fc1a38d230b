#!/usr/bin/env bash
# The main job: the laboratory's fracture intersection (Kordilla, Noffz & Tartakovsky 2016,
# Figs. 1, 6-8). Installs fracsph (scripts/setup.sh), then runs water from a 1.5 mm tube at
# 2 mL/min down the face of a 5 cm PMMA block, across a 2.5 mm horizontal fracture and down the
# block below onto the digital scale, for 10 s of flow at dx = 0.5 mm with the shipped
# water-on-PMMA calibration (fracsph experiment fracture-intersection). It writes
# experiment-out/fracture-intersection.json (injected, on the scale, in the fracture, first
# arrival, bypass ratio, flow mode and trails, outflow against time), the scale against time and
# two front views (PNG), and the frames (experiment-out/run-*/frames, HDF5 + XDMF for ParaView).
# Measured: 213 s of wall time on a 2-core AMD EPYC VM (2 threads). Progress lines with an ETA
# every 10 s. `bash scripts/main.sh DIR --quick` runs a 1 cm block for 0.3 s; other options are
# fracsph experiment's (--flow-rate, --dx, --height, --t-end, --seed). The paper's sessile-drop
# experiment (Fig. 2) stays available: fracsph validate sessile --out DIR --workers 2 (hours).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
out="${1:-experiment-out}"
shift || true
fracsph experiment fracture-intersection --out "$out" "$@"
