"""`fracsph validate reproducibility --ranks 1,2,3,4`: bitwise the same run on any rank and thread count.

The scene is the laboratory's in small (fracsph.scenes.fracture_intersection: dx = 0.5 mm, a
6 mm block face over a 2.5 mm fracture, 8 mm wide and periodic across, the calibrated
water-on-PMMA cohesion and adhesion, gravity along -z), with a tube inlet delivering 2 mL/min and
outflow faces (the fracture's back, the floor, the far side), a drop of R = 2 mm on the face
below the tube from the start, so that the fluid is spread over every rank from the first step,
and a blob of R = 1 mm in the fracture thrown at its back (0.4 m/s), so that the outflow acts.
Every pass runs: density, pressure and viscosity, pair force (fluid-fluid and fluid-wall), walls,
bounce-back, the inlet and the outflow.

Each (ranks, threads) pair runs the case with ``neighbors.reproducible = true`` through the C++
front end (``fracsph-run`` under mpirun), writing a frame every FRAME_EVERY steps; every frame is
compared with the one-rank, one-thread run's by particle id: the largest position deviation in
dx, and whether positions and velocities are bitwise equal. The same case in the default mode
(half lists, summed in list order) on the same rank counts shows what "the same result" means
there: how fast runs on different rank counts part (the deviation's growth per 1000 steps). The
two modes' wall times on one rank and one thread give the mode's cost.

Pass: every reproducible run is bitwise equal to the reference at every frame (same ids, same
positions, same velocities), and every run's mass balance closes to one particle mass.
"""
from __future__ import annotations

import glob
import json
import os
import shutil
import subprocess
import time

import h5py
import numpy as np

from .. import Neighbors, Output, parallel, scenes
from . import report

DX = 5e-4
DROP_RADIUS = 2e-3
BLOB_RADIUS, BLOB_SPEED = 1e-3, 0.4  # [m], [m/s] along +x, into the fracture's outflow face
STEPS, QUICK_STEPS = 10_000, 1_500
#: A frame every this many steps: the default mode's runs part within a few hundred steps, and
#: the growth of their difference is measured over the frames before they have.
FRAME_EVERY = 100


def build(out_dir, steps, reproducible):
    """The case (JSON + HDF5) in out_dir; returns its path."""
    sim, info = scenes.fracture_intersection(dx=DX, flow_rate_ml_min=2.0, upper_height=6e-3, lower_height=2e-3,
                                             width=8e-3, fracture_depth=4e-3,
                                             output=Output(quiet=True, every_steps=FRAME_EVERY))
    sim.neighbors = Neighbors(reproducible=reproducible)
    # A jittered lattice drop on the face (an exact lattice under cohesion sits on an unstable
    # symmetric state, validation/decomposition.py), centred under the tube.
    rng = np.random.default_rng(25)
    n = int(np.ceil(DROP_RADIUS / DX))
    ijk = np.stack(np.meshgrid(*[np.arange(-n, n + 1)] * 3, indexing="ij"), axis=-1).reshape(-1, 3).astype(float)
    ijk = ijk[np.linalg.norm(ijk, axis=1) <= DROP_RADIUS / DX]
    centre = np.array([-(DROP_RADIUS + 0.5 * DX), info.inlet_center[1], 7.5e-3])
    sim.add_fluid_points(centre + (ijk + rng.uniform(-0.05, 0.05, ijk.shape)) * DX)
    # And a blob in the fracture thrown at its back, so that the outflow face acts from the start.
    blob = ijk[np.linalg.norm(ijk, axis=1) <= BLOB_RADIUS / DX]
    centre = np.array([0.5 * info.fracture_depth, info.inlet_center[1],
                       0.5 * (info.fracture_floor_z + info.fracture_roof_z)])
    sim.add_fluid_points(centre + (blob + rng.uniform(-0.05, 0.05, blob.shape)) * DX, velocity=(BLOB_SPEED, 0.0, 0.0))
    os.makedirs(out_dir, exist_ok=True)
    mode = "reproducible" if reproducible else "default"
    return sim.write_case(os.path.join(out_dir, f"reproducibility-{mode}.json"), steps=steps)


def fluid_frames(out):
    """The fluid of every frame in out/frames, sorted by id: [(step, id, position, velocity, attrs)]."""
    frames = []
    for path in sorted(glob.glob(os.path.join(out, "frames", "frame_*.h5"))):
        with h5py.File(path, "r") as h:
            p = h["particles"]
            fluid = p["kind"][...] == 0
            ids = p["id"][...][fluid]
            order = np.argsort(ids)
            frames.append((int(h.attrs["step"]), ids[order], p["position"][...][fluid][order],
                           p["velocity"][...][fluid][order], dict(h.attrs)))
    return frames


def run_case(case, out, ranks, threads):
    """Runs `case` with fracsph-run on `ranks` ranks of `threads` threads; returns (frames, wall_s)."""
    cmd, env = parallel.launch(ranks, [parallel.run_executable(), case, "-o", out, "-q"], threads=threads)
    # Oversubscribed runs (ranks x threads > cores) must not spin-wait on each other's cores.
    env.setdefault("OMP_WAIT_POLICY", "passive")
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"reproducibility run on {ranks} rank(s) x {threads} thread(s) failed "
                           f"(exit {r.returncode}):\n{r.stderr[-3000:]}")
    return fluid_frames(out), wall


def bitwise_equal(a, b):
    """The same bits (0.0 and -0.0 differ, NaNs of one pattern agree), not the same values."""
    a, b = np.ascontiguousarray(a, np.float64), np.ascontiguousarray(b, np.float64)
    return a.shape == b.shape and bool(np.array_equal(a.view(np.uint64), b.view(np.uint64)))


def compare(frames, reference):
    """Per frame: (step, largest position deviation [dx] over the particles both runs hold,
    bitwise: the same ids, positions and velocities). Runs that part may let different particles
    through the outflow faces by a frame; then the ids differ and only the shared ones count."""
    rows = []
    for (step, ids, pos, vel, _), (ref_step, ref_ids, ref_pos, ref_vel, _) in zip(frames, reference):
        if step != ref_step:
            raise RuntimeError(f"frame of step {step} against the reference's of step {ref_step}")
        _, mine, theirs = np.intersect1d(ids, ref_ids, assume_unique=True, return_indices=True)
        dev = float(np.abs(pos[mine] - ref_pos[theirs]).max() / DX) if len(mine) else 0.0
        same = np.array_equal(ids, ref_ids) and bitwise_equal(pos, ref_pos) and bitwise_equal(vel, ref_vel)
        rows.append((step, dev, same))
    if len(frames) != len(reference):
        raise RuntimeError(f"{len(frames)} frames against the reference's {len(reference)}")
    return rows


#: Deviations above this [dx] are left out of the growth fit: there the runs have parted (the
#: deviation saturates at the size of the motion) and no longer grow exponentially.
GROWTH_FIT_BELOW_DX = 1e-2


def growth_per_1000_steps(rows):
    """Least-squares slope of log10(deviation) against steps/1000 over the frames where two runs
    differ by less than GROWTH_FIT_BELOW_DX (None when fewer than two do): how many decades the
    difference grows per 1000 steps while it is still small."""
    pts = [(s, d) for s, d, _ in rows if 0.0 < d < GROWTH_FIT_BELOW_DX]
    if len(pts) < 2:
        return None
    return float(np.polyfit([s / 1000.0 for s, _ in pts], np.log10([d for _, d in pts]), 1)[0])


def reproducibility(out_dir, quick=False, plot=True, ranks=None):
    counts = report.rank_counts("reproducibility", ranks, quick)
    steps = QUICK_STEPS if quick else STEPS
    layouts = [(1, 2)] + [(k, t) for k in counts[1:] for t in ((1,) if quick else (1, 2))]
    cases = {mode: build(out_dir, steps, mode == "reproducible") for mode in ("reproducible", "default")}
    runs_dir = os.path.join(out_dir, "reproducibility-runs")
    results = {}

    with open(cases["reproducible"]) as f:
        physics = json.load(f)["physics"]
    particle_mass = physics["rho0"] * physics["dx"] ** 3  # the drop's, the blob's and the inlet's

    def one(mode, k, t):
        out = os.path.join(runs_dir, f"{mode}-{k}x{t}")
        shutil.rmtree(out, ignore_errors=True)  # a folder left by an interrupted call
        frames, wall = run_case(cases[mode], out, k, t)
        results[(mode, k, t)] = frames
        ref = results[(mode, 1, 1)]
        rows = compare(frames, ref)
        last = frames[-1][4]
        row = {"mode": mode, "ranks": k, "threads": t, "steps": steps, "dx": DX, "fluid": len(frames[-1][1]),
               "wall_s": wall, "max_position_deviation_dx": max(d for _, d, _ in rows) if rows else 0.0,
               "bitwise": all(b for _, _, b in rows),
               "deviation_by_step": [[s, d] for s, d, _ in rows],
               "injected_mass_kg": float(last.get("inlet_injected_mass_kg", 0.0)),
               "outflow_particles": int(last.get("outflow_particles", 0)),
               "mass_balance_error_particles": abs(float(last.get("mass_balance_error_kg", 0.0))) / particle_mass}
        row["error_rel"] = row["max_position_deviation_dx"]
        if mode == "default" and k > 1:
            row["growth_decades_per_1000_steps"] = growth_per_1000_steps(rows)
        report.progress("reproducibility", f"{mode}, {k} rank(s) x {t} thread(s)", row, lambda r: (
            f"{'bitwise equal' if r['bitwise'] else 'deviation %.2e dx' % r['max_position_deviation_dx']} to 1 x 1 "
            f"over {r['steps']} steps, {r['fluid']} fluid, {r['outflow_particles']} left, {r['wall_s']:.1f} s"))
        return row

    runs = [one("reproducible", 1, 1)] + [one("reproducible", k, t) for k, t in layouts]
    runs += [one("default", 1, 1)] + [one("default", k, 1) for k in counts[1:]]
    repro = [r for r in runs if r["mode"] == "reproducible"]
    wall = {r["mode"]: r["wall_s"] for r in runs if r["ranks"] == 1 and r["threads"] == 1}
    ok = (all(r["bitwise"] and r["max_position_deviation_dx"] == 0.0 for r in repro)
          and all(r["mass_balance_error_particles"] <= 1.0 for r in runs))
    rep = {"case": "reproducibility",
           "scene": "fracture intersection in small (dx = 0.5 mm, 6 mm face, 2.5 mm fracture, 8 mm periodic width) "
                    "with a 2 mL/min tube inlet, outflow faces, an R = 2 mm drop on the face and an R = 1 mm blob thrown "
                    "into the fracture's outflow, calibrated water-pmma",
           "steps": steps, "frame_every_steps": FRAME_EVERY,
           "reference": "the one-rank, one-thread run of the same mode",
           "bars": {"reproducible_position_deviation_dx": 0.0, "mass_balance_particles": 1.0},
           "cost_ratio_reproducible_over_default": wall["reproducible"] / wall["default"],
           "runs": runs, "quick": quick, "pass": ok}

    def figure(path):
        fig, ax = report.panels(2, (10, 3.8))
        for r in runs:
            if r["ranks"] == 1 and r["threads"] == 1:
                continue
            pts = [(s, d) for s, d in r["deviation_by_step"] if s >= 0]
            floor = 1e-18
            style = "o-" if r["mode"] == "default" else "s--"
            ax[0].semilogy([s for s, _ in pts], [max(d, floor) for _, d in pts], style, ms=3,
                           label=f"{r['mode']}, {r['ranks']} x {r['threads']}")
        ax[0].axhline(1e-18, color="k", lw=0.6)
        ax[0].text(0, 2e-18, "bitwise equal (plotted at 1e-18)", fontsize=7)
        report.label(ax[0], "step", "max |x - x(1 rank, 1 thread)| [dx]", "deviation from one rank, one thread")
        modes = ["default", "reproducible"]
        ax[1].bar(modes, [wall[m] for m in modes], color=["tab:blue", "tab:orange"])
        report.label(ax[1], "mode", "wall time, 1 rank x 1 thread [s]",
                     f"cost: {rep['cost_ratio_reproducible_over_default']:.2f}x", legend=False)
        report.save_figure(fig, path)

    rep = report.conclude(out_dir, rep, figure, plot, columns=["mode", "ranks", "threads", "max_position_deviation_dx",
                                                               "bitwise", "fluid", "outflow_particles", "wall_s"])
    shutil.rmtree(runs_dir, ignore_errors=True)
    return rep
