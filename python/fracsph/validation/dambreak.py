"""The collapse of a water column without surface tension (issue 22's "no cohesion" bar): a column
of width a and height 2 a released against a wall at x = 0 on a floor, quasi-2-D (periodic and
DEPTH_DX spacings deep in y), its surge front Z = x_front / a against T = t sqrt(2 g / a), with
the measurements of Martin & Moyce (1952, Phil. Trans. R. Soc. A 244, 312; a = 2.25 in) and
Koshizuka & Oka (1996, Nucl. Sci. Eng. 123, 421), read from their figures
(dam_break_reference.csv beside this file, with its source).

The model is the paper's without a pair force: Wendland C2 at h = 3.42 dx, Tait with
c0 = 10 sqrt(2 g a) (Mach ~0.1 at the front's speed), water's viscosity, the walls' no-slip
and bounce-back, and the EOS clamped at physics.pressure_floor = 0: a free surface without
cohesion has a kernel-deficient summation density, and the negative Tait pressure there is a
tension the physics does not have (without the clamp 17-21 % of this column pairs).

The front is the largest connected body's farthest particle plus half a spacing (spray ahead of
it is not the surge). Bars, at the finest resolution: the front within FRONT_BAR of every
reference point with T in TIME_WINDOW, and the pairing watch's fraction under
PAIRING_BAR throughout.

    fracsph validate dam-break --out DIR            # a/dx = 20 and 40
    fracsph validate dam-break --out DIR --quick    # a/dx = 10 (CI)
"""
from __future__ import annotations

import csv
import math
import os
import time

import numpy as np

from .. import Domain, Physics, Simulation, flowmodes
from ..errors import SimulationError
from . import report

G = 9.81
COLUMN_WIDTH = 2.25 * 0.0254          # a [m], Martin & Moyce's larger column
DEPTH_DX = 8                          # spacings of the periodic depth
TANK_LENGTH = 5.0                     # in a: the floor reaches 5 a (an outflow face beyond)
T_END = 3.2                           # in T = t sqrt(2 g / a)
SAMPLE_T = 0.1
TIME_WINDOW = (1.5, 3.0)
FRONT_BAR = 0.10
PAIRING_BAR = 0.01
RESOLUTIONS = (20, 40)                # a / dx
QUICK_RESOLUTIONS = (10,)
LINK_OVER_DX = 1.5


def reference(path=None):
    """{source: (T array, Z array)} of dam_break_reference.csv (Martin & Moyce's a = 2.25 in)."""
    path = path or os.path.join(os.path.dirname(__file__), "dam_break_reference.csv")
    rows = {}
    with open(path) as f:
        for row in csv.DictReader(line for line in f if not line.startswith("#")):
            if row["source"] == "martin_moyce" and row["a_in"] != "2.25":
                continue
            rows.setdefault(row["source"], []).append((float(row["T"]), float(row["Z"])))
    return {k: (np.array([t for t, _ in v]), np.array([z for _, z in v])) for k, v in rows.items()}


def build(a_over_dx):
    a = COLUMN_WIDTH
    dx = a / a_over_dx
    c0 = 10.0 * math.sqrt(2.0 * G * a)
    physics = Physics(dx=dx, rho0=1000.0, c0=c0, mu=1e-3, h_over_dx=3.42, body_force=(0.0, 0.0, -G),
                      pressure_floor=0.0)
    depth = DEPTH_DX * dx
    layers = 3
    domain = Domain(lower=(-layers * dx, 0.0, -layers * dx), upper=(TANK_LENGTH * a, depth, 3.0 * a),
                    periodic=(False, True, False), outflow_upper=(True, False, True))
    sim = Simulation(physics=physics, domain=domain)
    sim.add_wall_plate(axis=2, at=0.0, facing=1, layers=layers, lower=(-layers * dx, 0.0, -layers * dx),
                       upper=(TANK_LENGTH * a, depth, 0.0))
    sim.add_wall_plate(axis=0, at=0.0, facing=1, layers=layers, lower=(-layers * dx, 0.0, 0.0),
                       upper=(0.0, depth, 3.0 * a))
    sim.add_fluid_block(lower=(0.0, 0.0, 0.0), upper=(a, depth, 2.0 * a))
    return sim, dx


def front(sim, dx):
    """The largest connected body's farthest x plus dx/2 [m]."""
    p = sim.fluid.position
    labels, _ = flowmodes.components(p, LINK_OVER_DX * dx, period=(0, float(sim.domain.get("upper")[1]), 0))
    body = labels == np.bincount(labels).argmax()
    return float(p[body, 0].max()) + 0.5 * dx


def run_one(a_over_dx, t_end=T_END):
    sim, dx = build(a_over_dx)
    a = COLUMN_WIDTH
    t_scale = math.sqrt(a / (2.0 * G))
    history = {"T": [0.0], "Z": [front(sim, dx) / a], "paired": [0.0]}
    t0 = time.perf_counter()
    status, message = "ran", ""
    try:
        for k in range(1, int(round(t_end / SAMPLE_T)) + 1):
            sim.run(t_end=k * SAMPLE_T * t_scale)
            history["T"].append(sim.time / t_scale)
            history["Z"].append(front(sim, dx) / a)
            history["paired"].append(float(sim.engine.collapsed_fraction))
    except SimulationError as err:
        status, message = "stopped", str(err)
    wall = time.perf_counter() - t0
    e = sim.engine
    errors = {}
    for source, (T, Z) in reference().items():
        inside = (T >= TIME_WINDOW[0]) & (T <= TIME_WINDOW[1]) & (T <= history["T"][-1])
        z_sim = np.interp(T[inside], history["T"], history["Z"])
        errors[source] = {"T": T[inside].tolist(), "Z_reference": Z[inside].tolist(), "Z": z_sim.tolist(),
                          "error_rel": ((z_sim - Z[inside]) / Z[inside]).tolist()}
    worst = max((abs(x) for v in errors.values() for x in v["error_rel"]), default=float("nan"))
    return {
        "a_over_dx": a_over_dx, "dx": dx, "a_m": a, "c0_m_s": sim.physics.get("c0"), "status": status, "message": message,
        "fluid_particles": e.n_fluid, "particles": e.n_fluid + e.n_walls, "steps": e.step_count, "wall_s": wall,
        "error_linf": worst, "errors": errors, "max_paired_fraction": max(history["paired"]),
        "max_mach": e.max_mach, "history": history, "core_build": report.core_build(),
    }


def dam_break(out_dir, quick=False, plot=True, resolutions=None):
    resolutions = resolutions or (QUICK_RESOLUTIONS if quick else RESOLUTIONS)
    saved = report.Resumable(out_dir, "dam-break", lambda r: r["a_over_dx"], enabled=not quick)
    saved.run_missing([(n,) for n in resolutions], lambda item: item[0], run_one, lambda n: f"a/dx = {n}", lambda r: (
        f"front within {100 * r['error_linf']:.1f} % of the references for T in {TIME_WINDOW}, "
        f"paired at most {100 * r['max_paired_fraction']:.2f} %, max Mach {r['max_mach']:.2f}, "
        f"{r['steps']} steps, {r['wall_s']:.0f} s"))
    runs = sorted(saved.runs, key=lambda r: r["a_over_dx"])
    finest = runs[-1]
    passed = bool(finest["status"] == "ran" and finest["error_linf"] <= FRONT_BAR
                  and finest["max_paired_fraction"] <= PAIRING_BAR)
    rep = {
        "case": "dam-break",
        "setup": {"a_m": COLUMN_WIDTH, "column": "a wide, 2 a tall", "depth_dx": DEPTH_DX, "h_over_dx": 3.42,
                  "c0": "10 sqrt(2 g a)", "pressure_floor_pa": 0.0, "mu_pa_s": 1e-3, "time_window_T": list(TIME_WINDOW)},
        "bars": {"front_rel": FRONT_BAR, "paired_fraction": PAIRING_BAR, "note": "at the finest resolution"},
        "runs": runs,
        "observed_order": report.observed_order(runs),
        "quick": quick,
        "pass": passed,
    }

    def figure(path):
        fig, (ax, bx) = report.two_panels()
        for source, (T, Z) in reference().items():
            ax.plot(T, Z, "ks" if source == "martin_moyce" else "k^", mfc="none",
                    label={"martin_moyce": "Martin & Moyce 1952", "koshizuka_oka": "Koshizuka & Oka 1996"}[source])
        for r in runs:
            ax.plot(r["history"]["T"], r["history"]["Z"], "-", label=f"fracsph a/dx = {r['a_over_dx']}")
        ax.axvspan(*TIME_WINDOW, color="0.9")
        ax.set_xlim(0, T_END)
        ax.set_ylim(0.8, 5)
        ax.set_xlabel("T = t sqrt(2 g / a)")
        ax.set_ylabel("Z = front / a")
        ax.set_title("water-column collapse, no surface tension")
        ax.legend(fontsize=7)
        bx.loglog([r["wall_s"] for r in runs], [r["error_linf"] for r in runs], "o-")
        for r in runs:
            bx.annotate(f"a/dx {r['a_over_dx']}", (r["wall_s"], r["error_linf"]), fontsize=7)
        bx.axhline(FRONT_BAR, color="tab:red", lw=0.8)
        bx.set_xlabel("wall time [s]")
        bx.set_ylabel(f"max |Z - Z_ref| / Z_ref, T in {TIME_WINDOW}")
        bx.set_title("error against run time")
        report.save_figure(fig, path)

    return report.conclude(out_dir, "dam-break", rep, figure if plot else None, saved,
                           ["a_over_dx", "fluid_particles", "steps", "wall_s", "error_linf", "max_paired_fraction",
                            "max_mach"])
