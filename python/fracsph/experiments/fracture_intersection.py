"""The fracture intersection at one flow rate (issue 20 s6-7; Kordilla et al. 2016 Figs. 6-8):
water from a tube at the top edge of the upper block runs down its face, meets the horizontal
fracture, and what passes it lands on the digital scale under the lower block.

Per run: the mass injected, on the scale, in the fracture and the balance's error; the first
arrival on the scale; the bypass ratio (scale over injected) at the end; the flow mode and
trails of the last frame and their history; the outflow against time; the bodies of water
followed over the frames (`droplets`: volume, speed, detachment, merges, splits, the fracture
reached, crossed or holding them) and the run's `flow_summary` (flowmodes.FlowTracker). Pictures:
the front view when the first droplet has left the tube, the front view at the end, a GIF of the
front view over the frames, and the scale against time.

Ensembles (issue 21 s2; the paper's Figs. 6-8): `flow_rates` and `ensemble=N` run N seeded
members at each flow rate, each with the inlet's seeded noise (ENSEMBLE_INLET: the rate's
pulsation and the emission's position jitter, so that members differ as the laboratory's
repeats do), and the report holds per flow rate the bypass ratio and the first arrival (mean,
std, n), the outflow against time of every member (Fig. 7) and the Fig. 8 events (fluid that
crossed the fracture's floor plane and was pulled back), judged against the laboratory:

    fracsph experiment fracture-intersection --out DIR                       # the main job: one run
    fracsph experiment fracture-intersection --out DIR --flow-rate all --ensemble 5

Finished members are kept in DIR/fracture-intersection.partial.json (report.Resumable); run
again in the same DIR, an ensemble runs only the rest.
"""
from __future__ import annotations

import dataclasses
import glob
import os

import numpy as np

from .. import Output, analysis, flowmodes, parallel, pictures, scenes
from ..errors import CaseError
from ..provenance import core_build
from ..validation import report

NAME = "fracture-intersection"
#: The main job's run (README): the lab's 2 mL/min through a 1.5 mm tube, d_f = 2.5 mm, a 5 cm
#: upper block, the shipped water-on-PMMA calibration at 0.5 mm, 10 s of flow.
FULL = dict(flow_rate_ml_min=2.0, dx=5e-4, upper_height=0.05, lower_height=0.02, width=0.02, fracture_depth=0.01,
            t_end=10.0)
#: What CI runs: a 1 cm block on a 1 cm strip for 0.3 s.
QUICK = dict(flow_rate_ml_min=3.0, dx=5e-4, upper_height=0.01, lower_height=0.005, width=0.01,
             fracture_depth=0.005, t_end=0.3)
#: The paper's flow rates [mL/min] (`--flow-rate all`).
FLOW_RATES = (1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5)
#: What makes an ensemble's members differ: the inlet's flow rate pulsates by 5 % (relative std,
#: correlated over 0.1 s, as a peristaltic pump's) and each emission is offset in the bore's plane
#: by up to 0.1 dx, both drawn from the member's seed. The run is chaotic (a 1e-13 dx difference
#: reaches a spacing within 1000 steps, docs/validation/reproducibility), so any seeded
#: perturbation gives independent members; these are small against the flow itself.
ENSEMBLE_INLET = dict(rate_noise=0.05, position_jitter=0.1)
#: The laboratory (Kordilla et al. 2016 s3.2, 10 repeats per rate, 90 s, 20 cm blocks): no
#: bypass at 3.0 mL/min and above, rising as the rate falls; first arrival 8.0 s at 2.0 mL/min.
LAB = {"bypass_zero_from_ml_min": 3.0, "first_arrival_s": 8.0, "first_arrival_flow_rate_ml_min": 2.0,
       "upper_height_m": 0.2, "repeats": 10, "duration_s": 90.0}
#: "~0" for the bypass ratio: under 5 % of what was injected on the scale.
BYPASS_ZERO = 0.05


def _frames(out):
    return sorted(glob.glob(os.path.join(out, "frames", "frame_*.h5")))


def run_one(out_dir, p, seed, *, overrides, grill, default_depth, noise, picture_dir, plot, movie, inlets=None):
    """One run of the scene `p` (FULL's keys) with `seed`: its row, the pictures in `picture_dir`
    (None: the run's own folder; the movie when `movie`). `noise`: the inlet's rate_noise and
    position_jitter. `inlets`: the scene's inlet keywords (tubes, inlet, fracture_back) for the
    fifteen-inlets experiment (None: one tube, the fracture's back an outflow face)."""
    comm = parallel.world()
    root = parallel.rank(comm) == 0
    inlets = dict(inlets or {})
    run_dir = os.path.join(out_dir, f"run-q{p['flow_rate_ml_min']:g}-dx{p['dx']:g}-seed{seed}"
                           + ("" if p["fracture_depth"] == default_depth else f"-depth{p['fracture_depth']:g}")
                           + "".join(f"-{k}{v:g}" for k, v in overrides.items()) + ("-grill" if grill else "")
                           + ("-noise" if any(noise.values()) else "")
                           + "".join(f"-{k}-{v}" for k, v in sorted(inlets.items())))
    picture_dir = picture_dir or run_dir
    # Frames every 0.1 s (at most 20 over a short run): a droplet slides down a 5 cm face in
    # about a second, so coarser frames would miss the first one on the face.
    frames_every = min(0.1, p["t_end"] / 20.0)
    sim, info = scenes.fracture_intersection(
        dx=p["dx"], flow_rate_ml_min=p["flow_rate_ml_min"], upper_height=p["upper_height"],
        lower_height=p["lower_height"], width=p["width"], fracture_depth=p["fracture_depth"], seed=seed,
        physics_overrides=overrides, grill=scenes.Grill() if grill else None, **noise, **inlets,
        output=Output(directory=run_dir, every_time=frames_every, scale_every=min(0.05, frames_every),
                      quiet=not root, progress_interval_s=10.0))
    ended = report.run_guarded(lambda: sim.run(t_end=p["t_end"]))
    row = {"flow_rate_ml_min": p["flow_rate_ml_min"], "dx": p["dx"], "seed": seed, "t_end_s": p["t_end"],
           "rate_noise": noise.get("rate_noise", 0.0), "position_jitter_dx": noise.get("position_jitter", 0.0),
           "ranks": 1 if comm is None else comm.Get_size(),
           "upper_height_m": p["upper_height"], "lower_height_m": p["lower_height"], "width_m": p["width"],
           "aperture_m": 2.5e-3, "fracture_depth_m": p["fracture_depth"], "fracture_back": info.fracture_back,
           "wall_particles": info.total_wall_particles, "physics_overrides": overrides,
           "grill": None if not grill else {**dataclasses.asdict(scenes.Grill()), "s_sf_N": info.grill_s_sf,
                                            "wall_particles": info.wall_particles["grill"]},
           "status": "ok" if ended.status == "ran" else ended.status,
           **({"message": ended.message} if ended.message else {}), "wall_s": ended.wall_s}
    row["simulated_s"] = sim.time
    row["steps"] = sim.step
    fed = sim.inlets
    scale = sim.scale
    everything = sim.gathered("position", "mass")
    row.update(inlet=info.inlet, tubes=len(info.inlet_centers) if info.inlet == "tubes" else 0,
               fracture_capacity_kg=(info.fracture_volume * float(sim.physics.get("rho0"))
                                     if info.fracture_back == "closed" else None),
               particle_mass_kg=fed[0]["particle_mass_kg"], injected_mass_kg=sum(i["injected_mass_kg"] for i in fed),
               backlog_kg=sum(i["backlog_kg"] for i in fed), blocked_steps=max(i["blocked_steps"] for i in fed),
               outflow_mass_kg=sim.outflow["z-"]["mass_kg"], left_face_mass_kg=sim.outflow["x-"]["mass_kg"],
               fracture_outflow_mass_kg=sim.outflow["x+"]["mass_kg"], mass_balance_error_kg=sim.mass_balance_error,
               active_walls=sim.engine.active_walls, max_mach=sim.engine.max_mach,
               first_arrival_s=flowmodes.first_arrival(scale),
               outflow=[[float(t), float(m)] for t, m in zip(scale["time_s"], scale["outflow_kg"])])
    row["bypass_ratio"] = (row["outflow_mass_kg"] / row["injected_mass_kg"]) if row["injected_mass_kg"] > 0 else 0.0
    row["late_bypass_ratio"] = flowmodes.late_bypass_ratio(scale)
    if root:
        pos, mass = everything["position"], everything["mass"]
        row["fluid_particles"] = int(len(pos))
        row["fracture_mass_kg"] = flowmodes.fracture_mass(pos, mass, floor_z=info.fracture_floor_z,
                                                          roof_z=info.fracture_roof_z)
        inlet_z = info.inlet_center[2]
        period = (0.0, p["width"], 0.0)      # the strip is periodic across the face
        first_droplet, shots, last = None, [], (None, None)
        tracker = flowmodes.FlowTracker(dx=p["dx"], rho0=float(sim.physics.get("rho0")), inlet_height=inlet_z,
                                        rivulet_length=0.5 * p["upper_height"],
                                        fracture=(info.fracture_floor_z, info.fracture_roof_z), period=period)
        for path in _frames(run_dir):
            f = analysis.read_frame(path)
            s = tracker.add_frame(f)      # classify's state, and the bodies followed by their ids
            t = float(f["attrs"]["time"])
            if plot and movie:
                shots.append((t, f["position"]))
            detached = any(c.top < inlet_z - 3 * p["dx"] for c in s.components)
            if first_droplet is None and detached:
                first_droplet = (t, f["position"])
            last = (t, s)
        # The end state: the last frame's, when it is the end (a run stopped early has none there).
        state = last[1] if last[0] is not None and abs(last[0] - sim.time) < 1e-9 else flowmodes.classify(
            pos, dx=p["dx"], inlet_height=inlet_z, rivulet_length=0.5 * p["upper_height"], period=period)
        row.update(mode=state.mode, trails=state.trails, components=len(state.components))
        row["mode_history"] = tracker.history()
        row["fracture_mass_history"] = tracker.fracture_mass_history()
        row["fracture_fill_s"] = flowmodes.fill_time(row["fracture_mass_history"], row["fracture_capacity_kg"], FILLED)
        row["steady_state_s"] = flowmodes.steady_state_time(scale, STEADY, STEADY_WINDOW_S)
        row["first_droplet_s"] = first_droplet[0] if first_droplet else None
        # The report keeps the bodies its statistics are over (droplets of at least the tracker's
        # min_droplet_ml, and rivulets) and their events; every body followed, residues and spray
        # included, goes to the run's folder (flow-tracks.json), not into the report.
        tracks, summary = tracker.tracks(), tracker.summary()
        kept = tracker.kept(tracks)
        report.write(run_dir, "flow-tracks", {"tracks": tracks, "events": summary["events"]})
        row["droplets"] = [t for t in tracks if t["track"] in kept]
        row["returned_fluid"] = summary["returned_fluid"]
        volume = {t["track"]: t["max_volume_m3"] * 1e6 for t in tracks}
        row["fig8_bodies"] = [{"t_s": e["t_s"], "track": e["track"], "max_volume_ml": volume.get(e["track"])}
                              for e in summary["events"] if e["event"] == "returned_across_fracture"]
        row["flow_summary"] = {**summary, "events": [e for e in summary["events"] if e["track"] in kept],
                               "all_tracks_file": os.path.relpath(os.path.join(run_dir, "flow-tracks.json"), out_dir)}
    if root and plot:
        try:
            z_hi = float(sim.domain.get("upper")[2])
            view = dict(dx=p["dx"], lateral_range=(0.0, p["width"]), vertical_range=(0.0, z_hi),
                        inlet=[c[1:] for c in info.inlet_centers] if info.inlet == "tubes" else None,
                        fracture=(info.fracture_floor_z, info.fracture_roof_z),
                        grill=None if info.grill_top_z is None else (scenes.Grill().drop, info.grill_top_z))
            if first_droplet:
                pictures.front_view(first_droplet[1], path=os.path.join(picture_dir, f"{NAME}-first-droplet.png"),
                                    title=f"{p['flow_rate_ml_min']:g} mL/min, t = {first_droplet[0]:.2f} s", **view)
            pictures.front_view(everything["position"], path=os.path.join(picture_dir, f"{NAME}-end.png"),
                                title=f"{p['flow_rate_ml_min']:g} mL/min, t = {sim.time:.2f} s: {row['mode']}", **view)
            pictures.scale_plot(scale, rho0=float(sim.physics.get("rho0")),
                                path=os.path.join(picture_dir, f"{NAME}.png" if movie else f"{NAME}-scale.png"),
                                title=f"digital scale, {p['flow_rate_ml_min']:g} mL/min, first arrival "
                                      + (f"{row['first_arrival_s']:.2f} s" if row["first_arrival_s"] is not None
                                         else "none yet"))
            if shots and movie:
                pictures.movie(shots, os.path.join(picture_dir, f"{NAME}.gif"),
                               title=f"{p['flow_rate_ml_min']:g} mL/min", **view)
        except ImportError:
            print("fracsph experiment: matplotlib not installed; no pictures (pip install matplotlib)")
    row["core_build"] = core_build()
    # The analysis ran on rank 0: every rank gets its row (the progress lines and the ensemble's
    # figures read it on every rank).
    return row if comm is None else comm.bcast(row if root else None, root=0)


#: The fracture is full when it holds this share of its capacity (depth x width x aperture x rho0).
FILLED = 0.9
#: Steady state: the scale gains at least this share of the injection rate over STEADY_WINDOW_S.
STEADY, STEADY_WINDOW_S = 0.9, 1.0


def _valid(row):
    """The run reached its end and its mass balance closed to one particle mass."""
    return row["status"] == "ok" and abs(row["mass_balance_error_kg"]) < row["particle_mass_kg"]


def _stat(values):
    v = [float(x) for x in values if x is not None]
    return {"mean": float(np.mean(v)) if v else None, "std": float(np.std(v, ddof=1)) if len(v) > 1 else None,
            "n": len(v)}


def per_flow_rate(runs):
    """The ensemble's figures per flow rate (keys "1.5", "2", ...): "bypass_ratio" {mean, std
    (sample), n, late: the same of late_bypass_ratio}; "first_arrival_s" {mean, std, n: the members that arrived, runs: all}, the
    members with nothing on the scale by their end left out of the mean."""
    rates = sorted({r["flow_rate_ml_min"] for r in runs})
    bypass, arrival = {}, {}
    for q in rates:
        rs = [r for r in runs if r["flow_rate_ml_min"] == q]
        bypass[f"{q:g}"] = {**_stat(r["bypass_ratio"] for r in rs),
                            "late": _stat(r.get("late_bypass_ratio") for r in rs)}
        arrival[f"{q:g}"] = {**_stat(r["first_arrival_s"] for r in rs), "runs": len(rs)}
    return bypass, arrival


def fig8_events(runs):
    """The paper's Fig. 8 event, found in every member: the bodies that crossed the fracture's
    floor plane and came back above it with most of their volume (the tracker's
    returned_across_fracture), and the fluid that came back particle by particle."""
    out = []
    for r in runs:
        back = r.get("returned_fluid") or {}
        if r.get("fig8_bodies") or back.get("particles"):
            out.append({"flow_rate_ml_min": r["flow_rate_ml_min"], "seed": r["seed"],
                        "returned_particles": back.get("particles", 0), "returned_mass_kg": back.get("mass_kg", 0.0),
                        "first_return_s": back.get("first_s"), "bodies": r.get("fig8_bodies", [])})
    return out


def slim(row, every_s=0.1):
    """An ensemble member's row as the report keeps it: the bodies followed and their events stay
    in its run folder (flow-tracks.json; the summary keeps a count per event kind and the time in
    each mode, the frames' mode history is left out), the scale's rows every `every_s` [s]. 35
    full rows made a 1 MB report."""
    row = dict(row)
    row.pop("droplets", None)
    row.pop("mode_history", None)          # the summary keeps the time in each mode
    if "flow_summary" in row:
        summary = dict(row["flow_summary"])
        counts = {}
        for e in summary.pop("events", []):
            counts[e["event"]] = counts.get(e["event"], 0) + 1
        row["flow_summary"] = {**summary, "event_counts": counts}
    kept, last = [], None
    for t, m in row.get("outflow", []):
        if last is None or t >= last + every_s - 1e-9:
            kept.append([t, m])
            last = t
    if row.get("outflow") and kept[-1] != row["outflow"][-1]:
        kept.append(row["outflow"][-1])
    row["outflow"] = kept
    return row


def compare(runs, bypass, arrival, upper_height):
    """The laboratory's targets, each with its figures and whether it is met (None: not judged)."""
    qs = np.array([r["flow_rate_ml_min"] for r in runs])
    ratios = np.array([r["bypass_ratio"] for r in runs])
    rho, falls = None, None
    if len(set(qs.tolist())) > 1:
        from scipy.stats import spearmanr

        # Every member's ratio the same (e.g. nothing on the scale anywhere): no rank order, and
        # the laboratory's rise at low rates is not there.
        rho = None if np.ptp(ratios) == 0 else float(spearmanr(qs, ratios)[0])
        falls = rho is not None and rho < 0
    high = {q: b["mean"] for q, b in bypass.items() if float(q) >= LAB["bypass_zero_from_ml_min"]}
    at_lab_rate = arrival.get(f"{LAB['first_arrival_flow_rate_ml_min']:g}")
    same_block = abs(upper_height - LAB["upper_height_m"]) < 1e-9
    arrival_met = None
    if at_lab_rate is not None and same_block:
        arrival_met = bool(at_lab_rate["mean"] is not None
                           and abs(at_lab_rate["mean"] - LAB["first_arrival_s"]) <= 0.25 * LAB["first_arrival_s"])
    return {
        "bypass_falls_with_flow_rate": {"spearman_rho": rho, "met": falls},
        "bypass_zero_from_3_ml_min": {"means": high, "bar": BYPASS_ZERO,
                                      "met": bool(all(m < BYPASS_ZERO for m in high.values())) if high else None},
        "first_arrival_at_2_ml_min": {
            "mean_s": None if at_lab_rate is None else at_lab_rate["mean"], "laboratory_s": LAB["first_arrival_s"],
            "upper_height_m": upper_height, "laboratory_upper_height_m": LAB["upper_height_m"], "met": arrival_met,
            "note": None if same_block else "not judged: the laboratory's blocks are 20 cm, these "
                                            f"{upper_height * 100:g} cm (--height 0.2 for the laboratory's)"},
    }


def _scene_settings(base, ensemble, seed, **given):
    """The scene's settings (`base` with the `given` ones that are not None, as floats), after
    the ensemble's checks: N >= 2 members, seeds 0..N-1 (so no other seed with it)."""
    if ensemble is not None and (isinstance(ensemble, bool) or not isinstance(ensemble, int) or ensemble < 2):
        raise CaseError(f"ensemble = {ensemble!r}: the members per flow rate or inlet kind, an integer >= 2",
                        key="ensemble", value=repr(ensemble), allowed="2, 3, ...")
    if ensemble is not None and seed:
        raise CaseError(f"seed = {seed!r} with an ensemble: its members are seeds 0..N-1", key="seed",
                        value=repr(seed), allowed="0 (not given)")
    p = dict(base)
    for key, value in given.items():
        if value is not None:
            p[key] = float(value)
    return p


def run(out_dir, *, quick=False, flow_rate_ml_min=None, flow_rates=None, ensemble=None, dx=None, height=None,
        t_end=None, seed=0, plot=True, physics_overrides=None, fracture_depth=None, grill=False):
    """Runs the scene, analyses it and writes OUT/fracture-intersection.json and its PNGs.
    One run at `flow_rate_ml_min` (default 2.0) and `seed`, with a steady inlet (the main job);
    or, with `flow_rates` (a list [mL/min]) or `ensemble` = N >= 2, N members per flow rate,
    seeds 0..N-1, each with ENSEMBLE_INLET's noise (N = 1 without `ensemble`).
    `physics_overrides`: {physics key: value} in place of the calibration's (a candidate model,
    e.g. {"contact_line_friction": 1.0}; the run's folder and row name it). `fracture_depth` [m]:
    how far the horizontal fracture reaches before its outflow face (the folder names it when it
    is not the default). `grill`: the blocks stand on the lab's hydrophobic grill (scenes.Grill())."""
    if flow_rates is not None and flow_rate_ml_min is not None:
        raise CaseError("give flow_rates or flow_rate_ml_min, not both", key="flow_rates", value=repr(flow_rates),
                        allowed="one of the two")
    for q in flow_rates or ():
        if not (isinstance(q, (int, float)) and not isinstance(q, bool) and 0 < q < 1e3):
            raise CaseError(f"flow rate {q!r}: must be a number in (0, 1000) mL/min", key="flow_rates",
                            value=repr(q), allowed="(0, 1000) mL/min")
    p = _scene_settings(QUICK if quick else FULL, ensemble, seed, flow_rate_ml_min=flow_rate_ml_min, dx=dx,
                        upper_height=height, t_end=t_end, fracture_depth=fracture_depth)
    default_depth = FULL["fracture_depth"] if not quick else QUICK["fracture_depth"]
    overrides = {k: float(v) for k, v in sorted((physics_overrides or {}).items())}
    single = flow_rates is None and ensemble is None
    rates = [p["flow_rate_ml_min"]] if flow_rates is None else [float(q) for q in flow_rates]
    seeds = [seed] if ensemble is None else list(range(ensemble))
    noise = {} if single else dict(ENSEMBLE_INLET)
    root = parallel.rank(parallel.world()) == 0
    saved = report.Resumable(out_dir, NAME, lambda r: (r["flow_rate_ml_min"], r["dx"], r["seed"], r["upper_height_m"],
                                                       r.get("t_end_s"), r["fracture_depth_m"], r.get("rate_noise"),
                                                       tuple(sorted(r["physics_overrides"].items())), bool(r["grill"])),
                             enabled=not (single or quick), program="fracsph experiment")

    def one(q, s):
        pq = {**p, "flow_rate_ml_min": q}
        # The main job's pictures beside its report; an ensemble's first member's in its folder.
        row = run_one(out_dir, pq, s, overrides=overrides, grill=grill, default_depth=default_depth, noise=noise,
                      picture_dir=out_dir if single else None, plot=plot and (single or s == 0), movie=single)
        return row if single else slim(row)

    key = lambda item: (item[0], p["dx"], item[1], p["upper_height"], p["t_end"], p["fracture_depth"],
                        noise.get("rate_noise", 0.0), tuple(overrides.items()), bool(grill))
    runs = saved.run_missing([(q, s) for q in rates for s in seeds], key, one,
                             lambda q, s: f"{q:g} mL/min, seed {s}",
                             lambda r: (f"bypass {r['bypass_ratio']:.2f}, first arrival "
                                        + ("none" if r["first_arrival_s"] is None else f"{r['first_arrival_s']:.2f} s")
                                        + f", {r['simulated_s']:.2f} s in {r['wall_s']:.0f} s"))
    bypass, arrival = per_flow_rate(runs)
    valid = all(_valid(r) for r in runs)
    rep = {"experiment": NAME, "case": NAME, "quick": quick, "runs": runs, "bypass_ratio": bypass,
           "first_arrival_s": arrival}
    if single:
        rep.update(criterion="the run reached t_end and the mass balance closed to one particle mass; the comparison "
                             "with the laboratory is the ensemble's (--flow-rate all --ensemble 5)",
                   **{"pass": bool(valid)})
    else:
        comparison = compare(runs, bypass, arrival, p["upper_height"])
        judged = [c["met"] for c in comparison.values() if c["met"] is not None]
        rep.update(setup={**{k: v for k, v in p.items() if k != "flow_rate_ml_min"}, "flow_rates_ml_min": rates,
                          "members": len(seeds), "inlet_noise": noise, "physics_overrides": overrides,
                          "grill": bool(grill), "calibration": "water-pmma"},
                   laboratory=LAB, comparison=comparison, fig8_events=fig8_events(runs),
                   criterion="every member reached t_end with its mass balance closed, and every laboratory target "
                             "that can be judged at this block height is met (the bypass ratio falls with the flow "
                             f"rate (Spearman's rho < 0) and is under {BYPASS_ZERO:g} at 3.0 mL/min and above; the "
                             "first arrival at 2.0 mL/min within 25 % of 8.0 s on 20 cm blocks)",
                   **{"pass": bool(valid and (quick or all(judged)))})
    if single:
        if root:
            report.write(out_dir, NAME, rep)
            row = runs[0]
            print(f"fracsph experiment {NAME}: {row['simulated_s']:.3g} s of flow at {row['flow_rate_ml_min']:g} "
                  f"mL/min in {row['wall_s']:.0f} s; injected {row['injected_mass_kg'] * 1e6:.3g} mg, on the scale "
                  f"{row['outflow_mass_kg'] * 1e6:.3g} mg (bypass {row['bypass_ratio']:.2f}), first arrival "
                  f"{'none' if row['first_arrival_s'] is None else format(row['first_arrival_s'], '.2f') + ' s'}, "
                  f"mode {row.get('mode')}, {row.get('trails')} trail(s); "
                  f"{'pass' if rep['pass'] else 'FAIL'}", flush=True)
        return rep
    return report.conclude(out_dir, rep, lambda path: _ensemble_figure(rep, path), plot and root, saved,
                           ["flow_rate_ml_min", "seed", "status", "bypass_ratio", "first_arrival_s", "mode", "trails",
                            "steps", "wall_s"])


def _ensemble_figure(rep, path):
    """Bypass ratio and first arrival against flow rate (members and their mean +- std, the
    laboratory beside them), and the scale against time at the lowest, middle and highest
    rates (the paper's Fig. 7: every member thin, their mean thick)."""
    runs, lab = rep["runs"], rep["laboratory"]
    fig, (a, b, c) = report.panels(3, size=(16, 4.4))
    qs = sorted(float(q) for q in rep["bypass_ratio"])
    a.plot([r["flow_rate_ml_min"] for r in runs], [r["bypass_ratio"] for r in runs], ".", color="0.6",
           label="members")
    stats = [rep["bypass_ratio"][f"{q:g}"] for q in qs]
    a.errorbar(qs, [s["mean"] for s in stats], yerr=[s["std"] or 0.0 for s in stats], fmt="o-", capsize=3,
               label="mean +- std, whole run")
    late = [(q, s["late"]) for q, s in zip(qs, stats) if s["late"]["mean"] is not None]
    if late:
        a.errorbar([q for q, _ in late], [s["mean"] for _, s in late], yerr=[s["std"] or 0.0 for _, s in late],
                   fmt="s--", capsize=3, label="mean +- std, last 40 % of the run")
    a.axvspan(lab["bypass_zero_from_ml_min"], max(qs + [lab["bypass_zero_from_ml_min"]]) + 0.25, color="tab:green",
              alpha=0.15, label=f"laboratory: ~0 from {lab['bypass_zero_from_ml_min']:g} mL/min")
    a.set_ylim(-0.05, 1.05)
    report.label(a, "flow rate [mL/min]", "bypass ratio (scale / injected)", "bypass at the fracture")
    arr = [(r["flow_rate_ml_min"], r["first_arrival_s"]) for r in runs if r["first_arrival_s"] is not None]
    if arr:
        b.plot(*zip(*arr), ".", color="0.6", label="members")
    st = [(q, rep["first_arrival_s"][f"{q:g}"]) for q in qs if rep["first_arrival_s"][f"{q:g}"]["mean"] is not None]
    if st:
        b.errorbar([q for q, _ in st], [s["mean"] for _, s in st], yerr=[s["std"] or 0.0 for _, s in st], fmt="o-",
                   capsize=3, label=f"mean +- std ({rep['setup']['upper_height'] * 100:g} cm block)")
    b.plot([lab["first_arrival_flow_rate_ml_min"]], [lab["first_arrival_s"]], "*", ms=12, color="tab:red",
           label=f"laboratory ({lab['upper_height_m'] * 100:g} cm blocks)")
    report.label(b, "flow rate [mL/min]", "first arrival on the scale [s]", "first arrival")
    shown = sorted({qs[0], qs[len(qs) // 2], qs[-1]})
    for k, q in enumerate(shown):
        colour = f"C{k}"
        members = [r for r in runs if r["flow_rate_ml_min"] == q and r["outflow"]]
        for r in members:
            t, m = np.array(r["outflow"]).T
            c.plot(t, m * 1e6, lw=0.6, alpha=0.5, color=colour)
        if members:
            n = min(len(r["outflow"]) for r in members)
            t = np.array(members[0]["outflow"])[:n, 0]
            mean = np.mean([np.array(r["outflow"])[:n, 1] for r in members], axis=0)
            c.plot(t, mean * 1e6, lw=2, color=colour, label=f"{q:g} mL/min (mean of {len(members)})")
    report.label(c, "time [s]", "on the scale [mg]", "outflow against time (Fig. 7)")
    report.save_figure(fig, path)


#: The fifteen-inlets experiment (Fig. 4): the lab's 15 tubes at 2.5 mL/min each, equally spaced
#: along the top of a 20 cm block (13.3 mm apart), as a periodic strip of FIFTEEN_TUBES of them
#: 13.5 mm apart (27 spacings at 0.5 mm), against the sponge (the diffuse inlet) of the same total
#: rate; the fracture closed 5 mm behind the face (its back wall's surface 3.5 mm in), so that it
#: fills within the run (the lab's reaches 20 cm and filled over tens of seconds; this one holds
#: 0.24 mL, three seconds of the strip's 5 mL/min).
FIFTEEN_NAME = "fifteen-inlets"
FIFTEEN_TUBES, FIFTEEN_PITCH = 2, 0.0135
FIFTEEN = dict(flow_rate_ml_min=2.5, dx=5e-4, upper_height=0.05, lower_height=0.02, width=FIFTEEN_TUBES * FIFTEEN_PITCH,
               fracture_depth=0.005, t_end=12.0)
FIFTEEN_QUICK = dict(flow_rate_ml_min=2.5, dx=5e-4, upper_height=0.01, lower_height=0.005,
                     width=FIFTEEN_TUBES * FIFTEEN_PITCH, fracture_depth=0.005, t_end=0.3)
INLET_KINDS = {"point-wise": {"inlet": "tubes"}, "diffuse": {"inlet": "diffuse"}}
#: The laboratory's ordering (Kordilla et al. 2016 s3.1, Fig. 4).
FIFTEEN_LAB = {"first_arrival": "point-wise earlier", "fracture_fill": "diffuse faster",
               "steady_state": "diffuse sooner", "trails": "point-wise more (15 droplet trails)"}


def fifteen_inlets(out_dir, *, quick=False, flow_rate_ml_min=None, flow_rates=None, ensemble=None, dx=None,
                   height=None, t_end=None, seed=0, plot=True, physics_overrides=None, fracture_depth=None,
                   grill=False):
    """The point-wise and the diffuse inlet on the stacked blocks (Fig. 4): FIFTEEN_TUBES tubes at
    `flow_rate_ml_min` (2.5) each on a periodic strip, and the sponge of the same total rate, the
    fracture closed `fracture_depth` behind the face. Per kind (with `ensemble` = N, N seeded
    members each, with the inlets' noise): the scale against time, the first arrival, the time
    the fracture is full (FILLED of its capacity), the time to steady state (the scale gaining
    STEADY of the inflow over STEADY_WINDOW_S), the trails; the laboratory's ordering judged.
    Writes DIR/fifteen-inlets.json and its PNG."""
    if flow_rates is not None:
        raise CaseError("fifteen-inlets runs one rate per tube (--flow-rate Q, default 2.5 mL/min)", key="flow_rates",
                        value=repr(flow_rates), allowed="one rate")
    p = _scene_settings(FIFTEEN_QUICK if quick else FIFTEEN, ensemble, seed, flow_rate_ml_min=flow_rate_ml_min,
                        dx=dx, upper_height=height, t_end=t_end, fracture_depth=fracture_depth)
    default_depth = FULL["fracture_depth"]
    overrides = {k: float(v) for k, v in sorted((physics_overrides or {}).items())}
    seeds = [seed] if ensemble is None else list(range(ensemble))
    root = parallel.rank(parallel.world()) == 0
    saved = report.Resumable(out_dir, FIFTEEN_NAME,
                             lambda r: (r["inlet"], r["seed"], r["dx"], r["upper_height_m"], r["t_end_s"],
                                        r["fracture_depth_m"], r["flow_rate_ml_min"], r["rate_noise"],
                                        tuple(sorted(r["physics_overrides"].items())), bool(r["grill"])),
                             enabled=not quick, program="fracsph experiment")

    def one(kind, s):
        noise = {} if ensemble is None else {k: v for k, v in ENSEMBLE_INLET.items()
                                             if kind == "point-wise" or k != "position_jitter"}
        row = run_one(out_dir, p, s, overrides=overrides, grill=grill, default_depth=default_depth, noise=noise,
                      picture_dir=None, plot=plot and s == seeds[0], movie=False,
                      inlets={**INLET_KINDS[kind], "tubes": FIFTEEN_TUBES, "fracture_back": "closed"})
        return {**row, "inlet_kind": kind}

    key = lambda item: (INLET_KINDS[item[0]]["inlet"], item[1], p["dx"], p["upper_height"], p["t_end"],
                        p["fracture_depth"], p["flow_rate_ml_min"], 0.0 if ensemble is None else
                        ENSEMBLE_INLET["rate_noise"], tuple(overrides.items()), bool(grill))
    runs = saved.run_missing([(kind, s) for kind in INLET_KINDS for s in seeds], key, one,
                             lambda kind, s: f"{kind}, seed {s}",
                             lambda r: (f"first arrival {r['first_arrival_s']}, fracture full at {r['fracture_fill_s']}, "
                                        f"steady at {r['steady_state_s']}, {r['flow_summary']['max_trails']} trail(s) "
                                        f"at most; {r['simulated_s']:.2f} s in {r['wall_s']:.0f} s"))
    by_kind = {kind: [r for r in runs if r["inlet_kind"] == kind] for kind in INLET_KINDS}
    figures = {name: {kind: _stat(r[field] for r in rs) for kind, rs in by_kind.items()}
               for name, field in (("first_arrival_s", "first_arrival_s"), ("fracture_fill_s", "fracture_fill_s"),
                                   ("steady_state_s", "steady_state_s"))}
    for name in figures:        # how many members never got there within the run
        for kind, rs in by_kind.items():
            figures[name][kind]["never"] = sum(r[name] is None for r in rs)
    trails = {kind: {**_stat(r["flow_summary"]["max_trails"] for r in rs),
                     "final": _stat(r["flow_summary"]["final_trails"] for r in rs)} for kind, rs in by_kind.items()}

    def earlier(a, b, name):
        """Whether kind a's mean time is before kind b's (a member that never got there counts as
        after every one that did); None when neither got there."""
        ma, mb = figures[name][a], figures[name][b]
        if ma["n"] == 0 and mb["n"] == 0:
            return None
        if ma["n"] == 0 or mb["n"] == 0:
            return mb["n"] == 0
        return bool(ma["mean"] < mb["mean"] and ma["never"] <= mb["never"])

    comparison = {"point_wise_arrives_first": earlier("point-wise", "diffuse", "first_arrival_s"),
                  "diffuse_fills_the_fracture_faster": earlier("diffuse", "point-wise", "fracture_fill_s"),
                  "diffuse_reaches_steady_state_sooner": earlier("diffuse", "point-wise", "steady_state_s"),
                  "point_wise_forms_more_trails": bool(trails["point-wise"]["mean"] > trails["diffuse"]["mean"])}
    judged = [v for v in comparison.values() if v is not None]
    valid = all(_valid(r) for r in runs)
    rep = {"experiment": FIFTEEN_NAME, "case": FIFTEEN_NAME, "quick": quick,
           "setup": {**p, "tubes": FIFTEEN_TUBES, "tube_pitch_m": FIFTEEN_PITCH, "fracture_back": "closed",
                     "members": len(seeds), "physics_overrides": overrides, "calibration": "water-pmma",
                     "stands_for": f"the lab's 15 tubes 13.3 mm apart along a 20 cm block: a periodic strip of "
                                   f"{FIFTEEN_TUBES} tubes {FIFTEEN_PITCH * 1e3:g} mm apart, and the sponge across "
                                   "the same strip at the same total rate",
                     "filled_share": FILLED, "steady_share": STEADY, "steady_window_s": STEADY_WINDOW_S},
           "laboratory": FIFTEEN_LAB, **figures, "trails": trails, "comparison": comparison, "runs": runs,
           "criterion": "every run reached t_end with its mass balance closed, and the laboratory's ordering holds "
                        "wherever it can be judged within the run (point-wise arrives first and forms more trails; "
                        "diffuse fills the fracture faster and reaches steady state sooner)",
           "pass": bool(valid and (quick or (judged and all(judged))))}

    def figure(path):
        fig, (a, b, c) = report.panels(3, size=(16, 4.4))
        for k, (kind, rs) in enumerate(by_kind.items()):
            for j, r in enumerate(rs):
                if r["outflow"]:
                    t, m = np.array(r["outflow"]).T
                    a.plot(t, m * 1e6, color=f"C{k}", lw=1.5 if j == 0 else 0.6, label=kind if j == 0 else None)
                if r.get("fracture_mass_history"):
                    tf, mf = np.array(r["fracture_mass_history"]).T
                    b.plot(tf, mf * 1e6, color=f"C{k}", lw=1.5 if j == 0 else 0.6, label=kind if j == 0 else None)
        cap = runs[0].get("fracture_capacity_kg")
        if cap:
            b.axhline(cap * 1e6, color="0.5", ls=":", label="the fracture's capacity")
        report.label(a, "time [s]", "on the scale [mg]", "outflow against time (Fig. 4)")
        report.label(b, "time [s]", "in the fracture [mg]", "filling the fracture")
        kinds = list(by_kind)
        c.bar(kinds, [trails[kd]["mean"] or 0 for kd in kinds], yerr=[trails[kd]["std"] or 0 for kd in kinds],
              color=["C0", "C1"], capsize=4)
        report.label(c, "inlet", f"most trails at once (strip of {FIFTEEN_TUBES} inlets)", "trails", legend=False)
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot and root, saved,
                           ["inlet_kind", "seed", "status", "first_arrival_s", "fracture_fill_s", "steady_state_s",
                            "bypass_ratio", "trails", "steps", "wall_s"])
