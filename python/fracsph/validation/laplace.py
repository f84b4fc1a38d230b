"""Laplace test: free cohesive drops without gravity, P_in - P_out = 2 sigma / R (physics.md s6).

Drops of radius R = 8, 12, 16, 20 lattice spacings at the cohesive equilibrium density, in a
periodic box large enough that no image interacts, no gravity. P_in is the mean mechanical
pressure of the particles within R/2 of the centre of mass, averaged over the second half of the
run: each particle's share of the virial of the SPH pressure force and of the pair force,
(rho_i / 3 m_i) (w_i^press + w_i^pair), the same forces the slab's Kirkwood-Buff sum counts. R is
the equimolar radius (the sphere holding the drop's mass at its interior density). Outside is
vacuum (P_out = 0), so each drop reads a tension sigma(R) = P_in R / 2.

sigma(R) is not the flat interface's. The EOS is soft (c0 = 1.5 m/s: rho c0^2 = 2.1 kPa), so the
Laplace pressure compresses the drop (5 % at R = 8 spacings, P_in = 110 Pa), and a compressed
liquid of pair forces has a larger tension (the pair part grows as n^2). Measured: at c0 = 1.5
m/s, sigma(8 spacings) is 12 % above the film's, at c0 = 2 m/s 4.7 %. The excess falls as P_in,
as 1/R, so the tension of the flat interface is the intercept of a straight line through
sigma(R) against 1/R (a Tolman-type fit), and that is what the slab's Kirkwood-Buff sigma must
agree with (within 5 %). The older reading, half the slope of P_in against 1/R with a free
intercept, is reported beside it (sigma_linear_fit_n_m).

Each drop settles as the sessile drops do (fracsph.protocols.settle): RING_CAPILLARY_TIMES
capillary times t_c = sqrt(rho0 R^3 / sigma) at water's viscosity, DAMP_CAPILLARY_TIMES while mu
rises to 0.05 Pa s (MU_STATICS), then STEPS steps there, the second half averaged, sampled every
laplace_drops.SAMPLE_EVERY steps. The drop breathes (its acoustic mode, a period of ~50 steps at R = 8
spacings of 0.5 mm), and a sample every 50 steps caught it at nearly one phase: the quarter means
of one R = 8 drop (h = 2.4 dx calibration, water's viscosity throughout) swung from 0.063 to
0.102 N/m, and the shipped calibration's drops, started at 0.05 Pa s, read P_in R / 2 = 0.0672 /
0.0775 / 0.0746 / 0.0685 N/m at R = 8 / 12 / 16 / 20, not monotone in R. The film is the
calibration's own (films.measure_film at water's viscosity, FILM_MU), the sigma users are given.

The sets are the paper's two and the shipped water-pmma calibration at 0.5 mm
(films.CALIBRATED_SETS). The bar is judged on the calibration, the model users run (issue 3 puts
the 5 % agreement in its calibration section); the paper sets' agreement is reported beside it
(paper_sets_within_bar).
"""
from __future__ import annotations

import numpy as np

from ..config import DEFAULT_H_OVER_DX
from ..measurements import films, laplace_drops
from ..protocols import MU_STATICS
from . import report

RADII = (8, 12, 16, 20)
BAR = 0.05
# Steps at MU_STATICS after the settling, the second half averaged; 3000 at water's viscosity for
# the film (the calibration's 1500 read within 0.6 % of 9000, measured).
STEPS = 2400
FILM_STEPS = 3000


# The paper's two sets, and the calibrated model users run (films.CALIBRATED_SETS): the 5 %
# agreement of the two sigmas is the calibration's bar (issue 3, s5), so it is judged on the
# calibrated set; the paper sets' differences are reported beside it (paper_sets_within_bar).
SETS = ("low-res", "high-res", "water-pmma 0.5 mm")


# The drops settle as the sessile drops do (protocols.settle): they ring at water's viscosity, which
# melts the start lattice and lets the sphere find its shape, then mu rises to MU_STATICS, which
# damps the ringing, and the pressure is averaged there. The times are in capillary times of the
# drop, t_c = sqrt(rho0 R^3 / sigma_film), so every radius and resolution rings through the same
# number of shape oscillations (the l = 2 period is 2 pi t_c / sqrt(8) = 2.2 t_c): a fixed 0.4 s
# is 14 t_c at R = 8 spacings of 0.5 mm but 3.5 t_c at R = 20, and 40000 steps of the high-res
# set's 1e-5 s. The breathing mode outlasts the damping (the R = 8 drop's core density was 933
# kg/m^3 when mu reached 0.05 Pa s and 954 +- 1 after 3000 more steps), so only the second half
# of the STEPS there is averaged.
RING_CAPILLARY_TIMES = 2.0
DAMP_CAPILLARY_TIMES = 1.0
# The film is the calibration's (calibration.calibrate: films.measure_film at water's viscosity),
# the sigma users are given; at 0.05 Pa s from the start it creeps for > 9000 steps (the
# calibrated set read 0.0740 N/m there against 0.0697 / 0.0701 / 0.0703 after 1500 / 3000 / 9000
# steps at 1e-3 Pa s, measured).
FILM_MU = 1e-3


#: The key of a finished film or drop (report.Resumable): what it ran with.
_resume_key = report.fields("kind", "set", "profile", "s_factor", "radius_cells", "steps_asked", "ring_capillary_times",
                            "damp_capillary_times", "mu", "s_ff", "h_over_dx", "start")


def measure_set(set_name, radii, steps, film_steps, profile="literal_core", s_factor=1.0, kept=None,
                ring=RING_CAPILLARY_TIMES, damp=DAMP_CAPILLARY_TIMES, run_drop=laplace_drops.run_one,
                run_film=films.run_one, **overrides):
    """The film and drops of `radii` [spacings] of one parameter set, measured by `run_film`
    (films.run_one) and `run_drop` (laplace_drops.run_one); returns the set's summary (the
    flat-limit Laplace sigma, the film's, their difference) and its drop rows. `kept`
    (report.Resumable) gives back the runs already done with the same parameters."""
    kept = kept or report.Resumable(".", "laplace", _resume_key, enabled=False)
    p, physics = films.physics_for(set_name, profile, s_factor, **overrides)
    common = {"set": set_name, "profile": profile, "s_factor": s_factor, "s_ff": float(physics.get("s_ff")),
              "h_over_dx": float(physics.get("h_over_dx") or DEFAULT_H_OVER_DX)}
    film_key = dict(common, kind="film", steps_asked=film_steps, mu=FILM_MU)
    kb = kept.get(_resume_key(film_key))
    if kb is None:
        kb = {**run_film(set_name, profile, s_factor, steps=film_steps, **dict(overrides, mu=FILM_MU)), **film_key}
        kept.add(kb)
    rho0 = float(physics.get("rho0"))

    def drop(rc, key):
        t_c = (rho0 * (rc * p["dx"]) ** 3 / kb["sigma_measured"]) ** 0.5
        return {**run_drop(set_name, rc, profile, s_factor, steps=steps, ring_time=ring * t_c, damp_time=damp * t_c,
                           sigma_start=kb["sigma_measured"], **overrides), **key}

    keys = [dict(common, kind="drop", radius_cells=rc, steps_asked=steps, ring_capillary_times=ring,
                 damp_capillary_times=damp, mu=float(physics.get("mu")), start="laplace-compressed") for rc in radii]
    done = len(kept.runs)
    kept.run_missing(list(zip(radii, keys)), lambda item: _resume_key(item[1]), drop,
                     lambda rc, key: f"{set_name}, R = {rc} spacings", lambda r: (
        f"{r['radius_m'] * 1e3:.3f} mm, {r['particles']} particles: P_in = {r['pressure_inside_pa']:.2f} Pa, "
        f"P_in R / 2 = {r['sigma_of_radius_n_m']:.4f} N/m, core compression {r['core_compression'] * 100:.2f} %, "
        f"nn min {r['nn_min_dx']:.2f} dx, p01 {r['nn_p01_dx']:.2f} dx, {r['steps']} steps, {r['wall_s']:.1f} s"))
    runs = kept.runs[done:]
    inv_r = np.array([1.0 / r["radius_m"] for r in runs])
    p_in = np.array([r["pressure_inside_pa"] for r in runs])
    slope, intercept = np.polyfit(inv_r, p_in, 1)
    sig_r = 0.5 * p_in / inv_r
    tolman_slope, sigma = np.polyfit(inv_r, sig_r, 1)    # sigma(R) = sigma_flat + b / R
    agree = abs(sigma - kb["sigma_measured"]) / abs(kb["sigma_measured"])
    for r in runs:
        # How far this drop's own tension is from the film's.
        r["error_rel"] = float(abs(r["sigma_of_radius_n_m"] - kb["sigma_measured"]) / kb["sigma_measured"])
    summary = {"set": set_name, "sigma_laplace_n_m": float(sigma), "tolman_slope_n": float(tolman_slope),
               "sigma_linear_fit_n_m": float(0.5 * slope), "intercept_pa": float(intercept),
               "sigma_kirkwood_buff_n_m": kb["sigma_measured"], "sigma_pair_estimate_n_m": kb["sigma_pair_estimate"],
               "laplace_vs_slab_rel": float(agree), "slab_run": kb}
    print(f"fracsph validate laplace: {set_name}: sigma (flat limit of P R / 2) = {sigma:.4f} N/m, sigma "
          f"(Kirkwood-Buff film) = {kb['sigma_measured']:.4f} N/m, relative difference {agree:.3f}; half the "
          f"slope of P against 1/R: {0.5 * slope:.4f} N/m (intercept {intercept:.2f} Pa); pair-force estimate "
          f"{kb['sigma_pair_estimate']:.4f} N/m", flush=True)
    return summary, runs


def laplace(out_dir, quick=False, plot=True, sets=SETS, profile="literal_core", s_factor=1.0,
            run_drop=laplace_drops.run_one, run_film=films.run_one, **overrides):
    """Every set of `sets`: its film and its drops of RADII spacings (measure_set, with `run_film`
    and `run_drop`). The finished runs are kept in DIR/laplace.partial.json (report.Resumable):
    the full case takes hours."""
    overrides.setdefault("mu", MU_STATICS)
    radii = RADII[:2] if quick else RADII
    sets = sets[:1] if quick else sets
    # The quick run rings 1 capillary time and damps 0.5: it checks the chain, not the bar.
    steps, film_steps = (200, 600) if quick else (STEPS, FILM_STEPS)
    ring, damp = (1.0, 0.5) if quick else (RING_CAPILLARY_TIMES, DAMP_CAPILLARY_TIMES)
    kept = report.Resumable(out_dir, "laplace", _resume_key, enabled=not quick)
    summaries, runs = [], []
    for name in sets:
        summary, rows = measure_set(name, radii, steps, film_steps, profile, s_factor, kept, ring, damp, run_drop,
                                    run_film, **overrides)
        summaries.append(summary)
        runs.extend(rows)
    judged = [s for s in summaries if s["set"] in films.CALIBRATED_SETS] or summaries
    paper = [s for s in summaries if s["set"] not in films.CALIBRATED_SETS]
    rep = {"case": "laplace", "profile": profile, "s_factor": s_factor, "overrides": overrides,
           "sets": summaries, "bars": {"laplace_vs_slab_rel": BAR}, "runs": runs, "quick": quick,
           "settle": {"ring_capillary_times": ring, "damp_capillary_times": damp, "steps_averaged": steps // 2,
                      "film_mu_pa_s": FILM_MU, "film_steps": film_steps},
           "judged_sets": [s["set"] for s in judged],
           "paper_sets_within_bar": {s["set"]: bool(s["laplace_vs_slab_rel"] <= BAR) for s in paper},
           "pass": bool(all(s["laplace_vs_slab_rel"] <= BAR for s in judged))}
    return report.conclude(out_dir, rep, lambda path: draw(rep, path), plot, kept,
                           ["set", "radius_cells", "particles", "pressure_inside_pa", "sigma_of_radius_n_m", "error_rel",
                            "steps", "wall_s"])


def draw(rep, path):
    """The figure of a laplace report (P_in and P_in R / 2 against 1/R, per set)."""
    summaries, runs = rep["sets"], rep["runs"]
    fig, (ax, bx) = report.panels(2, (11, 4))
    for summary in summaries:
        rows = [r for r in runs if r["set"] == summary["set"]]
        inv_r = np.array([1.0 / r["radius_m"] for r in rows])
        xx = np.linspace(0, inv_r.max() * 1.1, 50)
        line, = ax.plot(inv_r, [r["pressure_inside_pa"] for r in rows], "o", label=f"{summary['set']} drops")
        ax.plot(xx, 2 * summary["sigma_kirkwood_buff_n_m"] * xx, "--", color=line.get_color(),
                label=f"2 sigma_film / R, sigma_film = {summary['sigma_kirkwood_buff_n_m']:.3f} N/m")
        bx.plot(inv_r, [r["sigma_of_radius_n_m"] for r in rows], "o", color=line.get_color(),
                label=f"{summary['set']}: P_in R / 2")
        bx.plot(xx, summary["sigma_laplace_n_m"] + summary["tolman_slope_n"] * xx, "-", color=line.get_color(),
                label=f"flat limit {summary['sigma_laplace_n_m']:.3f} N/m")
        bx.axhline(summary["sigma_kirkwood_buff_n_m"], color=line.get_color(), ls="--", lw=0.8,
                   label=f"film {summary['sigma_kirkwood_buff_n_m']:.3f} N/m")
    report.label(ax, "1/R [1/m]", "P_in [Pa]")
    report.label(bx, "1/R [1/m]", "sigma(R) = P_in R / 2 [N/m]")
    report.save_figure(fig, path)

