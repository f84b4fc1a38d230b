"""The `fracsph` command line.

    fracsph run CASE.json [-o OUT] [--steps N | --t-end T] [--restart latest|FILE] [--walltime S] [-q | -v]
    fracsph validate NAME [--out DIR] [--quick]       NAME: poiseuille, couette, hydrostatic, slab,
                                                      laplace, pair-force-map, static-drop, stability,
                                                      contact-angle, sessile
    fracsph validate decomposition --ranks 1,2,3,4 [--out DIR]
    fracsph validate sessile --workers 2 [--out DIR]  the drops in 2 processes, costliest first
    fracsph validate sessile --symmetry none          whole drops (default: a quarter, 2 mirror planes)
    fracsph bench NAME [--json FILE] [--ranks 1,2]    NAME: tank
    fracsph calibrate --sigma 0.07 --theta 65 --dx 5e-4 [--h-over-dx 3.42] [--json FILE] [--store NAME]
Exit codes: 0 done, 2 bad input, 3 run-time guard, 1 anything else.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import sys

from . import _fracsph, calibration, materials, parallel, validation
from .bench import BENCHMARKS
from .config import DEFAULT_H_OVER_DX, schema
from .errors import CaseError, SimulationError
from .experiments import EXPERIMENT_FLOW_RATES, EXPERIMENTS


def _run(args):
    # The same C++ run procedure as fracsph-run (cpp/include/fracsph/app/run_case.hpp).
    walltime = float("inf") if args.walltime is None else args.walltime
    return _fracsph.run_case_file(args.case, out_dir=args.out or "", steps=-1 if args.steps is None else args.steps,
                                  t_end=-1.0 if args.t_end is None else args.t_end, restart=args.restart or "",
                                  walltime_s=walltime, quiet=args.quiet, verbose=args.verbose, program="fracsph run",
                                  comm=parallel.world())


def _validate(args):
    ranks = None
    if args.ranks:
        try:
            ranks = [int(k) for k in args.ranks.split(",") if k.strip()]
        except ValueError:
            raise CaseError(f"--ranks {args.ranks}: a comma-separated list of rank counts, e.g. 1,2,3,4",
                            key="ranks", value=args.ranks, allowed="1,2,...") from None
    rep = validation.run(args.name, args.out, quick=args.quick, plot=not args.no_plot, ranks=ranks,
                         workers=args.workers, symmetry=args.symmetry, calibration=args.calibration)
    return 0 if rep["pass"] else 4


def _experiment(args):
    if args.name not in EXPERIMENTS:
        raise CaseError(f"unknown experiment '{args.name}'; known: {', '.join(sorted(EXPERIMENTS))}",
                        key="experiment", value=args.name, allowed=", ".join(sorted(EXPERIMENTS)))
    one, several = _flow_rates(args.flow_rate, EXPERIMENT_FLOW_RATES[args.name])
    extra = {} if args.ensemble is None else {"ensemble": args.ensemble}
    if extra and args.name == "flow-modes":
        raise CaseError("--ensemble is fracture-intersection's and fifteen-inlets' (not flow-modes')", key="ensemble",
                        value=str(args.ensemble), allowed="fracture-intersection, fifteen-inlets")
    rep = EXPERIMENTS[args.name](args.out, quick=args.quick, flow_rate_ml_min=one, flow_rates=several, dx=args.dx,
                                 height=args.height, t_end=args.t_end, seed=args.seed, plot=not args.no_plot,
                                 physics_overrides=_physics_overrides(args.physics), fracture_depth=args.fracture_depth,
                                 grill=args.grill, **extra)
    return 0 if rep["pass"] else 4


def _flow_rates(text, every):
    """--flow-rate: one rate (mL/min), a comma-separated list, or "all" (the experiment's `every`):
    (one, None) or (None, [rates])."""
    if text is None:
        return None, None
    if text.strip() == "all":
        return None, list(every)
    try:
        rates = [float(q) for q in text.split(",") if q.strip()]
    except ValueError:
        rates = []
    if not rates or not all(0 < q < 1e3 for q in rates):
        raise CaseError(f"--flow-rate {text}: a rate in mL/min, a comma-separated list of rates in (0, 1000), or all",
                        key="flow_rate", value=text, allowed="Q, Q1,Q2,..., all")
    return (rates[0], None) if len(rates) == 1 and "," not in text else (None, rates)


def _physics_overrides(items):
    """{key: number} from --physics KEY=VALUE options; each key must be a numeric physics key."""
    out = {}
    numeric = sorted(k for k, spec in schema()["physics"].items() if spec["type"] == "a number")
    for item in items or ():
        key, sep, value = item.partition("=")
        if key == "dx":
            raise CaseError(f"--physics {item}: the spacing shapes the scene; use --dx", key="physics.dx",
                            value=value, allowed="--dx")
        if not sep or key not in numeric:
            raise CaseError(f"--physics {item}: KEY=VALUE with KEY a numeric physics key ({', '.join(numeric)})",
                            key="physics", value=item, allowed=", ".join(numeric))
        try:
            out[key] = float(value)
        except ValueError:
            raise CaseError(f"--physics {item}: physics.{key} = {value!r} is not a number", key=f"physics.{key}", value=value,
                            allowed="a number") from None
    return out



def _bench(args):
    if args.name not in BENCHMARKS:
        raise CaseError(f"unknown benchmark '{args.name}'; known: {', '.join(sorted(BENCHMARKS))}",
                        key="bench", value=args.name, allowed=", ".join(sorted(BENCHMARKS)))
    BENCHMARKS[args.name](args)
    return 0


def _calibrate(args):
    if args.coating_of and args.physics:
        raise CaseError("--physics with --coating-of: a coating keeps its base's water, model keys included",
                        key="physics", value=",".join(args.physics), allowed="--physics without --coating-of")
    if args.coating_of:
        res = calibration.calibrate_coating(base=args.coating_of, theta=args.theta, dx=args.dx,
                                            theta_volume_ml=args.theta_volume, drop_ring_time=args.drop_ring_time,
                                            drop_damp_time=args.drop_damp_time, drop_free=args.drop_free,
                                            ratio_guess=args.ratio_guess, max_iterations=args.max_iterations)
        args.sigma = res["sigma_target"]
        args.pair_force = res["physics"]["pair_force"]
    else:
        res = _calibrate_water(args)
    return _report_calibration(args, res)


def _calibrate_water(args):
    return calibration.calibrate(sigma=args.sigma, theta=args.theta, dx=args.dx, h_over_dx=args.h_over_dx,
                                profile=args.pair_force, c0=args.c0, rho0=args.rho0, rho_wall=args.rho_wall,
                                sigma_tol=args.sigma_tol, film_steps=args.film_steps, film_repeats=args.film_repeats,
                                drop_ring_time=args.drop_ring_time,
                                drop_damp_time=args.drop_damp_time, drop_free=args.drop_free,
                                theta_drop=args.theta_drop,
                                theta_volume_ml=0.05 if args.theta_volume is None else args.theta_volume,
                                s_ff_guess=args.s_ff_guess, ratio_guess=args.ratio_guess,
                                max_iterations=args.max_iterations, physics_extra=_physics_overrides(args.physics))


def _report_calibration(args, res):
    # What made the entry, for the registry's provenance (docs/calibration.md).
    res.setdefault("command", "fracsph " + shlex.join(args.argv))
    res.setdefault("fracsph_version", _fracsph.__version__)
    print(f"fracsph calibrate: dx = {args.dx:g} m, {args.pair_force}: s_ff = {res['s_ff']:.5e} N, "
          f"s_sf = {res['s_sf']:.5e} N (s_sf/s_ff = {res['ratio_s_sf_over_s_ff']:.4f}); measured sigma = "
          f"{res['sigma_measured']:.4f} N/m (target {args.sigma:g}), theta = {res['theta_measured']:.1f} deg "
          f"(target {args.theta:g}); {res['wall_s']:.0f} s")
    if args.json:
        tmp = args.json + ".tmp"
        with open(tmp, "w") as f:
            json.dump(res, f, indent=2)
            f.write("\n")
        os.replace(tmp, args.json)
    if args.store:
        path = materials.store(args.store, res)
        print(f"fracsph calibrate: stored as '{args.store}' at dx = {args.dx:g} m in {path}; use "
              f"fracsph.Physics(**fracsph.calibrated('{args.store}', dx={args.dx:g}))")
    ok = res["sigma_within_tolerance"] and res["theta_within_tolerance"]
    if not ok:
        print("fracsph calibrate: a target was not reached within its tolerance (see the lines above)", file=sys.stderr)
    return 0 if ok else 4


def main(argv=None):
    p = argparse.ArgumentParser(prog="fracsph", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a case written by Simulation.write_case")
    r.add_argument("case")
    r.add_argument("-o", "--out", help="output folder (overrides output.directory)")
    r.add_argument("--steps", type=int)
    r.add_argument("--t-end", type=float)
    r.add_argument("-q", "--quiet", action="store_true")
    r.add_argument("-v", "--verbose", action="store_true", help="progress lines even if the case says quiet")
    r.add_argument("--restart", metavar="latest|FILE",
                   help="continue from the newest usable checkpoint in OUT/checkpoints, or from FILE")
    r.add_argument("--walltime", type=float, metavar="SECONDS",
                   help="wall-clock limit: write a checkpoint and exit 0 when reached (SIGTERM does the same)")
    r.set_defaults(func=_run)
    v = sub.add_parser("validate", help="run a validation case and write DIR/<name>.json and .png")
    v.add_argument("name")
    v.add_argument("--out", default="validation-out")
    v.add_argument("--quick", action="store_true", help="coarsest resolution only")
    v.add_argument("--no-plot", action="store_true")
    v.add_argument("--ranks", help="rank counts for 'decomposition', e.g. 1,2,3,4 (each run under mpirun)")
    v.add_argument("--workers", type=int, default=None,
                   help="'sessile': run the drops in this many processes side by side, costliest first")
    v.add_argument("--symmetry", choices=("quarter", "none"), default=None,
                   help="'sessile': run each drop as a quarter with mirror planes at x = 0 and y = 0 (the "
                        "default, a quarter of the cost), or whole ('none')")
    v.add_argument("--calibration", metavar="NAME", default=None,
                   help="capillary-wave, impact, liquid-structure, sessile, sliding-drop, stability: judge the stored "
                        "calibration NAME instead of the shipped water-pmma (a candidate model, e.g. one made by "
                        "fracsph calibrate --physics particle_shifting=0.5 --store NAME)")
    v.set_defaults(func=_validate)
    x = sub.add_parser("experiment", help="run one of the paper's experiments and write DIR/<name>.json and PNGs")
    x.add_argument("name", help="fracture-intersection, flow-modes or fifteen-inlets")
    x.add_argument("--out", default="experiment-out")
    x.add_argument("--quick", action="store_true", help="a tiny version (a 1 cm block or plate for 0.3 s)")
    x.add_argument("--flow-rate", help="mL/min (default 2.0 for fracture-intersection, the paper's list for "
                                        "flow-modes, 2.5 per tube for fifteen-inlets): one rate, a comma-separated "
                                        "list, or all")
    x.add_argument("--ensemble", type=int, default=None,
                   help="fracture-intersection and fifteen-inlets: N >= 2 seeded members per flow rate or inlet "
                        "kind (seeds 0..N-1, each with the inlet's noise), the figures as mean, std and n")
    x.add_argument("--dx", type=float, help="particle spacing [m] (default 5e-4)")
    x.add_argument("--height", type=float, help="upper block height [m] (default 0.05)")
    x.add_argument("--t-end", type=float, help="simulated seconds of flow (default 10; flow-modes 4, fifteen-inlets 12)")
    x.add_argument("--fracture-depth", type=float,
                   help="how far the horizontal fracture reaches into the blocks before its outflow face [m] "
                        "(default 0.01; the lab's reaches 0.2)")
    x.add_argument("--grill", action="store_true",
                   help="stand the blocks on the lab's hydrophobic grill (fracsph.scenes.Grill: 2 mm bars coated "
                        "with the water-grill calibration, theta 110 deg, one under the face's foot, 5 mm above "
                        "the scale)")
    x.add_argument("--seed", type=int, default=0)
    x.add_argument("--physics", action="append", metavar="KEY=VALUE",
                   help="a physics key in place of the calibration's (a candidate model, e.g. "
                        "contact_line_friction=1.0); repeatable; the run's folder and row name it")
    x.add_argument("--no-plot", action="store_true")
    x.set_defaults(func=_experiment)
    b = sub.add_parser("bench", help="run a benchmark and print (and write) its figures")
    b.add_argument("name")
    b.add_argument("--json", help="write the results to this JSON file")
    b.add_argument("--threads", default=None, help="thread counts, comma separated (default 1,2; 1 per rank with --ranks)")
    b.add_argument("--ranks", default=None, help="MPI rank counts, comma separated: each runs under mpirun -n K")
    b.add_argument("--steps", type=int, default=100)
    b.add_argument("--cells", type=int, default=40, help="fluid cells per side")
    b.add_argument("--variants", default="plain",
                   help="tank variants, comma separated: plain, cohesion, idle_walls; plain_reproducible and "
                        "cohesion_reproducible run them in reproducible mode (neighbors.reproducible)")
    b.add_argument("--h-over-dx", type=float, default=None,
                   help="tank: the kernel's support h / dx (default 3.42, LAMMPS's side; the calibration's is 2.4)")
    b.add_argument("--out", default=None, help="cost-model: the report's folder (default cost-model-out)")
    b.add_argument("--quick", action="store_true", help="cost-model: a tiny version (CI)")
    b.set_defaults(func=_bench)
    c = sub.add_parser("calibrate", help="find s_ff and s_sf for a surface tension and contact angle by simulation")
    c.add_argument("--sigma", type=float, default=0.07, help="target surface tension [N/m]")
    c.add_argument("--theta", type=float, default=65.0, help="target contact angle [deg]")
    c.add_argument("--dx", type=float, default=5e-4, help="lattice spacing [m]")
    c.add_argument("--h-over-dx", type=float, default=DEFAULT_H_OVER_DX)
    c.add_argument("--pair-force", default="literal_core")
    c.add_argument("--c0", type=float, default=1.5, help="speed of sound [m/s]")
    c.add_argument("--rho0", type=float, default=930.0, help="fluid reference density [kg/m^3]")
    c.add_argument("--rho-wall", type=float, default=1000.0, help="wall density [kg/m^3]")
    c.add_argument("--sigma-tol", type=float, default=0.03,
                   help="relative tolerance of the film's sigma (0.03); a stiff c0 scatters the film's mean from "
                        "run to run by more (two runs 20 %% apart at c0 = 10 m/s, docs/physics.md s3c: "
                        "see --film-repeats)")
    c.add_argument("--film-steps", type=int, default=1500,
                   help="steps of each Kirkwood-Buff film, the second half averaged (1500)")
    c.add_argument("--film-repeats", type=int, default=1,
                   help="films per s_ff: 1, the lattice start; N > 1, the mean of N seeded jittered starts, with its "
                        "standard error (a stiff c0's film scatters from run to run)")
    c.add_argument("--drop-ring-time", type=float, default=None,
                   help="seconds the calibration drop rings at water's viscosity before it is damped (0.4)")
    c.add_argument("--drop-damp-time", type=float, default=None,
                   help="seconds over which the viscosity then rises to 0.05 Pa s (0.2)")
    c.add_argument("--drop-free", type=int, default=500)
    c.add_argument("--theta-drop", choices=("zero-gravity", "sessile"), default="zero-gravity",
                   help="the drop theta is measured on: a 6-spacing drop without gravity (spherical cap), or a "
                        "sessile drop of --theta-volume mL under gravity (Young-Laplace angle of its apex height)")
    c.add_argument("--theta-volume", type=float, default=None,
                   help="volume of the sessile theta drop [mL] (0.05; with --coating-of, the base's)")
    c.add_argument("--coating-of", metavar="NAME", default=None,
                   help="a coating: keep the stored calibration NAME's water (s_ff, kernel, EOS) and fit s_sf alone "
                        "to --theta, on the drop NAME measured its angle on (e.g. the lab's hydrophobic grill: "
                        "--coating-of water-pmma --theta 110 --store water-grill)")
    c.add_argument("--s-ff-guess", type=float, default=None,
                   help="first s_ff to try [N] (default: scaled from a reference film), e.g. a neighbouring calibration's")
    c.add_argument("--ratio-guess", type=float, default=None, help="first s_sf/s_ff to try (default 0.3)")
    c.add_argument("--max-iterations", type=int, default=6)
    c.add_argument("--json", help="write s_ff, s_sf, sigma_measured, theta_measured (and the rest) to FILE")
    c.add_argument("--store", metavar="NAME", help="store the result under NAME for fracsph.calibrated(NAME, dx=)")
    c.add_argument("--physics", action="append", metavar="KEY=VALUE",
                   help="a further physics key every film and drop of the fit runs with, stored with the result (a "
                        "candidate model's water, e.g. particle_shifting=0.5); repeatable; needs --theta-drop sessile")
    c.set_defaults(func=_calibrate)
    args = p.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    # Under mpirun every rank raises the same error (the engine's checks are collective): rank 0
    # reports it.
    root = parallel.launched_ranks() <= 1 or parallel.rank(parallel.world()) == 0
    try:
        return args.func(args)
    except CaseError as e:
        root and print(f"fracsph: bad input: {e}", file=sys.stderr)
        return 2
    except SimulationError as e:
        root and print(str(e), file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
