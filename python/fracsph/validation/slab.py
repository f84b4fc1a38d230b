"""Kirkwood-Buff slab: surface tension of a cohesive film with two free surfaces (physics.md s3).

A film periodic in x and y (10 x 10 lattice spacings), 16 spacings thick, no gravity, started at
the cohesive equilibrium density of its parameters (fracsph.analysis.equilibrium_density). After
the surfaces relax, sigma = (1/2A) sum over pairs (F_ij/r)(z^2 - (x^2+y^2)/2) is averaged over
the second half of the run, counting the SPH pressure forces and the pair forces; the normal
stress W_zz/A must vanish (mechanical equilibrium). Parameter sets are the paper's (physics.md
table), read with the pair-force profile of the case (default: literal), and the literal reading
with s_ff x 0.2 that physics.md's prototype measured. error_rel is relative to the paper's claimed
0.07 N/m: it says how far the printed parameters are from the paper's claim under each reading.
"""
from __future__ import annotations

import time

import numpy as np

from .. import Domain, Output, Physics, Simulation
from .. import analysis
from ..errors import CaseError, SimulationError
from ..materials import calibrated
from . import report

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


def measure_film(physics, steps=2000, lateral=10, thickness=16):
    """Kirkwood-Buff sigma of a film of `physics` at its equilibrium density (any dx)."""
    dx = float(physics.get("dx"))
    eq = analysis.equilibrium_density(physics)
    a = eq["spacing"]
    w = lateral * a
    t = thickness * a
    margin = 12 * dx * float(physics.get("h_over_dx") or 3.42)
    sim = Simulation(physics=physics,
                     domain=Domain(lower=(0, 0, -margin), upper=(w, w, t + margin), periodic=(True, True, False)),
                     output=Output(quiet=True))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(w, w, t), spacing=a)
    t0 = time.perf_counter()
    samples = []
    chunk = 50
    for k in range(steps // chunk):
        sim.run(steps=chunk)
        if k >= (steps // chunk) // 2:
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


def slab(out_dir, quick=False, plot=True):
    cases = [("low-res", "literal", 1.0)] if quick else [
        ("low-res", "literal_core", 1.0), ("low-res", "literal", 1.0), ("low-res", "literal", 0.2),
        ("low-res", "repulsive_core", 1.0), ("low-res", "attractive_only", 1.0), ("low-res", "cosine", 1.0),
        ("high-res", "literal_core", 1.0), ("high-res", "literal", 1.0)]
    runs = []
    for set_name, profile, factor in cases:
        try:
            r = run_one(set_name, profile, factor, steps=1000 if quick else 3000)
        except (CaseError, SimulationError) as err:     # no equilibrium density, or the film flew apart
            runs.append({"set": set_name, "profile": profile, "s_factor": factor, "status": "stopped",
                         "message": str(err)})
            print(f"fracsph validate slab: {set_name} {profile} s_ff x {factor:g}: stopped: {err}", flush=True)
            continue
        r["status"] = "ran"
        runs.append(r)
        print(f"fracsph validate slab: {set_name} {profile} s_ff x {factor:g}: sigma = {r['sigma_measured']:.4f} "
              f"+- {r['sigma_std']:.4f} N/m (pressure {r['sigma_pressure_part']:+.4f}, pair "
              f"{r['sigma_pair_part']:+.4f}), normal stress {r['normal_stress_n_m']:+.2e} N/m, density "
              f"{r['mean_density']:.0f} (eq {r['equilibrium_density']:.0f}), nn min {r['nn_min_dx']:.2f} dx, "
              f"p01 {r['nn_p01_dx']:.2f} dx, {r['steps']} steps, {r['wall_s']:.1f} s", flush=True)
    # Mechanical equilibrium: the normal stress is small against the tension.
    ran = [r for r in runs if r["status"] == "ran"]
    balanced = bool(ran) and all(abs(r["normal_stress_n_m"]) <= 0.1 * max(abs(r["sigma_measured"]), 1e-3) for r in ran)
    rep = {"case": "slab", "reference": "paper's claim sigma = 0.07 N/m (error_rel); Laplace comparison: pending",
           "bars": {"normal_stress_over_sigma": 0.1}, "runs": runs, "quick": quick, "pass": bool(balanced)}

    def figure(path):
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4))
        labels = [f"{r['set']}\n{r['profile']} x{r['s_factor']:g}" for r in ran]
        ax.bar(labels, [r["sigma_measured"] for r in ran], yerr=[r["sigma_std"] for r in ran])
        ax.tick_params(axis="x", labelsize=6)
        ax.axhline(SIGMA_PAPER, color="k", lw=0.8, label="paper's claim 0.07 N/m")
        ax.set_ylabel("sigma (Kirkwood-Buff) [N/m]")
        ax.legend(fontsize=8)
        report.save_figure(fig, path)

    report.write(out_dir, "slab", rep, figure if plot else None)
    return rep
