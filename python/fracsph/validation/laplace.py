"""Laplace test: free cohesive drops without gravity, P_in - P_out = 2 sigma / R (physics.md s6).

Drops of radius R = 8, 12, 16, 20 lattice spacings at the cohesive equilibrium density, in a
periodic box large enough that no image interacts, no gravity. P_in is the mean mechanical
pressure of the particles within R/2 of the centre of mass, averaged over the second half of the
run: each particle's share of the virial of the SPH pressure force and of the pair force,
(rho_i / 3 m_i) (w_i^press + w_i^pair), the same forces the slab's Kirkwood-Buff sum counts. R is
the equimolar radius (the sphere holding the drop's mass at its interior density). Outside is vacuum (P_out = 0). A straight-line fit of P_in against 1/R gives sigma = slope / 2; its
intercept is the bulk pressure (about zero at the equilibrium density). The slab's Kirkwood-Buff
sigma is the second measurement it must agree with (within 5 %). Both run at mu = 0.05 Pa s
(validation.wetting.MU_STATICS): the pressure jump and the film tension are static, and the
overdamped drop settles instead of ringing through its shape modes.
"""
from __future__ import annotations

import time

import numpy as np

from .. import Domain, Output, Simulation
from .. import analysis
from . import report, slab

RADII = (8, 12, 16, 20)


def run_one(set_name, radius_cells, profile="literal", s_factor=1.0, steps=400, **overrides):
    p, physics = slab.physics_for(set_name, profile, s_factor, **overrides)
    eq = analysis.equilibrium_density(physics)
    a = eq["spacing"]
    radius = radius_cells * a
    box = 2 * radius + 4 * 3.42 * p["dx"] * 2
    sim = Simulation(physics=physics, domain=Domain(lower=(0, 0, 0), upper=(box,) * 3, periodic=(False,) * 3),
                     output=Output(quiet=True))
    sim.add_fluid_sphere(center=(box / 2,) * 3, radius=radius, spacing=a)
    t0 = time.perf_counter()
    chunk, samples = 50, []
    for k in range(steps // chunk):
        sim.run(steps=chunk)
        if k >= (steps // chunk) // 2:
            pos = sim.fluid.position
            c = pos.mean(axis=0)
            rr = np.sqrt(((pos - c) ** 2).sum(axis=1))
            r_drop = np.percentile(rr, 99)
            core = rr < 0.5 * r_drop
            e = sim.engine
            w = e.pressure_virial_per_particle() + e.pair_virial_per_particle()
            rho = sim.fluid.density
            p_mech = rho / (3 * sim.fluid.mass) * w
            # Equimolar radius: the sphere holding the drop's mass at its interior density.
            r_equimolar = (3 * float(sim.fluid.mass.sum()) / (4 * np.pi * float(rho[core].mean()))) ** (1 / 3)
            samples.append((float(p_mech[core].mean()), r_equimolar))
    wall = time.perf_counter() - t0
    e = sim.engine
    p_in = float(np.mean([s[0] for s in samples]))
    r_eff = float(np.mean([s[1] for s in samples]))
    nn = analysis.nearest_neighbour_stats(sim.fluid.position)
    return {"set": set_name, "profile": profile, "s_factor": s_factor, "radius_cells": radius_cells,
            "radius_m": r_eff, "dx": p["dx"], "particles": e.n_fluid, "steps": e.step_count, "wall_s": wall,
            "pressure_inside_pa": p_in, "nn_min_dx": nn["min"] / p["dx"], "nn_p01_dx": nn["p01"] / p["dx"]}


def laplace(out_dir, quick=False, plot=True, set_name="low-res", profile="literal_core", s_factor=1.0, **overrides):
    # Statics do not depend on the viscosity; at 0.05 Pa s the lattice sphere settles in tens of
    # steps instead of ringing through its shape modes (~400-step periods at R = 10 spacings).
    from .wetting import MU_STATICS

    overrides.setdefault("mu", MU_STATICS)
    radii = RADII[:2] if quick else RADII
    runs = []
    for rc in radii:
        # 1800 steps: at 600, the R = 12 drop still read P R/2 = 0.292 N/m; at 1800 it reads 0.218,
        # as R = 8 does (measured; the shape modes of larger drops ring longer).
        r = run_one(set_name, rc, profile, s_factor, steps=200 if quick else 1800, **overrides)
        runs.append(r)
        print(f"fracsph validate laplace: R = {rc} spacings ({r['radius_m'] * 1e3:.3f} mm), {r['particles']} "
              f"particles: P_in = {r['pressure_inside_pa']:.2f} Pa, nn min {r['nn_min_dx']:.2f} dx, "
              f"p01 {r['nn_p01_dx']:.2f} dx, {r['steps']} steps, {r['wall_s']:.1f} s", flush=True)
    inv_r = np.array([1.0 / r["radius_m"] for r in runs])
    p_in = np.array([r["pressure_inside_pa"] for r in runs])
    slope, intercept = np.polyfit(inv_r, p_in, 1)
    sigma = 0.5 * slope
    kb = slab.run_one(set_name, profile, s_factor, steps=600 if quick else 3000, **overrides)
    agree = abs(sigma - kb["sigma_measured"]) / abs(kb["sigma_measured"])
    for r in runs:
        r["error_rel"] = float(abs(r["pressure_inside_pa"] - (2 * kb["sigma_measured"] / r["radius_m"] + intercept))
                               / (2 * kb["sigma_measured"] / r["radius_m"]))
    rep = {"case": "laplace", "set": set_name, "profile": profile, "s_factor": s_factor, "overrides": overrides,
           "sigma_laplace_n_m": float(sigma), "intercept_pa": float(intercept),
           "sigma_kirkwood_buff_n_m": kb["sigma_measured"], "sigma_pair_estimate_n_m": kb["sigma_pair_estimate"],
           "laplace_vs_slab_rel": float(agree), "bars": {"laplace_vs_slab_rel": 0.05},
           "runs": runs, "slab_run": kb, "quick": quick, "pass": bool(agree <= 0.05)}
    print(f"sigma (Laplace) = {sigma:.4f} N/m, sigma (Kirkwood-Buff slab) = {kb['sigma_measured']:.4f} N/m, "
          f"relative difference {agree:.3f}, intercept {intercept:.2f} Pa, pass = {rep['pass']}")

    def figure(path):
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(inv_r, p_in, "o", label="fracsph drops")
        xx = np.linspace(0, inv_r.max() * 1.1, 50)
        ax.plot(xx, slope * xx + intercept, "-", label=f"fit: sigma = {sigma:.3f} N/m")
        ax.plot(xx, 2 * kb["sigma_measured"] * xx + intercept, "--",
                label=f"2 sigma_KB / R, sigma_KB = {kb['sigma_measured']:.3f} N/m")
        ax.set_xlabel("1/R [1/m]")
        ax.set_ylabel("P_in [Pa]")
        ax.legend(fontsize=8)
        report.save_figure(fig, path)

    report.write(out_dir, "laplace", rep, figure if plot else None)
    return rep
