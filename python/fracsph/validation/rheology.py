"""A liquid, not a solid, in motion (issue 22 item 6): the decay of a shear wave in the calibrated
water, which tells a liquid from a solid and measures the viscosity the water really has.

A periodic cube of CELLS^3 particles (side L = CELLS dx; no surface, no walls, no gravity) starts
on a jittered lattice, is quenched (Simulation.relax: velocities zeroed every 10 steps for
QUENCH_STEPS) and left at rest for `age` viscous times (its start lattice melts and the motion of
the melt dies down: fracsph validate liquid-structure), then gets the shear wave

    v_x += U sin(k z),   k = 2 pi / L.

In a Newtonian liquid of kinematic viscosity nu = mu / rho0 the wave decays without changing sign,

    a(t) = U exp(-nu k^2 t)                   (d v_x / dt = nu d^2 v_x / dz^2; Lamb 1932, art. 345)

while in a solid of shear modulus G it rings at omega = k sqrt(G / rho) (a standing shear wave). A
Kelvin-Voigt material (spring G and dashpot nu_eff side by side) does both:
a = exp(-gamma t) cos(omega t) with gamma = nu_eff k^2 / 2 and omega^2 = G k^2 / rho - gamma^2.

Measured: the mode's amplitude a(t) = 2 <v_x sin(k z)> over the particles every SAMPLE_STEPS steps
for RUN_VISCOUS_TIMES of the viscous time 1 / (nu k^2). A wave that never changes sign (beyond
CROSSING_LEVEL U) is fitted with U' exp(-gamma t): nu_eff = gamma / k^2, G = 0. One that rings is
fitted with a damped cosine: nu_eff = 2 gamma / k^2, G = rho0 (omega^2 + gamma^2) / k^2. Beside
them the jostling: the rms of v_y and v_z over the wave's run against U (the particles pushing past
each other), and the rest speed, the rms velocity at the end of the rest.

Pass, at every resolution: no ringing and nu_eff within NU_BAR of nu, for the judged calibration
aged AGE_VISCOUS_TIMES. Beside it (not in the verdict): the same water fresh from its quench (age
0), the plain fluid of the same kernel (no pair force: is it the kernel or the pair force?) and
the other stored kernel, h = 3.42 dx.

    fracsph validate shear-wave --out DIR            # dx = 0.5 and 0.25 mm, with the candidates
    fracsph validate shear-wave --out DIR --quick    # 0.5 mm, 10^3 cube, fresh, 300 steps (CI)
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import curve_fit

from .. import Domain, Physics, Simulation, geometry
from ..config import DEFAULT_H_OVER_DX
from ..materials import DEFAULT_CALIBRATION, calibrated
from ..provenance import core_build
from . import report

CALIBRATION = DEFAULT_CALIBRATION
CELLS = 16                    # the cube's side in spacings, one wavelength
QUICK_CELLS = 10
JITTER_DX = 0.05              # seeded uniform jitter of the start lattice, in spacings
QUENCH_STEPS = 600
SPEED_M_S = 0.02              # U: Reynolds number U / (nu k) = 24 at 0.5 mm
AGE_VISCOUS_TIMES = 0.5       # rest before the wave, in viscous times 1 / (nu k^2)
RUN_VISCOUS_TIMES = 0.5       # the wave's run: theory falls to exp(-0.5) = 0.61
QUICK_STEPS = 300
SAMPLE_STEPS = 20
CROSSING_LEVEL = 0.05         # a sign change counts where |a| > this share of U on both sides
NU_BAR = 0.20
MIN_SAMPLES = 5               # fewer samples of the wave are not fitted
RESOLUTIONS = (5e-4, 2.5e-4)
#: Beside the judged water (not in the verdict), at 0.5 mm: (label, calibration or None for the
#: judged one, physics overrides, age in viscous times).
CANDIDATES = (
    ("fresh", None, {}, 0.0),
    ("plain fluid, same kernel", None, {"s_ff": 0.0, "s_sf": 0.0}, AGE_VISCOUS_TIMES),
    (f"plain fluid, h = {DEFAULT_H_OVER_DX:g} dx", None, {"s_ff": 0.0, "s_sf": 0.0, "h_over_dx": DEFAULT_H_OVER_DX},
     AGE_VISCOUS_TIMES),
    ("the h = 3.42 dx calibration", "water-pmma-h3.42", {}, AGE_VISCOUS_TIMES),
)


def decaying(t, a0, gamma):
    return a0 * np.exp(-gamma * t)


def ringing(t, a0, gamma, omega, phase):
    return a0 * np.exp(-gamma * t) * np.cos(omega * t + phase)


def crossings(a, level):
    """Sign changes of `a` counted only between samples beyond +-level (noise near zero is not one)."""
    signs = np.sign(a[np.abs(a) > level])
    return int(np.sum(signs[1:] != signs[:-1]))


def fit_wave(t, a, nu, k, rho):
    """What the mode's history `a` / U at times `t` says: the fitted decay and ringing, the
    effective viscosity and shear modulus (module docstring)."""
    n_cross = crossings(a, CROSSING_LEVEL) if len(t) else None
    gamma_viscous = nu * k * k
    out = {"crossings": n_cross, "gamma_fit": float("nan"), "omega_fit": 0.0, "nu_eff": float("nan"),
           "shear_modulus_pa": 0.0, "fit_rms": float("nan"), "fit": "none"}
    if len(t) < MIN_SAMPLES:
        out.update(fit="too few samples", nu_ratio=float("nan"))
        return out
    try:
        if n_cross == 0:
            popt, _ = curve_fit(decaying, t, a, p0=(1.0, gamma_viscous), bounds=([0.0, 0.0], [3.0, 1e5]))
            out.update(gamma_fit=float(popt[1]), nu_eff=float(popt[1]) / k ** 2, fit="exponential",
                       fit_rms=float(np.sqrt(np.mean((decaying(t, *popt) - a) ** 2))))
        else:
            # The ringing's period from the crossings as the first guess, over the time they were
            # counted in (while |a| > CROSSING_LEVEL), not the whole run.
            counted = t[np.abs(a) > CROSSING_LEVEL]
            omega0 = math.pi * n_cross / max(counted[-1] - counted[0], 1e-30)
            popt, _ = curve_fit(ringing, t, a, p0=(1.0, omega0 / 4.0, omega0, 0.0),
                                bounds=([0.0, 0.0, 0.0, -math.pi], [3.0, 1e5, 1e6, math.pi]), maxfev=20000)
            gamma, omega = float(popt[1]), float(popt[2])
            out.update(gamma_fit=gamma, omega_fit=omega, nu_eff=2.0 * gamma / k ** 2,
                       shear_modulus_pa=rho * (omega ** 2 + gamma ** 2) / k ** 2, fit="damped cosine",
                       fit_rms=float(np.sqrt(np.mean((ringing(t, *popt) - a) ** 2))))
    except (RuntimeError, ValueError) as err:
        out["fit"] = f"failed: {err}"
    out["nu_ratio"] = out["nu_eff"] / nu
    return out


def model_name(overrides):
    """The physics overrides as text, "calibrated" when there are none (report.model_name)."""
    return report.model_name(overrides, unchanged="calibrated")


def run_one(dx, calibration=CALIBRATION, overrides=None, age=AGE_VISCOUS_TIMES, label="judged", quick=False,
            seed=1, cells=None):
    """One shear wave (module docstring) in the water of `calibration` at `dx` with the physics
    `overrides`, after `age` viscous times at rest, in a cube of `cells` spacings (default CELLS;
    QUICK_CELLS in the quick run: a smaller cube is a cheaper screen of candidates, at a shorter
    wavelength); its row."""
    overrides = dict(overrides or {})
    kw = {**calibrated(calibration, dx=dx), "body_force": (0.0, 0.0, 0.0), **overrides}
    cells = cells or (QUICK_CELLS if quick else CELLS)
    side = cells * dx
    k = 2.0 * math.pi / side
    nu = kw["mu"] / kw["rho0"]
    viscous_time = 1.0 / (nu * k * k)
    sim = Simulation(physics=Physics(**kw), domain=Domain(lower=(0, 0, 0), upper=(side, side, side),
                                                           periodic=(True, True, True)))
    start = geometry.lattice_block((0, 0, 0), (side, side, side), dx)
    rng = np.random.default_rng(seed)
    sim.add_fluid_points(start + rng.uniform(-JITTER_DX, JITTER_DX, start.shape) * dx)
    history = {"t": [], "amplitude": [], "jostling": []}
    rest_vrms = float("nan")

    def prepare():
        nonlocal rest_vrms
        sim.relax(steps=QUICK_STEPS if quick else QUENCH_STEPS)
        if age > 0.0:
            sim.run(t_end=sim.time + age * viscous_time)
        v = sim.fluid.velocity.copy()
        rest_vrms = float(np.sqrt(np.mean(np.sum(v * v, axis=1))))
        v[:, 0] += SPEED_M_S * np.sin(k * sim.fluid.position[:, 2])
        sim.set_fluid_velocity(v)

    prepared = report.run_guarded(prepare)
    t_wave = sim.time

    def sample(s):
        p, v = s.fluid.position, s.fluid.velocity
        history["t"].append(s.time - t_wave)
        history["amplitude"].append(float(2.0 * np.mean(v[:, 0] * np.sin(k * p[:, 2])) / SPEED_M_S))
        history["jostling"].append(float(np.sqrt(np.mean(v[:, 1] ** 2 + v[:, 2] ** 2)) / SPEED_M_S))

    ended = prepared
    if prepared.status == "ran":
        sample(sim)
        advance = (lambda: sim.run(steps=QUICK_STEPS, callback=sample, every=SAMPLE_STEPS)) if quick else \
            (lambda: sim.run(t_end=t_wave + RUN_VISCOUS_TIMES * viscous_time, callback=sample, every=SAMPLE_STEPS))
        ended = report.run_guarded(advance)
    t, a = np.array(history["t"]), np.array(history["amplitude"])
    fit = fit_wave(t, a, nu, k, kw["rho0"])
    e = sim.engine
    return {
        "label": label, "dx": dx, "calibration": calibration, "model": model_name(overrides),
        "physics_overrides": overrides, "h_over_dx": kw.get("h_over_dx"), "c0_m_s": kw["c0"], "cells": cells,
        "age_viscous_times": age, "speed_m_s": SPEED_M_S, "k_per_m": k, "nu_m2_s": nu,
        "viscous_time_s": viscous_time, "gamma_viscous": nu * k * k, "status": ended.status,
        "message": prepared.message or ended.message, "rest_vrms_m_s": rest_vrms,
        "jostling_over_u": float(np.mean(history["jostling"][1:])) if len(history["jostling"]) > 1 else float("nan"),
        "amplitude_end": float(a[-1]) if len(a) else float("nan"),
        "theory_end": float(math.exp(-nu * k * k * t[-1])) if len(t) else float("nan"),
        **fit, "liquid": fit["crossings"] == 0, "fluid_particles": e.n_fluid, "steps": e.step_count,
        "wall_s": prepared.wall_s + (ended.wall_s if ended is not prepared else 0.0), "history": history,
        "core_build": core_build(),
    }


def shear_wave(out_dir, quick=False, plot=True, run=run_one, calibration=CALIBRATION):
    """The wave in the stored calibration `calibration` aged AGE_VISCOUS_TIMES at every spacing of
    RESOLUTIONS, and the CANDIDATES beside it at 0.5 mm (the quick run: one fresh wave at 0.5 mm
    for QUICK_STEPS); `run` is one wave (run_one). Finished waves are kept in
    DIR/shear-wave.partial.json (report.Resumable)."""
    if quick:
        todo = [("judged", 5e-4, calibration, (), 0.0)]
    else:
        todo = [("judged", dx, calibration, (), AGE_VISCOUS_TIMES) for dx in RESOLUTIONS]
        todo += [(label, 5e-4, cal or calibration, tuple(sorted(o.items())), age) for label, cal, o, age in CANDIDATES
                 if cal != calibration]
    saved = report.Resumable(out_dir, "shear-wave", report.fields("label", "dx", "calibration", "model",
                                                                  "age_viscous_times"), enabled=not quick)
    runs = saved.run_missing(
        todo, lambda item: (item[0], item[1], item[2], model_name(dict(item[3])), item[4]),
        lambda label, dx, cal, o, age: run(dx, calibration=cal, overrides=dict(o), age=age, label=label, quick=quick),
        lambda label, dx, cal, o, age: f"{label}: {cal}, {model_name(dict(o))}, dx = {dx * 1e3:g} mm, aged {age:g}",
        lambda r: (f"{'liquid' if r['liquid'] else 'rings'}: nu_eff {r['nu_ratio']:.2f} nu, G "
                   f"{r['shear_modulus_pa']:.3g} Pa, amplitude {r['amplitude_end']:.3f} (theory "
                   f"{r['theory_end']:.3f}), jostling {r['jostling_over_u']:.2f} U, {r['steps']} steps, "
                   f"{r['wall_s']:.0f} s"))
    judged = [r for r in runs if r["label"] == "judged"]
    passed = bool(not quick and all(r["status"] == "ran" and r["liquid"] and abs(r["nu_ratio"] - 1.0) <= NU_BAR
                                    for r in judged))
    rep = {"case": "shear-wave",
           "setup": {"calibration": calibration, "cells": QUICK_CELLS if quick else CELLS, "jitter_dx": JITTER_DX,
                     "quench_steps": QUENCH_STEPS, "speed_m_s": SPEED_M_S,
                     "age_viscous_times": AGE_VISCOUS_TIMES, "run_viscous_times": RUN_VISCOUS_TIMES,
                     "wave": "v_x += U sin(k z), k = 2 pi / L, periodic cube, no gravity",
                     "theory": "a(t) = U exp(-nu k^2 t), nu = mu / rho0"},
           "bars": {"nu_rel": NU_BAR, "crossings": 0, "note": "every resolution, the judged water aged"},
           "runs": runs, "quick": quick, "pass": passed}

    def figure(path):
        fig, (a, b) = report.panels()
        for r in runs:
            h = r["history"]
            t = np.array(h["t"]) / r["viscous_time_s"]
            a.plot(t, h["amplitude"], label=f"{r['label']}, dx {r['dx'] * 1e3:g} mm, h {r['h_over_dx']:g} dx")
        tt = np.linspace(0.0, RUN_VISCOUS_TIMES, 50)
        a.plot(tt, np.exp(-tt), "k:", lw=1.2, label="Newtonian liquid, nu = mu / rho0")
        a.axhline(0.0, color="0.7", lw=0.8)
        report.label(a, "t / (1 / nu k^2)", "a(t) / U", "a shear wave in the water")
        for r in runs:
            b.loglog(r["wall_s"], max(abs(r["nu_ratio"] - 1.0), 1e-3), "o" if r["liquid"] else "x",
                     label=f"{r['label']}, dx {r['dx'] * 1e3:g} mm ({'liquid' if r['liquid'] else 'rings'})")
        b.axhline(NU_BAR, color="tab:red", lw=0.8)
        report.label(b, "wall time [s]", "|nu_eff / nu - 1|", "error against run time (x: rings, a solid)")
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot, saved,
                           ["label", "dx", "h_over_dx", "model", "age_viscous_times", "liquid", "nu_ratio",
                            "shear_modulus_pa", "jostling_over_u", "steps", "wall_s"])
