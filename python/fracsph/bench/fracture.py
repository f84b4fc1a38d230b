"""fracsph bench fracture: the main job's scene (fracsph.scenes.fracture_intersection at 2 mL/min,
dx = 0.5 mm, a 5 cm block) from rest for `--steps` steps (default of the command: 100; use a few
thousand, the water is still in the tube for the first ~500), in this process, at the thread count
of `--threads` (its first entry). Reports fluid particle-steps/s, and each phase's share of the
wall time, the inlets (emission, spacing checks, driven bores), the mass ledger's scale and the
flow-mode analysis of the last state included. Not a test: numbers for the README and issues."""
from __future__ import annotations

import time

from .. import Output, flowmodes, get_threads, scenes, set_threads
from .results import write_json


def fracture(args):
    before = get_threads()
    threads = int(str(args.threads or before).split(",")[0])
    set_threads(threads)
    try:
        return _measure(args, threads)
    finally:
        set_threads(before)   # a caller in the same process keeps its thread count


def _measure(args, threads):
    sim, info = scenes.fracture_intersection(output=Output(quiet=True))
    e = sim.engine
    e.reset_phase_times()
    fluid_steps = 0
    t0 = time.time()
    chunk = max(1, args.steps // 20)
    done = 0
    while done < args.steps:
        n = min(chunk, args.steps - done)
        sim.run(steps=n)
        fluid_steps += n * len(sim.fluid)   # the count at the end of each chunk: it only grows between outflows
        done += n
    wall = time.time() - t0
    t1 = time.time()
    state = flowmodes.classify(sim.fluid.position, dx=5e-4, inlet_height=info.inlet_center[2], rivulet_length=0.025)
    analysis_s = time.time() - t1
    phases = dict(e.phase_times())
    phases["flow-mode analysis"] = analysis_s
    phases["other (Python, run loop)"] = max(0.0, wall - sum(v for k, v in phases.items() if k != "flow-mode analysis"))
    total = wall + analysis_s
    row = {"benchmark": "fracture", "threads": threads, "steps": args.steps, "simulated_s": sim.time,
           "fluid_particles": len(sim.fluid), "wall_particles": info.total_wall_particles,
           "active_walls": e.active_walls, "wall_s": wall, "fluid_particle_steps_per_s": fluid_steps / wall,
           "phase_s": phases, "phase_fraction": {k: v / total for k, v in phases.items()}, "mode": state.mode}
    print(f"fracture (5 cm, 2 mL/min, dx = 0.5 mm), {threads} thread(s): {args.steps} steps to t = {sim.time:.3f} s, "
          f"{len(sim.fluid)} fluid particles, {e.active_walls} of {info.total_wall_particles} walls active; "
          f"{row['fluid_particle_steps_per_s']:.3e} fluid particle-steps/s; "
          + ", ".join(f"{k} {100 * v:.1f} %" for k, v in row["phase_fraction"].items()), flush=True)
    if args.json:
        write_json(args.json, row)
    return row
