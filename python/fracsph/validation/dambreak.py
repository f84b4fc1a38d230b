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

Beside this model (the verdict's), the full study runs CANDIDATES, each judged by the same bars
(`candidates` in the JSON): the EOS without the clamp, with Monaghan's artificial stress
(physics.artificial_stress, docs/physics.md s2), which repels pairs in tension and keeps it, and
with particle shifting (physics.particle_shifting, docs/physics.md s5b), which moves particles
away from crowding and keeps the tension too.

    fracsph validate dam-break --out DIR            # a/dx = 20 and 40
    fracsph validate dam-break --out DIR --quick    # a/dx = 10 (CI)
"""
from __future__ import annotations

import csv
import math
import os

import numpy as np

from .. import Domain, Physics, Simulation, flowmodes
from ..provenance import core_build
from ..references import G
from . import report

# The paper's kernel support for the collapse without a pair force (this case's model, whatever
# the schema's default becomes).
H_OVER_DX = 3.42

COLUMN_WIDTH = 2.25 * 0.0254          # a [m], Martin & Moyce's larger column
DEPTH_DX = 8                          # spacings of the periodic depth
TANK_LENGTH = 5.0                     # in a: the floor reaches 5 a (an outflow face beyond)
T_END = 3.2                           # in T = t sqrt(2 g / a)
SAMPLE_T = 0.1
TIME_WINDOW = (1.5, 3.0)
FRONT_BAR = 0.10
PAIRING_BAR = 0.01
RESOLUTIONS = (20, 40)                # a / dx
#: The verdict's model, and the candidates run beside it: physics keys over the column's own.
MODEL = ("pressure floor 0", {"pressure_floor": 0.0})
CANDIDATES = (("no floor", {}), ("no floor, artificial stress 0.2", {"artificial_stress": 0.2}),
              ("no floor, artificial stress 0.5", {"artificial_stress": 0.5}),
              ("no floor, particle shifting 2", {"particle_shifting": 2.0}),
              ("no floor, particle shifting 5", {"particle_shifting": 5.0}))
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


def build(a_over_dx, overrides=MODEL[1]):
    """The column at a / dx with physics `overrides` (MODEL's, or a candidate's)."""
    a = COLUMN_WIDTH
    dx = a / a_over_dx
    c0 = 10.0 * math.sqrt(2.0 * G * a)
    physics = Physics(dx=dx, rho0=1000.0, c0=c0, mu=1e-3, h_over_dx=H_OVER_DX, body_force=(0.0, 0.0, -G),
                      **overrides)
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


def run_one(a_over_dx, model=MODEL, t_end=T_END):
    """One column at a / dx with `model` = (name, physics overrides)."""
    sim, dx = build(a_over_dx, model[1])
    a = COLUMN_WIDTH
    t_scale = math.sqrt(a / (2.0 * G))
    history = {"T": [0.0], "Z": [front(sim, dx) / a], "paired": [0.0]}

    def advance():
        for k in range(1, int(round(t_end / SAMPLE_T)) + 1):
            sim.run(t_end=k * SAMPLE_T * t_scale)
            history["T"].append(sim.time / t_scale)
            history["Z"].append(front(sim, dx) / a)
            history["paired"].append(float(sim.engine.collapsed_fraction))

    ended = report.run_guarded(advance)
    e = sim.engine
    errors = {}
    for source, (T, Z) in reference().items():
        inside = (T >= TIME_WINDOW[0]) & (T <= TIME_WINDOW[1]) & (T <= history["T"][-1])
        z_sim = np.interp(T[inside], history["T"], history["Z"])
        errors[source] = {"T": T[inside].tolist(), "Z_reference": Z[inside].tolist(), "Z": z_sim.tolist(),
                          "error_rel": ((z_sim - Z[inside]) / Z[inside]).tolist()}
    worst = max((abs(x) for v in errors.values() for x in v["error_rel"]), default=float("nan"))
    return {
        "a_over_dx": a_over_dx, "model": model[0], "physics_overrides": dict(model[1]), "dx": dx, "a_m": a,
        "c0_m_s": sim.physics.get("c0"),
        "status": ended.status, "message": ended.message, "fluid_particles": e.n_fluid, "particles": e.n_fluid + e.n_walls,
        "steps": e.step_count, "wall_s": ended.wall_s,
        "error_linf": worst, "errors": errors, "max_paired_fraction": max(history["paired"]),
        "max_mach": e.max_mach, "history": history, "core_build": core_build(),
    }


def _model_name(row):
    return row.get("model", MODEL[0])   # rows of reports written before the candidates were the model's


def verdict(runs):
    """pass at the finest resolution of one model's runs (the module's bars)."""
    finest = max(runs, key=lambda r: r["a_over_dx"])
    return bool(finest["status"] == "ran" and finest["error_linf"] <= FRONT_BAR
                and finest["max_paired_fraction"] <= PAIRING_BAR)


def dam_break(out_dir, quick=False, plot=True, resolutions=None, run=run_one):
    """MODEL and CANDIDATES at every a / dx of `resolutions` (default RESOLUTIONS; MODEL at
    QUICK_RESOLUTIONS in the quick run); `run` is one column (run_one). The finished columns are
    kept in DIR/dam-break.partial.json (report.Resumable)."""
    resolutions = resolutions or (QUICK_RESOLUTIONS if quick else RESOLUTIONS)
    models = (MODEL,) if quick else (MODEL,) + CANDIDATES
    saved = report.Resumable(out_dir, "dam-break", lambda r: (r["a_over_dx"], _model_name(r)), enabled=not quick)
    saved.run_missing([(n, m) for m in models for n in resolutions], lambda item: (item[0], item[1][0]), run,
                      lambda n, m: f"a/dx = {n}, {m[0]}", lambda r: (
        f"front within {100 * r['error_linf']:.1f} % of the references for T in {TIME_WINDOW}, "
        f"paired at most {100 * r['max_paired_fraction']:.2f} %, max Mach {r['max_mach']:.2f}, "
        f"{r['steps']} steps, {r['wall_s']:.0f} s"))
    runs = sorted(({**r, "model": _model_name(r), "physics_overrides": r.get("physics_overrides", MODEL[1])}
                   for r in saved.runs),
                  key=lambda r: ([m[0] for m in models].index(r["model"]), r["a_over_dx"]))
    by_model = {m[0]: [r for r in runs if r["model"] == m[0]] for m in models}
    model_runs = by_model[MODEL[0]]
    passed = verdict(model_runs)
    candidates = {}
    for name, rows in by_model.items():
        if name == MODEL[0] or not rows:
            continue
        finest = max(rows, key=lambda r: r["a_over_dx"])
        candidates[name] = {"pass": verdict(rows), "error_linf_finest": finest["error_linf"],
                            "max_paired_fraction_finest": finest["max_paired_fraction"],
                            "by_a_over_dx": {str(r["a_over_dx"]): {"error_linf": r["error_linf"],
                                                                   "max_paired_fraction": r["max_paired_fraction"],
                                                                   "status": r["status"], "wall_s": r["wall_s"]}
                                             for r in rows}}
    rep = {
        "case": "dam-break",
        "setup": {"a_m": COLUMN_WIDTH, "column": "a wide, 2 a tall", "depth_dx": DEPTH_DX, "h_over_dx": H_OVER_DX,
                  "c0": "10 sqrt(2 g a)", "model": MODEL[0], "physics_overrides": MODEL[1], "mu_pa_s": 1e-3,
                  "time_window_T": list(TIME_WINDOW)},
        "bars": {"front_rel": FRONT_BAR, "paired_fraction": PAIRING_BAR, "note": "at the finest resolution"},
        "candidates": candidates,
        "runs": runs,
        "observed_order": report.observed_order(model_runs),
        "quick": quick,
        "pass": passed,
    }

    def figure(path):
        fig, (ax, bx) = report.panels()
        for source, (T, Z) in reference().items():
            ax.plot(T, Z, "ks" if source == "martin_moyce" else "k^", mfc="none",
                    label={"martin_moyce": "Martin & Moyce 1952", "koshizuka_oka": "Koshizuka & Oka 1996"}[source])
        for name, rows in by_model.items():
            if rows:
                finest = max(rows, key=lambda r: r["a_over_dx"])
                ax.plot(finest["history"]["T"], finest["history"]["Z"], "-",
                        label=f"{name}, a/dx = {finest['a_over_dx']}")
        ax.axvspan(*TIME_WINDOW, color="0.9")
        ax.set_xlim(0, T_END)
        ax.set_ylim(0.8, 5)
        report.label(ax, "T = t sqrt(2 g / a)", "Z = front / a", "water-column collapse, no surface tension")
        for name, rows in by_model.items():
            if rows:
                bx.loglog([r["wall_s"] for r in rows], [r["error_linf"] for r in rows], "o-", label=name)
                for r in rows:
                    bx.annotate(f"{r['a_over_dx']}, {100 * r['max_paired_fraction']:.0f} % paired",
                                (r["wall_s"], r["error_linf"]), fontsize=6)
        bx.axhline(FRONT_BAR, color="tab:red", lw=0.8)
        report.label(bx, "wall time [s]", f"max |Z - Z_ref| / Z_ref, T in {TIME_WINDOW}",
                     "error against run time (a/dx, paired share)")
        report.save_figure(fig, path)

    for name, cand in candidates.items():
        print(f"candidate {name}: pass = {cand['pass']}, front within {100 * cand['error_linf_finest']:.1f} %, "
              f"paired at most {100 * cand['max_paired_fraction_finest']:.1f} % at the finest resolution")
    return report.conclude(out_dir, rep, figure, plot, saved,
                           ["a_over_dx", "model", "fluid_particles", "steps", "wall_s", "error_linf",
                            "max_paired_fraction", "max_mach"])
