"""Capillary waves on a film (issue 22's "one tension" in motion): a standing wave of wavelength
lambda on a film of depth d on the plate, no gravity, against linear theory:

    omega^2 = (sigma k^3 / rho + g k) tanh(k d)      (inviscid, rigid bottom; g = 0 here)
    a(t) = A exp(-gamma t) sin(omega t),  gamma = 2 nu k^2   (Lamb 1932, art. 348: weak damping)

with sigma the calibration's measured film tension and nu = mu / rho0.

The start: a flat film (periodic in x and, DEPTH_DX spacings deep, in y) is relaxed for
RELAX_STEPS steps and rests REST_PERIODS periods of theory, so that the melt of the start lattice
is over before the wave begins; then every particle gets the velocity of the linear mode whose
surface is flat at t = 0, the potential phi = (A omega / (k sinh k d)) cos(k x) cosh(k z).
Its amplitude is the surface's cos(k x) coefficient from the fluid's mass moment,
a = 2 sum(m z cos k x) / M (exact for an incompressible film, for any flow inside it: no surface
needs finding), sampled every SAMPLE_STEPS steps. A film that has not flattened by then (the
shipped water at 0.5 mm kept 0.39 dx of cos k x) goes on relaxing under the wave; so a twin of the
same prepared film, not kicked, runs beside it (the engine is deterministic at one thread count),
and the wave is the kicked film's amplitude less the twin's. A damped sine (plus a constant) is
fitted to that. The bar judges the restoring frequency omega0 = sqrt(omega_fit^2 + gamma_fit^2)
(a damped oscillator rings at sqrt(omega0^2 - gamma^2)), against the inviscid theory.
The amplitude is lambda / 40, a steepness k A = 0.16: the linear regime. A steeper wave (k A =
0.31) damped three to four times faster in this solver without a pair force (docs/physics.md s6).

Bars at the finest resolution, with the shipped calibration: omega within OMEGA_BAR of theory and
gamma within GAMMA_BAR of 2 nu k^2.

Beside the verdict:
- the other stored calibration (h = 3.42 dx) at 0.5 mm;
- a control per judged wave: the same fluid and wave without the pair force (s_ff = s_sf = 0,
  pressure floor 0), restored by gravity instead (omega^2 = g k tanh k d). It measures the
  solver's own damping of a free-surface wave: the part of the decay that no pair force causes.

    fracsph validate capillary-wave --out DIR            # lambda = 40 spacings at 0.5 and 0.25 mm
    fracsph validate capillary-wave --out DIR --quick    # lambda = 20 spacings at 0.5 mm, 2 periods
"""
from __future__ import annotations

import math
import time

import numpy as np
from scipy.optimize import curve_fit

from .. import Domain, Physics, Simulation, geometry
from ..materials import DEFAULT_CALIBRATION, calibrated
from ..materials import entry as calibration_entry
from ..provenance import core_build
from ..references import G
from . import report

CALIBRATION = DEFAULT_CALIBRATION
DEPTH_DX = 8
SAMPLE_STEPS = 20
RELAX_STEPS = 600
REST_PERIODS = 0.5
MIN_FIT_SAMPLES = 10
GRAVITY = G
OMEGA_BAR = 0.05
GAMMA_BAR = 0.20
CAPILLARY, GRAVITY_CONTROL = "capillary", "gravity, no pair force"
#: (dx, wavelength / dx, film depth / dx, amplitude / dx, periods of theory to run)
RUNS = ((5e-4, 40, 20, 1.0, 4.0), (2.5e-4, 40, 20, 1.0, 4.0))
QUICK_RUNS = ((5e-4, 20, 10, 0.5, 2.0),)
#: Beside the shipped model (not in the verdict): the other stored calibration, with the longer
#: kernel h = 3.42 dx, on the same wave at 0.5 mm.
CANDIDATES = ((5e-4, 40, 20, 1.0, 4.0, "water-pmma-h3.42"),)


def theory(sigma, rho, mu, k, depth, gravity=0.0):
    """(omega [rad/s], gamma [1/s]) of linear theory."""
    return (math.sqrt((sigma * k ** 3 / rho + gravity * k) * math.tanh(k * depth)), 2.0 * mu / rho * k ** 2)


def damped(t, a0, gamma, omega, phase, offset):
    return a0 * np.exp(-gamma * t) * np.cos(omega * t + phase) + offset


def mode_velocity(position, amplitude, omega, k, depth):
    """The velocity of the linear standing mode whose surface is flat at t = 0 and rises as
    amplitude * sin(omega t) cos(k x): u = grad phi, phi = (A omega / (k sinh k d)) cos(k x) cosh(k z),
    with the bottom at z = 0 (divergence-free; w = 0 on the bottom)."""
    c = amplitude * omega / math.sinh(k * depth)
    x, z = position[:, 0], np.clip(position[:, 2], 0.0, None)
    v = np.zeros_like(position)
    v[:, 0] = -c * np.sin(k * x) * np.cosh(k * z)
    v[:, 2] = c * np.cos(k * x) * np.sinh(k * z)
    return v


def surface_amplitude(position, mass, k):
    """The surface's cos(k x) coefficient of a film on z = 0 from its mass moment: for an
    incompressible film of surface d + eta(x), sum(m z cos k x) = rho W (d eta_k L / 2 + O(eta^2)),
    so eta_k = 2 sum(m z cos k x) / M."""
    return float(2.0 * np.sum(mass * position[:, 2] * np.cos(k * position[:, 0])) / np.sum(mass))


def run_one(dx, wavelength_dx, depth_dx, amplitude_dx, periods, calibration=CALIBRATION, restoring=CAPILLARY):
    """One wave (module docstring): `restoring` CAPILLARY (the calibrated water, no gravity) or
    GRAVITY_CONTROL (the same fluid without its pair force, under gravity); its row."""
    control = restoring == GRAVITY_CONTROL
    if restoring not in (CAPILLARY, GRAVITY_CONTROL):
        raise ValueError(f"restoring = {restoring!r}: one of {CAPILLARY!r}, {GRAVITY_CONTROL!r}")
    kw = {**calibrated(calibration, dx=dx), "body_force": (0.0, 0.0, -GRAVITY if control else 0.0)}
    if control:
        kw.update(s_ff=0.0, s_sf=0.0, pressure_floor=0.0)
    sigma = 0.0 if control else calibration_entry(calibration, dx=dx)["sigma_measured"]
    L, D, A = wavelength_dx * dx, depth_dx * dx, amplitude_dx * dx
    k = 2.0 * math.pi / L
    omega_th, gamma_th = theory(sigma, kw["rho0"], kw["mu"], k, D, GRAVITY if control else 0.0)
    started = time.perf_counter()

    def prepared_film():
        sim = Simulation(physics=Physics(**kw),
                         domain=Domain(lower=(0.0, 0.0, -3 * dx), upper=(L, DEPTH_DX * dx, D + A + 10 * dx),
                                       periodic=(True, True, False)))
        sim.add_wall_plate(axis=2, at=0.0, facing=1)
        sim.add_fluid_points(geometry.lattice_block((0.0, 0.0, 0.0), (L, DEPTH_DX * dx, D), dx))
        ended = report.run_guarded(lambda: (sim.relax(steps=RELAX_STEPS),
                                            sim.run(t_end=sim.time + REST_PERIODS * 2.0 * math.pi / omega_th)))
        return sim, ended

    def twin_stopped(guarded):
        """A guard that stopped the un-kicked twin, named as the twin's."""
        stopped = guarded.status != "ran" and guarded.message
        return guarded._replace(message="un-kicked twin: " + guarded.message) if stopped else guarded

    def measured_dx(s):
        return surface_amplitude(s.fluid.position, s.fluid.mass, k) / dx

    def follow(s, t_wave, duration):
        history = {"t": [], "amplitude_dx": []}

        def sample(s):
            history["t"].append(s.time - t_wave)
            history["amplitude_dx"].append(measured_dx(s))

        sample(s)
        ended = report.run_guarded(lambda: s.run(t_end=t_wave + duration, callback=sample, every=SAMPLE_STEPS))
        return history, ended

    sim, prepared = prepared_film()
    twin, twin_prepared = prepared_film() if prepared.status == "ran" else (None, prepared)
    ended = prepared if prepared.status != "ran" else twin_stopped(twin_prepared)
    history, start_dx = {"t": [], "amplitude_dx": [], "kicked_dx": [], "twin_dx": []}, float("nan")
    if ended.status == "ran":
        start_dx = measured_dx(sim)
        sim.set_fluid_velocity(sim.fluid.velocity + mode_velocity(sim.fluid.position, A, omega_th, k, D))
        duration = periods * 2.0 * math.pi / omega_th
        kicked, ended = follow(sim, sim.time, duration)
        # The twin runs as long as the kicked film did (the whole duration unless a guard stopped it).
        rest, rest_ended = follow(twin, twin.time, duration if ended.status == "ran" else kicked["t"][-1])
        if rest_ended.status != "ran":
            # A twin stopped early: the wave only as far as the twin went.
            kept = int(np.searchsorted(kicked["t"], rest["t"][-1], side="right"))
            kicked = {key: values[:kept] for key, values in kicked.items()}
        ended = ended if ended.status != "ran" else twin_stopped(rest_ended)
        # The twin's steps differ from the kicked run's (adaptive dt): its amplitude at their times.
        twin_dx = np.interp(kicked["t"], rest["t"], rest["amplitude_dx"])
        history = {"t": kicked["t"], "amplitude_dx": (np.array(kicked["amplitude_dx"]) - twin_dx).tolist(),
                   "kicked_dx": kicked["amplitude_dx"], "twin_dx": twin_dx.tolist()}
    message = ended.message
    t, a = np.array(history["t"]), np.array(history["amplitude_dx"])
    fit = {"omega": float("nan"), "gamma": float("nan"), "amplitude_dx": float("nan"), "rms_dx": float("nan")}
    if len(t) < MIN_FIT_SAMPLES or t[-1] < 2.0 * math.pi / omega_th:
        message = message or f"too short to fit: {len(t)} samples over {t[-1] if len(t) else 0.0:.3g} s"
    else:
        try:
            # a0 cos(omega t + phase) with phase -pi/2 is the mode's a0 sin(omega t).
            popt, _ = curve_fit(damped, t, a, p0=(amplitude_dx, gamma_th + 1.0, omega_th, -0.5 * math.pi, 0.0),
                                bounds=([0.0, 0.0, 0.2 * omega_th, -math.pi, -amplitude_dx],
                                        [3.0 * amplitude_dx, 1e4, 3.0 * omega_th, math.pi, amplitude_dx]),
                                maxfev=20000)
            fit = {"omega": float(popt[2]), "gamma": float(popt[1]), "amplitude_dx": float(popt[0]),
                   "rms_dx": float(np.sqrt(np.mean((damped(t, *popt) - a) ** 2)))}
        except (RuntimeError, ValueError, TypeError) as err:
            message = message or f"fit failed: {err}"
    omega0 = math.hypot(fit["omega"], fit["gamma"])
    e = sim.engine
    return {
        "dx": dx, "calibration": calibration, "restoring": restoring, "h_over_dx": kw.get("h_over_dx"),
        "wavelength_dx": wavelength_dx, "depth_dx": depth_dx, "amplitude_dx": amplitude_dx, "steepness_ka": k * A,
        "status": ended.status, "message": message, "sigma_n_m": sigma, "gravity_m_s2": GRAVITY if control else 0.0,
        "k_per_m": k, "omega_theory": omega_th, "gamma_viscous": gamma_th, "omega_fit": fit["omega"],
        "gamma_fit": fit["gamma"], "amplitude_fit_dx": fit["amplitude_dx"], "fit_rms_dx": fit["rms_dx"],
        "omega_ratio": fit["omega"] / omega_th, "omega0_ratio": omega0 / omega_th,
        "gamma_ratio": fit["gamma"] / gamma_th, "amplitude_start_dx": start_dx,
        # steps: the kicked film's; wall_s: both films (the kicked one and its twin) and the fit.
        "fluid_particles": e.n_fluid, "steps": e.step_count, "wall_s": time.perf_counter() - started,
        "history": history, "core_build": core_build(),
    }


def capillary_wave(out_dir, quick=False, plot=True, run=run_one, calibration=CALIBRATION):
    """Every wave of RUNS (QUICK_RUNS in the quick run) in the stored calibration `calibration`,
    each beside its gravity control, and the CANDIDATES (not in the quick run); `run` is one wave
    (run_one). The finished waves are kept in DIR/capillary-wave.partial.json (report.Resumable)."""
    setup = {"calibration": calibration, "gravity_judged_wave": 0.0, "depth_periodic_dx": DEPTH_DX,
             "relax_steps": RELAX_STEPS, "rest_periods": REST_PERIODS,
             "start": "a flat film, relaxed and rested, then the linear mode's velocity (flat at t = 0); "
                      "the wave is its amplitude less that of an un-kicked twin of the same film",
             "amplitude": "2 sum(m z cos k x) / M, the surface's cos(k x) coefficient",
             "theory": "omega^2 = (sigma k^3 / rho + g k) tanh(k d), gamma = 2 nu k^2",
             "sigma": "the calibration's measured film tension",
             "control": f"'{GRAVITY_CONTROL}': the same fluid and wave without the pair force (s_ff = s_sf = 0, "
                        f"pressure floor 0) under g = {GRAVITY} m/s^2: the solver's own damping"}
    # A partial file of another setup (an older version of this case) is not resumed.
    saved = report.Resumable(out_dir, "capillary-wave",
                             report.fields("dx", "wavelength_dx", "calibration", "restoring"), enabled=not quick,
                             setup=setup)
    waves = QUICK_RUNS if quick else RUNS
    todo = [(*w, calibration, restoring) for w in waves for restoring in (CAPILLARY, GRAVITY_CONTROL)]
    if not quick:
        todo += [(*c, CAPILLARY) for c in CANDIDATES if c[5] != calibration]
    runs = saved.run_missing(
        todo, lambda item: (item[0], item[1], item[5], item[6]), run,
        lambda dx, lam, d, a, periods, cal, restoring: (f"lambda = {lam} dx, d = {d} dx at dx = {dx * 1e3:g} mm, "
                                                        f"{cal}, {restoring}"),
        lambda r: (f"omega {r['omega_fit']:.1f} rad/s (restoring {r['omega0_ratio']:.3f} of theory), decay "
                   f"{r['gamma_fit']:.2f}/s = {r['gamma_ratio']:.1f} x 2 nu k^2, fit rms {r['fit_rms_dx']:.3f} dx, "
                   f"start {r['amplitude_start_dx']:+.3f} dx, {r['steps']} steps, {r['wall_s']:.0f} s"))
    judged = [r for r in runs if r["calibration"] == calibration and r["restoring"] == CAPILLARY]
    finest = min(judged, key=lambda r: r["dx"])
    passed = bool(finest["status"] == "ran" and abs(finest["omega0_ratio"] - 1.0) <= OMEGA_BAR
                  and abs(finest["gamma_ratio"] - 1.0) <= GAMMA_BAR)
    rep = {"case": "capillary-wave",
           "setup": setup,
           "bars": {"omega_rel": OMEGA_BAR, "gamma_rel": GAMMA_BAR,
                    "note": "at the finest resolution, the capillary wave of the judged calibration; omega is "
                            "the restoring frequency sqrt(omega_fit^2 + gamma_fit^2)"},
           "runs": runs, "quick": quick, "pass": passed}

    def figure(path):
        fig, (a, b) = report.panels()
        for r in runs:
            h = r["history"]
            t = np.array(h["t"])
            line, = a.plot(t * r["omega_theory"] / (2 * math.pi), np.array(h["amplitude_dx"]) / r["amplitude_dx"],
                           "--" if r["restoring"] == GRAVITY_CONTROL else "-",
                           label=f"dx {r['dx'] * 1e3:g} mm, {r['calibration']}, {r['restoring']}")
            a.plot(t * r["omega_theory"] / (2 * math.pi),
                   np.exp(-r["gamma_viscous"] * t) * np.sin(r["omega_theory"] * t), ":", color=line.get_color(), lw=0.9)
        report.label(a, "t / T (theory's period)", "amplitude / imposed (dotted: linear theory)",
                     "a standing wave on a film (dashed: gravity, no pair force)")
        for r in runs:
            tag = f"dx {r['dx'] * 1e3:g} mm, h {r['h_over_dx']:g} dx" + (", gravity" if r["restoring"] != CAPILLARY else "")
            b.loglog(r["wall_s"], abs(r["omega0_ratio"] - 1.0), "o", label=f"omega0, {tag}")
            b.loglog(r["wall_s"], abs(r["gamma_ratio"] - 1.0), "s", label=f"decay, {tag}")
        b.axhline(OMEGA_BAR, color="tab:red", lw=0.8)
        report.label(b, "wall time [s]", "|fit / theory - 1|", "error against run time")
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot, saved,
                           ["dx", "calibration", "restoring", "wavelength_dx", "fluid_particles", "omega0_ratio",
                            "gamma_ratio", "amplitude_start_dx", "fit_rms_dx", "steps", "wall_s"])
