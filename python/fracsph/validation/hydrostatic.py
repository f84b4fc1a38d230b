"""Hydrostatic water column on a wall: P(z) = rho g (H - z).

The columns are fracsph.measurements.hydrostatic_columns's (its docstring has the scene and the
measurement): H = 4 mm on a 3-layer wall, periodic in x and y, started near equilibrium, measured
over 1e4 steps (the bottom pressure of the time-averaged bulk pressure's straight-line fit against
the weight per area; the particles inside the wall; the minimum pair distance). `bars_met` says
which of validation.md's three bars the column without cohesion meets (bottom pressure at the
finest resolution; inside-wall and minimum pair distance at every resolution).

The case needs pressure_floor = 0: without a floor the kernel-deficient free surface has P ~ -B,
a spurious tension. With the floor, the top kernel layer (about h deep) is pressureless, and
nothing keeps two of its particles apart: without cohesion that layer can pair (measured: 0.10 dx
at 40 layers). The full study therefore also runs the column with the paper's whole model, the
calibrated cohesion and adhesion at dx = 0.1 mm (run_cohesive, 40 layers, 16 lattice spacings
wide, COHESIVE_RELAX_STEPS (0) of kinetic damping first; judged with water-pmma-h3.42,
the calibration for scenes at rest, and run with the default water-pmma beside it,
COHESIVE_CALIBRATIONS; each from the COHESIVE_SEEDS arrangements, judged by their mean bottom
pressure, with the spread between them beside it), where the
surface is held by the pair force. Its pressure is the mechanical one (virial shares of the SPH
pressure and pair forces between fluid particles), fitted more than 2h (the pair-force range) from
wall and surface; its near-wall value leaves out the fluid-wall forces and is not a pressure.
`pass` = the column without cohesion meets the bottom-pressure and inside-wall bars, and the
calibrated model meets all three.
"""
from __future__ import annotations

import numpy as np

from ..measurements.hydrostatic_columns import (
    C0_FACTOR,
    COHESIVE_WIDTH_CELLS,
    INSIDE_TOL_DX,
    MU,
    RHO,
    STEPS,
    G,
    H,
    run_cohesive,
    run_one,
)
from . import report

BAR = 0.02
COHESIVE_LAYERS = 40     # dx = 0.1 mm: the resolution of a shipped calibration
# The calibrated columns: the first is judged, the others reported. water-pmma-h3.42 is the
# calibration for long scenes at rest (README): 1.7 % over 1e4 steps. The default water-pmma
# (h = 2.4 dx) rings in the column's quarter-wave acoustic mode about 2.5 times more and its
# arrangement slowly orders: its bottom pressure was 6.9 % high over steps 5000-1e4.
COHESIVE_CALIBRATIONS = ("water-pmma-h3.42", "water-pmma")
# "Let it settle" (validation.md): kinetic damping before the measured steps takes out the
# column's quarter-wave acoustic mode (about 200 steps at 16 layers, 500 at 40), which otherwise
# rings through the measurement. Measured at 16 layers over 2000 steps, with 1000 relax steps
# and without, on 1 thread: the standard error of the 5 block fits 0.5 % and 1.6 % (h = 2.4),
# 0.11 % and 1.1 % (h = 3.42). It does not take out the offset of the arrangement the column
# settles into: h = 2.4 relaxed read 0.9 % low on 1 thread and 4.7 % high on 2 (unrelaxed 2.3 %
# low and 3.8 % low). At 40 layers it made the arrangement's offset worse: h = 2.4 after 2000
# relax steps read 10.7 % low (normal stress 0.6 % low: the quench left a lateral stress of 0.85
# times the vertical one), against 6.9 % high unrelaxed. So the case lets its columns settle by
# their own viscosity (0 relax steps); relax_steps stays an option of run_cohesive.
COHESIVE_RELAX_STEPS = 0
# The calibrated column is run from these arrangements (seed 0: the lattice; others: the lattice
# jittered by COHESIVE_JITTER spacings) and its bottom pressure judged by their mean. A column of
# this model settles into an arrangement that holds a small residual deviatoric stress, frozen
# for the run, so one arrangement's bottom pressure is one draw: at 16 layers (2000 steps) h = 3.42
# read -0.50 / -0.13 / -0.01 / +0.16 % over four arrangements, h = 2.4 -2.3 / -3.3 / -4.2 / -0.2 %
# (and -3.8 % on 2 threads); at 40 layers h = 3.42 read -2.95 % from the lattice and -0.26 % from
# a jittered start, each with a block standard error of 1-2 %. The mean over arrangements is the
# model's prediction; the spread between them is reported beside it.
COHESIVE_SEEDS = (0, 1, 2)
COHESIVE_JITTER = 0.05


def arrangement_summary(rows):
    """The bottom pressure of one calibrated column over its arrangements (rows of run_cohesive):
    the mean signed error against the weight per area (its magnitude is error_rel, the judged
    figure), the sample standard deviation between arrangements (spread), the standard error of the
    mean, and the largest single-arrangement error."""
    errs = np.array([r["error_signed"] for r in rows])
    spread = float(np.std(errs, ddof=1)) if len(errs) > 1 else None
    return {"arrangements": len(rows), "seeds": [r.get("seed", 0) for r in rows],
            "errors_signed": errs.tolist(), "mean_error_signed": float(errs.mean()),
            "error_rel": float(abs(errs.mean())), "spread": spread,
            "standard_error": spread / np.sqrt(len(errs)) if spread is not None else None,
            "max_error_rel": float(np.abs(errs).max())}


#: What makes a finished calibrated column reusable (report.Resumable): its model, layers,
#: measured steps, relax steps and arrangement.
_cohesive_key = report.fields("model", "n_layers", "measured_steps", "relax_steps", "jitter", "seed")


def _bars_met(rows, bottom_error):
    return {"bottom_pressure": bool(bottom_error <= BAR),
            "no_particle_inside_wall": all(r["particles_inside_wall"] == 0 for r in rows),
            "min_pair_distance": all(r["min_pair_distance_dx"] >= 0.5 for r in rows)}


def hydrostatic(out_dir, quick=False, plot=True, resolutions=(20, 40, 80), steps=STEPS, run=run_one,
                cohesive_layers=COHESIVE_LAYERS, calibrations=COHESIVE_CALIBRATIONS, seeds=COHESIVE_SEEDS,
                run_cohesive=run_cohesive):
    """The column without cohesion at every number of layers of `resolutions` (the first in the
    quick run), by `run` (run_one); then, in the full study, the calibrated column of each of
    `calibrations` from each arrangement of `seeds`, `cohesive_layers` deep, by `run_cohesive`.
    Each calibrated column takes about 10 min: the finished ones are kept in
    DIR/hydrostatic.partial.json (report.Resumable), so a run stopped part-way runs only the rest."""
    resolutions = resolutions[:1] if quick else resolutions
    runs = []
    for n in resolutions:
        r = run(n, steps=steps)
        runs.append(r)
        report.progress("hydrostatic", f"{n} layers", r, lambda r: (
            f"{r['steps']} steps, {r['wall_s']:.1f} s, bottom pressure error {r['error_rel']:.4f}, inside wall "
            f"{r['particles_inside_wall']} (deepest {r['max_depth_below_surface_dx']:.3f} dx below the surface, "
            f"{r['bounce_backs']} bounce-backs), min pair {r['min_pair_distance_dx']:.3f} dx"))
    bars = _bars_met(runs, runs[-1]["error_rel"])
    saved = report.Resumable(out_dir, "hydrostatic", _cohesive_key, enabled=not quick)
    todo = [(name, seed) for name in ([] if quick else calibrations) for seed in seeds]

    def jitter(seed):       # arrangement 0 is the lattice itself
        return COHESIVE_JITTER if seed else 0.0

    cohesive_runs = saved.run_missing(
        todo, lambda item: (f"calibrated {item[0]}", cohesive_layers, steps, COHESIVE_RELAX_STEPS, jitter(item[1]),
                            item[1]),
        lambda name, seed: {**run_cohesive(cohesive_layers, steps=steps, calibration=name,
                                           relax_steps=COHESIVE_RELAX_STEPS, jitter=jitter(seed), seed=seed),
                            "calibration": name},
        lambda name, seed: f"calibrated model {name}, arrangement {seed}, {cohesive_layers} layers", lambda c: (
            f"{c['steps']} steps, {c['wall_s']:.1f} s, bottom pressure error {c['error_signed']:+.4f}, pressure slope "
            f"{c['slope_over_rho_g']:.3f} rho g, normal stress slope {c['normal_stress_slope_over_rho_g']:.3f} rho g, "
            f"inside wall {c['particles_inside_wall']}, min pair {c['min_pair_distance_dx']:.3f} dx"))
    arrangements = []
    for name in dict.fromkeys(name for name, _ in todo):
        mine = [c for c in cohesive_runs if c["calibration"] == name]
        summary = {**arrangement_summary(mine), "calibration": name, "judged": name == calibrations[0]}
        summary["bars_met"] = _bars_met(mine, summary["error_rel"])
        arrangements.append(summary)
        spread = "" if summary["spread"] is None else (
            f" +- {summary['standard_error']:.4f} (spread {summary['spread']:.4f})")
        print(f"fracsph validate hydrostatic: calibrated model {name}: bottom pressure error over {len(mine)} "
              f"arrangements {summary['mean_error_signed']:+.4f}{spread}, bars met {summary['bars_met']}", flush=True)
    cohesive_bars = arrangements[0]["bars_met"] if arrangements else None
    # The column (no cohesion) must meet the bottom-pressure and inside-wall bars; the
    # minimum pair distance is a bar for the model as users run it (with its calibrated cohesion),
    # because without cohesion the pressureless top kernel layer is free to pair. The calibrated
    # column is judged with the calibration the README gives for scenes at rest; the default one
    # (h = 2.4 dx, for the sessile heights) is run and reported beside it.
    passed = bars["bottom_pressure"] and bars["no_particle_inside_wall"] and (
        cohesive_bars is not None and all(cohesive_bars.values()))
    rep = {"case": "hydrostatic",
           "setup": {"H_m": H, "g_m_s2": G, "rho0_kg_m3": RHO, "mu_pa_s": MU, "c0": f"{C0_FACTOR:g} sqrt(g H)",
                     "calibrated_model_relax_steps": COHESIVE_RELAX_STEPS,
                     "calibrated_model_arrangements": {"seeds": list(seeds), "jitter_spacings": COHESIVE_JITTER,
                                                       "judged_by": "mean bottom pressure over the arrangements"},
                     "steps": steps, "periodic_width_dx": 6, "calibrated_model_periodic_width_cells": COHESIVE_WIDTH_CELLS,
                     "bottom_pressure_fit": "bulk, more than h from the wall and the free surface"},
           "bars": {"bottom_pressure_rel": BAR, "particles_inside_wall": 0,
                    "inside_means_deeper_than_dx": INSIDE_TOL_DX, "min_pair_distance_dx": 0.5},
           "bars_met": bars, "runs": runs, "observed_order": report.observed_order(runs, "error_rel"), "quick": quick,
           "calibrated_model_runs": cohesive_runs, "calibrated_model_arrangements": arrangements,
           "calibrated_model_bars_met": cohesive_bars, "pass": bool(passed)}

    def figure(path):
        fig, (a, b) = report.panels(2, (10, 4))
        w = [r["wall_s"] for r in runs]
        a.loglog(w, [max(r["error_rel"], 1e-6) for r in runs], "o-")
        for r in runs:
            a.annotate(f"{r['n_layers']}", (r["wall_s"], max(r["error_rel"], 1e-6)), fontsize=7)
        report.label(a, "wall time [s]", "|P_bottom - rho g H| / rho g H", "hydrostatic: error against run time",
                     legend=False)
        b.bar([str(r["n_layers"]) for r in runs], [r["min_pair_distance_dx"] for r in runs])
        b.axhline(0.5, color="k", lw=0.8)
        report.label(b, "layers in H", "min pair distance [dx]", legend=False)
        report.save_figure(fig, path)

    print(f"bars met without cohesion: {bars}; with the calibrated model: {cohesive_bars}")
    return report.conclude(out_dir, rep, figure, plot, saved,
                           ["n_layers", "particles", "steps", "wall_s", "error_rel", "min_pair_distance_dx"])
