"""Plane Poiseuille and Couette flow between plates (Morris, Fox & Zhu 1997).

Plates at y = 0 and y = L = 1e-3 m, periodic in x and z, nu = 1e-6 m^2/s, rho = 1000 kg/m^3.
Poiseuille: body force F = 1e-4 m/s^2 along x, both plates at rest, v_max = F L^2 / (8 nu).
Couette: no body force, the top plate moves at v0 = 1.25e-5 m/s.
Both start from rest; the analytic transient series is compared at t = 0.0225, 0.045, 0.1125 s and
at t = 1 s (steady within 5e-5 of v_max). Errors are relative to v_max = 1.25e-5 m/s.
"""
from __future__ import annotations

import time

import numpy as np

from .. import Domain, Output, Physics, Simulation
from ..config import DEFAULT_H_OVER_DX
from . import report

L = 1.0e-3
NU = 1.0e-6
RHO = 1000.0
F = 1.0e-4
V0 = 1.25e-5
VMAX = 1.25e-5
TIMES = (0.0225, 0.045, 0.1125, 1.0)
STEADY = 1.0
FIRST_BAR, STEADY_BAR = 0.05, 0.02
C0 = 0.05   # m/s: 4000 v_max; 0.02 let the particle arrangement drift (measured)


def poiseuille_exact(y, t, terms=200):
    v = F / (2 * NU) * y * (L - y)
    for n in range(terms):
        k = 2 * n + 1
        v -= 4 * F * L * L / (NU * np.pi ** 3 * k ** 3) * np.sin(k * np.pi * y / L) * \
            np.exp(-k * k * np.pi ** 2 * NU * t / (L * L))
    return v


def couette_exact(y, t, terms=400):
    v = V0 * y / L
    for n in range(1, terms):
        v += 2 * V0 / (n * np.pi) * (-1) ** n * np.sin(n * np.pi * y / L) * \
            np.exp(-NU * n * n * np.pi ** 2 * t / (L * L))
    return v


def build(n_across, kind, width_cells=6):
    """The channel scene with n_across fluid particles between the plates."""
    dx = L / n_across
    w = width_cells * dx
    body = (F, 0.0, 0.0) if kind == "poiseuille" else (0.0, 0.0, 0.0)
    sim = Simulation(
        physics=Physics(dx=dx, rho0=RHO, c0=C0, mu=NU * RHO, body_force=body),
        domain=Domain(lower=(0.0, -4 * dx, 0.0), upper=(w, L + 4 * dx, w), periodic=(True, False, True)),
        output=Output(quiet=True))
    sim.add_fluid_block(lower=(0.0, 0.0, 0.0), upper=(w, L, w))
    sim.add_wall_plate(axis="y", at=0.0, facing=+1)
    top = (V0, 0.0, 0.0) if kind == "couette" else (0.0, 0.0, 0.0)
    sim.add_wall_plate(axis="y", at=L, facing=-1, velocity=top)
    return sim


def run_one(n_across, kind):
    exact = poiseuille_exact if kind == "poiseuille" else couette_exact
    sim = build(n_across, kind)
    t0 = time.perf_counter()
    errors = {}
    profiles = {}
    for t in TIMES:
        sim.run(t_end=t)
        y = sim.fluid.position[:, 1]
        vx = sim.fluid.velocity[:, 0]
        err = vx - exact(y, t)
        errors[t] = (float(np.max(np.abs(err)) / VMAX), float(np.sqrt(np.mean(err ** 2)) / VMAX))
        order = np.argsort(y)
        profiles[t] = (y[order], vx[order])
    wall = time.perf_counter() - t0
    e = sim.engine
    return {
        "n_across": n_across, "dx": L / n_across, "particles": e.n_fluid + e.n_walls,
        "fluid_particles": e.n_fluid, "steps": e.step_count, "wall_s": wall,
        "error_linf": errors[STEADY][0], "error_l2": errors[STEADY][1],
        "error_linf_at": {f"{t:g}": errors[t][0] for t in TIMES},
        "error_l2_at": {f"{t:g}": errors[t][1] for t in TIMES},
    }, profiles


def _study(kind, out_dir, quick, plot, resolutions=(10, 20, 40), run=run_one):
    resolutions = resolutions[:1] if quick else resolutions
    runs, profiles = [], {}
    for n in resolutions:
        r, profiles[n] = run(n, kind)
        runs.append(r)
        report.progress(kind, f"{n} across", r, lambda r: (
            f"{r['steps']} steps, {r['wall_s']:.1f} s, L-inf {r['error_linf']:.4f} (steady), "
            + ", ".join(f"t={k}: {v:.4f}" for k, v in r["error_linf_at"].items())))
    finest = runs[-1]
    transient_ok = all(v <= FIRST_BAR for k, v in finest["error_linf_at"].items() if float(k) < STEADY)
    passed = finest["error_linf"] <= STEADY_BAR and transient_ok
    rep = {
        "case": kind,
        "setup": {"L_m": L, "nu_m2_s": NU, "rho_kg_m3": RHO, "v_max_m_s": VMAX,
                  "body_force_m_s2": F if kind == "poiseuille" else 0.0,
                  "top_plate_velocity_m_s": V0 if kind == "couette" else 0.0,
                  "periodic_width_dx": 6, "c0_m_s": C0, "h_over_dx": DEFAULT_H_OVER_DX, "times_s": list(TIMES)},
        "bars": {"steady_linf": STEADY_BAR, "transient_linf": FIRST_BAR,
                 "note": "errors relative to v_max; bars apply to the finest resolution"},
        "runs": runs,
        "observed_order": report.observed_order(runs),
        "quick": quick,
        "pass": bool(passed),
    }
    exact = poiseuille_exact if kind == "poiseuille" else couette_exact

    def figure(path):
        fig, (a, b) = report.panels()
        yy = np.linspace(0, L, 200)
        n = resolutions[-1]
        for t in TIMES:
            a.plot(exact(yy, t) * 1e6, yy * 1e3, "k-", lw=0.8)
            y, v = profiles[n][t]
            a.plot(v * 1e6, y * 1e3, ".", ms=2, label=f"t = {t:g} s")
        report.label(a, "v_x [um/s]", "y [mm]", f"{kind}: {n} particles across (lines: analytic)")
        w = [r["wall_s"] for r in runs]
        b.loglog(w, [r["error_linf"] for r in runs], "o-", label="L-inf (steady)")
        b.loglog(w, [r["error_l2"] for r in runs], "s-", label="L2 (steady)")
        for r in runs:
            b.annotate(f"{r['n_across']}", (r["wall_s"], r["error_linf"]), fontsize=7)
        report.label(b, "wall time [s]", "error / v_max", "error against run time")
        report.save_figure(fig, path)

    print(f"observed order {rep['observed_order']}")
    return report.conclude(out_dir, rep, figure, plot,
                           columns=["n_across", "particles", "steps", "wall_s", "error_linf", "error_l2"])


def poiseuille(out_dir, quick=False, plot=True, run=run_one):
    """Plane Poiseuille flow at 10, 20, 40 particles across (10 in the quick run); `run` is one
    channel (run_one)."""
    return _study("poiseuille", out_dir, quick, plot, run=run)


def couette(out_dir, quick=False, plot=True, run=run_one):
    """Plane Couette flow at 10, 20, 40 particles across (10 in the quick run); `run` is one
    channel (run_one)."""
    return _study("couette", out_dir, quick, plot, run=run)
