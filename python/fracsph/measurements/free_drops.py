"""A free cohesive drop: a sphere of fluid on a lattice at the cohesive equilibrium density of
its physics (fracsph.analysis.equilibrium_density), centred in a closed box with a margin of
several kernel supports, no gravity unless a case adds it (`free_drop`); optionally over a plate.
The static-drop and stability cases, the contact-angle drops and the calibration start from it.

`observe` runs a drop and returns its figures over the run: the peak speed (over the second half:
the first is the transient its release leaves), the density error, the kinetic energy and the
nearest-neighbour distances.

`low_res_physics` is the paper's low-res set (rho0 930 kg/m^3, c0 1.5 m/s, s_ff 3e-5 N at dx = 0.5
mm) with s_ff scaled in proportion to dx: the pair-force tension scales as s_ff n^2 h^5 ~ s_ff/dx
(physics.md s3, Fowler estimate), so s_ff ~ dx keeps sigma fixed across resolutions (the paper's
two sets follow the same rule: 3e-5 at 0.5 mm, 6.5e-6 at 0.1 mm).
"""
from __future__ import annotations

import time

import numpy as np

from .. import analysis
from ..config import DEFAULT_H_OVER_DX, Domain, Output, Physics
from ..errors import CaseError
from ..protocols import second_half
from ..simulation import Simulation

LOW_RES = dict(dx=5e-4, rho0=930.0, rho_wall=1000.0, c0=1.5, s_ff=3.0e-5, s_sf=8.0e-6)


def low_res_physics(dx=LOW_RES["dx"], profile="literal_core", s_factor=1.0, **overrides):
    """The paper's low-res set at spacing dx (s_ff, s_sf scaled by dx / 0.5 mm and by s_factor)."""
    scale = dx / LOW_RES["dx"] * s_factor
    kw = dict(dx=dx, rho0=LOW_RES["rho0"], rho_wall=LOW_RES["rho_wall"], c0=LOW_RES["c0"], mu=1e-3, pair_force=profile,
              s_ff=LOW_RES["s_ff"] * scale, s_sf=LOW_RES["s_sf"] * scale)
    kw.update(overrides)
    return Physics(**kw)


def free_drop(physics, radius, *, time_section=None, margin_h=4.0, gravity=None, wall_below=None,
              velocity=(0.0, 0.0, 0.0), center_offset=(0.0, 0.0, 0.0), dump_directory="", neighbors=None,
              outflow=False):
    """A drop of `radius` [m] at its equilibrium density in a closed box; returns (sim, eq).
    `wall_below` = gap [m] between the drop and a 3-layer plate under it (None: no wall);
    `dump_directory`: where guard dumps go (a validation's output folder); `neighbors`: a
    fracsph.Neighbors section (lists, pairing watch); `outflow`: every face of the box is an
    outflow face (fluid that reaches it leaves and is counted, Simulation.outflow) instead of
    closed (fluid that reaches it stops the run)."""
    eq = analysis.equilibrium_density(physics)
    a = eq["spacing"]
    h = float(physics.get("h_over_dx") or DEFAULT_H_OVER_DX) * float(physics.get("dx"))
    half = radius + margin_h * h
    lower = [-half, -half, -half]
    upper = [half, half, half]
    if wall_below is not None:
        lower[2] = -(radius + wall_below) - 4 * float(physics.get("dx"))
    faces = dict(outflow_lower=(True,) * 3, outflow_upper=(True,) * 3) if outflow else {}
    kw = dict(physics=physics, domain=Domain(lower=tuple(lower), upper=tuple(upper), **faces),
              output=Output(quiet=True, dump_directory=str(dump_directory)))
    if time_section is not None:
        kw["time"] = time_section
    if neighbors is not None:
        kw["neighbors"] = neighbors
    sim = Simulation(**kw)
    sim.add_fluid_sphere(center=tuple(center_offset), radius=radius, spacing=a, velocity=velocity)
    if wall_below is not None:
        sim.add_wall_plate(axis="z", at=-(radius + wall_below), facing=+1)
    return sim, eq


DENSITY_REFERENCES = ("equilibrium", "start")


def observe(sim, eq, steps, checks=50, relax_steps=0, density_reference="equilibrium", periodic_lengths=None):
    """Settles the drop for `relax_steps` (Simulation.relax: the lattice sphere finds its shape),
    then runs `steps` in `checks` chunks; returns the drop's figures over those steps (peak speed,
    density error, kinetic energy series, nearest-neighbour distances in dx).

    density_error_rel, the largest over the checks of:
    - "equilibrium": |mean density of the core - eq's density| / eq's density, the core being the
      particles within half the drop's (99th-percentile) radius of its centroid: a sample of the
      interior (for the 5-spacing drop at h = 3.42 dx it reaches within h of the surface);
    - "start": |mean density of the whole fluid - its mean after the relaxation| / the latter: a
      body with no full-kernel interior (a sessile drop at 0.5 mm is under 2 h high), whose
      summation density is kernel-deficient everywhere, compared with itself.
    `periodic_lengths`: the box's periodic lengths for the nearest-neighbour distances (inf
    where not periodic)."""
    if density_reference not in DENSITY_REFERENCES:
        raise CaseError(f"observe: density_reference = {density_reference!r}", key="density_reference",
                        value=repr(density_reference), allowed=", ".join(DENSITY_REFERENCES))
    dx = float(sim.physics.get("dx"))
    if relax_steps:
        sim.relax(steps=relax_steps, every=10)
    start_density = float(np.mean(sim.fluid.density)) if density_reference == "start" else None
    peaks, dens_err, ke = [], 0.0, []
    chunk = max(1, steps // checks)
    done = 0
    t0 = time.perf_counter()
    while done < steps:
        n = min(chunk, steps - done)
        sim.run(steps=n)
        done += n
        v = np.linalg.norm(sim.fluid.velocity, axis=1)
        peaks.append(float(v.max()))
        if start_density is not None:
            dens_err = max(dens_err, float(abs(np.mean(sim.fluid.density) - start_density) / start_density))
        else:
            pos = sim.fluid.position
            rr = np.linalg.norm(pos - pos.mean(axis=0), axis=1)
            core = rr < 0.5 * np.percentile(rr, 99)
            if core.any():
                dens_err = max(dens_err, float(abs(sim.fluid.density[core].mean() - eq["density"]) / eq["density"]))
        u = sim.fluid.velocity
        ke.append(float(0.5 * np.sum(sim.fluid.mass * np.sum(u * u, axis=1))))
    wall = time.perf_counter() - t0
    nn = analysis.nearest_neighbour_stats(sim.fluid.position, periodic_lengths=periodic_lengths)
    # The release from relaxation starts a transient that decays; the spurious currents proper are
    # what is left in the second half.
    return {"wall_s": wall, "peak_speed_m_s": max(second_half(peaks)), "peak_speed_whole_run_m_s": max(peaks),
            "density_error_rel": dens_err,
            "kinetic_energy_j": {"first": ke[0], "middle": ke[len(ke) // 2], "max": max(ke), "last": ke[-1]},
            "nn_min_dx": nn["min"] / dx, "nn_p01_dx": nn["p01"] / dx}
