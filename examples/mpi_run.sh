#!/usr/bin/env bash
# The same case on one and on two ranks with the C++ executable: the channel of channel.py,
# written as a case file, then run by fracsph-run under mpirun.
#
#   bash examples/mpi_run.sh [OUT]        (inside the .venv: `. .venv/bin/activate`)
set -euo pipefail
out=${1:-mpi-out}
mkdir -p "$out"
python - "$out" <<'PY'
import sys
import fracsph

out = sys.argv[1]
L, n = 1e-3, 10
dx = L / n
sim = fracsph.Simulation(
    physics=fracsph.Physics(dx=dx, rho0=1000.0, c0=0.02, mu=1e-3, body_force=(1e-4, 0, 0)),
    domain=fracsph.Domain(lower=(0, -4 * dx, 0), upper=(8 * dx, L + 4 * dx, 8 * dx), periodic=(True, False, True)))
sim.add_fluid_block(lower=(0, 0, 0), upper=(8 * dx, L, 8 * dx))
sim.add_wall_plate(axis="y", at=0.0, facing=+1)
sim.add_wall_plate(axis="y", at=L, facing=-1)
sim.write_case(f"{out}/channel.json", steps=200)
PY
# Open MPI refuses root unless told; harmless otherwise.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
fracsph-run "$out/channel.json" -o "$out/one" -q
mpirun -n 2 --oversubscribe --bind-to none fracsph-run "$out/channel.json" -o "$out/two" -q
python - "$out" <<'PY'
import glob, sys
import h5py
import numpy as np

out = sys.argv[1]
def last(d):
    with h5py.File(sorted(glob.glob(f"{out}/{d}/frames/frame_*.h5"))[-1], "r") as f:
        order = np.argsort(f["particles/id"][:])
        return f["particles/position"][:][order], int(f.attrs["step"])
(p1, s1), (p2, s2) = last("one"), last("two")
print(f"step {s1} on one rank, {s2} on two: largest position difference {np.abs(p1 - p2).max():.3e} m")
PY
