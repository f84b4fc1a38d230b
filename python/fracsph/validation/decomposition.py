"""`fracsph validate decomposition --ranks 1,2,3,4`: the same run on several rank counts.

The scene is the paper's: a wetting, cohesive drop sliding down a vertical plate (dx = 0.5 mm,
R = 2.5 mm, the calibrated water-on-PMMA strengths, gravity along -z, a plate much larger than the
drop so most walls are idle). Each rank count runs in its own ``mpirun -n K python -m
fracsph.validation.decomposition --worker ...`` through the public Python API (COMM_WORLD), and
rank 0 gathers the fluid by id. Against the one-rank run: the largest position deviation in dx and
the relative kinetic-energy deviation after `steps` steps; and the work imbalance (max/mean over
ranks of the pairs each rank's fluid is in) right after the last re-cut.

The drop starts from a jittered lattice: an exact lattice under cohesion sits on an unstable
symmetric state whose break-up amplifies round-off ~1e4-fold within 25 steps; it does so on one
rank between 1 and 2 OpenMP threads exactly as between 1 and 3 ranks, so it says nothing about the
decomposition (measured, issue 4's note). Pass: deviations <= 1e-10 (dx, relative) and imbalance
<= 1.05 at every rank count.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

from .. import Domain, Output, Physics, Simulation, _fracsph, calibrated, parallel
from ..references import G
from . import report

STEPS = 100
DX = 5e-4
RADIUS = 2.5e-3


def build(out_dir):
    """The sliding-drop scene, written as OUT/decomposition-case.json (+ .h5); returns its path."""
    physics = calibrated("water-pmma", dx=DX)
    physics["body_force"] = (0.0, 0.0, -G)
    sim = Simulation(
        physics=Physics(**physics),
        domain=Domain(lower=(-2e-3, -6e-3, -12e-3), upper=(8e-3, 6e-3, 12e-3), periodic=(False, False, False)),
        output=Output(quiet=True), comm=None)
    rng = np.random.default_rng(2016)
    n = int(np.ceil(RADIUS / DX))
    ijk = np.stack(np.meshgrid(*[np.arange(-n, n + 1)] * 3, indexing="ij"), axis=-1).reshape(-1, 3).astype(float)
    ijk = ijk[np.linalg.norm(ijk, axis=1) <= RADIUS / DX]
    centre = np.array([RADIUS + 0.5 * DX, 0.0, 4e-3])
    pts = centre + (ijk + rng.uniform(-0.05, 0.05, ijk.shape)) * DX
    sim.add_fluid_points(pts)
    sim.add_wall_plate(axis="x", at=0.0, facing=+1)
    os.makedirs(out_dir, exist_ok=True)
    return sim.write_case(os.path.join(out_dir, "decomposition-case.json"), steps=STEPS)


def _worker(case, npz, steps):
    """Runs under mpirun: the case on COMM_WORLD through the Python API; rank 0 writes npz + stats."""
    comm = parallel.world()
    case_json, particles = _fracsph.load_case(case)
    engine = _fracsph.Engine(case_json, **particles, comm=comm)
    parallel.barrier(comm)
    t0 = time.perf_counter()
    engine.run_steps(steps)
    wall = time.perf_counter() - t0
    phases = engine.phase_times()
    if comm is not None:
        from mpi4py import MPI

        phases = {k: comm.allreduce(v, op=MPI.MAX) for k, v in phases.items()}
        wall = comm.allreduce(wall, op=MPI.MAX)
    g = engine.gather_fluid(["id", "position", "velocity", "mass"])
    if parallel.rank(comm) == 0:
        stats = {"ranks": engine.ranks, "fluid": engine.fluid_count, "walls": engine.n_walls, "steps": steps,
                 "wall_s": wall, "imbalance": engine.imbalance_after_balance if engine.ranks > 1 else 1.0,
                 "imbalance_last_rebuild": engine.imbalance, "rebalances": engine.rebalances,
                 "list_rebuilds": engine.list_rebuilds, "phase_s_max_over_ranks": phases}
        np.savez(npz, stats=json.dumps(stats), **g)


def _run_on(ranks, case, npz, steps):
    cmd, env = parallel.launch(ranks, [sys.executable, "-m", "fracsph.validation.decomposition", "--worker",
                                       case, npz, str(steps)])
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if r.returncode != 0:
        raise RuntimeError(f"decomposition run on {ranks} rank(s) failed:\n{r.stderr[-3000:]}")
    with np.load(npz) as f:
        return {k: f[k] for k in f.files}


def decomposition(out_dir, quick=False, plot=True, ranks=None):
    counts = report.rank_counts("decomposition", ranks, quick)
    case = build(out_dir)
    results, runs = {}, []
    for k in counts:
        res = _run_on(k, case, os.path.join(out_dir, f"decomposition-{k}.npz"), STEPS)
        results[k] = res
        stats = json.loads(str(res["stats"]))
        ref = results[1]
        if not np.array_equal(ref["id"], res["id"]):
            raise RuntimeError(f"{k} ranks: the gathered fluid holds other ids than the one-rank run")
        dev = float(np.abs(res["position"] - ref["position"]).max() / DX)
        ke = lambda f: 0.5 * float(np.sum(f["mass"] * np.sum(f["velocity"] ** 2, axis=1)))
        ke_dev = abs(ke(res) - ke(ref)) / ke(ref)
        ph = stats["phase_s_max_over_ranks"]
        row = {"ranks": k, "dx": DX, "particles": stats["fluid"] + stats["walls"], "fluid": stats["fluid"],
               "steps": stats["steps"], "wall_s": stats["wall_s"], "max_position_deviation_dx": dev,
               "kinetic_energy_deviation_rel": ke_dev, "imbalance": stats["imbalance"],
               "imbalance_last_rebuild": stats["imbalance_last_rebuild"], "rebalances": stats["rebalances"],
               "communication_s": ph.get("communication", 0.0), "phase_s_max_over_ranks": ph,
               "error_rel": dev}
        runs.append(row)
        report.progress("decomposition", f"{k} rank(s)", row, lambda r: (
            f"deviation {r['max_position_deviation_dx']:.2e} dx, kinetic energy {r['kinetic_energy_deviation_rel']:.2e}, "
            f"imbalance {r['imbalance']:.3f} after {r['rebalances']} re-cut(s), {r['wall_s']:.2f} s "
            f"({r['communication_s']:.2f} s communication)"))
    ok = all(r["max_position_deviation_dx"] <= 1e-10 and r["kinetic_energy_deviation_rel"] <= 1e-10
             and r["imbalance"] <= 1.05 for r in runs)
    rep = {"case": "decomposition", "scene": "cohesive drop (R = 2.5 mm) sliding down a vertical plate, dx = 0.5 mm",
           "steps": STEPS, "reference": "the one-rank run", "tolerances": {"position_dx": 1e-10, "kinetic_energy_rel": 1e-10,
                                                                           "imbalance": 1.05},
           "runs": runs, "pass": ok}

    def figure(path):
        fig, ax = report.panels(2, (9, 3.6))
        r = [x["ranks"] for x in runs]
        ax[0].semilogy(r[1:], [max(x["max_position_deviation_dx"], 1e-18) for x in runs[1:]], "o-", label="position [dx]")
        ax[0].semilogy(r[1:], [max(x["kinetic_energy_deviation_rel"], 1e-18) for x in runs[1:]], "s-",
                       label="kinetic energy [rel]")
        ax[0].axhline(1e-10, color="k", ls="--", lw=0.8, label="bar 1e-10")
        report.label(ax[0], "ranks", f"deviation from 1 rank after {STEPS} steps")
        ax[1].bar(r, [x["imbalance"] for x in runs], color="tab:blue", label="imbalance after balancing")
        ax[1].axhline(1.05, color="k", ls="--", lw=0.8, label="bar 1.05")
        ax[1].set_ylim(0.9, 1.2)
        report.label(ax[1], "ranks", "max / mean work")
        report.save_figure(fig, path)

    for k in counts:
        os.remove(os.path.join(out_dir, f"decomposition-{k}.npz"))
    return report.conclude(out_dir, rep, figure, plot, columns=["ranks", "max_position_deviation_dx",
                                                                "kinetic_energy_deviation_rel", "imbalance", "wall_s",
                                                                "communication_s"])


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--worker":
        _worker(sys.argv[2], sys.argv[3], int(sys.argv[4]))
    else:
        sys.exit("usage: python -m fracsph.validation.decomposition --worker CASE NPZ STEPS")
