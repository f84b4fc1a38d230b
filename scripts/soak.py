#!/usr/bin/env python3
"""A soak with faults (issue 25): the main scene run to the end once, and once killed again and
again and resumed, whose last frames must be bitwise the same.

    python scripts/soak.py --out DIR [--steps 100000] [--kills 10] [--seed 0] [--ranks 2]
                           [--other-ranks 1,3] [--checkpoint-every 2000] [--reuse-reference]

The scene is the main job's (fracsph.scenes.fracture_intersection at its defaults: dx = 0.5 mm,
a 5 cm block over a 2.5 mm fracture and a 2 cm block, a tube inlet at 2 mL/min, outflow faces),
in reproducible mode (neighbors.reproducible), with a checkpoint every --checkpoint-every steps
and a frame every twentieth of the run. It runs through fracsph-run under mpirun:

1. uninterrupted, on --ranks ranks: the reference;
2. the soak: started on --ranks ranks and, --kills times, stopped after a random wall time
   (the reference's wall time x the fraction of steps left / (kills left + 1) x U[0.3, 1]) by SIGKILL to every process
   of the job or by SIGTERM to every rank (as a batch system ends a job: each rank writes a
   checkpoint at the end of its step and exits 0), each chosen at random (seeded), then resumed
   with `--restart latest` (from scratch when no checkpoint was written yet), on --ranks ranks
   or, one time in three, on one of --other-ranks;
3. the comparison: every frame both runs wrote (by particle id: ids, positions, velocities
   bitwise), and the last frame's mass balance (injected - in the scene - left through the
   outflow faces) in particle masses.

Pass: all --kills faults were delivered, the soak's last frame (and every frame) is bitwise the
reference's, and its mass balance closes to one particle mass. Writes DIR/soak.json and DIR/soak.png (the report's shape is the
validation cases': fracsph.validation.report); the committed copy is docs/validation/soak/.
Run it with the Python that has fracsph installed (`. .venv/bin/activate`). Measured figures
and the command that made them are in the committed report.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time

import numpy as np

from fracsph import Neighbors, Output, parallel, scenes
from fracsph.validation import report, reproducibility


def build(out_dir, steps, checkpoint_every, dx):
    # The case names a folder (a checkpoint interval needs one); each run's -o replaces it.
    output = Output(directory=os.path.join(out_dir, "soak"), quiet=True, every_steps=max(1, steps // 20),
                    checkpoint_every_steps=checkpoint_every, checkpoint_keep=2)
    sim, info = scenes.fracture_intersection(dx=dx, output=output)
    sim.neighbors = Neighbors(reproducible=True)
    os.makedirs(out_dir, exist_ok=True)
    return sim.write_case(os.path.join(out_dir, "soak-case.json"), steps=steps), info


def frames(out):
    """{step: (ids, positions, velocities, attrs)} of the fluid of every frame in out/frames."""
    return {f[0]: f[1:] for f in reproducibility.fluid_frames(out)}


def newest_checkpoint_step(out):
    found = sorted(glob.glob(os.path.join(out, "checkpoints", "checkpoint_*.h5")))
    return int(os.path.basename(found[-1])[len("checkpoint_"):-3]) if found else None


def ranks_of(p, ranks):
    """The processes that run the ranks: mpirun's children, or the process itself on one rank."""
    if ranks <= 1:
        return [p.pid]
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(p.pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


def stop(p, ranks, fault):
    """Sends `fault` as a batch system or a crash would: SIGTERM to every rank (each stops at the
    end of its step, writes a checkpoint and exits 0; mpirun itself would abort the job on it),
    SIGKILL to every rank and to mpirun."""
    targets = ranks_of(p, ranks) + ([p.pid] if fault == "SIGKILL" and ranks > 1 else [])
    for pid in targets:
        try:
            os.kill(pid, signal.SIGKILL if fault == "SIGKILL" else signal.SIGTERM)
        except ProcessLookupError:
            pass  # it ended meanwhile


def start(case, out, ranks, restart):
    cmd, env = parallel.launch(ranks, [parallel.run_executable(), case, "-o", out, "-q"]
                               + (["--restart", "latest"] if restart else []), threads=1)
    # Its own session, so that a SIGKILL reaches mpirun and every rank at once.
    return subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="soak-out")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--other-ranks", default="1,3")
    ap.add_argument("--checkpoint-every", type=int, default=2000)
    ap.add_argument("--dx", type=float, default=5e-4)
    ap.add_argument("--reuse-reference", action="store_true",
                    help="take the uninterrupted run from an earlier call in the same --out (same steps, ranks, "
                         "checkpoint interval and dx) instead of running it again")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.kills < 0 or args.ranks < 1 or args.checkpoint_every < 1:
        ap.error("--steps, --ranks and --checkpoint-every must be >= 1, --kills >= 0")
    others = [int(k) for k in args.other_ranks.split(",") if k.strip()]
    rng = random.Random(args.seed)
    case, _ = build(args.out, args.steps, args.checkpoint_every, args.dx)
    shutil.rmtree(os.path.join(args.out, "soak"), ignore_errors=True)  # never resume an earlier soak

    full = os.path.join(args.out, "full")
    reference_file = os.path.join(full, "reference.json")
    reference = {"steps": args.steps, "ranks": args.ranks, "checkpoint_every": args.checkpoint_every, "dx": args.dx}
    kept = None
    if args.reuse_reference and os.path.exists(reference_file):
        with open(reference_file) as f:
            kept = json.load(f)
    if kept is not None and all(kept.get(k) == v for k, v in reference.items()):
        reference_wall = kept["wall_s"]
        print(f"soak: reusing the uninterrupted run in {full} ({reference_wall:.0f} s)", flush=True)
    else:
        shutil.rmtree(full, ignore_errors=True)
        t0 = time.perf_counter()
        p = start(case, full, args.ranks, restart=False)
        _, err = p.communicate()
        reference_wall = time.perf_counter() - t0
        if p.returncode != 0:
            sys.exit(f"soak: the uninterrupted run failed (exit {p.returncode}):\n{err[-3000:]}")
        with open(reference_file, "w") as f:
            json.dump({**reference, "wall_s": reference_wall}, f)
        print(f"soak: uninterrupted run on {args.ranks} ranks: {args.steps} steps in {reference_wall:.0f} s", flush=True)

    soak = os.path.join(args.out, "soak")
    attempts, kills_left, ranks, soak_wall = [], args.kills, args.ranks, 0.0
    while True:
        restart = newest_checkpoint_step(soak) is not None
        from_step = newest_checkpoint_step(soak) if restart else 0
        t0 = time.perf_counter()
        p = start(case, soak, ranks, restart)
        fault = None
        if kills_left > 0:
            # Spread the kills left over the steps left: the run's cost per step grows as the
            # inlet fills the scene, so the remaining fraction of the steps underestimates the
            # time left and each kill lands before the end.
            left = 1.0 - from_step / args.steps
            delay = rng.uniform(0.3, 1.0) * reference_wall * left / (kills_left + 1)
            fault = rng.choice(["SIGKILL", "SIGTERM"])
            try:
                p.wait(timeout=delay)
                fault = None  # it ended first
            except subprocess.TimeoutExpired:
                stop(p, ranks, fault)
                kills_left -= 1
        _, err = p.communicate()
        wall = time.perf_counter() - t0
        soak_wall += wall
        row = {"attempt": len(attempts) + 1, "ranks": ranks, "restarted_from_step": from_step if restart else None,
               "fault": fault, "exit_code": p.returncode, "wall_s": wall,
               "checkpoint_step_after": newest_checkpoint_step(soak)}
        attempts.append(row)
        print(f"soak: attempt {row['attempt']} on {ranks} ranks from step {from_step}: "
              f"{fault or 'ran to the end'}, exit {p.returncode}, {wall:.0f} s, newest checkpoint "
              f"{row['checkpoint_step_after']}", flush=True)
        # A run ends 0 when it reached its last step or stopped cleanly on SIGTERM; a SIGKILL that
        # came after the run's end leaves its 0.
        if p.returncode != 0 and fault != "SIGKILL":
            sys.exit(f"soak: attempt {row['attempt']} exited {p.returncode}:\n{err[-3000:]}")
        if fault is None or (fault == "SIGKILL" and p.returncode == 0):  # SIGKILL never ends 0: it came late
            break
        ranks = rng.choice(others) if others and rng.random() < 1 / 3 else args.ranks

    ref, got = frames(full), frames(soak)
    if not got or not ref:
        sys.exit(f"soak: no frames to compare ({len(ref)} uninterrupted, {len(got)} soaked)")
    compared = []
    for step in sorted(set(ref) & set(got)):
        a, b = ref[step], got[step]
        same_ids = np.array_equal(a[0], b[0])
        compared.append({"step": step, "ids_equal": bool(same_ids),
                         "bitwise": bool(same_ids and reproducibility.bitwise_equal(a[1], b[1])
                                         and reproducibility.bitwise_equal(a[2], b[2])),
                         "max_position_deviation_dx": float(np.abs(a[1] - b[1]).max() / args.dx)
                         if same_ids and len(a[0]) else (0.0 if same_ids else float("inf"))})
    last = got[max(got)][3]
    fluid = len(got[max(got)][0])
    particle_mass = float(last["fluid_mass_kg"]) / max(1, fluid)
    balance = abs(float(last["mass_balance_error_kg"])) / particle_mass
    final_bitwise = bool(compared) and compared[-1]["step"] == args.steps and compared[-1]["bitwise"]
    faults = sum(a["fault"] is not None for a in attempts)
    # All --kills faults delivered: a run that ends before its last kill is a shorter soak.
    ok = final_bitwise and all(c["bitwise"] for c in compared) and balance <= 1.0 and faults == args.kills
    rep = {"case": "soak", "command": "python scripts/soak.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "scene": "the main job's fracture intersection (scenes.fracture_intersection defaults), reproducible mode",
           "steps": args.steps, "kills": args.kills, "faults_delivered": faults, "seed": args.seed, "ranks": args.ranks,
           "other_ranks": others, "checkpoint_every_steps": args.checkpoint_every, "dx": args.dx,
           "reference_wall_s": reference_wall, "soak_wall_s": soak_wall, "fluid_at_end": fluid,
           "injected_mass_kg": float(last.get("inlet_injected_mass_kg", 0.0)),
           "outflow_mass_kg": float(last.get("outflow_mass_kg", 0.0)),
           "mass_balance_error_particles": balance, "final_frame_bitwise": final_bitwise,
           "frames_compared": compared, "runs": attempts, "pass": ok}

    def figure(path):
        fig, ax = report.panels(2, (10, 3.8))
        start_step = [a["restarted_from_step"] or 0 for a in attempts]
        end_step = [a["checkpoint_step_after"] if a["fault"] else args.steps for a in attempts]
        for a, s0, s1 in zip(attempts, start_step, end_step):
            color = {"SIGKILL": "tab:red", "SIGTERM": "tab:orange", None: "tab:green"}[a["fault"]]
            ax[0].plot([a["attempt"]] * 2, [s0, s1 or s0], color=color, lw=6)
            ax[0].text(a["attempt"], (s1 or s0), f"{a['ranks']}r", fontsize=7, ha="center", va="bottom")
        for name, color in (("SIGKILL", "tab:red"), ("SIGTERM", "tab:orange"), ("to the end", "tab:green")):
            ax[0].plot([], [], color=color, lw=6, label=name)
        report.label(ax[0], "attempt", "steps (from restart to newest checkpoint)", "the soak's attempts (ranks on top)")
        ax[1].semilogy([c["step"] for c in compared], [max(c["max_position_deviation_dx"], 1e-18) for c in compared], "o-",
                       label="soak vs uninterrupted")
        ax[1].axhline(1e-18, color="k", lw=0.6)
        report.label(ax[1], "step", "max position deviation [dx] (1e-18: bitwise)",
                     f"final frame bitwise: {final_bitwise}; balance {balance:.2g} particles")
        report.save_figure(fig, path)

    report.conclude(args.out, rep, figure, columns=["attempt", "ranks", "restarted_from_step", "fault", "exit_code",
                                                     "wall_s", "checkpoint_step_after"])
    return 0 if ok else 4


if __name__ == "__main__":
    sys.exit(main())
