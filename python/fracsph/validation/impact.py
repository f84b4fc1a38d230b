"""A drop hitting the plate (issue 22's extreme case): a 0.1 mL water drop at 1 and 2 m/s onto a
horizontal PMMA-like plate (Weber ~80 and ~320), with the shipped calibration and the default
watches; does it spread and recoil without a guard, and how far does it spread?

The maximum spreading ratio D_max / D_0 is compared with the correlation of Laan, de Bruin,
Bartolo, Josserand & Bonn (2014, Phys. Rev. Applied 2, 044018),

    D_max / D_0 = Re^(1/5) P^(1/2) / (A + P^(1/2)),   P = We Re^(-2/5),   A = 1.24,

with We = rho U^2 D_0 / sigma and Re = rho U D_0 / mu of water (sigma = 0.072 N/m), and, as a
second reference, with Clanet, Beguin, Richard & Quere (2004, J. Fluid Mech. 517, 199):
D_max / D_0 = 0.9 We^(1/4). D is the wetted footprint's diameter (the largest connected body's fluid within one
spacing of the plate: the mean of its x and y extents plus a spacing), sampled every SAMPLE_STEPS steps;
D_max is the largest running median over SMOOTH_SAMPLES samples.
The bar: within SPREAD_BAR of Laan et al. at the finest resolution, at both speeds, with no guard
firing. Each run is made twice: with the default watches (the verdict's), and with the Mach guard
off, so that the spread of a run that left the weakly compressible regime is still measured.

    fracsph validate impact --out DIR            # dx = 0.5 and 0.25 mm
    fracsph validate impact --out DIR --quick    # 1 m/s at 0.5 mm (CI)
"""
from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import median_filter

from .. import Domain, Neighbors, Output, Physics, Simulation, flowmodes
from ..materials import DEFAULT_CALIBRATION, calibrated
from ..provenance import core_build
from ..references import G
from . import report

CALIBRATION = DEFAULT_CALIBRATION
SIGMA = 0.072
RHO = 998.0
MU = 1.0e-3
VOLUME_ML = 0.1
SPEEDS = (1.0, 2.0)
RESOLUTIONS = (5e-4, 2.5e-4)
SPREAD_BAR = 0.10
SAMPLE_STEPS = 10
SMOOTH_SAMPLES = 5
DURATION_D0_OVER_U = 4.0      # simulated time, in D_0 / U: the spread and the start of the recoil


def drop_diameter(volume_ml=VOLUME_ML):
    return (6.0 * volume_ml * 1e-6 / math.pi) ** (1.0 / 3.0)


def laan(speed, d0=None):
    """D_max / D_0 of Laan et al. (2014)."""
    d0 = d0 or drop_diameter()
    we, re = RHO * speed ** 2 * d0 / SIGMA, RHO * speed * d0 / MU
    p = we * re ** (-0.4)
    return re ** 0.2 * math.sqrt(p) / (1.24 + math.sqrt(p))


def clanet(speed, d0=None):
    """D_max / D_0 of Clanet et al. (2004)."""
    d0 = d0 or drop_diameter()
    return 0.9 * (RHO * speed ** 2 * d0 / SIGMA) ** 0.25


def build(dx, speed, guarded=True, dump_directory="", calibration=CALIBRATION):
    """The plate and the falling drop of the stored calibration `calibration`; guard dumps go to
    `dump_directory` (the case's folder)."""
    d0 = drop_diameter()
    half = 0.5 * math.ceil(3.0 * laan(speed) * d0 / dx) * dx        # the plate: 3 D_max(Laan) across
    kw = {**calibrated(calibration, dx=dx), "body_force": (0.0, 0.0, -G)}
    sim = Simulation(physics=Physics(**kw),
                     domain=Domain(lower=(-half, -half, -3 * dx), upper=(half, half, 2.0 * d0 + 4 * dx),
                                   periodic=(True, True, False), outflow_upper=(False, False, True)),
                     neighbors=None if guarded else Neighbors(mach_limit=0.0),
                     output=Output(quiet=True, dump_directory=str(dump_directory)))
    sim.add_wall_plate(axis=2, at=0.0, facing=1)
    sim.add_fluid_sphere(center=(0.0, 0.0, 0.5 * d0 + 1.5 * dx), radius=0.5 * d0, velocity=(0.0, 0.0, -speed))
    return sim, d0


def footprint(sim, dx):
    """The wetted footprint's diameter [m]; a footprint that reaches across the periodic plate
    is reported as the plate's width (the run then says `reached_edge`)."""
    p = sim.fluid.position
    lo, hi = np.asarray(sim.domain.get("lower")), np.asarray(sim.domain.get("upper"))
    # The largest connected body: particles splashed off it are not its footprint.
    labels, _ = flowmodes.components(p, 1.5 * dx, period=(hi[0] - lo[0], hi[1] - lo[1], 0))
    low = p[(labels == np.bincount(labels).argmax()) & (p[:, 2] < dx)]
    if len(low) == 0:
        return 0.0
    return 0.5 * (np.ptp(low[:, 0]) + np.ptp(low[:, 1])) + dx


def run_one(dx, speed, guarded=True, dump_directory="", calibration=CALIBRATION):
    sim, d0 = build(dx, speed, guarded, dump_directory, calibration)
    t_end = DURATION_D0_OVER_U * d0 / speed
    history = {"t": [], "D_over_D0": []}

    def sample(s):
        history["t"].append(s.time)
        history["D_over_D0"].append(footprint(s, dx) / d0)

    ended = report.run_guarded(lambda: sim.run(t_end=t_end, callback=sample, every=SAMPLE_STEPS))
    e = sim.engine
    # A rim that joins or leaves the largest body for one sample flips the footprint: D_max is the
    # maximum of its running median over SMOOTH_SAMPLES samples.
    smooth = median_filter(np.asarray(history["D_over_D0"]), size=SMOOTH_SAMPLES, mode="nearest") \
        if history["t"] else np.zeros(1)
    spread = float(smooth.max())
    k = int(np.argmax(smooth))
    ref = laan(speed, d0)
    return {
        "dx": dx, "speed_m_s": speed, "guarded": guarded, "calibration": calibration, "volume_ml": VOLUME_ML,
        "d0_m": d0, "d0_over_dx": d0 / dx,
        "weber": RHO * speed ** 2 * d0 / SIGMA, "reynolds": RHO * speed * d0 / MU,
        "status": ended.status, "message": ended.message, "guard": ended.guard, "simulated_s": sim.time, "t_end_s": t_end,
        "fluid_particles": e.n_fluid, "particles": e.n_fluid + e.n_walls, "steps": e.step_count, "wall_s": ended.wall_s,
        "spread_max": spread, "t_spread_max_s": history["t"][k] if history["t"] else None,
        "spread_final": history["D_over_D0"][-1] if history["t"] else None,
        "recoiled": bool(history["t"] and history["D_over_D0"][-1] < 0.95 * spread),
        "reached_edge": bool(spread * d0 > 0.9 * (sim.domain.get("upper")[0] - sim.domain.get("lower")[0])),
        "laan": ref, "clanet": clanet(speed, d0), "error_rel": spread / ref - 1.0,
        "max_mach": e.max_mach, "c0_m_s": sim.physics.get("c0"), "history": history, "core_build": core_build(),
    }


def impact(out_dir, quick=False, plot=True, run=run_one, calibration=CALIBRATION):
    """Each speed of SPEEDS at each spacing of RESOLUTIONS (1 m/s at 0.5 mm in the quick run), of
    the stored calibration `calibration`; `run` is one drop (run_one). The finished drops are kept in DIR/impact.partial.json
    (report.Resumable)."""
    # Each run twice: with the default watches (the verdict's), and with the Mach guard off, to
    # measure the spread of a run that has left the weakly compressible regime.
    todo = [(5e-4, 1.0, g) for g in (True, False)] if quick else \
        [(dx, u, g) for dx in RESOLUTIONS for u in SPEEDS for g in (True, False)]
    # Rows kept before they named their calibration ran the shipped one.
    saved = report.Resumable(out_dir, "impact", lambda r: (r.get("calibration", CALIBRATION), r["dx"], r["speed_m_s"],
                                                           r["guarded"]), enabled=not quick)
    runs = saved.run_missing(
        todo, lambda item: (calibration, *item),
        lambda dx, u, guarded: run(dx, u, guarded, dump_directory=out_dir, calibration=calibration),
        lambda dx, u, guarded: f"{u:g} m/s at dx = {dx * 1e3:g} mm" + ("" if guarded else ", Mach guard off"),
        lambda r: (f"D_max/D_0 = {r['spread_max']:.2f} (Laan {r['laan']:.2f}, Clanet {r['clanet']:.2f}; "
                   f"{100 * r['error_rel']:+.1f} %), recoiled {r['recoiled']}, max Mach {r['max_mach']:.2f}, "
                   f"{r['steps']} steps, {r['wall_s']:.0f} s"))
    finest = min(r["dx"] for r in runs)
    at_finest = [r for r in runs if r["dx"] == finest and r["guarded"]]
    passed = bool(all(r["status"] == "ran" and abs(r["error_rel"]) <= SPREAD_BAR for r in at_finest)
                  and {r["speed_m_s"] for r in at_finest} >= (set(SPEEDS) if not quick else {1.0}))
    rep = {"case": "impact",
           "setup": {"calibration": calibration, "volume_ml": VOLUME_ML, "speeds_m_s": list(SPEEDS),
                     "sigma_reference_n_m": SIGMA, "mu_reference_pa_s": MU,
                     "duration": f"{DURATION_D0_OVER_U} D0/U", "footprint": "fluid within one dx of the plate"},
           "bars": {"spread_rel_to_laan": SPREAD_BAR, "note": "at the finest resolution, both speeds, no guard"},
           "runs": runs, "quick": quick, "pass": passed}

    def figure(path):
        fig, (a, b) = report.panels()
        for r in runs:
            h = r["history"]
            a.plot(np.array(h["t"]) * r["speed_m_s"] / r["d0_m"], h["D_over_D0"], "-" if r["guarded"] else "--",
                   label=f"{r['speed_m_s']:g} m/s, dx {r['dx'] * 1e3:g} mm" + ("" if r["guarded"] else ", guard off")
                   + ("" if r["status"] == "ran" else " (stopped)"))
        for u, ls in zip(SPEEDS, ("--", ":")):
            a.axhline(laan(u), color="k", ls=ls, lw=0.8, label=f"Laan et al. 2014, {u:g} m/s")
        report.label(a, "t U / D_0", "D / D_0 (wetted footprint)", "a 0.1 mL drop hitting the plate")
        for r in runs:
            b.loglog(r["wall_s"], max(abs(r["error_rel"]), 1e-3), "o" if r["speed_m_s"] == 1.0 else "s",
                     mfc="k" if r["status"] == "ran" else "none", mec="k")
            b.annotate(f"{r['speed_m_s']:g} m/s, {r['dx'] * 1e3:g} mm", (r["wall_s"], max(abs(r["error_rel"]), 1e-3)),
                       fontsize=7)
        b.axhline(SPREAD_BAR, color="tab:red", lw=0.8)
        report.label(b, "wall time [s]", "|D_max / D_max(Laan) - 1|", "error against run time (open: a guard stopped it)",
                     legend=False)
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot, saved,
                           ["dx", "speed_m_s", "guarded", "status", "spread_max", "laan", "clanet", "error_rel",
                            "recoiled", "max_mach", "steps", "wall_s"])
