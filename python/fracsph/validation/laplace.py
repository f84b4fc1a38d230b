"""Laplace test: free cohesive drops without gravity, P_in - P_out = 2 sigma / R (physics.md s6).

Drops of radius R = 8, 12, 16, 20 lattice spacings at the cohesive equilibrium density, in a
periodic box large enough that no image interacts, no gravity. P_in is the mean mechanical
pressure of the particles within R/2 of the centre of mass, averaged over the second half of the
run: each particle's share of the virial of the SPH pressure force and of the pair force,
(rho_i / 3 m_i) (w_i^press + w_i^pair), the same forces the slab's Kirkwood-Buff sum counts. R is
the equimolar radius (the sphere holding the drop's mass at its interior density). Outside is
vacuum (P_out = 0), so each drop reads a tension sigma(R) = P_in R / 2.

sigma(R) is not the flat interface's. The EOS is soft (c0 = 1.5 m/s: rho c0^2 = 2.1 kPa), so the
Laplace pressure compresses the drop (5 % at R = 8 spacings, P_in = 110 Pa), and a compressed
liquid of pair forces has a larger tension (the pair part grows as n^2). Measured: at c0 = 1.5
m/s, sigma(8 spacings) is 12 % above the film's, at c0 = 2 m/s 4.7 %. The excess falls as P_in,
as 1/R, so the tension of the flat interface is the intercept of a straight line through
sigma(R) against 1/R (a Tolman-type fit), and that is what the slab's Kirkwood-Buff sigma must
agree with (within 5 %). The older reading, half the slope of P_in against 1/R with a free
intercept, is reported beside it (sigma_linear_fit_n_m). Both run at mu = 0.05 Pa s
(validation.wetting.MU_STATICS): the pressure jump and the film tension are static, and the
overdamped drop settles instead of ringing through its shape modes.

The sets are the paper's two and the shipped water-pmma calibration at 0.5 mm
(slab.CALIBRATED_SETS). The bar is judged on the calibration, the model users run (issue 3 puts
the 5 % agreement in its calibration section); the paper sets' agreement is reported beside it
(paper_sets_within_bar).
"""
from __future__ import annotations

import time

import numpy as np

from .. import Domain, Output, Simulation
from .. import analysis
from . import report, slab

RADII = (8, 12, 16, 20)
BAR = 0.05


def run_one(set_name, radius_cells, profile="literal", s_factor=1.0, steps=400, **overrides):
    p, physics = slab.physics_for(set_name, profile, s_factor, **overrides)
    eq = analysis.equilibrium_density(physics)
    a = eq["spacing"]
    radius = radius_cells * a
    box = 2 * radius + 8 * float(physics.get("h_over_dx") or 3.42) * p["dx"]    # 4 kernel supports each side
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
            samples.append((float(p_mech[core].mean()), r_equimolar, float(rho[core].mean())))
    wall = time.perf_counter() - t0
    e = sim.engine
    p_in = float(np.mean([s[0] for s in samples]))
    r_eff = float(np.mean([s[1] for s in samples]))
    rho_core = float(np.mean([s[2] for s in samples]))
    nn = analysis.nearest_neighbour_stats(sim.fluid.position)
    return {"set": set_name, "profile": physics.get("pair_force") or profile, "s_factor": s_factor, "radius_cells": radius_cells,
            "radius_m": r_eff, "dx": p["dx"], "particles": e.n_fluid, "steps": e.step_count, "wall_s": wall,
            "pressure_inside_pa": p_in, "sigma_of_radius_n_m": 0.5 * p_in * r_eff,
            "core_compression": rho_core / eq["density"] - 1.0, "nn_min_dx": nn["min"] / p["dx"], "nn_p01_dx": nn["p01"] / p["dx"]}


# The paper's two sets, and the calibrated model users run (slab.CALIBRATED_SETS): the 5 %
# agreement of the two sigmas is the calibration's bar (issue 3, s5), so it is judged on the
# calibrated set; the paper sets' differences are reported beside it (paper_sets_within_bar).
SETS = ("low-res", "high-res", "water-pmma 0.5 mm")


def measure_set(set_name, radii, steps, film_steps, profile="literal_core", s_factor=1.0, **overrides):
    """Drops of `radii` [spacings] and the film of one parameter set; returns the set's summary
    (the flat-limit Laplace sigma, the film's, their difference) and its drop rows."""
    runs = []
    for rc in radii:
        r = run_one(set_name, rc, profile, s_factor, steps=steps, **overrides)
        runs.append(r)
        report.progress("laplace", f"{set_name}, R = {rc} spacings", r, lambda r: (
            f"{r['radius_m'] * 1e3:.3f} mm, {r['particles']} particles: P_in = {r['pressure_inside_pa']:.2f} Pa, "
            f"P_in R / 2 = {r['sigma_of_radius_n_m']:.4f} N/m, core compression {r['core_compression'] * 100:.2f} %, "
            f"nn min {r['nn_min_dx']:.2f} dx, p01 {r['nn_p01_dx']:.2f} dx, {r['steps']} steps, {r['wall_s']:.1f} s"))
    inv_r = np.array([1.0 / r["radius_m"] for r in runs])
    p_in = np.array([r["pressure_inside_pa"] for r in runs])
    slope, intercept = np.polyfit(inv_r, p_in, 1)
    sig_r = 0.5 * p_in / inv_r
    tolman_slope, sigma = np.polyfit(inv_r, sig_r, 1)    # sigma(R) = sigma_flat + b / R
    kb = slab.run_one(set_name, profile, s_factor, steps=film_steps, **overrides)
    agree = abs(sigma - kb["sigma_measured"]) / abs(kb["sigma_measured"])
    for r in runs:
        # How far this drop's own tension is from the film's.
        r["error_rel"] = float(abs(r["sigma_of_radius_n_m"] - kb["sigma_measured"]) / kb["sigma_measured"])
    summary = {"set": set_name, "sigma_laplace_n_m": float(sigma), "tolman_slope_n": float(tolman_slope),
               "sigma_linear_fit_n_m": float(0.5 * slope), "intercept_pa": float(intercept),
               "sigma_kirkwood_buff_n_m": kb["sigma_measured"], "sigma_pair_estimate_n_m": kb["sigma_pair_estimate"],
               "laplace_vs_slab_rel": float(agree), "slab_run": kb}
    print(f"fracsph validate laplace: {set_name}: sigma (flat limit of P R / 2) = {sigma:.4f} N/m, sigma "
          f"(Kirkwood-Buff film) = {kb['sigma_measured']:.4f} N/m, relative difference {agree:.3f}; half the "
          f"slope of P against 1/R: {0.5 * slope:.4f} N/m (intercept {intercept:.2f} Pa); pair-force estimate "
          f"{kb['sigma_pair_estimate']:.4f} N/m", flush=True)
    return summary, runs


def laplace(out_dir, quick=False, plot=True, sets=SETS, profile="literal_core", s_factor=1.0, **overrides):
    # Statics do not depend on the viscosity; at 0.05 Pa s the lattice sphere settles in tens of
    # steps instead of ringing through its shape modes (~400-step periods at R = 10 spacings).
    # No wall here, so no contact-line hysteresis (wetting.settle) to shake loose.
    from .wetting import MU_STATICS

    overrides.setdefault("mu", MU_STATICS)
    radii = RADII[:2] if quick else RADII
    sets = sets[:1] if quick else sets
    # 1800 steps: at 600, the R = 12 drop still read P R/2 = 0.292 N/m; at 1800 it reads 0.218,
    # as R = 8 does (measured; the shape modes of larger drops ring longer).
    # The film: 9000 steps. At 3000 the high-res film (dt 1e-5 s, 0.032 s) had not settled at
    # 0.05 Pa s: 0.2547 N/m, against 0.2375 after 9000 steps and 0.2354 at 1e-3 Pa s (measured);
    # the low-res film reads 0.1952-0.1971 at 3000 and 0.1962 at 9000.
    steps, film_steps = (200, 600) if quick else (1800, 9000)
    summaries, runs = [], []
    for name in sets:
        summary, rows = measure_set(name, radii, steps, film_steps, profile, s_factor, **overrides)
        summaries.append(summary)
        runs.extend(rows)
    judged = [s for s in summaries if s["set"] in slab.CALIBRATED_SETS] or summaries
    paper = [s for s in summaries if s["set"] not in slab.CALIBRATED_SETS]
    rep = {"case": "laplace", "profile": profile, "s_factor": s_factor, "overrides": overrides,
           "sets": summaries, "bars": {"laplace_vs_slab_rel": BAR}, "runs": runs, "quick": quick,
           "judged_sets": [s["set"] for s in judged],
           "paper_sets_within_bar": {s["set"]: bool(s["laplace_vs_slab_rel"] <= BAR) for s in paper},
           "pass": bool(all(s["laplace_vs_slab_rel"] <= BAR for s in judged))}
    print(f"pass = {rep['pass']}")

    report.write(out_dir, "laplace", rep, (lambda path: draw(rep, path)) if plot else None)
    return rep


def draw(rep, path):
    """The figure of a laplace report (P_in and P_in R / 2 against 1/R, per set)."""
    summaries, runs = rep["sets"], rep["runs"]
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4))
    for summary in summaries:
        rows = [r for r in runs if r["set"] == summary["set"]]
        inv_r = np.array([1.0 / r["radius_m"] for r in rows])
        xx = np.linspace(0, inv_r.max() * 1.1, 50)
        line, = ax.plot(inv_r, [r["pressure_inside_pa"] for r in rows], "o", label=f"{summary['set']} drops")
        ax.plot(xx, 2 * summary["sigma_kirkwood_buff_n_m"] * xx, "--", color=line.get_color(),
                label=f"2 sigma_film / R, sigma_film = {summary['sigma_kirkwood_buff_n_m']:.3f} N/m")
        bx.plot(inv_r, [r["sigma_of_radius_n_m"] for r in rows], "o", color=line.get_color(),
                label=f"{summary['set']}: P_in R / 2")
        bx.plot(xx, summary["sigma_laplace_n_m"] + summary["tolman_slope_n"] * xx, "-", color=line.get_color(),
                label=f"flat limit {summary['sigma_laplace_n_m']:.3f} N/m")
        bx.axhline(summary["sigma_kirkwood_buff_n_m"], color=line.get_color(), ls="--", lw=0.8,
                   label=f"film {summary['sigma_kirkwood_buff_n_m']:.3f} N/m")
    ax.set_xlabel("1/R [1/m]")
    ax.set_ylabel("P_in [Pa]")
    ax.legend(fontsize=7)
    bx.set_xlabel("1/R [1/m]")
    bx.set_ylabel("sigma(R) = P_in R / 2 [N/m]")
    bx.legend(fontsize=7)
    report.save_figure(fig, path)

