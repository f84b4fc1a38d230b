"""Map of the pair-force model over its free parameters: arrangement and tension together.

For each combination of the repulsive-core weight A (F/s = A w(r/h) - B w(r/2h), B = 1/8, so
A = 1/8 is the literal reading with no core), c0 and the pressure floor, at the printed low-res
set: a free drop of radius 8 spacings (fracsph.measurements.laplace_drops.run_one, 400 steps: a
1st percentile of nearest-neighbour distances >= 0.5 dx is a stable arrangement) and a
Kirkwood-Buff film (fracsph.measurements.films.run_one, 600 steps: sigma and its normal stress).
physics.md section 3 asks to pick the default by arrangement and sigma together; this is the table
to pick from (sigma then scales with s_ff for the calibration).
"""
from __future__ import annotations

import itertools
import time

from ..errors import CaseError, SimulationError
from ..measurements import films, laplace_drops
from . import report


def pairforce_map(out_dir, quick=False, plot=True, run_drop=laplace_drops.run_one, run_film=films.run_one):
    """Every combination of the grid (two in the quick run); `run_drop` and `run_film` measure
    one drop and one film (laplace_drops.run_one, films.run_one)."""
    grid = list(itertools.product((0.125, 1.0, 2.0), (1.5, 5.0), (None, 0.0)))
    if quick:
        grid = grid[:2]
    runs = []
    for a, c0, floor in grid:
        t0 = time.perf_counter()
        overrides = {"c0": c0, "pair_force_A": a}
        if floor is not None:
            overrides["pressure_floor"] = floor
        r = {"A": a, "c0": c0, "pressure_floor": floor}
        try:
            drop = run_drop("low-res", 8, "literal", 1.0, steps=400, **overrides)
            film = run_film("low-res", "literal", 1.0, steps=600, **overrides)
            r.update(equilibrium_density=film["equilibrium_density"], drop_p01_dx=drop["nn_p01_dx"],
                     drop_min_dx=drop["nn_min_dx"], film_p01_dx=film["nn_p01_dx"], sigma_n_m=film["sigma_measured"],
                     normal_stress_n_m=film["normal_stress_n_m"],
                     stable=bool(0.5 <= drop["nn_p01_dx"] <= 1.2 and film["nn_p01_dx"] >= 0.5),
                     wall_s=time.perf_counter() - t0, dx=film["dx"], particles=drop["particles"] + film["particles"],
                     steps=drop["steps"] + film["steps"])
        except (CaseError, SimulationError) as err:   # no equilibrium, or the drop flew apart: a result
            r = {**report.stopped(r, err), "stable": False}
        runs.append(r)
        report.progress("pair-force-map", f"A = {a:g}, c0 = {c0:g}, floor = {floor}", r, lambda r: (
            f"rho_eq {r['equilibrium_density']:.0f}, drop p01 {r['drop_p01_dx']:.2f} dx, film p01 "
            f"{r['film_p01_dx']:.2f} dx, sigma {r['sigma_n_m']:.4f} N/m, normal {r['normal_stress_n_m']:+.4f} N/m, "
            f"{'stable' if r['stable'] else 'NOT stable'} ({r['wall_s']:.0f} s)"))
    rep = {"case": "pair-force-map", "set": "low-res printed s_ff = 3e-5 N, literal attraction B = 1/8 at 2h",
           "runs": runs, "quick": quick, "pass": any(r.get("stable") for r in runs)}
    return report.conclude(out_dir, rep, columns=["A", "c0", "pressure_floor", "drop_p01_dx", "film_p01_dx", "sigma_n_m",
                                                  "stable"])
