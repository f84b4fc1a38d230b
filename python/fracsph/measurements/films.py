"""A Kirkwood-Buff film: the surface tension of a cohesive film with two free surfaces (physics.md s3).

`measure_film(physics)`: a film periodic in x and y (10 x 10 lattice spacings), 16 spacings thick,
no gravity, started at the cohesive equilibrium density of its physics
(fracsph.analysis.equilibrium_density). After the surfaces relax, sigma = (1/2A) sum over pairs
(F_ij/r)(z^2 - (x^2+y^2)/2) is averaged over the second half of the run, counting the SPH pressure
forces and the pair forces; the normal stress W_zz/A must vanish (mechanical equilibrium).
`run_one(set_name, profile)`: the film of one of the paper's parameter sets (SETS, physics.md
table) read with a pair-force profile, or of a stored calibration (CALIBRATED_SETS), with its
error_rel against the paper's claimed 0.07 N/m (SIGMA_PAPER). The slab and Laplace cases, the
pair-force map and the calibration's s_ff search measure their films here.
"""
from __future__ import annotations

import time

import numpy as np

from .. import analysis, geometry
from ..config import DEFAULT_H_OVER_DX, Domain, Output, Physics
from ..errors import CaseError
from ..materials import calibrated
from ..protocols import in_second_half
from ..simulation import Simulation

SIGMA_PAPER = 0.07
SETS = {
    "low-res": dict(dx=5e-4, rho0=930.0, c0=1.5, s_ff=3.0e-5),
    "high-res": dict(dx=1e-4, rho0=950.0, c0=4.0, s_ff=6.5e-6),
}
# The model users run: a stored calibration at one spacing (fracsph calibrate ... --store NAME).
CALIBRATED_SETS = {"water-pmma 0.5 mm": ("water-pmma", 5e-4)}


def physics_for(set_name, profile="literal", s_factor=1.0, **overrides):
    """Physics of a paper parameter set read with `profile`, s_ff scaled by `s_factor`;
    `overrides` are Physics keywords replacing the set's (c0=..., pair_force_A=...). A set of
    CALIBRATED_SETS is the stored calibration as it is (its own profile, s_ff, c0 and h/dx)."""
    if set_name in CALIBRATED_SETS:
        name, dx = CALIBRATED_SETS[set_name]
        kw = calibrated(name, dx=dx)
        kw.pop("s_sf", None)            # no wall in a free drop or a film
        kw["s_ff"] *= s_factor
        kw.update(overrides)
        return {"dx": dx, "s_ff": kw["s_ff"]}, Physics(**kw)
    if set_name not in SETS:
        known = ", ".join([*SETS, *CALIBRATED_SETS])
        raise CaseError(f"unknown parameter set {set_name!r} (known: {known})", key="set", value=repr(set_name),
                        allowed=known)
    p = dict(SETS[set_name])
    p["s_ff"] *= s_factor
    kw = dict(dx=p["dx"], rho0=p["rho0"], c0=p["c0"], mu=1e-3, pair_force=profile, s_ff=p["s_ff"])
    kw.update(overrides)
    return p, Physics(**kw)


JITTER_SPACINGS = 0.05      # a seeded film's start: uniform jitter of its lattice, in spacings


def film(physics, lateral=10, thickness=16, output=None, neighbors=None, jitter_seed=None):
    """The film of this module (periodic in x and y, `lateral` x `lateral` lattice spacings,
    `thickness` spacings thick, 12 h of empty space above and below) at the equilibrium density
    of `physics`; returns (sim, eq, side [m]). `output` / `neighbors`: the run's sections
    (default: quiet, the engine's watches). `jitter_seed`: start from the lattice jittered by
    JITTER_SPACINGS with this seed (independent members of an ensemble), else from the lattice."""
    dx = float(physics.get("dx"))
    eq = analysis.equilibrium_density(physics)
    a = eq["spacing"]
    w = lateral * a
    t = thickness * a
    margin = 12 * dx * float(physics.get("h_over_dx") or DEFAULT_H_OVER_DX)
    kw = dict(physics=physics, output=output or Output(quiet=True),
              domain=Domain(lower=(0, 0, -margin), upper=(w, w, t + margin), periodic=(True, True, False)))
    if neighbors is not None:
        kw["neighbors"] = neighbors
    sim = Simulation(**kw)
    if jitter_seed is None:
        sim.add_fluid_block(lower=(0, 0, 0), upper=(w, w, t), spacing=a)
    else:
        sites = geometry.lattice_block((0, 0, 0), (w, w, t), a)
        rng = np.random.default_rng(int(jitter_seed))
        sim.add_fluid_points(sites + rng.uniform(-JITTER_SPACINGS, JITTER_SPACINGS, sites.shape) * a)
    return sim, eq, w


def measure_film(physics, steps=2000, lateral=10, thickness=16, jitter_seed=None):
    """Kirkwood-Buff sigma of a film of `physics` at its equilibrium density (any dx), started
    from the lattice or, with `jitter_seed`, from it jittered (film)."""
    dx = float(physics.get("dx"))
    sim, eq, w = film(physics, lateral, thickness, jitter_seed=jitter_seed)
    t0 = time.perf_counter()
    samples = []
    chunk = 50
    for k in range(steps // chunk):
        sim.run(steps=chunk)
        if in_second_half(k, steps // chunk):
            samples.append(analysis.kirkwood_buff(sim, w * w))
    wall = time.perf_counter() - t0
    sig = np.array([s["sigma_n_m"] for s in samples])
    normal = np.array([s["normal_stress_n_m"] for s in samples])
    nn = analysis.nearest_neighbour_stats(sim.fluid.position, periodic_lengths=(w, w, np.inf))
    e = sim.engine
    return {
        "dx": dx, "s_ff": float(physics.get("s_ff")),
        "particles": e.n_fluid, "steps": e.step_count, "wall_s": wall,
        "equilibrium_density": eq["density"], "mean_density": float(np.mean(sim.fluid.density)),
        "sigma_measured": float(sig.mean()), "sigma_std": float(sig.std()),
        "sigma_pressure_part": float(np.mean([s["sigma_pressure_part"] for s in samples])),
        "sigma_pair_part": float(np.mean([s["sigma_pair_part"] for s in samples])),
        "normal_stress_n_m": float(normal.mean()),
        "sigma_pair_estimate": e.pair_force_estimates()["sigma_pair_n_m"],
        "nn_min_dx": nn["min"] / dx, "nn_p01_dx": nn["p01"] / dx,
    }


def run_one(set_name, profile="literal", s_factor=1.0, steps=2000, lateral=10, thickness=16, **overrides):
    """One film of a paper parameter set read with `profile`, at its equilibrium density."""
    p, physics = physics_for(set_name, profile, s_factor, **overrides)
    r = measure_film(physics, steps, lateral, thickness)
    r.update({"set": set_name, "profile": profile, "s_factor": s_factor, "overrides": overrides,
              "error_rel": float(abs(r["sigma_measured"] - SIGMA_PAPER) / SIGMA_PAPER)})
    return r
