"""The `fracsph` command line.

    fracsph run CASE.json [-o OUT] [--steps N | --t-end T] [-q | -v]
    fracsph validate NAME [--out DIR] [--quick]       NAME: poiseuille, couette, hydrostatic, slab,
                                                      laplace, pair-force-map
    fracsph bench NAME [--json FILE]                  NAME: tank
Exit codes: 0 done, 2 bad input, 3 run-time guard, 1 anything else.
"""
from __future__ import annotations

import argparse
import json
import sys

from . import _fracsph
from .errors import CaseError, SimulationError


def _run(args):
    case_json, particles = _fracsph.load_case(args.case)
    doc = json.loads(case_json)
    if args.out:
        doc["output"]["directory"] = args.out
    if args.quiet:
        doc["output"]["quiet"] = True
    if args.verbose:
        doc["output"]["quiet"] = False
    if args.steps is not None:
        doc["time"].pop("t_end", None)
        doc["time"]["steps"] = args.steps
    if args.t_end is not None:
        doc["time"].pop("steps", None)
        doc["time"]["t_end"] = args.t_end
    engine = _fracsph.Engine(json.dumps(doc), **particles)
    engine.run()
    if not args.quiet:
        print(f"fracsph run: done, {engine.step_count} steps, t = {engine.time:.6e} s", file=sys.stderr)
    return 0


def _validate(args):
    from . import validation

    rep = validation.run(args.name, args.out, quick=args.quick, plot=not args.no_plot)
    return 0 if rep["pass"] else 4


def _bench(args):
    from .bench import BENCHMARKS

    if args.name not in BENCHMARKS:
        raise CaseError(f"unknown benchmark '{args.name}'; known: {', '.join(sorted(BENCHMARKS))}",
                        key="bench", value=args.name, allowed=", ".join(sorted(BENCHMARKS)))
    BENCHMARKS[args.name](args)
    return 0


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
    r.set_defaults(func=_run)
    v = sub.add_parser("validate", help="run a validation case and write DIR/<name>.json and .png")
    v.add_argument("name")
    v.add_argument("--out", default="validation-out")
    v.add_argument("--quick", action="store_true", help="coarsest resolution only")
    v.add_argument("--no-plot", action="store_true")
    v.set_defaults(func=_validate)
    b = sub.add_parser("bench", help="run a benchmark and print (and write) its figures")
    b.add_argument("name")
    b.add_argument("--json", help="write the results to this JSON file")
    b.add_argument("--threads", default="1,2", help="thread counts, comma separated")
    b.add_argument("--steps", type=int, default=100)
    b.add_argument("--cells", type=int, default=40, help="fluid cells per side")
    b.add_argument("--variants", default="plain",
                   help="tank variants, comma separated: plain, cohesion, idle_walls")
    b.set_defaults(func=_bench)
    args = p.parse_args(argv)
    try:
        return args.func(args)
    except CaseError as e:
        print(f"fracsph: bad input: {e}", file=sys.stderr)
        return 2
    except SimulationError as e:
        print(str(e), file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
