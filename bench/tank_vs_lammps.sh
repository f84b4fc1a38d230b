#!/usr/bin/env bash
# fracsph's tank benchmark and LAMMPS's SPH package on the same scene, one after the other on
# this machine (compare them as a ratio from one invocation). Writes OUT/fracsph_tank.json,
# OUT/lammps_tank.json and prints the per-core speed ratio.
#   usage: bench/tank_vs_lammps.sh [OUT=bench-out] [STEPS=100] [HF=3.42]
# HF is the kernel's support h / dx on both sides (3.42: the LAMMPS input's; 2.4: fracsph's
# calibrated water).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-bench-out}; steps=${2:-100}; hf=${3:-3.42}
mkdir -p "$out"
fracsph bench tank --threads 1,2 --steps "$steps" --h-over-dx "$hf" --json "$out/fracsph_tank.json"
HF=$hf NS=$steps bash "$here/bench/run_lammps.sh" | tee "$out/lammps_tank.json"
python3 - "$out/fracsph_tank.json" "$out/lammps_tank.json" <<'PY'
import json, sys
f = json.load(open(sys.argv[1])); l = json.loads(open(sys.argv[2]).read().strip().splitlines()[-1])
one = [r for r in f["runs"] if r["threads"] == 1][0]
print(f"fracsph 1 thread: {one['particle_steps_per_s']:.3e} particle-steps/s, peak RSS {one['peak_rss_mb']:.0f} MB")
print(f"LAMMPS  1 rank  : {l['particle_steps_per_s']:.3e} particle-steps/s, peak RSS {l['peak_rss_mb']:.0f} MB")
print(f"per-core speed ratio fracsph / LAMMPS = {one['particle_steps_per_s'] / l['particle_steps_per_s']:.2f}")
PY
