"""A liquid, not a solid (issue 22's "soft solid"): does the calibrated water forget the lattice it
starts on?

A periodic cube of the calibrated water (no free surface, no walls, no gravity) starts on the
simple cubic lattice with a small seeded jitter, at rest, and runs STEPS steps. Its structure at
the end, against the lattice's and a liquid's:

- the bond-orientational order Q6 of Steinhardt, Nelson & Ronchetti (1983, Phys. Rev. B 28, 784),
  over bonds shorter than BOND_OVER_DX spacings and averaged over the whole sample: 0.354 on the
  simple cubic lattice, about 1 / sqrt(bonds) (~0.02 here) in an isotropic liquid;
- the lattice memory: the share of particles still within a quarter spacing of a lattice site
  (the lattice carried along with the sample's mean displacement): 1 on the lattice, ~0.07 (the
  volume share of those spheres) once the sites are forgotten;
- the radial distribution function g(r), its first peak's height and place.

Pass, at every resolution: Q6 under Q6_BAR and the lattice memory under MEMORY_BAR.

    fracsph validate liquid-structure --out DIR            # dx = 0.5 and 0.25 mm, 1e4 steps; 0.5 mm 4e4
    fracsph validate liquid-structure --out DIR --quick    # 0.5 mm, 1000 steps (CI)
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from .. import Domain, Physics, Simulation, geometry
from ..materials import DEFAULT_CALIBRATION, calibrated
from ..provenance import core_build
from . import report

CALIBRATION = DEFAULT_CALIBRATION
CELLS = 12                    # lattice sites per side of the cube
JITTER_DX = 0.05              # seeded uniform jitter of the start, in spacings
STEPS = 10000
LONG_STEPS = 40000
QUICK_STEPS = 1000
RESOLUTIONS = (5e-4, 2.5e-4)
BOND_OVER_DX = 1.3            # the first shell: nearest neighbours at ~1 dx, the next at 1.41 dx
Q6_BAR = 0.1
MEMORY_BAR = 0.2
RDF_MAX_DX = 3.0
RDF_BINS = 60
SAMPLES = 10


def _sph_harm(degree, order, polar, azimuth):
    """Y_l^m (l = degree, m = order) with the polar angle first; scipy renamed and reordered it in 1.15."""
    from scipy import special

    if hasattr(special, "sph_harm_y"):
        return special.sph_harm_y(degree, order, polar, azimuth)
    return special.sph_harm(order, degree, azimuth, polar)


def q6(positions, box, cutoff):
    """Steinhardt's Q6 averaged over every bond shorter than `cutoff` (periodic `box`), and the
    number of bonds."""
    tree = cKDTree(np.mod(positions, box), boxsize=box)
    pairs = tree.query_pairs(cutoff, output_type="ndarray")
    if len(pairs) == 0:
        return 0.0, 0
    d = positions[pairs[:, 1]] - positions[pairs[:, 0]]
    d -= box * np.round(d / box)
    r = np.linalg.norm(d, axis=1)
    polar = np.arccos(np.clip(d[:, 2] / r, -1.0, 1.0))
    azimuth = np.arctan2(d[:, 1], d[:, 0])
    total = 0.0
    for m in range(-6, 7):
        # A bond and its reverse: Y(-d) = (-1)^l Y(d), and l = 6 is even, so one direction is enough.
        total += abs(_sph_harm(6, m, polar, azimuth).mean()) ** 2
    return float(math.sqrt(4.0 * math.pi / 13.0 * total)), int(len(pairs))


def lattice_memory(positions, start, dx):
    """Share of particles within dx/4 of a lattice site, the lattice moved with the mean
    displacement."""
    shift = (positions - start).mean(axis=0)
    off = positions - shift - start[0]
    frac = off / dx - np.round(off / dx)
    return float(np.mean(np.linalg.norm(frac, axis=1) < 0.25))


def rdf(positions, box, dx):
    """(r/dx bin centres, g(r)) up to RDF_MAX_DX spacings."""
    tree = cKDTree(np.mod(positions, box), boxsize=box)
    edges = np.linspace(0.0, RDF_MAX_DX * dx, RDF_BINS + 1)
    # Cumulative pair counts (each particle with itself at r = 0 in the first); their differences
    # are the pairs in each shell.
    counts = np.diff(tree.count_neighbors(tree, edges, cumulative=True))
    shells = 4.0 / 3.0 * math.pi * np.diff(edges ** 3)
    density = len(positions) / float(np.prod(box))
    g = counts / (len(positions) * density * shells)
    return 0.5 * (edges[1:] + edges[:-1]) / dx, g


def run_one(dx, steps, seed=1, calibration=CALIBRATION):
    kw = dict(calibrated(calibration, dx=dx))
    side = CELLS * dx
    sim = Simulation(physics=Physics(**kw), domain=Domain(lower=(0, 0, 0), upper=(side, side, side),
                                                           periodic=(True, True, True)))
    start = geometry.lattice_block((0, 0, 0), (side, side, side), dx)
    rng = np.random.default_rng(seed)
    sim.add_fluid_points(start + rng.uniform(-JITTER_DX, JITTER_DX, start.shape) * dx)
    box = np.array([side] * 3)
    history = {"step": [], "q6": [], "lattice_memory": []}

    def sample(s):
        p = s.fluid.position[np.argsort(s.fluid.id)]
        history["step"].append(s.step)
        history["q6"].append(q6(p, box, BOND_OVER_DX * dx)[0])
        history["lattice_memory"].append(lattice_memory(p, start, dx))

    sample(sim)
    ended = report.run_guarded(lambda: sim.run(steps=steps, callback=sample, every=max(1, steps // SAMPLES)))
    p = sim.fluid.position[np.argsort(sim.fluid.id)]
    r, g = rdf(p, box, dx)
    k = int(np.argmax(g))
    q, bonds = q6(p, box, BOND_OVER_DX * dx)
    return {
        "dx": dx, "calibration": calibration, "cells": CELLS, "steps": sim.step, "status": ended.status, "message": ended.message,
        "fluid_particles": len(p), "wall_s": ended.wall_s, "c0_m_s": kw["c0"], "h_over_dx": kw.get("h_over_dx"),
        "q6": q, "bonds": bonds, "q6_isotropic_scale": 1.0 / math.sqrt(max(bonds, 1)),
        "lattice_memory": lattice_memory(p, start, dx), "rdf_peak": float(g[k]), "rdf_peak_r_over_dx": float(r[k]),
        "rdf": {"r_over_dx": r.tolist(), "g": g.tolist()}, "history": history,
        "collapsed_fraction": float(sim.engine.collapsed_fraction), "core_build": core_build(),
    }


def liquid_structure(out_dir, quick=False, plot=True, run=run_one, calibration=CALIBRATION):
    """The cube of the stored calibration `calibration` at every spacing of RESOLUTIONS for STEPS,
    and at 0.5 mm for LONG_STEPS (0.5 mm for QUICK_STEPS in the quick run); `run` is one cube
    (run_one). The finished cubes are kept in
    DIR/liquid-structure.partial.json (report.Resumable)."""
    # The long run at 0.5 mm says whether the order that returns after the melt keeps growing.
    todo = [(5e-4, QUICK_STEPS)] if quick else [(dx, STEPS) for dx in RESOLUTIONS] + [(5e-4, LONG_STEPS)]
    # Rows kept before they named their calibration ran the shipped one.
    saved = report.Resumable(out_dir, "liquid-structure",
                             lambda r: (r.get("calibration", CALIBRATION), r["dx"], r["steps"]), enabled=not quick)
    runs = saved.run_missing(todo, lambda item: (calibration, *item),
                             lambda dx, steps: run(dx, steps, calibration=calibration),
                             lambda dx, steps: f"dx = {dx * 1e3:g} mm, {steps} steps", lambda r: (
        f"Q6 {r['q6']:.3f} (lattice 0.354, isotropic ~{r['q6_isotropic_scale']:.3f}), lattice memory "
        f"{r['lattice_memory']:.2f}, g(r) peak {r['rdf_peak']:.2f} at {r['rdf_peak_r_over_dx']:.2f} dx, "
        f"{r['wall_s']:.0f} s"))
    passed = bool(all(r["status"] == "ran" and r["q6"] < Q6_BAR and r["lattice_memory"] < MEMORY_BAR for r in runs))
    rep = {"case": "liquid-structure",
           "setup": {"calibration": calibration, "cells": CELLS, "jitter_dx": JITTER_DX, "bond_over_dx": BOND_OVER_DX,
                     "start": "simple cubic lattice at rest, periodic, no gravity"},
           "bars": {"q6": Q6_BAR, "lattice_memory": MEMORY_BAR, "note": "every resolution"},
           "runs": runs, "quick": quick, "pass": passed}

    def figure(path):
        fig, (a, b) = report.panels()
        for r in runs:
            a.plot(r["rdf"]["r_over_dx"][1:], r["rdf"]["g"][1:], label=f"dx {r['dx'] * 1e3:g} mm, step {r['steps']}")
        for x in (1.0, math.sqrt(2.0), math.sqrt(3.0), 2.0):
            a.axvline(x, color="0.8", lw=0.8)
        report.label(a, "r / dx (grey: the lattice's shells)", "g(r)", "radial distribution at the end")
        for r in runs:
            h = r["history"]
            b.plot(h["step"], h["q6"], "-", label=f"Q6, dx {r['dx'] * 1e3:g} mm, {r['steps']} steps")
            b.plot(h["step"], h["lattice_memory"], "--", label=f"lattice memory, dx {r['dx'] * 1e3:g} mm, {r['steps']} steps")
        b.axhline(0.354, color="k", lw=0.8, ls=":")
        b.axhline(Q6_BAR, color="tab:red", lw=0.8)
        report.label(b, "step", "order (dotted: simple cubic Q6)", "does the water forget its lattice?")
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot, saved,
                           ["dx", "steps", "fluid_particles", "q6", "lattice_memory", "rdf_peak", "rdf_peak_r_over_dx",
                            "wall_s"])
