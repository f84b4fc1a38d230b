"""A hydrostatic water column on a wall, and its pressure against P(z) = rho g (H - z).

`run_one(n_layers)`: a column of height H = 4 mm on a 3-layer wall, periodic in x and y, gravity
9.81 m/s^2, water viscosity, c0 = 20 sqrt(g H), the EOS clamped at physics.pressure_floor = 0.
The fluid starts on a lattice pre-compressed to the hydrostatic density (the inverse Tait EOS),
so it starts near equilibrium. `run_cohesive(n_layers, calibration=)`: the same column with the
paper's whole model, a stored calibration's cohesion and adhesion, started at the cohesive
equilibrium density. Each is measured over `steps` (500 checks):

- bottom pressure: a straight-line fit of the time-averaged particle pressure (the second half of
  the checks) over the bulk, where the kernel support is complete (more than h from the wall and
  from the free surface; 2h, the pair-force range, for the calibrated column, whose pressure is the
  mechanical one), extrapolated to the wall surface z = 0, against the weight per area. Within h
  of the wall the SPH pressure is biased low by the dummy-particle wall; that bias is reported as
  near_wall_pressure_deviation_rel.
- particles inside the wall at any of the checks. "Inside" means more than INSIDE_TOL_DX = 0.1 dx
  behind the nominal wall surface z = 0 (the first wall layer is at -0.5 dx); the deepest position
  reached is max_depth_below_surface_dx. The bounce-back (physics.md s4) holds particles at
  phi_s = 0.5, which for a flat wall is the nominal surface.
- the minimum pair distance in dx at the end.
- how much the bottom pressure moves within the measured half: the same fit on each of BLOCKS
  stretches of it (bottom_pressure_block_errors_rel, and the standard error of their mean,
  bottom_pressure_std_error_rel). A column that rings or slowly rearranges shows it here.

error_l2 is the RMS deviation of the time-averaged bulk pressure from rho0 g (H - z), relative to
rho0 g H. The hydrostatic case runs its columns here.
"""
from __future__ import annotations

import time

import numpy as np

from .. import analysis
from ..config import DEFAULT_H_OVER_DX, Domain, Neighbors, Output, Physics
from ..errors import CaseError
from ..materials import calibrated
from ..protocols import in_second_half
from ..references import G
from ..simulation import Simulation

H = 4.0e-3
RHO = 1000.0
MU = 1.0e-3
STEPS = 10000
INSIDE_TOL_DX = 0.1
C0_FACTOR = 20.0
# The periodic width of the cohesive column in lattice spacings. With the h = 2.4 dx calibration a
# column 8 wide held a deviatoric stress (pressure slope 1.61 rho g, normal stress 0.82 rho g over
# 4000 steps at 40 layers): the short kernel orders the liquid, and a narrow periodic box locks the
# order in. 16 wide it is a liquid at rest over 1e4 steps (0.95 and 0.97 rho g; at 16 layers over
# 2000 steps 1.00 and 1.00), though over steps 1e4-2e4 the two drift apart again (0.70 and 0.93):
# the arrangement slowly orders (README, calibrations).
COHESIVE_WIDTH_CELLS = 16
BLOCKS = 5     # the measured half is also fitted in this many blocks: the bottom pressure's spread


def hydrostatic_lattice(n_layers, dx, width_cells, c0):
    """Fluid sites whose layer spacing gives the Tait density of P = rho0 g (H - z)."""
    b = c0 * c0 * RHO / 7.0
    z = 0.5 * dx
    zs = []
    for _ in range(n_layers):
        zs.append(z)
        p = RHO * G * (H - z)
        rho = RHO * (p / b + 1.0) ** (1.0 / 7.0)
        z += dx * RHO / rho
    xy = (np.arange(width_cells) + 0.5) * dx
    gx, gy, gz = np.meshgrid(xy, xy, np.array(zs), indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)


def run_one(n_layers, steps=STEPS, width_cells=6):
    """The non-cohesive column of the issue: EOS pressure, floor 0."""
    dx = H / n_layers
    c0 = C0_FACTOR * np.sqrt(G * H)
    w = width_cells * dx
    sim = Simulation(
        physics=Physics(dx=dx, rho0=RHO, c0=c0, mu=MU, body_force=(0.0, 0.0, -G), pressure_floor=0.0),
        domain=Domain(lower=(0.0, 0.0, -4 * dx), upper=(w, w, 2 * H), periodic=(True, True, False)),
        neighbors=Neighbors(), output=Output(quiet=True))
    sim.add_fluid_points(hydrostatic_lattice(n_layers, dx, width_cells, c0))
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)
    row = _measure(sim, dx, w, steps, weight_per_area=RHO * G * H, rho_g=RHO * G, fit_margin=DEFAULT_H_OVER_DX * dx,
                   mechanical=False)
    row["n_layers"] = n_layers
    return row


def run_cohesive(n_layers=40, steps=STEPS, width_cells=COHESIVE_WIDTH_CELLS, calibration="water-pmma",
                 relax_steps=0, jitter=0.0, seed=0):
    """The same column with the paper's full model: the calibrated cohesion and adhesion
    (fracsph.calibrated(calibration, dx=H/n_layers)), no pressure floor, started on a lattice at
    the cohesive equilibrium density. The pressure is the mechanical one (each particle's virial
    share of the SPH pressure and pair forces), fitted more than the pair-force range 2h from the
    wall and the surface; the reference is the column's weight per area. The row also gives the
    normal stress on horizontal planes (the virial's zz part alone): in a liquid at rest it rises
    with depth as the pressure does; where it does not, the column holds a deviatoric stress.
    `relax_steps` > 0: first that many steps of kinetic damping (Simulation.relax), which take
    the start's acoustic ringing out before the `steps` measured ones.
    `jitter` > 0 moves every lattice site by a uniform random offset of up to `jitter` lattice
    spacings along each axis (numpy generator `seed`): each seed is another arrangement of the same
    column, so the spread of the bottom pressure between arrangements can be measured."""
    if not (0.0 <= jitter < 0.25):
        raise CaseError(f"hydrostatic column: jitter = {jitter!r} lattice spacings", key="jitter",
                        value=repr(jitter), allowed="0 <= jitter < 0.25")
    dx = H / n_layers
    kw = calibrated(calibration, dx=dx)
    kw["body_force"] = (0.0, 0.0, -G)
    physics = Physics(**kw)
    a = analysis.equilibrium_density(physics)["spacing"]
    w = width_cells * a
    xy = (np.arange(width_cells) + 0.5) * a
    gx, gy, gz = np.meshgrid(xy, xy, (np.arange(n_layers) + 0.5) * a, indexing="ij")
    sim = Simulation(physics=physics,
                     domain=Domain(lower=(0.0, 0.0, -4 * dx), upper=(w, w, 2 * H), periodic=(True, True, False)),
                     neighbors=Neighbors(), output=Output(quiet=True))
    sites = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    if jitter > 0.0:
        sites += np.random.default_rng(seed).uniform(-jitter * a, jitter * a, size=sites.shape)
    sim.add_fluid_points(sites)
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)
    rho0 = float(kw["rho0"])
    weight = n_layers * rho0 * dx ** 3 * G / (a * a)       # per area: the column's mass is fixed
    rho_eq = rho0 * dx ** 3 / a ** 3
    if relax_steps:
        sim.relax(steps=int(relax_steps))
    row = _measure(sim, dx, w, steps, weight_per_area=weight, rho_g=rho_eq * G,
                   fit_margin=2 * float(kw.get("h_over_dx", DEFAULT_H_OVER_DX)) * dx, mechanical=True)
    row.update(n_layers=n_layers, model=f"calibrated {calibration}", equilibrium_density=rho_eq,
               measured_steps=int(steps), relax_steps=int(relax_steps), jitter=float(jitter), seed=int(seed))
    return row


def _measure(sim, dx, width, steps, weight_per_area, rho_g, fit_margin, mechanical, checks=500):
    """Runs the column and measures it: time-averaged pressure profile over the second half, a
    straight-line fit over the bulk (more than fit_margin from wall and surface) extrapolated to
    the wall surface z = 0 against the weight per area, particles inside the wall at every check,
    and the minimum pair distance at the end."""
    t0 = time.perf_counter()
    inside, depth = 0, 0.0
    pzz_sum = None
    n, measured = sim.engine.n_fluid, checks - checks // 2
    # Sums over each of the BLOCKS stretches of the measured (second) half.
    block_p, block_z, block_n = np.zeros((BLOCKS, n)), np.zeros((BLOCKS, n)), np.zeros(BLOCKS)
    for k in range(checks):
        sim.run(steps=steps // checks)
        pos = sim.fluid.position
        inside = max(inside, int(np.sum(pos[:, 2] < -INSIDE_TOL_DX * dx)))
        depth = max(depth, float(-pos[:, 2].min() / dx))
        if in_second_half(k, checks):   # the time average
            order = np.argsort(sim.fluid.id)
            if mechanical:
                stress = analysis.local_stress(sim)[order]
                p, p_zz = stress.mean(axis=1), stress[:, 2]
                pzz_sum = p_zz if pzz_sum is None else pzz_sum + p_zz
            else:
                p = sim.fluid.pressure[order]
            z = pos[order, 2]
            b = (k - checks // 2) * BLOCKS // measured
            block_p[b] += p
            block_z[b] += z
            block_n[b] += 1
    wall = time.perf_counter() - t0
    min_pair = analysis.nearest_neighbour_stats(sim.fluid.position, periodic_lengths=(width, width, np.inf))["min"] / dx
    samples = block_n.sum()
    p_mean, z_mean = block_p.sum(axis=0) / samples, block_z.sum(axis=0) / samples
    sel, (slope, intercept) = _bulk_line(z_mean, p_mean, fit_margin)
    near_wall = z_mean < fit_margin
    p_ref = weight_per_area
    surface = p_ref / rho_g                     # where the hydrostatic line reaches zero
    profile_err = (p_mean[sel] - rho_g * (surface - z_mean[sel])) / p_ref
    # The same fit on each block's average: how much the bottom pressure moves between stretches
    # of the run (a ringing column, a slowly changing arrangement), against p_ref.
    block_err = [float((_bulk_line(bz / bn, bp / bn, fit_margin)[1][1] - p_ref) / p_ref)
                 for bp, bz, bn in zip(block_p, block_z, block_n) if bn > 0]
    e = sim.engine
    if pzz_sum is not None:
        # The normal stress on horizontal planes, -sigma_zz: the weight above balances it in any
        # material at rest, so where it is hydrostatic and the trace is not, the column carries a
        # deviatoric stress (it is not a liquid at rest).
        slope_zz, intercept_zz = np.polyfit(z_mean[sel], pzz_sum[sel] / samples, 1)
        normal_stress = {"bottom_normal_stress_pa": float(intercept_zz),
                         "normal_stress_slope_over_rho_g": float(-slope_zz / rho_g)}
    else:
        normal_stress = {}
    return {**normal_stress,
        "dx": dx, "particles": e.n_fluid + e.n_walls, "fluid_particles": e.n_fluid,
        "steps": e.step_count, "wall_s": wall, "simulated_s": e.time,
        "bottom_pressure_pa": float(intercept), "reference_pa": p_ref,
        "error_signed": float((intercept - p_ref) / p_ref),
        "error_rel": float(abs(intercept - p_ref) / p_ref), "error_linf": float(abs(intercept - p_ref) / p_ref),
        "bottom_pressure_block_errors_rel": block_err,
        "bottom_pressure_std_error_rel": float(np.std(block_err, ddof=1) / np.sqrt(len(block_err)))
        if len(block_err) > 1 else None,
        "error_l2": float(np.sqrt(np.mean(profile_err ** 2))),
        "slope_over_rho_g": float(-slope / rho_g),
        "near_wall_pressure_deviation_rel": float(np.mean(p_mean[near_wall] - rho_g * (surface - z_mean[near_wall])) / p_ref),
        "particles_inside_wall": inside, "max_depth_below_surface_dx": depth,
        "bounce_backs": e.bounce_backs, "min_pair_distance_dx": float(min_pair),
    }


def _bulk_line(z, p, margin):
    """Straight-line fit of p against z over the bulk, more than `margin` from the wall (z = 0) and
    from the top particle: the SPH pressure is consistent only where the kernel support is
    complete, so the fit is extrapolated to the wall surface. Returns (selection, (slope,
    intercept))."""
    sel = (z > margin) & (z < float(z.max()) - margin)
    return sel, np.polyfit(z[sel], p[sel], 1)
