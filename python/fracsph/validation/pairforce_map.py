"""Map of the pair-force model over its free parameters: arrangement and tension together.

For each combination of the repulsive-core weight A (F/s = A w(r/h) - B w(r/2h), B = 1/8, so
A = 1/8 is the literal reading with no core), c0 and the pressure floor, at the printed low-res
s_ff: a free drop of radius 8 spacings (1st percentile of nearest-neighbour distances after 400
steps: >= 0.5 dx is a stable arrangement) and a Kirkwood-Buff film (sigma and its normal stress
over steps 300-600). physics.md section 3 asks to pick the default by arrangement and sigma
together; this is the table to pick from (sigma then scales with s_ff for the calibration).
"""
from __future__ import annotations

import itertools
import time

import numpy as np

from .. import Domain, Output, Physics, Simulation
from .. import analysis
from ..errors import CaseError, SimulationError
from . import report

DX, RHO0, S_FF = 5e-4, 930.0, 3.0e-5


def _physics(a, c0, floor):
    extra = {} if floor is None else {"pressure_floor": floor}
    return Physics(dx=DX, rho0=RHO0, c0=c0, mu=1e-3, pair_force="literal", s_ff=S_FF, pair_force_A=a, **extra)


def drop_p01(physics, spacing, steps=400):
    radius = 8 * spacing
    box = 2 * radius + 30 * DX
    sim = Simulation(physics=physics, domain=Domain(lower=(0, 0, 0), upper=(box,) * 3), output=Output(quiet=True))
    sim.add_fluid_sphere(center=(box / 2,) * 3, radius=radius, spacing=spacing)
    sim.run(steps=steps)
    nn = analysis.nearest_neighbour_stats(sim.fluid.position)
    return nn["p01"] / DX, nn["min"] / DX


def film_sigma(physics, spacing, steps=600):
    w, t, m = 10 * spacing, 16 * spacing, 12 * DX * 3.42
    sim = Simulation(physics=physics, domain=Domain(lower=(0, 0, -m), upper=(w, w, t + m), periodic=(True, True, False)),
                     output=Output(quiet=True))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(w, w, t), spacing=spacing)
    samples = []
    for k in range(steps // 50):
        sim.run(steps=50)
        if k >= (steps // 50) // 2:
            samples.append(analysis.kirkwood_buff(sim, w * w))
    return (float(np.mean([s["sigma_n_m"] for s in samples])), float(np.mean([s["normal_stress_n_m"] for s in samples])),
            analysis.nearest_neighbour_stats(sim.fluid.position, (w, w, np.inf))["p01"] / DX)


def pairforce_map(out_dir, quick=False, plot=True):
    grid = list(itertools.product((0.125, 1.0, 2.0), (1.5, 5.0), (None, 0.0)))
    if quick:
        grid = grid[:2]
    runs = []
    for a, c0, floor in grid:
        t0 = time.perf_counter()
        physics = _physics(a, c0, floor)
        try:
            eq = analysis.equilibrium_density(physics)
        except CaseError as err:   # no zero of the bulk pressure: record and go on
            runs.append({"A": a, "c0": c0, "pressure_floor": floor, "status": f"no equilibrium: {err}"})
            continue
        try:
            p01, pmin = drop_p01(physics, eq["spacing"])
            sigma, normal, film_p01 = film_sigma(physics, eq["spacing"])
        except SimulationError as err:   # the drop flew apart, for instance: that is a result
            runs.append({"A": a, "c0": c0, "pressure_floor": floor, "status": f"stopped: {err}",
                         "stable": False})
            print(f"pair-force map: A = {a:g}, c0 = {c0:g}, floor = {floor}: stopped: {err}", flush=True)
            continue
        r = {"A": a, "c0": c0, "pressure_floor": floor, "equilibrium_density": eq["density"],
             "drop_p01_dx": p01, "drop_min_dx": pmin, "film_p01_dx": film_p01, "sigma_n_m": sigma,
             "normal_stress_n_m": normal, "stable": bool(p01 >= 0.5 and film_p01 >= 0.5 and p01 <= 1.2),
             "wall_s": time.perf_counter() - t0, "dx": DX, "particles": None, "steps": 1000}
        runs.append(r)
        print(f"pair-force map: A = {a:g}, c0 = {c0:g}, floor = {floor}: rho_eq {eq['density']:.0f}, drop p01 "
              f"{p01:.2f} dx, film p01 {film_p01:.2f} dx, sigma {sigma:.4f} N/m, normal {normal:+.4f} N/m, "
              f"{'stable' if r['stable'] else 'NOT stable'} ({r['wall_s']:.0f} s)", flush=True)
    rep = {"case": "pair-force-map", "set": "low-res printed s_ff = 3e-5 N, literal attraction B = 1/8 at 2h",
           "runs": runs, "quick": quick, "pass": any(r.get("stable") for r in runs)}
    report.write(out_dir, "pair-force-map", rep, None)
    return rep
