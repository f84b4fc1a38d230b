"""Kirkwood-Buff slab: surface tension of a cohesive film with two free surfaces (physics.md s3).

Each row is a film of fracsph.measurements.films (`run_one`): periodic in x and y (10 x 10 lattice
spacings), 16 spacings thick, no gravity, started at the cohesive equilibrium density of its
parameters; sigma is the Kirkwood-Buff sum of the SPH pressure and pair forces over the second
half of the run, and the normal stress W_zz/A must vanish (mechanical equilibrium, the bar).
Parameter sets are the paper's (physics.md table), read with the pair-force profile of the case
(default: literal), and the literal reading with s_ff x 0.2 that physics.md's prototype measured.
error_rel is relative to the paper's claimed 0.07 N/m: it says how far the printed parameters are
from the paper's claim under each reading.
"""
from __future__ import annotations

from ..errors import CaseError, SimulationError
from ..measurements.films import SIGMA_PAPER, run_one
from . import report


def slab(out_dir, quick=False, plot=True, run=run_one):
    """Every parameter set and reading of the study (one in the quick run); `run` measures one
    film (films.run_one)."""
    cases = [("low-res", "literal", 1.0)] if quick else [
        ("low-res", "literal_core", 1.0), ("low-res", "literal", 1.0), ("low-res", "literal", 0.2),
        ("low-res", "repulsive_core", 1.0), ("low-res", "attractive_only", 1.0), ("low-res", "cosine", 1.0),
        ("high-res", "literal_core", 1.0), ("high-res", "literal", 1.0)]
    runs = []
    for set_name, profile, factor in cases:
        try:
            r = {**run(set_name, profile, factor, steps=1000 if quick else 3000), "status": "ran"}
        except (CaseError, SimulationError) as err:     # no equilibrium density, or the film flew apart
            r = report.stopped({"set": set_name, "profile": profile, "s_factor": factor}, err)
        runs.append(r)
        report.progress("slab", f"{set_name} {profile} s_ff x {factor:g}", r, lambda r: (
            f"sigma = {r['sigma_measured']:.4f} +- {r['sigma_std']:.4f} N/m (pressure {r['sigma_pressure_part']:+.4f}, "
            f"pair {r['sigma_pair_part']:+.4f}), normal stress {r['normal_stress_n_m']:+.2e} N/m, density "
            f"{r['mean_density']:.0f} (eq {r['equilibrium_density']:.0f}), nn min {r['nn_min_dx']:.2f} dx, "
            f"p01 {r['nn_p01_dx']:.2f} dx, {r['steps']} steps, {r['wall_s']:.1f} s"))
    # Mechanical equilibrium: the normal stress is small against the tension.
    ran = [r for r in runs if r["status"] == "ran"]
    balanced = bool(ran) and all(abs(r["normal_stress_n_m"]) <= 0.1 * max(abs(r["sigma_measured"]), 1e-3) for r in ran)
    rep = {"case": "slab", "reference": "paper's claim sigma = 0.07 N/m (error_rel); Laplace comparison: pending",
           "bars": {"normal_stress_over_sigma": 0.1}, "runs": runs, "quick": quick, "pass": bool(balanced)}

    def figure(path):
        fig, ax = report.panels(1, (7, 4))
        labels = [f"{r['set']}\n{r['profile']} x{r['s_factor']:g}" for r in ran]
        ax.bar(labels, [r["sigma_measured"] for r in ran], yerr=[r["sigma_std"] for r in ran])
        ax.tick_params(axis="x", labelsize=6)
        ax.axhline(SIGMA_PAPER, color="k", lw=0.8, label="paper's claim 0.07 N/m")
        report.label(ax, "", "sigma (Kirkwood-Buff) [N/m]")
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot)
