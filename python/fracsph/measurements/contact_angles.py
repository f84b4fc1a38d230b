"""The contact angle of a small sessile drop (physics.md s3, s4).

`run_ratio(ratio)`: a drop of RADIUS (2.5 mm, 5 lattice spacings at the paper's low-res dx = 0.5
mm) at s_sf = ratio s_ff, placed half a spacing above a 3-layer wall, by default without gravity
(Bond number 0, so the static drop is exactly a spherical cap). It spreads and settles by
fracsph.protocols.settle (ringing at water's viscosity, then damping to MU_STATICS), and the angle
is averaged over `free_steps` at MU_STATICS. `measure_angle`: the angle comes from the height of
the drop's centroid above the wall surface and its volume V (particle count x mass / equilibrium
density): for a spherical cap of angle theta, z_c / V^(1/3) is a monotonic function of theta
(fracsph.references.cap_centroid_ratio), inverted by bisection. The centroid averages every
particle, so the angle is not at the mercy of the single highest particle (an apex-height estimate
fluctuated by +-12 deg on a 6-spacing drop). Its cap error says how far the drop is from the
spherical cap the angle assumes: the apex height (highest particle plus half a spacing) against the
height of the cap of that angle and volume. The contact-angle case and the calibration's
zero-gravity theta drop measure here.
"""
from __future__ import annotations

import time

import numpy as np

from .. import analysis
from ..errors import CaseError, SimulationError
from ..protocols import DAMP_TIME, RING_TIME, second_half, settle
from ..references import cap_angle_from_centroid
from .free_drops import LOW_RES, free_drop, low_res_physics

RADIUS = 2.5e-3
FREE_STEPS = 500


def measure_angle(sim, eq, wall_surface_z):
    """(theta [deg], apex height [m], cap error). theta comes from the centroid height of all the
    particles and the drop's volume (a sum over every particle, so it is not at the mercy of the
    single highest one); the cap error is the relative mismatch of the apex height (highest
    particle plus half a spacing) against the height of the cap of that angle and volume."""
    pos = sim.fluid.position
    spacing = eq["spacing"]
    volume = len(pos) * float(sim.fluid.mass[0]) / eq["density"]
    theta = cap_angle_from_centroid(float(pos[:, 2].mean()) - wall_surface_z, volume)
    apex = float(pos[:, 2].max()) + 0.5 * spacing - wall_surface_z
    c = np.cos(np.radians(theta))
    radius = (3 * volume / (np.pi * (2 + c) * (1 - c) ** 2)) ** (1 / 3)
    cap_height = radius * (1 - c)
    return theta, apex, abs(apex - cap_height) / cap_height


def run_ratio(ratio, dx=LOW_RES["dx"], ring_time=RING_TIME, damp_time=DAMP_TIME, free_steps=FREE_STEPS,
              radius=RADIUS, gravity=0.0, dump_directory="", **overrides):
    """One sessile drop at s_sf = ratio * s_ff (gravity [m/s^2] along -z), settled by `settle`
    (ring_time, damp_time [s]) and measured over `free_steps` at MU_STATICS; returns its row.
    `overrides` are Physics keywords (s_ff=..., c0=...) replacing the low-res set's."""
    base = low_res_physics(dx, **overrides)
    s_ff = float(base.get("s_ff"))
    overrides = {k: v for k, v in overrides.items() if k != "s_sf"}
    physics = low_res_physics(dx, **{**overrides, "s_sf": ratio * s_ff, "body_force": (0.0, 0.0, -gravity)})
    gap = 0.5 * dx
    row = {"ratio_s_sf_over_s_ff": ratio, "s_ff": s_ff, "s_sf": ratio * s_ff, "dx": dx, "gravity_m_s2": gravity,
           "radius_m": radius}
    t0 = time.perf_counter()
    try:
        sim, eq = free_drop(physics, radius, wall_below=gap, margin_h=6.0, dump_directory=dump_directory)
        surface = -(radius + gap)
        settle(sim, ring_time, damp_time)
        angles, cap_err = [], []
        chunk = max(1, free_steps // 20)
        for _ in range(20):
            sim.run(steps=chunk)
            th, height, err = measure_angle(sim, eq, surface)
            angles.append(th)
            cap_err.append(err)
        nn = analysis.nearest_neighbour_stats(sim.fluid.position)
        est = sim.engine.pair_force_estimates()
        bond = float(eq["density"] * gravity * radius ** 2 / max(est["sigma_pair_n_m"], 1e-12))
        row.update(status="ran", particles=sim.engine.n_fluid + sim.engine.n_walls, fluid_particles=sim.engine.n_fluid,
                   steps=sim.engine.step_count, theta_deg=float(np.mean(second_half(angles))),
                   theta_std_deg=float(np.std(second_half(angles))), height_m=height,
                   bond_pair_estimate=bond, error_rel=float(np.mean(second_half(cap_err))),
                   nn_min_dx=nn["min"] / dx, nn_p01_dx=nn["p01"] / dx,
                   bounce_backs=sim.engine.bounce_backs)
    except (CaseError, SimulationError) as err:
        row.update(status="stopped", message=str(err), steps=0)
    row["wall_s"] = time.perf_counter() - t0
    return row
