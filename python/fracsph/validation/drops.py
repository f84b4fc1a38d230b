"""Free cohesive drops: the static-drop quality study and the stability table (issue 3).

Both start from `free_drop` and are measured by `observe` (fracsph.measurements.free_drops): a
sphere of fluid on a lattice at the cohesive equilibrium density of its physics, centred in a
closed box, no gravity unless a case adds it. The static drops use the paper's low-res set with
s_ff scaled in proportion to dx (`low_res_physics`, there).

static-drop: peak spurious speed, density error and nearest-neighbour distances of a drop at rest
over 1e4 steps after 1000 steps of relaxation (velocities removed every 10 steps, so the lattice
sphere settles into its shape first), three resolutions (R = 5, 7, 10 spacings of a 2.5 mm drop), every pair-force
profile. The peak speed is the largest particle speed over the second half of the 1e4 steps (the
first half is the decaying release transient; its peak is reported too). error_rel = peak speed /
capillary speed sqrt(sigma_pair / (rho R)), sigma_pair being the
start-up estimate (physics.md s3).

stability: the default profile at the shipped calibration (what users run; `strength="printed"`
for the paper's printed values) on stiff and extreme cases (c0 from 1.5 to 100 m/s, dt above its
limit, sigma x 10, a drop thrown at a wall, a drop overlapping a wall): each ends `stable`,
`unstable` (ran to the end but the energy grew or the arrangement collapsed unnoticed) or
`stopped` (a guard or an input check ended it with its message). The runs use the pairing and
agitation watches as guards (neighbors.collapse_action = agitation_action = "stop"): a drop whose
arrangement collapses stops once more than 1 % of it has had a neighbour closer than 0.25 dx for
200 steps, one whose arrangement boils once its particles' RMS velocity relative to their
neighbours (a ~200-step mean) has exceeded 0.25 capillary speeds of one spacing for 1500 steps.
"""
from __future__ import annotations

import functools
import os
import time

import numpy as np

from .. import Neighbors, Output, Physics, Simulation, Time
from ..errors import CaseError, SimulationError
from ..materials import DEFAULT_CALIBRATION, calibrated
from ..materials import entry as calibration_entry
from ..measurements.films import film
from ..measurements.free_drops import free_drop, low_res_physics, observe
from ..measurements.sessile_drops import sessile_start
from ..references import G
from . import report

# (profile, s_ff factor on the printed low-res value): every profile at the printed strength, and
# the two range-2h readings at the strength that gives sigma ~ 0.07 N/m (literal_core: 0.271 from
# fracsph calibrate at dx = 0.5 mm; literal: 0.25, from its Kirkwood-Buff sigma 0.057 N/m at 0.2).
STATIC_ROWS = (("literal_core", 1.0), ("literal_core", 0.271), ("literal", 1.0), ("literal", 0.25),
               ("repulsive_core", 1.0), ("attractive_only", 1.0), ("cosine", 1.0))
DROP_RADIUS = 2.5e-3
RADIUS_CELLS = (5, 7, 10)
STEPS = 10000
RELAX_STEPS = 1000
NN_BAR_DX = 0.5


def run_static(profile, radius_cells, steps=STEPS, radius=DROP_RADIUS, s_factor=1.0, dump_directory="", **overrides):
    dx = radius / radius_cells
    physics = low_res_physics(dx, profile, s_factor, **overrides)
    row = {"profile": profile, "s_factor": s_factor, "radius_cells": radius_cells, "dx": dx, "steps_asked": steps}
    t0 = time.perf_counter()
    try:
        sim, eq = free_drop(physics, radius, dump_directory=dump_directory)
        est = sim.engine.pair_force_estimates()
        row.update(particles=sim.engine.n_fluid, equilibrium_density=eq["density"],
                   sigma_pair_estimate_n_m=est["sigma_pair_n_m"])
        row.update(observe(sim, eq, steps, relax_steps=RELAX_STEPS))
        row["steps"] = sim.engine.step_count - RELAX_STEPS
        row["relax_steps"] = RELAX_STEPS
        u_cap = np.sqrt(max(est["sigma_pair_n_m"], 1e-12) / (eq["density"] * radius))
        row["capillary_speed_m_s"] = float(u_cap)
        row["error_rel"] = row["peak_speed_m_s"] / float(u_cap)
        row["status"] = "stable" if row["nn_p01_dx"] >= NN_BAR_DX else "unstable"
    except (CaseError, SimulationError) as err:
        # A guard's report says the step it stopped at (counted after the relaxation steps).
        stopped_at = (getattr(err, "report", None) or {}).get("step")
        row.update(status="stopped", message=str(err), particles=row.get("particles", 0),
                   steps=max(int(stopped_at) - RELAX_STEPS, 0) if stopped_at is not None else 0,
                   wall_s=time.perf_counter() - t0)
    return row


def static_drop(out_dir, quick=False, plot=True, rows=STATIC_ROWS, run=run_static):
    """Every (profile, s_ff factor) of `rows` at every radius of RADIUS_CELLS; `run` is one drop
    (run_static). The full case runs 21 drops of 1.1e4 steps (about 2 h on one core): the
    finished ones are kept in DIR/static-drop.partial.json (report.Resumable), and a later run in
    the same DIR runs only the drops not done there with the same profile, strength, radius and
    steps."""
    steps = 500 if quick else STEPS
    cells = RADIUS_CELLS[:1] if quick else RADIUS_CELLS
    rows = rows[:1] if quick else rows
    saved = report.Resumable(out_dir, "static-drop", report.fields("profile", "s_factor", "radius_cells", "steps_asked"),
                             enabled=not quick)
    runs = saved.run_missing(
        [(prof, factor, rc) for prof, factor in rows for rc in cells], lambda item: (*item, steps),
        lambda prof, factor, rc: run(prof, rc, steps, s_factor=factor, dump_directory=out_dir),
        lambda prof, factor, rc: f"{prof} (s_ff x {factor:g}), R = {rc} dx", lambda r: (
            f"{r['particles']} particles, {r['steps']} steps, {r['wall_s']:.1f} s: peak speed "
            f"{r['peak_speed_m_s']:.3e} m/s ({r['error_rel']:.3f} of the capillary speed), density error "
            f"{r['density_error_rel']:.4f}, nn min {r['nn_min_dx']:.2f} dx, p01 {r['nn_p01_dx']:.2f} dx: {r['status']}"))
    default = [r for r in runs if r["profile"] == rows[0][0]]
    passed = all(r["status"] == "stable" for r in default)
    rep = {"case": "static-drop", "setup": {"radius_m": DROP_RADIUS, "steps": steps, "parameters": "low-res set, s ~ dx",
                                            "relax_steps": RELAX_STEPS, "gravity": False},
           "bars": {"nn_p01_dx_at_least": NN_BAR_DX, "applies_to": rows[0][0]},
           "runs": runs, "quick": quick, "pass": bool(passed)}
    profiles = list(dict.fromkeys(f"{p} x{f:g}" for p, f in rows))

    def figure(path):
        fig, (a, b) = report.panels(2, (11, 4))
        for prof in profiles:
            rs = [r for r in runs if f"{r['profile']} x{r['s_factor']:g}" == prof and r["status"] != "stopped"]
            if not rs:
                continue
            a.loglog([r["wall_s"] for r in rs], [max(r["error_rel"], 1e-9) for r in rs], "o-", label=prof)
            b.plot([r["radius_cells"] for r in rs], [r["nn_p01_dx"] for r in rs], "o-", label=prof)
        report.label(a, "wall time [s]", "peak spurious speed / capillary speed", "static drop: error against run time",
                     legend=False)
        b.axhline(NN_BAR_DX, color="k", lw=0.8)
        report.label(b, "drop radius [spacings]", "1st percentile nearest neighbour [dx]")
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot, saved)


# ---------------------------------------------------------------------------------------------
# Stability table

STAB_CELLS = 5
STAB_STEPS = 10000
STAB_RELAX = 500


SESSILE_ML = 0.1
SESSILE_PRINTED_THETA_DEG = 90.0      # the printed set has no calibrated angle: a hemisphere's start
ROW_BODIES = ("film", "sessile")


def _body_and_c0(name):
    """A row's body ("film", "sessile", or None: the free drop) and its c0 [m/s] (None: a row that
    keeps the calibration's), from names as "c0=10", "film c0=10", "sessile c0=20"."""
    words = name.split()
    body = words[0] if len(words) == 2 and words[0] in ROW_BODIES else None
    last = words[-1]
    c0 = float(last[3:]) if last.startswith("c0=") and (body or len(words) == 1) else None
    return body, c0


def _stable_dt(physics, radius):
    """The adaptive step the engine chooses for this drop after one step (its stable limit)."""
    sim, _ = free_drop(physics, radius)
    sim.run(steps=1)
    return sim.dt


def _classify(row, ke_growth_bar=10.0, energy_baseline="first"):
    # Energy growth against the first check ("first"), or against the run's middle ("middle": a
    # film, whose lattice start keeps a stress the relaxation does not remove, gains energy in its
    # first hundreds of steps when released, and an instability goes on growing after that).
    ke = row["kinetic_energy_j"]
    grew = ke["last"] > ke_growth_bar * max(ke[energy_baseline], 1e-30)
    collapsed = row["nn_p01_dx"] < NN_BAR_DX
    row["energy_grew"] = bool(grew)
    return "unstable" if (grew or collapsed) else "stable"


CALIBRATION = DEFAULT_CALIBRATION


def stability_physics(dx, strength="calibrated", s_scale=1.0, calibration=CALIBRATION, **overrides):
    """The stability table's physics: the stored calibration `calibration` at dx ("calibrated",
    what users run; the shipped water-pmma by default) or the paper's printed low-res strength
    ("printed"), s_ff and s_sf times s_scale."""
    if strength == "printed":
        return low_res_physics(dx, "literal_core", s_scale, **overrides)
    kw = calibrated(calibration, dx=dx)
    kw["s_ff"] *= s_scale
    kw["s_sf"] *= s_scale
    kw.update(overrides)
    return Physics(**kw)


def stability_case(name, steps=STAB_STEPS, strength="calibrated", dump_directory="", overrides=None,
                   calibration=CALIBRATION):
    """One row of the stability table, of the stored calibration `calibration`; `overrides`:
    physics keys of a candidate model over the table's (the c0 rows only). The pairing watch
    stops a run whose arrangement collapses (neighbors.collapse_action = "stop") and the
    agitation watch one whose arrangement boils (agitation_action = "stop"), so either is
    reported as such, at the step it happens, instead of a drop that ran to the end in pieces."""
    watches = Neighbors(collapse_action="stop", agitation_action="stop")
    drop = functools.partial(free_drop, dump_directory=dump_directory, neighbors=watches)
    dx = DROP_RADIUS / STAB_CELLS
    radius = DROP_RADIUS
    row = {"case": name, "strength": strength, "dx": dx, "steps_asked": steps,
           "calibration": calibration if strength == "calibrated" else None,
           "physics_overrides": dict(overrides or {})}
    physics_of = functools.partial(stability_physics, dx, strength, calibration=calibration)
    body, c0 = _body_and_c0(name)
    if overrides and c0 is None:
        raise CaseError(f"stability case {name!r}: candidate physics apply to the c0 rows only", key="overrides",
                        value=repr(overrides), allowed="only with the c0=... rows")
    observe_kw, baseline = {}, "first"
    row.update(body=body or "free drop", c0=c0, density_reference="start" if body == "sessile" else "equilibrium")
    try:
        if body == "film":
            # The calibration's own film (measurements.films), periodic sides, no wall, no gravity.
            physics = physics_of(c0=c0, **(overrides or {}))
            sim, eq, side = film(physics, output=Output(quiet=True, dump_directory=str(dump_directory)),
                                 neighbors=watches)
            observe_kw, baseline = dict(periodic_lengths=(side, side, np.inf)), "middle"
        elif body == "sessile":
            # A sessile drop of SESSILE_ML under gravity, started as the Young-Laplace drop of the
            # calibrated angle: the wall's rows. Under 2 h high at 0.5 mm, it has no full-kernel
            # interior, so its density error is the drift of its mean density from its own after
            # the relaxation (observe's "start"; the row's density_reference says which).
            physics = physics_of(c0=c0, body_force=(0.0, 0.0, -G), **(overrides or {}))
            start = sessile_start(physics, SESSILE_ML, calibration_entry(calibration, dx=dx)["theta_measured"]
                                  if strength == "calibrated" else SESSILE_PRINTED_THETA_DEG)
            sim = Simulation(physics=physics, domain=start.domain, neighbors=watches,
                             output=Output(quiet=True, dump_directory=str(dump_directory)))
            start.populate(sim)
            eq = start.eq
            observe_kw = dict(density_reference="start")
        elif c0 is not None:
            physics = physics_of(c0=c0, **(overrides or {}))
            sim, eq = drop(physics, radius)
        elif name.startswith("dt="):
            factor = float(name[3:].rstrip("x"))
            physics = physics_of()
            dt = factor * _stable_dt(physics, radius)
            row["dt_s"] = dt
            sim, eq = drop(physics, radius, time_section=Time(dt=dt))
        elif name == "sigma x 10":
            physics = physics_of(s_scale=10.0)
            sim, eq = drop(physics, radius)
        elif name == "0.1 mL drop thrown at a wall at 1 m/s":
            radius = (3 * 1e-7 / (4 * np.pi)) ** (1 / 3)
            physics = physics_of(body_force=(0.0, 0.0, -G))
            # The splash spreads to several drop diameters: a wide box (empty space costs nothing),
            # whose faces are outflow faces: spray that reaches one leaves and is counted (closed
            # faces stopped the run at step 507, a left-domain guard, when the first spray got there).
            sim, eq = drop(physics, radius, wall_below=0.5 * dx, velocity=(0.0, 0.0, -1.0), margin_h=30.0,
                           outflow=True)
        elif name == "drop overlapping a wall":
            physics = physics_of()
            sim, eq = drop(physics, radius, wall_below=-0.5 * radius)
        else:
            raise ValueError(f"unknown stability case {name!r}")
        row["particles"] = sim.engine.n_fluid
        relax = 0 if "thrown" in name else STAB_RELAX
        row["relax_steps"] = relax
        row.update(observe(sim, eq, steps, checks=20, relax_steps=relax, **observe_kw))
        row["steps"] = sim.engine.step_count - relax
        if any(sim.domain.get("outflow_lower")) or any(sim.domain.get("outflow_upper")):
            out = sim.outflow
            row["outflow_particles"] = int(out["particles"])
            row["outflow_mass_fraction"] = float(out["mass_kg"] / (out["mass_kg"] + np.sum(sim.fluid.mass)))
        row["status"] = _classify(row, energy_baseline=baseline)
    except (CaseError, SimulationError) as err:
        row.update(status="stopped", message=str(err), steps=row.get("steps", 0))
        report_ = getattr(err, "report", {}) or {}
        if "step" in report_:
            row.update(stopped_at_step=int(report_["step"]), guard=report_.get("kind"))
    return row


STABILITY_CASES = ("c0=1.5", "c0=4", "c0=10", "c0=20", "c0=100", "dt=1x", "dt=1.5x", "dt=2x", "sigma x 10",
                   "0.1 mL drop thrown at a wall at 1 m/s", "drop overlapping a wall",
                   "film c0=1.5", "film c0=10", "film c0=20",
                   "sessile c0=1.5", "sessile c0=10", "sessile c0=20")
#: The stiff rows of issue 22's first target: films, free drops and sessile drops at these c0
#: must all be `stable` for the table's `stiff_pass`.
STIFF_C0 = (10.0, 20.0)
DENSITY_BAR = 0.03        # |d rho| / rho: the paper's weakly compressible bound
#: Candidate remedies for the pairing of a stiff EOS, run on the stiff c0 rows beside the table
#: (issue 22 s1; their rows carry `model`, the verdict is the table's): the EOS clamped at 0
#: (no tension), Monaghan's artificial stress (docs/physics.md s2), and particle shifting
#: (docs/physics.md s5b) at 0.5 and 1.
STABILITY_CANDIDATES = (("pressure floor 0", {"pressure_floor": 0.0}),
                        ("artificial stress 0.2", {"artificial_stress": 0.2}),
                        ("particle shifting 0.5", {"particle_shifting": 0.5}),
                        ("particle shifting 1", {"particle_shifting": 1.0}))
STABILITY_CANDIDATE_CASES = ("c0=4", "c0=10", "c0=20")


def stability(out_dir, quick=False, plot=True, strength="calibrated", run=stability_case, calibration=CALIBRATION):
    """Every row of STABILITY_CASES, and the candidates on the stiff rows (two rows in the quick
    run), of the stored calibration `calibration` (fracsph validate stability --calibration NAME);
    `run` is one row (stability_case)."""
    # The quick run's 300 steps end inside a film's release from its lattice start (its energy is
    # still rising there: tests/python/test_validation_statics.py runs a film row for 1000).
    cases = ("c0=1.5", "drop overlapping a wall", "sessile c0=1.5") if quick else STABILITY_CASES
    steps = 300 if quick else STAB_STEPS
    items = [(name, None, None) for name in cases]
    if not quick:
        items += [(name, model, overrides) for model, overrides in STABILITY_CANDIDATES
                  for name in STABILITY_CANDIDATE_CASES]
    runs = []
    for name, model, overrides in items:
        # A candidate's guard dumps go to a folder of their own (dump names carry no model).
        dumps = out_dir if model is None else os.path.join(out_dir, "dumps-" + model.replace(" ", "-"))
        r = run(name, steps, strength, dump_directory=dumps, overrides=overrides, calibration=calibration)
        r["model"] = model or "table"
        runs.append(r)
        report.progress("stability", name + (f", {model}" if model else ""), r, lambda r: (
            f"{r['status']}, {r['steps']} steps, {r['wall_s']:.1f} s, density error {r['density_error_rel']:.4f}, "
            f"kinetic energy first/max/last {r['kinetic_energy_j']['first']:.2e}/{r['kinetic_energy_j']['max']:.2e}/"
            f"{r['kinetic_energy_j']['last']:.2e} J, peak speed {r['peak_speed_m_s']:.3f} m/s, p01 {r['nn_p01_dx']:.2f} dx"))
    # Pass: nothing ends silently wrong. Every run is stable, or was stopped with a message that
    # names what happened (a FRACSPH-ERROR guard line or an input error naming its key).
    def clear(r):
        return r["status"] == "stable" or (r["status"] == "stopped" and
                                          ("FRACSPH-ERROR" in r["message"] or "particles." in r["message"]
                                           or "overlap" in r["message"]))
    passed = all(clear(r) for r in runs if r["model"] == "table")
    # Issue 22's first target, apart: every c0 row held (no guard, p01 >= NN_BAR_DX, no energy
    # growth) with a density variation within DENSITY_BAR, and the same for the stiff rows alone.
    def held(r):
        return r["status"] == "stable" and r["density_error_rel"] <= DENSITY_BAR
    c0_rows = [r for r in runs if r["model"] == "table" and r["c0"] is not None]
    stiff_rows = [r for r in c0_rows if r["c0"] in STIFF_C0]
    # None: the run had no such rows (the quick run has no stiff ones). Every c0 row counts,
    # c0 = 100 m/s too (the issue: "stable at every c0 it tries").
    rep = {"case": "stability", "runs": runs, "quick": quick, "pass": bool(passed),
           "stable_at_every_c0": all(held(r) for r in c0_rows) if c0_rows else None,
           "stiff_pass": all(held(r) for r in stiff_rows) if stiff_rows else None,
           "setup": {"radius_m": DROP_RADIUS, "radius_cells": STAB_CELLS, "steps": steps,
                     "calibration": calibration if strength == "calibrated" else None,
                     "parameters": f"{calibration} calibration at dx = 0.5 mm" if strength == "calibrated" else
                     "printed low-res set"}}

    def figure(path):
        fig, ax = report.panels(1, (9, 4))
        names = [r["case"] + ("" if r["model"] == "table" else f" | {r['model']}") for r in runs]
        vals = [r.get("nn_p01_dx", 0.0) for r in runs]
        colours = {"stable": "tab:green", "unstable": "tab:orange", "stopped": "tab:red"}
        ax.bar(range(len(runs)), vals, color=[colours[r["status"]] for r in runs])
        ax.set_xticks(range(len(runs)))
        ax.set_xticklabels(names, rotation=30, ha="right", fontsize=7)
        ax.axhline(NN_BAR_DX, color="k", lw=0.8)
        report.label(ax, "", "1st percentile nearest neighbour [dx]",
                     "stability: green stable, orange unstable, red stopped (0: never ran)", legend=False)
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot)
