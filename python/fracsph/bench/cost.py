"""fracsph bench cost-model --out DIR: what a run costs, from runs measured on this machine, and
from it the core-hours of the paper's runs (issue 21 s4; Kordilla et al. 2016: about 3 million
particles at dx = 0.5 mm for the 15 inlets, t < 50 s, and 4.4 million for the 20 cm blocks, about
5 s of flow on 256 cores).

The model. A run of N particles (fluid and the walls within reach of fluid: the engine's work)
for T simulated seconds on p cores costs

    core-seconds = N * S(dx) * T / (R * E(p))

- S(dx), steps per simulated second: the engine's time-step limits (acoustic CFL, viscous, force,
  capillary, contact-line; docs/physics.md s6) at the start of the scene at each spacing, times
  the ratio of the steps the measured runs took to that start's (the flow's speeds shorten the
  acoustic step);
- R, particle-steps per core-second: the calibrated water's bulk rate (the cohesive tank of
  `fracsph bench tank` at the calibration's h, pair force to 2 h, one core);
- E(p), parallel efficiency: 1 / (1 + kappa g(p)), g(p) the ghost share of a rank's cube of
  N / p particles (a shell of the cutoff's depth, physics.md s7), kappa fitted to the measured
  efficiency of 2 ranks against 1 on the same tank (with its measured ghost share).

The measured runs (the main job's scene, fracsph.scenes.fracture_intersection, 2 threads) give
the particle-steps per simulated second against flow rate, block height and spacing, the
throughput of the small scene (whose fixed costs per step a 3 million particle run does not
have), and the scene on 1 and 2 ranks. Not a test: the JSON and PNG go to DIR, the report under
docs/validation/cost-model/.
"""
from __future__ import annotations

import os
import time

import numpy as np

from .. import Output, calibrated, scenes, set_threads
from ..provenance import core_build
from ..validation import report
from .results import write_json
from .tank import measure

#: The scene runs: (label, dx [m], flow rate [mL/min], upper block [m], simulated seconds).
SCENE_RUNS = (("1.5 mL/min", 5e-4, 1.5, 0.05, 2.0), ("3 mL/min", 5e-4, 3.0, 0.05, 2.0),
              ("4.5 mL/min", 5e-4, 4.5, 0.05, 2.0), ("10 cm block", 5e-4, 2.0, 0.10, 2.0),
              ("dx 0.5 mm, first 0.25 s", 5e-4, 2.0, 0.05, 0.25), ("dx 0.25 mm, first 0.25 s", 2.5e-4, 2.0, 0.05, 0.25))
#: The spacings of the steps-per-second table [m].
SPACINGS = (5e-4, 2.5e-4, 1e-4)
#: The paper's runs (s3.1 and s3.3, Figs. 3, 4 and 8): particles, spacing, simulated seconds, cores.
PAPER_RUNS = (
    {"run": "15 inlets (Figs. 3-4)", "particles": 3.0e6, "dx": 5e-4, "simulated_s": 50.0, "cores": 256},
    {"run": "20 cm blocks at 0.1 mm (Fig. 8)", "particles": 4.4e6, "dx": 1e-4, "simulated_s": 5.0, "cores": 256},
)
QUICK_SCENE_RUNS = (("quick", 5e-4, 3.0, 0.01, 0.05),)


def start_steps_per_s(dx, calibration="water-pmma"):
    """Steps per simulated second the engine takes at the start of the main job's scene at `dx`
    (a 1 cm block: the limits depend on the spacing and the calibration, not on the size)."""
    sim, _ = scenes.fracture_intersection(dx=dx, upper_height=0.01, lower_height=0.005, width=0.01,
                                          fracture_depth=0.002, calibration=calibration, output=Output(quiet=True))
    sim.engine.run_steps(1)
    limits = sim.engine.dt_limits()
    dt = min(v for v in limits.values() if v > 0)
    return 1.0 / dt, {k: float(v) for k, v in limits.items()}


def scene_run(label, dx, q, height, t_end, threads):
    """One measured run of the main job's scene: steps, wall time, and the fluid (and active
    wall) particle-steps it did, summed chunk by chunk."""
    set_threads(threads)
    sim, info = scenes.fracture_intersection(dx=dx, flow_rate_ml_min=q, upper_height=height,
                                             output=Output(quiet=True))
    e = sim.engine
    fluid_steps = wall_steps = 0.0
    t0 = time.perf_counter()
    chunk = t_end / 20.0
    while sim.time < t_end * (1 - 1e-9):
        s0 = e.step_count
        sim.run(t_end=min(t_end, sim.time + chunk))
        n = e.step_count - s0
        fluid_steps += n * e.n_fluid        # the count at the end of each chunk
        wall_steps += n * e.active_walls
    wall = time.perf_counter() - t0
    steps = e.step_count
    return {"label": label, "dx": dx, "flow_rate_ml_min": q, "upper_height_m": height, "simulated_s": sim.time,
            "threads": threads, "steps": steps, "wall_s": wall, "fluid_particles_end": e.n_fluid,
            "wall_particles": info.total_wall_particles, "active_walls_end": e.active_walls,
            "mean_fluid": fluid_steps / steps, "mean_active_walls": wall_steps / steps,
            "steps_per_simulated_s": steps / sim.time,
            "fluid_particle_steps_per_simulated_s": fluid_steps / sim.time,
            "fluid_particle_steps_per_core_s": fluid_steps / wall / threads,
            "worked_particle_steps_per_core_s": (fluid_steps + wall_steps) / wall / threads,
            "wall_s_per_simulated_s": wall / sim.time}


def ghost_share(particles, ranks, depth):
    """Ghosts per owned particle of a rank's cube of particles / ranks lattice sites with a ghost
    shell `depth` spacings deep on every side (more than one rank)."""
    n = (particles / ranks) ** (1.0 / 3.0)
    return ((n + 2.0 * depth) ** 3 - n ** 3) / n ** 3


def model(rate_per_core, kappa, depth, steps_per_s):
    """core_hours(particles, dx, simulated_s, cores) of the fitted model, with its efficiency."""

    def core_hours(particles, dx, simulated_s, cores):
        eff = 1.0 if cores <= 1 else 1.0 / (1.0 + kappa * ghost_share(particles, cores, depth))
        core_s = particles * steps_per_s(dx) * simulated_s / (rate_per_core * eff)
        return core_s / 3600.0, eff

    return core_hours


def cost_model(args):
    out_dir = getattr(args, "out", None) or "cost-model-out"
    quick = bool(getattr(args, "quick", False))
    os.makedirs(out_dir, exist_ok=True)
    cal = calibrated("water-pmma", dx=5e-4)
    h_over_dx = float(cal.get("h_over_dx", 2.4))
    # The cutoff's depth in spacings: the pair force reaches 2 h; the list's skin on top.
    depth = 2.0 * h_over_dx + 0.5
    started = time.time()
    print(f"fracsph bench cost-model: start-of-run time steps at dx = {', '.join(f'{d * 1e3:g}' for d in SPACINGS)} mm",
          flush=True)
    start = {f"{d:g}": start_steps_per_s(d) for d in (SPACINGS[:1] if quick else SPACINGS)}
    runs = []
    for label, dx, q, height, t_end in (QUICK_SCENE_RUNS if quick else SCENE_RUNS):
        r = scene_run(label, dx, q, height, t_end, threads=2)
        if f"{dx:g}" not in start:
            start[f"{dx:g}"] = start_steps_per_s(dx)
        r["start_steps_per_simulated_s"] = start[f"{dx:g}"][0]
        r["steps_over_start"] = r["steps_per_simulated_s"] / r["start_steps_per_simulated_s"]
        runs.append(r)
        print(f"fracsph bench cost-model: {label}: {r['steps']} steps for {r['simulated_s']:.2f} s in "
              f"{r['wall_s']:.0f} s, mean fluid {r['mean_fluid']:.0f}, {r['fluid_particle_steps_per_core_s']:.3g} "
              f"fluid particle-steps per core-second ({r['steps_over_start']:.2f} x the start's steps)", flush=True)
    # The flowing runs' steps against the start's: the correction the model applies at every dx.
    flowing = [r["steps_over_start"] for r in runs if r["simulated_s"] >= 1.0] or [r["steps_over_start"] for r in runs]
    correction = float(np.mean(flowing))
    cells, steps = (12, 5) if quick else (30, 20)
    tank = {"1 rank": measure("cohesion", 1, 1, steps, cells, h_over_dx),
            "2 threads": measure("cohesion", 2, 1, steps, cells, h_over_dx),
            "2 ranks": measure("cohesion", 1, 2, steps, cells, h_over_dx)}
    rate = tank["1 rank"]["particle_steps_per_s"]
    eff2 = tank["2 ranks"]["particle_steps_per_s"] / (2 * rate)
    # The measured ghosts at 2 ranks (remote_ghosts: other ranks' particles a rank holds) give
    # kappa: 1 / E2 = 1 + kappa g2.
    g2 = tank["2 ranks"].get("remote_ghosts_share") or ghost_share(tank["2 ranks"]["particles"], 2, depth)
    kappa = max(0.0, (1.0 / eff2 - 1.0) / g2) if g2 > 0 else 0.0
    def steps_per_s(dx):
        if f"{dx:g}" not in start:          # a spacing outside SPACINGS (the quick run's): measured once
            start[f"{dx:g}"] = start_steps_per_s(dx)
        return correction * start[f"{dx:g}"][0]

    core_hours = model(rate, kappa, depth, steps_per_s)
    paper = []
    for pr in PAPER_RUNS:
        hours, eff = core_hours(pr["particles"], pr["dx"], pr["simulated_s"], pr["cores"])
        paper.append({**pr, "steps": steps_per_s(pr["dx"]) * pr["simulated_s"], "core_hours": hours,
                      "efficiency": eff, "wall_hours_on_its_cores": hours / pr["cores"],
                      "efficiency_at_64": core_hours(pr["particles"], pr["dx"], pr["simulated_s"], 64)[1]})
    # The measured main job against the model's bulk rate: how much the small scene's fixed
    # costs per step weigh.
    rep = {"benchmark": "cost-model", "case": "cost-model", "quick": quick, "core_build": core_build(),
           "calibration": "water-pmma", "h_over_dx": h_over_dx, "ghost_depth_dx": depth,
           "start_time_steps": {k: {"steps_per_simulated_s": v[0], "limits_s": v[1]} for k, v in start.items()},
           "steps_correction": correction, "scene_runs": runs, "tank": tank,
           "model": {"rate_particle_steps_per_core_s": rate, "efficiency_2_ranks": eff2, "ghost_share_2_ranks": g2,
                     "kappa": kappa,
                     "steps_per_simulated_s": {f"{d:g}": steps_per_s(d) for d in (SPACINGS[:1] if quick else SPACINGS)},
                     "efficiency": {str(p): core_hours(4.4e6, 1e-4, 1.0, p)[1] for p in (2, 16, 64, 256)}},
           "paper_runs": paper, "wall_s": time.time() - started, "runs": runs,
           "pass": True, "criterion": "a benchmark: it ran (the figures are the report)"}

    def figure(path):
        fig, (a, b) = report.panels()
        for r in runs:
            a.plot(r["mean_fluid"], r["fluid_particle_steps_per_core_s"], "o")
            a.annotate(r["label"], (r["mean_fluid"], r["fluid_particle_steps_per_core_s"]), fontsize=7)
        a.axhline(rate, color="tab:red", ls="--", label=f"bulk rate, cohesive tank ({rate:.3g} per core-s)")
        a.set_xscale("log")
        report.label(a, "mean fluid particles", "fluid particle-steps per core-second", "measured throughput")
        ps = np.array([1, 2, 4, 16, 64, 256, 1024])
        for pr in PAPER_RUNS:
            b.plot(ps, [core_hours(pr["particles"], pr["dx"], pr["simulated_s"], int(p))[0] for p in ps], "o-",
                   label=f"{pr['run']}: {pr['particles'] / 1e6:g} M, {pr['simulated_s']:g} s")
        b.set_xscale("log")
        b.set_yscale("log")
        report.label(b, "cores", "core-hours", "the paper's runs, modelled")
        report.save_figure(fig, path)

    report.write(out_dir, "cost-model", rep, figure)
    for pr in paper:
        print(f"fracsph bench cost-model: {pr['run']}: {pr['particles'] / 1e6:g} M particles, "
              f"{pr['steps']:.3g} steps: {pr['core_hours']:.3g} core-hours, {pr['wall_hours_on_its_cores']:.3g} h "
              f"on {pr['cores']} cores (efficiency {pr['efficiency']:.2f})", flush=True)
    if getattr(args, "json", None):
        write_json(args.json, rep)
    return rep
