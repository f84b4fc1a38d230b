"""The droplet-to-rivulet transition on a vertical plate against flow rate (issue 21 s1; Kordilla,
Noffz & Tartakovsky 2016, Fig. 5): water from a 1.5 mm tube at the top edge of a vertical PMMA
plate runs down it as droplets at low flow rates and as a continuous rivulet at high ones. The
laboratory saw the transition at 3.0 +- 0.25 mL/min; the paper's SPH at 2.9 mL/min at dx = 0.1 mm
(more rivulets at 0.5 mm).

Per run (one flow rate, one spacing): the flow mode of every frame (flowmodes.classify) and the
time spent in each, the trails, the bodies of water followed over the frames (flowmodes.FlowTracker:
droplet volumes and speeds), and the width of the rivulet at the end. Per spacing: the transition
flow rate, the lowest Q whose run is a continuous rivulet by the end (`transition_ml_min`, null
when no run is). Pictures: the end of every run at the finest spacing side by side
(NAME-regimes.png, the paper's Fig. 5) and the mode against flow rate (NAME.png).

    fracsph experiment flow-modes --out DIR            # Q = 1.5-4.5 mL/min at dx = 0.5 mm, 4 s each
    fracsph experiment flow-modes --out DIR --dx 2.5e-4
    fracsph experiment flow-modes --out DIR --quick    # 2 flow rates on a 1 cm plate for 0.3 s (CI)

Finished runs are kept in DIR/flow-modes.partial.json (report.Resumable); run again in the same
DIR, it runs only the rest.
"""
from __future__ import annotations

import glob
import os

from .. import Output, analysis, flowmodes, pictures, scenes
from ..errors import CaseError
from ..provenance import core_build
from ..validation import report

NAME = "flow-modes"
#: The laboratory's transition (Kordilla et al. 2016, s3.1) and the paper's SPH's.
LAB_TRANSITION_ML_MIN, LAB_TRANSITION_STD = 3.0, 0.25
PAPER_SPH_TRANSITION_ML_MIN = 2.9
#: Flow rates [mL/min]: the paper's 1.5-4.5 in steps of 0.5, finer near the laboratory's transition.
FLOW_RATES = (1.5, 2.0, 2.5, 2.75, 3.0, 3.25, 3.5, 4.0, 4.5)
FULL = dict(dx=5e-4, height=0.05, width=0.02, t_end=4.0)
QUICK = dict(dx=5e-4, height=0.01, width=0.01, t_end=0.3)
QUICK_FLOW_RATES = (1.5, 4.5)


def _run_dir(out_dir, q, dx, seed, overrides):
    return os.path.join(out_dir, f"run-q{q:g}-dx{dx:g}-seed{seed}" + "".join(f"-{k}{v:g}" for k, v in
                                                                            sorted(overrides.items())))


def _frames(out_dir, row):
    run_dir = _run_dir(out_dir, row["flow_rate_ml_min"], row["dx"], row["seed"], row["physics_overrides"])
    return sorted(glob.glob(os.path.join(run_dir, "frames", "frame_*.h5")))


def run_one(q, dx, height, width, t_end, seed, out_dir, physics_overrides=None):
    """One flow rate `q` [mL/min] at spacing `dx` [m] on a plate `height` x `width` [m] for
    `t_end` [s], with the calibration's physics or `physics_overrides` in place of some of its
    keys (a candidate model): its row (mode history, trails, droplets, rivulet width, cost)."""
    overrides = {k: float(v) for k, v in sorted((physics_overrides or {}).items())}
    run_dir = _run_dir(out_dir, q, dx, seed, overrides)
    frames_every = min(0.1, t_end / 20.0)
    sim, info = scenes.vertical_plate(dx=dx, flow_rate_ml_min=q, height=height, width=width, seed=seed,
                                      physics_overrides=overrides,
                                      output=Output(directory=run_dir, every_time=frames_every, quiet=True))
    ended = report.run_guarded(lambda: sim.run(t_end=t_end))
    inlet_z = info.inlet_center[2]
    period = (0.0, width, 0.0)
    tracker = flowmodes.FlowTracker(dx=dx, rho0=float(sim.physics.get("rho0")), inlet_height=inlet_z,
                                    rivulet_length=0.5 * height, period=period)
    state = None
    for path in sorted(glob.glob(os.path.join(run_dir, "frames", "frame_*.h5"))):
        state = tracker.add_frame(analysis.read_frame(path))
    summary = tracker.summary()
    kept = tracker.kept()
    rivulets = [c for c in state.components if c.rivulet] if state else []
    e = sim.engine
    return {
        "flow_rate_ml_min": q, "dx": dx, "seed": seed, "physics_overrides": overrides, "plate_height_m": height,
        "width_m": width, "t_end_s": t_end,
        "status": "ok" if ended.status == "ran" else ended.status, "message": ended.message,
        "simulated_s": sim.time, "steps": e.step_count, "wall_s": ended.wall_s, "fluid_particles": e.n_fluid,
        "wall_particles": info.total_wall_particles, "injected_mass_kg": sim.inlets[0]["injected_mass_kg"],
        "outflow_mass_kg": sim.outflow["z-"]["mass_kg"], "max_mach": e.max_mach,
        "mode": state.mode if state else None, "trails": state.trails if state else 0,
        "rivulet_at_end": bool(state is not None and state.mode == "rivulet"),
        "rivulet_width_m": max((c.lateral[1] - c.lateral[0] + dx for c in rivulets), default=None),
        "mode_time_s": summary["mode_time_s"], "max_trails": summary["max_trails"],
        "droplets": summary["away_droplets"], "detached_droplets": summary["detached_droplets"],
        "droplet_volume_ml": summary["droplet_volume_ml"], "droplet_speed_m_s": summary["droplet_speed_m_s"],
        "droplet_particle_speed_m_s": summary["droplet_particle_speed_m_s"],
        "events": [ev for ev in summary["events"] if ev["track"] in kept],
        "mode_history": tracker.history(), "core_build": core_build(),
    }


def transition(runs):
    """{dx: the lowest flow rate [mL/min] whose run is a rivulet at its end, or None}."""
    out = {}
    for dx in sorted({r["dx"] for r in runs}):
        rivulet = [r["flow_rate_ml_min"] for r in runs if r["dx"] == dx and r["rivulet_at_end"]]
        out[f"{dx:g}"] = min(rivulet) if rivulet else None
    return out


def run(out_dir, *, quick=False, flow_rate_ml_min=None, dx=None, height=None, t_end=None, seed=0, plot=True,
        physics_overrides=None, fracture_depth=None, grill=False, flow_rates=None, run=run_one):
    """Every flow rate of FLOW_RATES (or `flow_rates`, or the one `flow_rate_ml_min`) at `dx`;
    writes DIR/flow-modes.json and its PNGs. `physics_overrides`: {physics key: value} in place of
    the calibration's (a candidate model; the runs' folders and rows name it). `fracture_depth` and
    `grill` are the fracture experiment's options and are refused here (a plate has no fracture)."""
    if fracture_depth is not None or grill:
        raise CaseError("flow-modes takes no --fracture-depth or --grill (a plate has no fracture)", key="experiment",
                        value=NAME, allowed="--flow-rate, --dx, --height, --t-end, --seed, --physics, --quick")
    overrides = {k: float(v) for k, v in sorted((physics_overrides or {}).items())}
    p = dict(QUICK if quick else FULL)
    for key, value in (("dx", dx), ("height", height), ("t_end", t_end)):
        if value is not None:
            p[key] = float(value)
    rates = (flow_rates or ((flow_rate_ml_min,) if flow_rate_ml_min is not None
                            else (QUICK_FLOW_RATES if quick else FLOW_RATES)))
    saved = report.Resumable(out_dir, NAME, lambda r: (r["flow_rate_ml_min"], r["dx"], r["seed"], r["plate_height_m"],
                                                       r["t_end_s"], tuple(sorted(r["physics_overrides"].items()))),
                             enabled=not quick, program="fracsph experiment")
    todo = [(float(q), p["dx"], p["height"], p["width"], p["t_end"], seed) for q in rates]
    runs = saved.run_missing(
        todo, lambda item: (item[0], item[1], item[5], item[2], item[4], tuple(overrides.items())),   # the resume key
        lambda q, dx_, h, w, t, s: run(q, dx_, h, w, t, s, out_dir, overrides),
        lambda q, dx_, h, w, t, s: f"{q:g} mL/min at dx = {dx_ * 1e3:g} mm",
        lambda r: (f"{r['mode']} at the end, {r['trails']} trail(s), {r['droplets']} droplet(s), "
                   f"{r['simulated_s']:.2f} s in {r['wall_s']:.0f} s"))
    trans = transition(runs)
    finest = f"{min(r['dx'] for r in runs):g}"
    at_finest = trans[finest]
    in_band = at_finest is not None and abs(at_finest - LAB_TRANSITION_ML_MIN) <= LAB_TRANSITION_STD
    rep = {"experiment": NAME, "case": NAME, "quick": quick,
           "setup": {**p, "calibration": "water-pmma", "physics_overrides": overrides, "inner_diameter_m": 1.5e-3,
                     "flow_rates_ml_min": list(rates),
                     "rivulet": "a thread from the inlet at least half the plate long, and nothing detached"},
           "laboratory": {"transition_ml_min": LAB_TRANSITION_ML_MIN, "std_ml_min": LAB_TRANSITION_STD,
                          "paper_sph_transition_ml_min": PAPER_SPH_TRANSITION_ML_MIN, "paper_sph_dx_m": 1e-4},
           "transition_ml_min": trans, "runs": runs,
           "criterion": "every run reached its end, and the transition flow rate at the finest spacing run is within "
                        "3.0 +- 0.25 mL/min (the quick run, a 1 cm plate for 0.3 s, is judged on the first alone)",
           "pass": bool(all(r["status"] == "ok" for r in runs) and (quick or in_band))}

    def figure(path):
        fig, (a, b) = report.panels()
        for dx_ in sorted({r["dx"] for r in runs}):
            rs = sorted((r for r in runs if r["dx"] == dx_), key=lambda r: r["flow_rate_ml_min"])
            qs = [r["flow_rate_ml_min"] for r in rs]
            share = [r["mode_time_s"]["rivulet"] / max(r["simulated_s"], 1e-12) for r in rs]
            a.plot(qs, share, "o-", label=f"dx = {dx_ * 1e3:g} mm: time as a rivulet")
            a.plot(qs, [1.0 if r["rivulet_at_end"] else 0.0 for r in rs], "x", label=f"dx = {dx_ * 1e3:g} mm: "
                   "rivulet at the end")
            b.plot(qs, [r["max_trails"] for r in rs], "s-", label=f"dx = {dx_ * 1e3:g} mm: most trails")
            b.plot(qs, [r["detached_droplets"] / max(r["simulated_s"], 1e-12) for r in rs], "d--",
                   label=f"dx = {dx_ * 1e3:g} mm: droplets detached per second")
        for ax in (a, b):
            ax.axvspan(LAB_TRANSITION_ML_MIN - LAB_TRANSITION_STD, LAB_TRANSITION_ML_MIN + LAB_TRANSITION_STD,
                       color="tab:green", alpha=0.2, label="laboratory transition, 3.0 +- 0.25 mL/min")
        a.set_ylim(-0.05, 1.05)
        report.label(a, "flow rate [mL/min]", "share of the run", "droplets to rivulet on a vertical plate")
        report.label(b, "flow rate [mL/min]", "trails; droplets per second", "trails and droplets")
        report.save_figure(fig, path)

    if plot:
        try:
            # The end of each run at the finest spacing, from its last frame.
            panels = [(f"{r['flow_rate_ml_min']:g} mL/min: {r['mode']}", analysis.read_frame(_frames(out_dir, r)[-1])
                       ["position"]) for r in sorted(runs, key=lambda r: r["flow_rate_ml_min"])
                      if f"{r['dx']:g}" == finest and _frames(out_dir, r)]
            if panels:
                pictures.front_views(panels, dx=float(finest), path=os.path.join(out_dir, f"{NAME}-regimes.png"),
                                     lateral_range=(0.0, p["width"]), vertical_range=(0.0, p["height"] + 0.005),
                                     title=f"the end of each run (t = {p['t_end']:g} s), dx = {float(finest) * 1e3:g} "
                                           "mm")
        except ImportError:
            print(f"fracsph experiment {NAME}: matplotlib not installed; no pictures (pip install matplotlib)")
    return report.conclude(out_dir, rep, figure, plot, saved,
                           ["flow_rate_ml_min", "dx", "status", "mode", "trails", "max_trails", "droplets",
                            "rivulet_width_m", "steps", "wall_s"])
