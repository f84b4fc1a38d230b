"""Capillary waves on a film (issue 22's "one tension" in motion): a standing wave of wavelength
lambda on a film of depth d on the plate, no gravity, started at rest with its surface at
d + A cos(k x); its amplitude against time, against linear theory:

    omega^2 = sigma k^3 tanh(k d) / rho          (inviscid, rigid bottom)
    a(t) = A exp(-gamma t) cos(omega t),  gamma = 2 nu k^2   (Lamb 1932, art. 348: weak damping)

with sigma the calibration's measured film tension and nu = mu / rho0. The amplitude is the
cos(k x) Fourier coefficient of the surface height, the highest particle of each dx column of
the film (periodic in x and, DEPTH_DX spacings deep, in y), sampled every SAMPLE_STEPS steps; a
damped cosine (plus a constant) is fitted to it. Bars at the finest resolution: omega within
OMEGA_BAR of theory and gamma within GAMMA_BAR of 2 nu k^2, with the shipped calibration; the
other stored calibration (h = 3.42 dx) runs beside it at 0.5 mm.

    fracsph validate capillary-wave --out DIR            # lambda = 40 spacings at 0.5 and 0.25 mm
    fracsph validate capillary-wave --out DIR --quick    # lambda = 20 spacings at 0.5 mm, 2 periods
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import curve_fit

from .. import Domain, Physics, Simulation, geometry
from ..materials import DEFAULT_CALIBRATION, calibrated
from ..materials import entry as calibration_entry
from ..provenance import core_build
from . import report

CALIBRATION = DEFAULT_CALIBRATION
DEPTH_DX = 8
SAMPLE_STEPS = 20
OMEGA_BAR = 0.05
GAMMA_BAR = 0.20
#: (dx, wavelength / dx, film depth / dx, amplitude / dx, periods of theory to run)
RUNS = ((5e-4, 40, 20, 2.0, 4.0, CALIBRATION), (2.5e-4, 40, 20, 2.0, 4.0, CALIBRATION))
QUICK_RUNS = ((5e-4, 20, 10, 1.0, 2.0, CALIBRATION),)
#: Beside the shipped model (not in the verdict): the other stored calibration, with the longer
#: kernel h = 3.42 dx, on the same wave at 0.5 mm.
CANDIDATES = ((5e-4, 40, 20, 2.0, 4.0, "water-pmma-h3.42"),)


def theory(sigma, rho, mu, k, depth):
    """(omega [rad/s], gamma [1/s]) of linear theory."""
    return math.sqrt(sigma * k ** 3 * math.tanh(k * depth) / rho), 2.0 * mu / rho * k ** 2


def damped(t, a0, gamma, omega, phase, offset):
    return a0 * np.exp(-gamma * t) * np.cos(omega * t + phase) + offset


def run_one(dx, wavelength_dx, depth_dx, amplitude_dx, periods, calibration=CALIBRATION):
    kw = {**calibrated(calibration, dx=dx), "body_force": (0.0, 0.0, 0.0)}
    sigma = calibration_entry(calibration, dx=dx)["sigma_measured"]
    L, D, A = wavelength_dx * dx, depth_dx * dx, amplitude_dx * dx
    k = 2.0 * math.pi / L
    omega_th, gamma_th = theory(sigma, kw["rho0"], kw["mu"], k, D)
    sim = Simulation(physics=Physics(**kw),
                     domain=Domain(lower=(0.0, 0.0, -3 * dx), upper=(L, DEPTH_DX * dx, D + A + 10 * dx),
                                   periodic=(True, True, False)))
    sim.add_wall_plate(axis=2, at=0.0, facing=1)
    pts = geometry.lattice_block((0.0, 0.0, 0.0), (L, DEPTH_DX * dx, D + 2 * A + dx), dx)
    sim.add_fluid_points(pts[pts[:, 2] < D + A * np.cos(k * pts[:, 0])])
    centres = (np.arange(wavelength_dx) + 0.5) * dx
    history = {"t": [], "amplitude_dx": []}

    def sample(s):
        p = s.fluid.position
        cols = np.clip(np.floor(np.mod(p[:, 0], L) / dx).astype(int), 0, wavelength_dx - 1)
        top = np.full(wavelength_dx, -np.inf)
        np.maximum.at(top, cols, p[:, 2])
        history["t"].append(s.time)
        history["amplitude_dx"].append(float(2.0 / wavelength_dx * np.sum((top - top.mean()) * np.cos(k * centres)) / dx))

    sample(sim)
    ended = report.run_guarded(lambda: sim.run(t_end=periods * 2.0 * math.pi / omega_th, callback=sample,
                                               every=SAMPLE_STEPS))
    message = ended.message
    t, a = np.array(history["t"]), np.array(history["amplitude_dx"])
    fit = {"omega": float("nan"), "gamma": float("nan"), "rms_dx": float("nan")}
    try:
        popt, _ = curve_fit(damped, t, a, p0=(amplitude_dx, gamma_th + 1.0, omega_th, 0.0, 0.0),
                            bounds=([0.0, 0.0, 0.2 * omega_th, -math.pi, -amplitude_dx],
                                    [3.0 * amplitude_dx, 1e4, 3.0 * omega_th, math.pi, amplitude_dx]), maxfev=20000)
        fit = {"omega": float(popt[2]), "gamma": float(popt[1]), "amplitude_dx": float(popt[0]),
               "rms_dx": float(np.sqrt(np.mean((damped(t, *popt) - a) ** 2)))}
    except (RuntimeError, ValueError) as err:
        message = message or f"fit failed: {err}"
    e = sim.engine
    return {
        "dx": dx, "calibration": calibration, "h_over_dx": kw.get("h_over_dx"), "wavelength_dx": wavelength_dx,
        "depth_dx": depth_dx, "amplitude_dx": amplitude_dx,
        "status": ended.status, "message": message, "sigma_n_m": sigma, "k_per_m": k,
        "omega_theory": omega_th, "gamma_viscous": gamma_th, "omega_fit": fit["omega"], "gamma_fit": fit["gamma"],
        "fit_rms_dx": fit["rms_dx"], "omega_ratio": fit["omega"] / omega_th, "gamma_ratio": fit["gamma"] / gamma_th,
        "fluid_particles": e.n_fluid, "steps": e.step_count, "wall_s": ended.wall_s, "history": history,
        "core_build": core_build(),
    }


def capillary_wave(out_dir, quick=False, plot=True, run=run_one, calibration=CALIBRATION):
    """Every wave of RUNS and CANDIDATES (QUICK_RUNS in the quick run), RUNS and QUICK_RUNS of the
    stored calibration `calibration`; `run` is one (run_one).
    The finished waves are kept in DIR/capillary-wave.partial.json (report.Resumable)."""
    saved = report.Resumable(out_dir, "capillary-wave", report.fields("dx", "wavelength_dx", "calibration"),
                             enabled=not quick)
    judged = [(*r[:5], calibration) for r in (QUICK_RUNS if quick else RUNS)]
    runs = saved.run_missing(
        judged if quick else judged + [c for c in CANDIDATES if c[5] != calibration],
        lambda item: (item[0], item[1], item[5]), run,
        lambda dx, lam, d, a, periods, cal: f"lambda = {lam} dx, d = {d} dx at dx = {dx * 1e3:g} mm, {cal}",
        lambda r: (f"omega {r['omega_fit']:.1f} rad/s = {r['omega_ratio']:.3f} of theory, decay {r['gamma_fit']:.2f}/s = "
                   f"{r['gamma_ratio']:.1f} x 2 nu k^2, fit rms {r['fit_rms_dx']:.2f} dx, {r['steps']} steps, "
                   f"{r['wall_s']:.0f} s"))
    finest = min((r for r in runs if r["calibration"] == calibration), key=lambda r: r["dx"])
    passed = bool(finest["status"] == "ran" and abs(finest["omega_ratio"] - 1.0) <= OMEGA_BAR
                  and abs(finest["gamma_ratio"] - 1.0) <= GAMMA_BAR)
    rep = {"case": "capillary-wave",
           "setup": {"calibration": calibration, "gravity": 0.0, "depth_periodic_dx": DEPTH_DX,
                     "theory": "omega^2 = sigma k^3 tanh(k d) / rho, gamma = 2 nu k^2",
                     "sigma": "the calibration's measured film tension"},
           "bars": {"omega_rel": OMEGA_BAR, "gamma_rel": GAMMA_BAR, "note": "at the finest resolution"},
           "runs": runs, "quick": quick, "pass": passed}

    def figure(path):
        fig, (a, b) = report.panels()
        for r in runs:
            h = r["history"]
            t = np.array(h["t"])
            line, = a.plot(t * r["omega_theory"] / (2 * math.pi), h["amplitude_dx"],
                           label=f"dx {r['dx'] * 1e3:g} mm, lambda {r['wavelength_dx']} dx, {r['calibration']}")
            a.plot(t * r["omega_theory"] / (2 * math.pi),
                   r["amplitude_dx"] * np.exp(-r["gamma_viscous"] * t) * np.cos(r["omega_theory"] * t), ":",
                   color=line.get_color(), lw=0.9)
        report.label(a, "t / T (theory's period)", "amplitude / dx (dotted: linear theory)",
                     "a standing capillary wave on a film")
        for r in runs:
            tag = f"dx {r['dx'] * 1e3:g} mm, h {r['h_over_dx']:g} dx"
            b.loglog(r["wall_s"], abs(r["omega_ratio"] - 1.0), "o", label=f"omega, {tag}")
            b.loglog(r["wall_s"], abs(r["gamma_ratio"] - 1.0), "s", label=f"decay, {tag}")
        b.axhline(OMEGA_BAR, color="tab:red", lw=0.8)
        report.label(b, "wall time [s]", "|fit / theory - 1|", "error against run time")
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot, saved,
                           ["dx", "calibration", "wavelength_dx", "fluid_particles", "omega_ratio", "gamma_ratio",
                            "fit_rms_dx", "steps", "wall_s"])
