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
"""
from __future__ import annotations

import dataclasses
import glob
import os

from .. import Output, analysis, flowmodes, parallel, pictures, scenes
from ..validation import report

NAME = "fracture-intersection"
#: The main job's run (README): the lab's 2 mL/min through a 1.5 mm tube, d_f = 2.5 mm, a 5 cm
#: upper block, the shipped water-on-PMMA calibration at 0.5 mm, 10 s of flow.
FULL = dict(flow_rate_ml_min=2.0, dx=5e-4, upper_height=0.05, lower_height=0.02, width=0.02, fracture_depth=0.01,
            t_end=10.0)
#: What CI runs: a 1 cm block on a 1 cm strip for 0.3 s.
QUICK = dict(flow_rate_ml_min=3.0, dx=5e-4, upper_height=0.01, lower_height=0.005, width=0.01,
             fracture_depth=0.005, t_end=0.3)


def _frames(out):
    return sorted(glob.glob(os.path.join(out, "frames", "frame_*.h5")))


def run(out_dir, *, quick=False, flow_rate_ml_min=None, dx=None, height=None, t_end=None, seed=0, plot=True,
        physics_overrides=None, fracture_depth=None, grill=False):
    """Runs the scene, analyses it and writes OUT/fracture-intersection.json and its PNGs.
    `physics_overrides`: {physics key: value} in place of the calibration's (a candidate model,
    e.g. {"contact_line_friction": 1.0}; the run's folder and row name it). `fracture_depth` [m]:
    how far the horizontal fracture reaches before its outflow face (the folder names it when it
    is not the default). `grill`: the blocks stand on the lab's hydrophobic grill (scenes.Grill())."""
    p = dict(QUICK if quick else FULL)
    default_depth = p["fracture_depth"]
    for key, value in (("flow_rate_ml_min", flow_rate_ml_min), ("dx", dx), ("upper_height", height),
                       ("t_end", t_end), ("fracture_depth", fracture_depth)):
        if value is not None:
            p[key] = float(value)
    comm = parallel.world()
    root = parallel.rank(comm) == 0
    overrides = {k: float(v) for k, v in sorted((physics_overrides or {}).items())}
    run_dir = os.path.join(out_dir, f"run-q{p['flow_rate_ml_min']:g}-dx{p['dx']:g}-seed{seed}"
                           + ("" if p["fracture_depth"] == default_depth else f"-depth{p['fracture_depth']:g}")
                           + "".join(f"-{k}{v:g}" for k, v in overrides.items()) + ("-grill" if grill else ""))
    # Frames every 0.1 s (at most 20 over a short run): a droplet slides down a 5 cm face in
    # about a second, so coarser frames would miss the first one on the face.
    frames_every = min(0.1, p["t_end"] / 20.0)
    sim, info = scenes.fracture_intersection(
        dx=p["dx"], flow_rate_ml_min=p["flow_rate_ml_min"], upper_height=p["upper_height"],
        lower_height=p["lower_height"], width=p["width"], fracture_depth=p["fracture_depth"], seed=seed,
        physics_overrides=overrides, grill=scenes.Grill() if grill else None,
        output=Output(directory=run_dir, every_time=frames_every, scale_every=min(0.05, frames_every),
                      quiet=not root, progress_interval_s=10.0))
    ended = report.run_guarded(lambda: sim.run(t_end=p["t_end"]))
    row = {"flow_rate_ml_min": p["flow_rate_ml_min"], "dx": p["dx"], "seed": seed,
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
    inlet = sim.inlets[0]
    scale = sim.scale
    everything = sim.gathered("position", "mass")
    row.update(particle_mass_kg=inlet["particle_mass_kg"], injected_mass_kg=inlet["injected_mass_kg"],
               backlog_kg=inlet["backlog_kg"], blocked_steps=inlet["blocked_steps"],
               outflow_mass_kg=sim.outflow["z-"]["mass_kg"], left_face_mass_kg=sim.outflow["x-"]["mass_kg"],
               fracture_outflow_mass_kg=sim.outflow["x+"]["mass_kg"], mass_balance_error_kg=sim.mass_balance_error,
               active_walls=sim.engine.active_walls, max_mach=sim.engine.max_mach,
               first_arrival_s=flowmodes.first_arrival(scale),
               outflow=[[float(t), float(m)] for t, m in zip(scale["time_s"], scale["outflow_kg"])])
    row["bypass_ratio"] = (row["outflow_mass_kg"] / row["injected_mass_kg"]) if row["injected_mass_kg"] > 0 else 0.0
    if root:
        pos, mass = everything["position"], everything["mass"]
        row["fluid_particles"] = int(len(pos))
        row["fracture_mass_kg"] = flowmodes.fracture_mass(pos, mass, floor_z=info.fracture_floor_z,
                                                          roof_z=info.fracture_roof_z)
        inlet_z = info.inlet_center[2]
        period = (0.0, p["width"], 0.0)      # the strip is periodic across the face
        state = flowmodes.classify(pos, dx=p["dx"], inlet_height=inlet_z, rivulet_length=0.5 * p["upper_height"],
                                   period=period)
        row.update(mode=state.mode, trails=state.trails, components=len(state.components))
        first_droplet, shots = None, []
        tracker = flowmodes.FlowTracker(dx=p["dx"], rho0=float(sim.physics.get("rho0")), inlet_height=inlet_z,
                                        rivulet_length=0.5 * p["upper_height"],
                                        fracture=(info.fracture_floor_z, info.fracture_roof_z), period=period)
        for path in _frames(run_dir):
            f = analysis.read_frame(path)
            s = tracker.add_frame(f)      # classify's state, and the bodies followed by their ids
            t = float(f["attrs"]["time"])
            if plot:
                shots.append((t, f["position"]))
            detached = any(c.top < inlet_z - 3 * p["dx"] for c in s.components)
            if first_droplet is None and detached:
                first_droplet = (t, f["position"])
        row["mode_history"] = tracker.history()
        row["first_droplet_s"] = first_droplet[0] if first_droplet else None
        # The report keeps the bodies its statistics are over (droplets of at least the tracker's
        # min_droplet_ml, and rivulets) and their events; every body followed, residues and spray
        # included, goes to the run's folder (flow-tracks.json), not into the report.
        tracks, summary = tracker.tracks(), tracker.summary()
        kept = tracker.kept(tracks)
        report.write(run_dir, "flow-tracks", {"tracks": tracks, "events": summary["events"]})
        row["droplets"] = [t for t in tracks if t["track"] in kept]
        row["flow_summary"] = {**summary, "events": [e for e in summary["events"] if e["track"] in kept],
                               "all_tracks_file": os.path.relpath(os.path.join(run_dir, "flow-tracks.json"), out_dir)}
    ok = row["status"] == "ok" and abs(row["mass_balance_error_kg"]) < row["particle_mass_kg"]
    rep = {"experiment": NAME, "quick": quick, "pass": bool(ok), "runs": [row],
           "criterion": "the run reached t_end and the mass balance closed to one particle mass; the comparison "
                        "with the laboratory is fracsph experiment's ensembles (issue 21)"}
    if root and plot:
        try:
            z_hi = float(sim.domain.get("upper")[2])
            view = dict(dx=p["dx"], lateral_range=(0.0, p["width"]), vertical_range=(0.0, z_hi),
                        inlet=info.inlet_center[1:], fracture=(info.fracture_floor_z, info.fracture_roof_z),
                        grill=None if info.grill_top_z is None else (scenes.Grill().drop, info.grill_top_z))
            if first_droplet:
                pictures.front_view(first_droplet[1], path=os.path.join(out_dir, f"{NAME}-first-droplet.png"),
                                    title=f"{p['flow_rate_ml_min']:g} mL/min, t = {first_droplet[0]:.2f} s", **view)
            pictures.front_view(everything["position"], path=os.path.join(out_dir, f"{NAME}-end.png"),
                                title=f"{p['flow_rate_ml_min']:g} mL/min, t = {sim.time:.2f} s: {row['mode']}", **view)
            pictures.scale_plot(scale, rho0=float(sim.physics.get("rho0")), path=os.path.join(out_dir, f"{NAME}.png"),
                                title=f"digital scale, {p['flow_rate_ml_min']:g} mL/min, first arrival "
                                      + (f"{row['first_arrival_s']:.2f} s" if row["first_arrival_s"] is not None
                                         else "none yet"))
            if shots:
                pictures.movie(shots, os.path.join(out_dir, f"{NAME}.gif"),
                               title=f"{p['flow_rate_ml_min']:g} mL/min", **view)
        except ImportError:
            print("fracsph experiment: matplotlib not installed; no pictures (pip install matplotlib)")
    report.write(out_dir, NAME, rep)
    if root:
        print(f"fracsph experiment {NAME}: {row['simulated_s']:.3g} s of flow at {row['flow_rate_ml_min']:g} mL/min "
              f"in {row['wall_s']:.0f} s; injected {row['injected_mass_kg'] * 1e6:.3g} mg, on the scale "
              f"{row['outflow_mass_kg'] * 1e6:.3g} mg (bypass {row['bypass_ratio']:.2f}), first arrival "
              f"{'none' if row['first_arrival_s'] is None else format(row['first_arrival_s'], '.2f') + ' s'}, "
              f"mode {row.get('mode')}, {row.get('trails')} trail(s); "
              f"{'pass' if ok else 'FAIL'}", flush=True)
    return rep
