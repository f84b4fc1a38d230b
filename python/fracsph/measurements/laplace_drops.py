"""A free cohesive drop's inside pressure: P_in - P_out = 2 sigma / R (physics.md s6).

`run_one(set_name, radius_cells)`: a drop of that many lattice spacings of a parameter set
(fracsph.measurements.films.physics_for), at the bulk density whose pressure is its Laplace
pressure, in a box large enough that no image interacts, no gravity; settled by
fracsph.protocols.settle when asked, then sampled every SAMPLE_EVERY steps. P_in is the mean
mechanical pressure of the particles within R/2 of the centre of mass over the second half of the
run: each particle's share of the virial of the SPH pressure force and of the pair force,
(rho_i / 3 m_i) (w_i^press + w_i^pair), the same forces the film's Kirkwood-Buff sum counts. R is
the equimolar radius (the sphere holding the drop's mass at its interior density). Outside is
vacuum (P_out = 0), so the drop reads a tension sigma(R) = P_in R / 2. The Laplace case and the
pair-force map run their drops here.
"""
from __future__ import annotations

import time

import numpy as np

from .. import analysis
from ..config import DEFAULT_H_OVER_DX, Domain, Output
from ..protocols import in_second_half, settle
from ..simulation import Simulation
from . import films

SAMPLE_EVERY = 10


def run_one(set_name, radius_cells, profile="literal", s_factor=1.0, steps=400, ring_time=0.0, damp_time=0.0,
            sigma_start=0.0, **overrides):
    """One drop of `radius_cells` spacings: started at the bulk density whose pressure is the
    Laplace pressure 2 sigma_start / R (sigma_start [N/m], 0: the free liquid's density), settled
    by settle(ring_time, damp_time) [s] when either is > 0, then `steps` steps of which the
    second half is averaged."""
    p, physics = films.physics_for(set_name, profile, s_factor, **overrides)
    free = eq = analysis.equilibrium_density(physics)
    if sigma_start > 0:
        # Started at the free liquid's density the drop is compressed by its own Laplace pressure
        # (3 % at R = 12 spacings) and breathes with that amplitude, which 0.05 Pa s damps over
        # thousands of steps (the core pressure of an R = 12 drop still drifted 6 % over the
        # averaged 1200 steps, measured); started at the compressed density it has little to do.
        eq = analysis.equilibrium_density(physics, pressure_pa=2 * sigma_start / (radius_cells * free["spacing"]))
    a = eq["spacing"]
    radius = radius_cells * a
    box = 2 * radius + 8 * float(physics.get("h_over_dx") or DEFAULT_H_OVER_DX) * p["dx"]    # 4 kernel supports each side
    sim = Simulation(physics=physics, domain=Domain(lower=(0, 0, 0), upper=(box,) * 3, periodic=(False,) * 3),
                     output=Output(quiet=True))
    sim.add_fluid_sphere(center=(box / 2,) * 3, radius=radius, spacing=a)
    t0 = time.perf_counter()
    if ring_time > 0 or damp_time > 0:
        settle(sim, ring_time, damp_time, mu_final=float(physics.get("mu")))
    settle_steps = sim.engine.step_count
    # Sampled every 10 steps: the drop breathes (its acoustic mode, ~50 steps at R = 8 spacings of
    # 0.5 mm) and is damped slowly even at 0.05 Pa s, so a sample every 50 steps aliased it into a
    # slow swing (quarter means of one run 0.063 to 0.102 N/m, measured).
    chunk, samples = SAMPLE_EVERY, []
    for k in range(steps // chunk):
        sim.run(steps=chunk)
        if in_second_half(k, steps // chunk):
            pos = sim.fluid.position
            c = pos.mean(axis=0)
            rr = np.sqrt(((pos - c) ** 2).sum(axis=1))
            r_drop = np.percentile(rr, 99)
            core = rr < 0.5 * r_drop
            rho = sim.fluid.density
            p_mech = analysis.local_stress(sim).mean(axis=1)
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
            "settle_steps": settle_steps, "ring_time_s": ring_time, "damp_time_s": damp_time,
            "mu": float(physics.get("mu")), "s_ff": float(physics.get("s_ff")),
            "h_over_dx": float(physics.get("h_over_dx") or DEFAULT_H_OVER_DX), "steps_asked": steps,
            "pressure_inside_pa": p_in, "sigma_of_radius_n_m": 0.5 * p_in * r_eff,
            "core_compression": rho_core / free["density"] - 1.0, "start_density": eq["density"],
            # The core pressure every `chunk` steps over the averaged second half: whether it settled.
            "pressure_inside_series_pa": [s[0] for s in samples], "series_every_steps": chunk,
            "nn_min_dx": nn["min"] / p["dx"], "nn_p01_dx": nn["p01"] / p["dx"]}
