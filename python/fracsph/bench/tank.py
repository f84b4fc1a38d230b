"""The tank benchmark: the scene of bench/lammps/tank_rest.lmp.

N x N x N fluid (default 40^3 = 64000) at rest on a 3-layer wall, periodic in x and y, free
surface on top, density summation + Tait + Morris, h = 3.42 dx (about 166 neighbours), dx = 5 mm,
c0 = 10 sqrt(g H), fixed dt = 0.1 h / c0 as in the LAMMPS input. Each thread count runs in a fresh
process so its peak resident memory is its own. Reports particle-steps/s, the time per phase and
bytes per particle.

With ``--ranks 1,2``, each rank count runs under ``mpirun -n K`` (threads per rank from --threads,
default 1): particle-steps/s of the whole run, the time in communication (ghost exchange and
refresh, migration, re-cuts; the largest over ranks), the other phases (largest over ranks), and
the work imbalance after balancing.
"""
from __future__ import annotations

import json
import resource
import subprocess
import sys
import time

import numpy as np

from .. import Domain, Neighbors, Output, Physics, Simulation, Time, parallel, set_threads
from ..errors import CaseError
from ..references import G
from . import arch
from .results import write_json

VARIANTS = ("plain", "cohesion", "idle_walls", "plain_reproducible", "cohesion_reproducible")
#: The suffix of a variant run in reproducible mode (neighbors.reproducible): its cost row.
REPRODUCIBLE = "_reproducible"


# The support of the LAMMPS side of the comparison (bench/lammps/tank_rest.lmp).
TANK_H_OVER_DX = 3.42


def build(cells=40, h_over_dx=TANK_H_OVER_DX, variant="plain"):
    """The tank; variant "cohesion" adds the literal pair force (range 2h, s_ff = 3e-5 N, fluid at
    rest in no equilibrium: a cost measurement only), "idle_walls" adds a wall block with ten times
    the tank's wall particles far from any fluid (it must cost nothing per step); a variant ending
    in "_reproducible" is its base variant in reproducible mode (neighbors.reproducible)."""
    reproducible = variant.endswith(REPRODUCIBLE)
    variant = variant.removesuffix(REPRODUCIBLE)
    dx = 0.005
    height = cells * dx
    c0 = 10.0 * np.sqrt(G * height)
    h = h_over_dx * dx
    w = cells * dx
    extra = {"pair_force": "literal", "s_ff": 3.0e-5} if variant == "cohesion" else {}
    idle_depth = 30 * dx if variant == "idle_walls" else 0.0
    sim = Simulation(
        physics=Physics(dx=dx, h_over_dx=h_over_dx, rho0=1000.0, c0=c0, mu=1.0e-3, body_force=(0, 0, -G),
                        **extra),
        domain=Domain(lower=(0, 0, -4 * dx - idle_depth - 10 * dx), upper=(w, w, height + 10 * dx),
                      periodic=(True, True, False)),
        time=Time(dt=0.1 * h / c0), neighbors=Neighbors(reproducible=reproducible), output=Output(quiet=True))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(w, w, height))
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)
    if variant == "idle_walls":
        # 30 layers (10x the 3-layer floor) starting 10 dx below the floor: beyond any cutoff.
        sim.add_wall_block(lower=(0, 0, -4 * dx - idle_depth - 6 * dx), upper=(w, w, -4 * dx - 6 * dx))
    return sim


def _worker(threads, steps, cells, variant="plain", h_over_dx=TANK_H_OVER_DX):
    """One measurement in this process (on COMM_WORLD under mpirun); the figures on rank 0."""
    set_threads(threads)
    sim = build(cells, h_over_dx=h_over_dx, variant=variant)
    e = sim.engine
    e.run_steps(20)      # warm-up, as the LAMMPS input
    e.reset_phase_times()
    parallel.barrier(sim.comm)
    t0 = time.perf_counter()
    e.run_steps(steps)
    wall = time.perf_counter() - t0
    n = e.fluid_count + e.n_walls
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    phases, engine_bytes = e.phase_times(), e.bytes()
    neighbours = e.mean_neighbours()
    ghosts = e.remote_ghosts
    if sim.comm is not None:
        from mpi4py import MPI

        # The slowest rank sets the pace: the largest time of each phase, the largest memory.
        phases = {k: sim.comm.allreduce(v, op=MPI.MAX) for k, v in phases.items()}
        wall = sim.comm.allreduce(wall, op=MPI.MAX)
        rss_mb = sim.comm.allreduce(rss_mb, op=MPI.MAX)
        engine_bytes = sim.comm.allreduce(engine_bytes, op=MPI.MAX)
        ghosts = sim.comm.allreduce(ghosts, op=MPI.SUM)
    return {"variant": variant, "threads": threads, "ranks": e.ranks, "particles": n, "fluid_particles": e.fluid_count,
            "h_over_dx": h_over_dx, "remote_ghosts": ghosts, "remote_ghosts_share": ghosts / n,
            "imbalance": e.imbalance_after_balance if e.ranks > 1 else 1.0, "rebalances": e.rebalances,
            "communication_s": phases.get("communication", 0.0),
            "communication_fraction": phases.get("communication", 0.0) / wall if wall > 0 else 0.0,
            "wall_particles": e.n_walls, "active_walls": e.active_walls, "steps": steps,
            "fluid_particle_steps_per_s": e.fluid_count * steps / wall, "pair_force_pairs": e.pair_force_pairs,
            "wall_s": wall, "particle_steps_per_s": n * steps / wall,
            "neighbours_mean": neighbours, "list_rebuilds": e.list_rebuilds,
            "phase_s": phases, "engine_bytes": engine_bytes, "peak_rss_mb": rss_mb,
            "bytes_per_particle_engine": engine_bytes / n,
            "bytes_per_particle_peak_rss": rss_mb * 1024 * 1024 / n}


def measure(variant, threads, ranks, steps, cells, h_over_dx=TANK_H_OVER_DX):
    """One tank measurement (_worker's row) in a fresh process, under mpirun for ranks > 1, so
    that its peak memory is its own."""
    code = ("import json; from fracsph import parallel; from fracsph.bench.tank import _worker; "
            f"r = _worker({threads}, {steps}, {cells}, '{variant}', h_over_dx={h_over_dx}); "
            "parallel.rank(parallel.world()) == 0 and print('RESULT' + json.dumps(r))")
    cmd, env = parallel.launch(ranks, [sys.executable, "-c", code], threads=threads)
    out = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if out.returncode != 0:
        raise RuntimeError(f"bench worker failed: {out.stderr[-2000:]}")
    line = [text for text in out.stdout.splitlines() if text.startswith("RESULT")][-1]
    return json.loads(line[len("RESULT"):])


def tank(args):
    ranks = [int(k) for k in str(args.ranks).split(",") if k] if getattr(args, "ranks", None) else None
    threads = [int(t) for t in str(args.threads or ("1" if ranks else "1,2")).split(",") if t]
    variants = [v for v in str(getattr(args, "variants", "plain")).split(",") if v]
    for v in variants:
        if v not in VARIANTS:
            raise CaseError(f"unknown tank variant '{v}'; known: {', '.join(VARIANTS)}", key="variants",
                            value=v, allowed=", ".join(VARIANTS))
    h_over_dx = float(getattr(args, "h_over_dx", None) or TANK_H_OVER_DX)
    if not (1.0 < h_over_dx < 6.0):
        raise CaseError(f"--h-over-dx {h_over_dx!r}: must be in (1, 6) (LAMMPS's side: 3.42; the calibration: 2.4)",
                        key="h_over_dx", value=repr(h_over_dx), allowed="(1, 6)")
    # Which code runs, and the portable code's rate beside it (the same invocation, one thread).
    code = arch.side_by_side()
    print(f"tank: {arch.describe(code)}", flush=True)
    runs = []
    for variant, t, k in [(v, t, k) for v in variants for t in threads for k in (ranks or [None])]:
        steps = args.steps if not variant.startswith("cohesion") else max(5, args.steps // 10)
        r = measure(variant, t, k or 1, steps, args.cells, h_over_dx)
        runs.append(r)
        ph = r["phase_s"]
        where = f"{r['ranks']} rank(s) x {t} thread(s)" if k is not None else f"{t} thread(s)"
        print(f"tank {args.cells}^3 {variant}: {where}: {r['particle_steps_per_s']:.3e} particle-steps/s "
              f"({r['fluid_particle_steps_per_s']:.3e} fluid), {r['wall_particles']} walls "
              f"({r['active_walls']} active), "
              f"{r['neighbours_mean']:.1f} neighbours, peak RSS {r['peak_rss_mb']:.0f} MB, "
              f"imbalance {r['imbalance']:.3f}, communication {r['communication_s']:.2f} s "
              f"({100 * r['communication_fraction']:.1f} %), phases "
              + ", ".join(f"{name} {v:.2f} s" for name, v in ph.items()), flush=True)
    result = {"benchmark": "tank", "cells": args.cells, "h_over_dx": h_over_dx, "arch": code, "runs": runs}
    plain = {r["threads"]: r for r in runs if r["variant"] == "plain" and r["ranks"] == 1}
    for r in runs:
        if r["variant"] != "plain" and r["ranks"] == 1 and r["threads"] in plain:
            r["fluid_throughput_vs_plain"] = r["fluid_particle_steps_per_s"] / plain[r["threads"]]["fluid_particle_steps_per_s"]
            print(f"tank {r['variant']} / plain at {r['threads']} thread(s): "
                  f"{r['fluid_throughput_vs_plain']:.3f} of the plain fluid throughput")
    default_mode = {(r["variant"], r["threads"], r["ranks"]): r for r in runs}
    for r in runs:
        base = default_mode.get((r["variant"].removesuffix(REPRODUCIBLE), r["threads"], r["ranks"]))
        if r["variant"].endswith(REPRODUCIBLE) and base:
            r["throughput_vs_default_mode"] = r["particle_steps_per_s"] / base["particle_steps_per_s"]
            print(f"tank {r['variant']} / {base['variant']} at {r['ranks']} rank(s) x {r['threads']} thread(s): "
                  f"{r['throughput_vs_default_mode']:.3f} of the default mode's throughput")
    if ranks:
        one = {(r["variant"], r["threads"]): r for r in runs if r["ranks"] == 1}
        for r in runs:
            base = one.get((r["variant"], r["threads"]))
            if base and r["ranks"] > 1:
                r["speedup_vs_one_rank"] = r["particle_steps_per_s"] / base["particle_steps_per_s"]
                print(f"tank {r['variant']}: {r['ranks']} ranks / 1 rank at {r['threads']} thread(s) per rank: "
                      f"{r['speedup_vs_one_rank']:.2f}x")
    if args.json:
        write_json(args.json, result)
    arch.check(code)        # after the figures are written: a slow build is reported, not hidden
    return result
