"""Wetting: the contact angle of small sessile drops against s_sf / s_ff (physics.md s3, s4).

A drop of radius 2.5 mm (5 lattice spacings at dx = 0.5 mm, the paper's low-res set) is placed
half a spacing above a 3-layer wall without gravity (Bond number 0, so the static drop is exactly
a spherical cap). It spreads and settles by `settle`: RING_TIME at water's viscosity, then a rise
of mu to MU_STATICS = 0.05 Pa s over DAMP_TIME. The contact line has hysteresis, so a drop damped
from the start freezes where it first pins (see `settle`); at water's viscosity alone it rings
for ~1e5 steps. The angle is then averaged over `free_steps` at MU_STATICS. The angle comes
from the height of the drop's centroid above the wall surface and its volume V (particle count x mass / equilibrium density): for a spherical cap of angle theta,
z_c / V^(1/3) is a monotonic function of theta (cap_centroid_ratio), inverted by bisection. The
centroid averages every particle, so the angle is not at the mercy of the single highest particle
(an apex-height estimate fluctuated by +-12 deg on a 6-spacing drop).

error_rel of a run says how far the drop is from the spherical cap the angle assumes: the apex
height (highest particle plus half a spacing) against the height of the cap of that angle and
volume. The table must fall monotonically with s_sf / s_ff (within 1 degree of noise), and the
ratio giving 65 degrees is interpolated from it.
"""
from __future__ import annotations

import time

import numpy as np

from .. import analysis
from ..errors import CaseError, SimulationError
from . import drops, report

RATIOS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
RADIUS = 2.5e-3
FREE_STEPS = 500
MU_STATICS = 0.05
MU_RING = 1.0e-3
RING_TIME = 0.4
DAMP_TIME = 0.2
QUICK_RING, QUICK_DAMP = 0.05, 0.03     # CI runs: the schedule's shape, not a settled drop
THETA_TARGET = 65.0


def settle(sim, ring_time=RING_TIME, damp_time=DAMP_TIME, mu_ring=MU_RING, mu_final=MU_STATICS, stages=10,
           start_time=None, progress=None, progress_every=200):
    """Brings a wetting drop to its most stable state: `ring_time` [s] at the low viscosity
    `mu_ring` (water's), then `damp_time` [s] in which mu rises geometrically to `mu_final` in
    `stages` steps, where it stays for the measurement.

    Why not settle at mu_final from the start: the contact line of this model has hysteresis,
    and an overdamped drop freezes at the first pinned state it reaches. Measured on 0.2 mL at
    dx = 0.5 mm, mu = 0.05 Pa s throughout: a drop started as a 35 deg cap froze at 2.39 mm, one
    started at 66.4 deg at 2.76 mm (12 % and 1 % from the Young-Laplace 2.73 mm). Ringing at
    1e-3 Pa s, the two starts end within 0.6 % of each other (2.67 and 2.69 mm after 0.8 s):
    the oscillation shakes the contact line loose, as a vibrated plate does for a real drop
    (the "most stable" angle of vibrated-drop experiments), and the slow rise of mu then lets
    the ringing die without freezing it at a swing.

    The schedule counts from `start_time` [s] (default: the simulation's time now). A simulation
    resumed from a checkpoint part-way (Simulation.resume) and given the schedule's original
    start skips the stages already run and continues the one it was in, at its viscosity.
    `progress(sim, schedule_end)` is called every `progress_every` steps and at each stage's end
    (schedule_end: the time [s] the whole schedule ends at; run_drop prints the drop's ETA from
    it); the steps are the same as without it. Returns the simulation."""
    if not (ring_time >= 0 and damp_time >= 0 and mu_ring > 0 and mu_final > 0 and stages >= 1):
        raise CaseError(f"settle: ring_time = {ring_time!r} s, damp_time = {damp_time!r} s, mu_ring = {mu_ring!r}, "
                        f"mu_final = {mu_final!r} Pa s, stages = {stages!r}", key="settle", value="see message",
                        allowed="times >= 0, viscosities > 0, stages >= 1")
    t = sim.engine.time if start_time is None else float(start_time)
    stage_ends = [t + ring_time] + [t + ring_time + damp_time * k / stages for k in range(1, stages + 1)]
    stage_mus = [mu_ring] + [mu_final if k == stages else mu_ring * (mu_final / mu_ring) ** (k / stages)
                             for k in range(1, stages + 1)]
    for t_end, mu in zip(stage_ends, stage_mus):
        if sim.engine.time < t_end * (1 - 1e-14):     # stages a resumed run has done are skipped
            sim.set_viscosity(mu)
            sim.run(t_end=t_end, every=progress_every,
                    callback=None if progress is None else lambda s: progress(s, stage_ends[-1]))
    sim.set_viscosity(mu_final)      # also where damp_time = 0 ran no stage
    return sim


def cap_angle_deg(height, volume):
    """Contact angle [deg] of a spherical cap of `height` and `volume`."""
    a2 = (6.0 * volume / (np.pi * height) - height * height) / 3.0
    if a2 <= 0:
        return 180.0
    return float(np.degrees(2.0 * np.arctan(height / np.sqrt(a2))))


def cap_centroid_ratio(theta_deg):
    """Centroid height above the base over V^(1/3) of a spherical cap of contact angle theta.
    With c = cos(theta), sphere radius R: z_c / R = 3 (1 + c)^2 / (4 (2 + c)) - c and
    V = (pi R^3 / 3)(2 + c)(1 - c)^2. It rises monotonically from 0 (a film) to 0.62 (a sphere)."""
    c = np.cos(np.radians(theta_deg))
    zc_over_r = 3 * (1 + c) ** 2 / (4 * (2 + c)) - c
    v_over_r3 = np.pi / 3 * (2 + c) * (1 - c) ** 2
    return zc_over_r / v_over_r3 ** (1 / 3)


def cap_angle_from_centroid(centroid_height, volume):
    """Contact angle [deg] of the spherical cap whose centroid is `centroid_height` above its base."""
    target = centroid_height / volume ** (1 / 3)
    lo, hi = 0.5, 179.5
    if target <= cap_centroid_ratio(lo):
        return lo
    if target >= cap_centroid_ratio(hi):
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if cap_centroid_ratio(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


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


def run_ratio(ratio, dx=drops.LOW_RES["dx"], ring_time=RING_TIME, damp_time=DAMP_TIME, free_steps=FREE_STEPS,
              radius=RADIUS, gravity=0.0, dump_directory="", **overrides):
    """One sessile drop at s_sf = ratio * s_ff (gravity [m/s^2] along -z), settled by `settle`
    (ring_time, damp_time [s]) and measured over `free_steps` at MU_STATICS; returns its row.
    `overrides` are Physics keywords (s_ff=..., c0=...) replacing the low-res set's."""
    base = drops.low_res_physics(dx, **overrides)
    s_ff = float(base.get("s_ff"))
    overrides = {k: v for k, v in overrides.items() if k != "s_sf"}
    physics = drops.low_res_physics(dx, **{**overrides, "s_sf": ratio * s_ff, "body_force": (0.0, 0.0, -gravity)})
    gap = 0.5 * dx
    row = {"ratio_s_sf_over_s_ff": ratio, "s_ff": s_ff, "s_sf": ratio * s_ff, "dx": dx, "gravity_m_s2": gravity,
           "radius_m": radius}
    t0 = time.perf_counter()
    try:
        sim, eq = drops.free_drop(physics, radius, wall_below=gap, margin_h=6.0, dump_directory=dump_directory)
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
                   steps=sim.engine.step_count, theta_deg=float(np.mean(angles[len(angles) // 2:])),
                   theta_std_deg=float(np.std(angles[len(angles) // 2:])), height_m=height,
                   bond_pair_estimate=bond, error_rel=float(np.mean(cap_err[len(cap_err) // 2:])), nn_min_dx=nn["min"] / dx, nn_p01_dx=nn["p01"] / dx,
                   bounce_backs=sim.engine.bounce_backs)
    except (CaseError, SimulationError) as err:
        row.update(status="stopped", message=str(err), steps=0)
    row["wall_s"] = time.perf_counter() - t0
    return row


def ratio_for_angle(runs, theta=THETA_TARGET):
    """s_sf / s_ff giving `theta` by linear interpolation in a table that falls with the ratio."""
    pts = sorted((r["ratio_s_sf_over_s_ff"], r["theta_deg"]) for r in runs if r["status"] == "ran")
    for (x0, t0), (x1, t1) in zip(pts, pts[1:]):
        if (t0 - theta) * (t1 - theta) <= 0 and t0 != t1:
            return float(x0 + (theta - t0) * (x1 - x0) / (t1 - t0))
    return None


def contact_angle(out_dir, quick=False, plot=True, ratios=RATIOS):
    ratios = (0.3,) if quick else ratios
    ring, damp = (QUICK_RING, QUICK_DAMP) if quick else (RING_TIME, DAMP_TIME)
    free = 100 if quick else FREE_STEPS
    runs = []
    for q in ratios:
        r = run_ratio(q, ring_time=ring, damp_time=damp, free_steps=free, dump_directory=out_dir)
        runs.append(r)
        report.progress("contact-angle", f"s_sf/s_ff = {q:g}", r, lambda r: (
            f"theta = {r['theta_deg']:.1f} +- {r['theta_std_deg']:.1f} deg, {r['fluid_particles']} fluid particles, "
            f"{r['steps']} steps, {r['wall_s']:.1f} s, cap error {r['error_rel']:.3f}, nn p01 {r['nn_p01_dx']:.2f} dx"))
    ran = [r for r in runs if r["status"] == "ran"]
    thetas = [r["theta_deg"] for r in ran]
    monotone = len(ran) == len(runs) and all(b <= a + 1.0 for a, b in zip(thetas, thetas[1:]))  # 1 deg noise
    q65 = ratio_for_angle(runs)
    rep = {"case": "contact-angle", "setup": {"radius_m": RADIUS, "dx": drops.LOW_RES["dx"], "ring_time_s": ring, "damp_time_s": damp,
                                              "mu_ring_pa_s": MU_RING, "mu_pa_s": MU_STATICS,
                                              "free_steps": free, "gravity_m_s2": 0.0, "parameters": "low-res set"},
           "runs": runs, "monotone": bool(monotone), "ratio_for_65_deg": q65, "quick": quick,
           "pass": bool(monotone and (quick or q65 is not None))}
    print(f"theta falls monotonically with s_sf/s_ff: {monotone}; s_sf/s_ff for {THETA_TARGET:g} deg: {q65}")

    def figure(path):
        import matplotlib.pyplot as plt

        fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
        a.plot([r["ratio_s_sf_over_s_ff"] for r in ran], thetas, "o-")
        a.axhline(THETA_TARGET, color="k", lw=0.8)
        a.set_xlabel("s_sf / s_ff")
        a.set_ylabel("contact angle [deg]")
        a.set_title("spherical-cap angle of small sessile drops")
        b.plot([r["wall_s"] for r in ran], [r["theta_std_deg"] for r in ran], "o")
        b.set_xlabel("wall time [s]")
        b.set_ylabel("angle fluctuation [deg]")
        report.save_figure(fig, path)

    report.write(out_dir, "contact-angle", rep, figure if plot else None)
    return rep
