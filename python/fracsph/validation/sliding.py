"""Sliding drops (the paper's droplet mode): does a drop on an inclined PMMA-like plate reach a
terminal speed, and which?

The scene: a plate of three wall layers under z = 0, periodic in x (down the slope) and y, so a
drop can slide as far as it likes; gravity tilted by the inclination alpha from the horizontal,
g = 9.81 (sin alpha, 0, -cos alpha) m/s^2. The drop starts at rest as the spherical cap of its
volume at the calibration's contact angle (geometry.lattice_cap), with the stored calibration of
its dx. Its speed is the mass-weighted mean velocity down the slope, sampled every SAMPLE_STEPS
steps.

Terminal speed: over the last third of the run, the least-squares slope of u(t) is under
TERMINAL_ACCELERATION of g sin alpha, and the body never spread over half the period (shed
drops and trails); then U is the mean of u there. Otherwise the run reports the late speed and
its acceleration as a fraction of g sin alpha (1: free sliding), and the peak speed.

The target. Water drops on PMMA do not run away: the dissipation in the contact line's viscous
wedge (Cox-Voinov, with a logarithm of macroscopic over molecular lengths, ~ 14) and the contact
angle hysteresis hold them to Ca = mu U / sigma ~ 1e-4 .. 1e-3 (Podgorski, Flesselles & Limat
2001; Le Grand, Daerr & Limat 2005: Ca grows linearly with Bo sin alpha above a threshold,
Bo = rho g V^(2/3) / sigma). The laboratory of the paper gives a bound in this project's own
reference numbers: at 2 mL/min the first water reached the scale under 20 cm blocks after 8.0 s
on average (Kordilla, Noffz & Tartakovsky 2016); after the 1.5 to 3 s a 0.05 to 0.1 mL drop
takes to form at the tube and 0.5 s into the collector, the first drops slid 20 cm at
LAB_SPEED_BAND = 2.5 to 5 cm/s on the dry vertical plate. The case passes when every vertical
run of 0.05 mL or more reaches a terminal speed inside that band, and the terminal speeds of
all runs that reach one grow linearly with Bo sin alpha (correlation >= 0.9).

Beside the shipped model the full study runs two candidate remedies; the verdict is the shipped
model's, and each candidate gets the same verdict beside it (`candidates` in the JSON):
- a wall viscosity of 10-300 mu in the fluid-wall viscous term (WALL_VISCOSITY_FACTORS), on the
  0.05 mL vertical drop at 0.5 mm: a friction on all fluid within h of the plate;
- a contact-line friction zeta (physics.contact_line_friction, docs/physics.md s4b), a force
  -zeta U_n per unit length at the contact line alone: zeta = 0.3, 1 and 3 Pa s on the 0.05 mL
  vertical drop at 0.5 mm (CONTACT_LINE_FRICTIONS), and CONTACT_LINE_FRICTION_STUDY on every
  run of the shipped study (RUNS), at both resolutions.

    fracsph validate sliding-drop --out DIR            # dx = 0.5 and 0.25 mm
    fracsph validate sliding-drop --out DIR --quick    # one drop at 0.5 mm, 0.15 s (CI)
"""
from __future__ import annotations

import math

import numpy as np

from .. import Domain, Neighbors, Physics, Simulation, flowmodes, geometry
from ..materials import DEFAULT_CALIBRATION, calibrated
from ..materials import entry as calibration_entry
from ..provenance import core_build
from ..references import G
from . import report

CALIBRATION = DEFAULT_CALIBRATION
SIGMA = 0.072                 # N/m, water at 20 C (the Bond number's)
RHO = 998.0                   # kg/m^3
LAB_SPEED_BAND = (0.025, 0.05)        # m/s, from the paper's first arrival (module docstring)
TERMINAL_ACCELERATION = 0.05          # of g sin alpha, over the last third of a run
SAMPLE_STEPS = 100
PLATE_LENGTH = 0.06           # m, the period down the slope
PLATE_WIDTH = 0.016           # m, the period across
HEADROOM = 0.012              # m above the plate
LINK_OVER_DX = 1.5            # particles closer than this are one body (flowmodes.classify's link)
#: (dx, volume mL, inclination deg, simulated time s) of the full study with the shipped model.
#: At 0.25 mm the cost is ~16 times that of 0.5 mm, so it runs the vertical drops only.
RUNS = ((5e-4, 0.02, 90.0, 0.6), (5e-4, 0.05, 90.0, 0.6), (5e-4, 0.1, 90.0, 0.6),
        (5e-4, 0.05, 30.0, 0.6), (5e-4, 0.05, 60.0, 0.6),
        (2.5e-4, 0.05, 90.0, 0.4), (2.5e-4, 0.1, 90.0, 0.4))
QUICK_RUNS = ((5e-4, 0.05, 90.0, 0.15),)
#: A candidate beside the shipped model, on the 0.05 mL vertical drop at 0.5 mm: a wall
#: viscosity of k mu in the fluid-wall viscous term (physics.wall_viscosity), a friction on the
#: fluid within h of the plate standing for the contact line's unresolved viscous wedge.
WALL_VISCOSITY_FACTORS = (10.0, 30.0, 100.0, 300.0)
#: The contact-line friction scan [Pa s] on the 0.05 mL vertical drop at 0.5 mm, and the value
#: run over the whole study.
CONTACT_LINE_FRICTIONS = (0.3, 1.0, 3.0)
CONTACT_LINE_FRICTION_STUDY = 1.0


def bond_number(volume_ml):
    """Bo = rho g V^(2/3) / sigma of water."""
    return RHO * G * (volume_ml * 1e-6) ** (2.0 / 3.0) / SIGMA


def build(dx, volume_ml, inclination_deg, physics_overrides=None, calibration=CALIBRATION):
    """The periodic inclined plate and the drop at rest, of the stored calibration `calibration`;
    returns (Simulation, contact angle). `physics_overrides`: Physics keywords that replace the
    calibration's (a candidate model)."""
    a = math.radians(inclination_deg)
    kw = {**calibrated(calibration, dx=dx), **(physics_overrides or {})}
    theta = calibration_entry(calibration, dx=dx)["theta_measured"]
    kw["body_force"] = (G * math.sin(a), 0.0, -G * math.cos(a))
    domain = Domain(lower=(0.0, -PLATE_WIDTH / 2, -3 * dx), upper=(PLATE_LENGTH, PLATE_WIDTH / 2, HEADROOM),
                    periodic=(True, True, False))
    # The drop slides for good: the Mach warning and guard off here; max_mach is a measured column.
    sim = Simulation(physics=Physics(**kw), domain=domain, neighbors=Neighbors(mach_limit=0.0, mach_warn=0.0))
    sim.add_wall_plate(axis=2, at=0.0, facing=1, layers=3)
    pts, _, _ = geometry.lattice_cap(volume_ml * 1e-6, theta, dx)
    pts[:, 0] += 0.25 * PLATE_LENGTH
    sim.add_fluid_points(pts)
    return sim, theta


def terminal(times, speeds, g_along):
    """(terminal speed or None, acceleration of the last third / g_along, mean speed there)."""
    t, u = np.asarray(times), np.asarray(speeds)
    last = t >= t[0] + (2.0 / 3.0) * (t[-1] - t[0])
    if last.sum() < 3:
        return None, float("nan"), float(u[-1])
    slope = float(np.polyfit(t[last], u[last], 1)[0])
    mean = float(u[last].mean())
    ratio = slope / g_along
    return (mean if abs(ratio) < TERMINAL_ACCELERATION else None), ratio, mean


def run_one(dx, volume_ml, inclination_deg, t_end, physics_overrides=None, calibration=CALIBRATION):
    sim, theta = build(dx, volume_ml, inclination_deg, physics_overrides, calibration)
    g_along = G * math.sin(math.radians(inclination_deg))
    samples = {"t": [], "u": [], "length_mm": [], "largest_body_fraction": []}

    def sample(s):
        v, p = s.fluid.velocity, s.fluid.position
        samples["t"].append(s.time)
        samples["u"].append(float(v[:, 0].mean()))
        # Down-slope extent of the body, across the period: the largest gap between sorted
        # positions is where it is not.
        x = np.sort(np.mod(p[:, 0], PLATE_LENGTH))
        gaps = np.diff(np.concatenate([x, [x[0] + PLATE_LENGTH]]))
        samples["length_mm"].append(1e3 * float(PLATE_LENGTH - gaps.max()))
        # The largest connected body's share of the fluid: the rest is shed drops and trails.
        labels, _ = flowmodes.components(p, LINK_OVER_DX * dx, period=(PLATE_LENGTH, PLATE_WIDTH, 0))
        samples["largest_body_fraction"].append(float(np.bincount(labels).max() / len(labels)))

    ended = report.run_guarded(lambda: sim.run(t_end=t_end, callback=sample, every=SAMPLE_STEPS))
    e = sim.engine
    if len(samples["t"]) > 3:
        u_term, accel, u_late = terminal(samples["t"], samples["u"], g_along)
    else:
        u_term, accel, u_late = None, float("nan"), float("nan")
    # The early acceleration (first fifth of the run) against free sliding.
    t, u = np.asarray(samples["t"]), np.asarray(samples["u"])
    early = t <= t[0] + 0.2 * (t[-1] - t[0]) if len(t) else t
    early_accel = float(np.polyfit(t[early], u[early], 1)[0] / g_along) if early.sum() >= 3 else float("nan")
    # A body that has spread over half the period (a trail of shed drops and film, or a film
    # meeting its own image) no longer measures a drop's speed.
    spread = bool(samples["length_mm"] and max(samples["length_mm"]) > 0.5e3 * PLATE_LENGTH)
    if spread:
        u_term = None
    speed = u_term if u_term is not None else u_late
    bo = bond_number(volume_ml)
    return {
        "dx": dx, "volume_ml": volume_ml, "inclination_deg": inclination_deg, "t_end_s": t_end,
        "status": ended.status, "message": ended.message, "calibration": calibration, "theta_deg": theta,
        "fluid_particles": e.n_fluid, "particles": e.n_fluid + e.n_walls, "steps": e.step_count, "wall_s": ended.wall_s,
        "bond_sin_alpha": bo * math.sin(math.radians(inclination_deg)),
        "terminal": u_term is not None, "terminal_speed_m_s": u_term, "late_speed_m_s": u_late,
        "late_acceleration_over_g_sin_alpha": accel, "early_acceleration_over_g_sin_alpha": early_accel,
        "capillary_number": 1e-3 * speed / SIGMA if math.isfinite(speed) else None,
        "max_mach": e.max_mach, "final_length_mm": samples["length_mm"][-1] if samples["length_mm"] else None,
        "final_largest_body_fraction": samples["largest_body_fraction"][-1] if samples["u"] else None,
        "spread_over_period": spread, "physics_overrides": dict(physics_overrides or {}),
        "peak_speed_m_s": float(max(samples["u"])) if samples["u"] else None,
        "history": {k: [float(x) for x in v] for k, v in samples.items()},
        "core_build": core_build(),
    }


def candidate_name(overrides):
    """'shipped', or the overrides as KEY=VALUE (a candidate model's name in the report)."""
    return report.model_name(overrides)


def verdict(runs):
    """pass, and the figures it rests on (module docstring), over the runs of one model."""
    lo, hi = LAB_SPEED_BAND
    vertical = [r for r in runs if r["inclination_deg"] == 90.0 and r["volume_ml"] >= 0.05]
    in_band = [r for r in vertical if r["terminal"] and lo <= r["terminal_speed_m_s"] <= hi]
    term = [r for r in runs if r["terminal"]]
    corr = None
    if len(term) >= 3:
        corr = float(np.corrcoef([r["bond_sin_alpha"] for r in term], [r["terminal_speed_m_s"] for r in term])[0, 1])
    # The scaling needs three terminal runs to be judged: a model with fewer cannot pass.
    passed = bool(vertical) and len(in_band) == len(vertical) and corr is not None and corr >= 0.9 and \
        all(r["status"] == "ran" for r in runs)
    return passed, {"vertical_runs": len(vertical), "vertical_in_lab_band": len(in_band),
                    "terminal_runs": len(term), "speed_bond_correlation": corr}


def _key(calibration, dx, vol, inc, t_end, overrides):
    return (calibration, dx, vol, inc, t_end, tuple(sorted(overrides.items())))


def study_runs():
    """The full study: the shipped model's RUNS, then the candidates (module docstring)."""
    mu = calibrated(CALIBRATION, dx=5e-4)["mu"]
    runs = [(*r, {}) for r in RUNS]
    runs += [(5e-4, 0.05, 90.0, 0.6, {"wall_viscosity": k * mu}) for k in WALL_VISCOSITY_FACTORS]
    runs += [(5e-4, 0.05, 90.0, 0.6, {"contact_line_friction": z}) for z in CONTACT_LINE_FRICTIONS
             if z != CONTACT_LINE_FRICTION_STUDY]
    runs += [(*r, {"contact_line_friction": CONTACT_LINE_FRICTION_STUDY}) for r in RUNS]
    return runs


def sliding_drop(out_dir, quick=False, plot=True, runs=None, run=run_one, calibration=CALIBRATION):
    """Every drop of `runs` [(dx, volume mL, inclination deg, t_end s, physics overrides)] of the
    stored calibration `calibration` (default: study_runs() for the shipped one, RUNS alone for
    another, QUICK_RUNS in the quick run); `run` is one (run_one). The finished drops are kept in
    DIR/sliding-drop.partial.json (report.Resumable)."""
    if runs is None:
        runs = [(*r, {}) for r in (QUICK_RUNS if quick else RUNS)] if quick or calibration != CALIBRATION \
            else study_runs()
    saved = report.Resumable(out_dir, "sliding-drop", lambda r: _key(r.get("calibration", CALIBRATION), r["dx"],
                                                                       r["volume_ml"], r["inclination_deg"],
                                                                       r["t_end_s"], r["physics_overrides"]),
                             enabled=not quick)
    saved.run_missing(
        runs, lambda item: _key(calibration, *item),
        lambda *item: run(*item, calibration=calibration),
        lambda dx, vol, inc, t_end, overrides: f"{vol:g} mL at {inc:g} deg, dx = {dx * 1e3:g} mm"
        + (f", {overrides}" if overrides else ""),
        lambda r: (
            f"{'terminal' if r['terminal'] else 'no terminal speed'}: {r['late_speed_m_s']:.3f} m/s late "
            f"(acceleration {r['late_acceleration_over_g_sin_alpha']:.2f} g sin a), early "
            f"{r['early_acceleration_over_g_sin_alpha']:.2f} g sin a, max Mach {r['max_mach']:.2f}, largest body "
            f"{r['final_largest_body_fraction']:.2f} of the fluid, {r['final_length_mm']:.1f} mm long, "
            f"{r['steps']} steps, {r['wall_s']:.0f} s"))
    rows = saved.runs
    shipped = [r for r in rows if not r["physics_overrides"]]
    passed, figures = verdict(shipped)
    models = {}
    for r in rows:
        if r["physics_overrides"]:
            models.setdefault(candidate_name(r["physics_overrides"]), []).append(r)
    candidates = {}
    for name, model_rows in models.items():
        ok, fig = verdict(model_rows)
        candidates[name] = {"pass": ok, **fig, "runs": [
            {k: r[k] for k in ("dx", "volume_ml", "inclination_deg", "bond_sin_alpha", "terminal",
                               "terminal_speed_m_s", "late_speed_m_s", "peak_speed_m_s", "final_length_mm",
                               "final_largest_body_fraction", "max_mach", "steps", "wall_s")}
            for r in model_rows]}
    rep = {
        "case": "sliding-drop",
        "setup": {"calibration": calibration, "plate_period_m": [PLATE_LENGTH, PLATE_WIDTH], "sample_steps": SAMPLE_STEPS,
                  "terminal_acceleration_bar": TERMINAL_ACCELERATION, "lab_speed_band_m_s": list(LAB_SPEED_BAND),
                  "start": "spherical cap at the calibrated angle, at rest"},
        "figures": figures,
        "candidates": candidates,
        "runs": rows,
        "quick": quick,
        "pass": passed,
    }

    def figure(path):
        from matplotlib.ticker import NullFormatter

        fig, (a, b, c) = report.panels(3, (15, 4.4))
        # (a) Every model on the 0.05 mL vertical drop at 0.5 mm.
        for r in rows:
            if (r["dx"], r["volume_ml"], r["inclination_deg"]) != (5e-4, 0.05, 90.0):
                continue
            h = r["history"]
            a.semilogy(h["t"], np.maximum(h["u"], 1e-3), "-" if not r["physics_overrides"] else "--",
                       label=candidate_name(r["physics_overrides"]))
        a.axhspan(*LAB_SPEED_BAND, color="tab:green", alpha=0.3, label="lab (first arrival)")
        a.set_ylim(3e-3, 3)
        report.label(a, "t [s]", "mean speed down the slope [m/s]", "0.05 mL, vertical, dx = 0.5 mm: each model")
        # (b) Speed against Bo sin(alpha) and (c) error against run time (late speed over the
        # lab's upper bound), the shipped model and the study's friction.
        study = {"contact_line_friction": CONTACT_LINE_FRICTION_STUDY}
        for model, colour in (({}, "k"), (study, "tab:red")):
            for r in rows:
                if r["physics_overrides"] != model:
                    continue
                style = dict(marker="o" if r["dx"] == 5e-4 else "s", ls="none", mec=colour,
                             mfc=colour if r["terminal"] else "none")
                b.semilogy(r["bond_sin_alpha"], r["late_speed_m_s"], **style)
                c.loglog(r["wall_s"], r["late_speed_m_s"] / LAB_SPEED_BAND[1], **style)
                c.annotate(f"{r['volume_ml']:g}/{r['inclination_deg']:g}",
                           (r["wall_s"], r["late_speed_m_s"] / LAB_SPEED_BAND[1]), fontsize=6)
            b.plot([], [], "o", color=colour, label=candidate_name(model))
        b.axhspan(*LAB_SPEED_BAND, color="tab:green", alpha=0.3, label="lab (first arrival)")
        report.label(b, "Bo sin(alpha)", "late speed [m/s]",
                     "speed against Bo sin(alpha)\n(o 0.5 mm, s 0.25 mm; filled: terminal)")
        c.axhspan(LAB_SPEED_BAND[0] / LAB_SPEED_BAND[1], 1.0, color="tab:green", alpha=0.3)
        c.xaxis.set_minor_formatter(NullFormatter())
        report.label(c, "wall time [s]", "late speed / lab's upper bound",
                     "against run time (mL / deg)", legend=False)
        report.save_figure(fig, path)

    print(f"figures: {figures}")
    for name, cand in candidates.items():
        print(f"candidate {name}: pass = {cand['pass']}, "
              f"{cand['vertical_in_lab_band']}/{cand['vertical_runs']} vertical drops in the lab's band, "
              f"speed-Bo correlation {cand['speed_bond_correlation']}")
    return report.conclude(out_dir, rep, figure, plot, saved,
                           ["dx", "volume_ml", "inclination_deg", "model", "terminal", "late_speed_m_s",
                            "late_acceleration_over_g_sin_alpha", "final_largest_body_fraction", "max_mach", "steps",
                            "wall_s"],
                           runs=[{**r, "model": candidate_name(r["physics_overrides"])} for r in rows])
