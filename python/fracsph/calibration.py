"""Calibration of the pair-force strengths to a surface tension and a contact angle, by simulation.

physics.md s3: the printed s_ff, s_sf give neither the paper's sigma nor its angle under any
reading, so both are measured and fitted:

1. s_ff to sigma: the Kirkwood-Buff tension of a film (measurements.films.measure_film). The pair
   tension scales as s_ff n^2 h^5 (Fowler), so the first guess is s_ff proportional to dx, to
   the target and to (3.42 / (h/dx))^5, from one reference measurement (literal_core: 0.198 N/m
   at the printed low-res s_ff = 3e-5 N, dx = 0.5 mm, h = 3.42 dx); then proportional updates
   s <- s * target / sigma(s), and a secant once two points exist, until sigma is within the tolerance (3 %).
   With film_repeats = N > 1 each s_ff is measured as the mean of N films from seeded jittered
   starts, with its standard error (a film at a stiff c0 wanders from run to run by more than the
   tolerance: docs/physics.md s3c).
2. s_sf to theta, with that s_ff, on one of two drops (`theta_drop`):
   - "zero-gravity" (the default): the spherical-cap angle of a sessile drop of 6 spacings radius
     without gravity (Bond number 0, so the cap is exact; measurements.contact_angles.run_ratio);
   - "sessile": the angle a goniometer-sized drop of `theta_volume_ml` (0.05 mL) stands at under
     gravity, from its apex height through the Young-Laplace equation
     (measurements.sessile_drops.run_drop, started as the Young-Laplace drop at the target
     angle). Why: the angle of this model depends on a drop's size in spacings, so a
     zero-gravity drop of 6 spacings reads a few degrees off the Fig. 2 drops (h = 2.4 dx,
     0.25 mm: they stood at 67-71 deg with the 6-spacing drop at 66.8), and the shipped
     h = 3.42 dx puddle limit is 7.5 deg off.
   Both settle by ringing at water's viscosity and then damping (protocols.settle).
   theta falls with q = s_sf/s_ff; cos(theta) is close to linear in q (measured slope about 1 at
   the low-res set), so a secant in (q, cos theta) from q = 0.3, until theta is within 2 degrees.

A coating (the same water on another solid: the lab's hydrophobic grill) keeps a stored
calibration's s_ff and fits s_sf alone to its angle (`calibrate_coating`):

    fracsph calibrate --coating-of water-pmma --theta 110 --dx 5e-4 --store water-grill

The result can be stored under a name and recalled in a script:

    fracsph calibrate --sigma 0.07 --theta 65 --dx 5e-4 --store water-pmma
    phys = fracsph.Physics(**fracsph.calibrated("water-pmma", dx=5e-4))

The registry (fracsph.materials) keeps stored calibrations: the user's ($FRACSPH_CALIBRATIONS,
else ~/.local/share/fracsph/calibrations.json) over the package's (fracsph/calibrations.json),
entry by entry. This module is the fitting procedure: it runs the scenes and measurements of
fracsph.measurements (films, free drops, contact angles, sessile drops) and reads them against
fracsph.references; the validation cases sit above it and take their calibrated physics from
fracsph.materials.
"""
from __future__ import annotations

import datetime
import math
import time

import numpy as np

from .config import DEFAULT_H_OVER_DX
from .errors import CaseError, SimulationError
from .materials import entry
from .measurements.contact_angles import run_ratio
from .measurements.films import measure_film
from .measurements.free_drops import low_res_physics
from .measurements.sessile_drops import run_drop
from .protocols import DAMP_TIME, RING_TIME
from .provenance import core_build
from .references import young_laplace_angle

# literal_core at the printed low-res set (s_ff = 3e-5 N, dx = 0.5 mm, c0 = 1.5 m/s): Kirkwood-Buff
# sigma 0.198 N/m over 3000 steps (fracsph validate slab). Only the first guess uses it.
REFERENCE_SIGMA = {"literal_core": 0.198, "literal": 0.356, "repulsive_core": 0.105}
REFERENCE_S_FF = 3.0e-5
REFERENCE_DX = 5e-4
REFERENCE_H_OVER_DX = 3.42
DROP_CELLS = 6


def _base_physics(dx, h_over_dx, profile, c0, rho0, rho_wall, s_ff, s_sf, **extra):
    return low_res_physics(dx, profile, h_over_dx=h_over_dx, c0=c0, rho0=rho0, rho_wall=rho_wall, s_ff=s_ff, s_sf=s_sf,
                           **extra)


def calibrate(*, sigma=0.07, theta=65.0, dx=5e-4, h_over_dx=DEFAULT_H_OVER_DX, profile="literal_core", c0=1.5, rho0=930.0,
              rho_wall=1000.0, sigma_tol=0.03, theta_tol_deg=2.0, film_steps=1500, film_repeats=1, drop_ring_time=None,
              drop_damp_time=None, drop_free=500, theta_drop="zero-gravity", theta_volume_ml=0.05, s_ff_guess=None,
              ratio_guess=None, max_iterations=6, physics_extra=None, log=print):
    """Finds s_ff and s_sf giving `sigma` [N/m] and `theta` [deg] at `dx` [m]. Returns a dict with
    s_ff, s_sf, sigma_measured, theta_measured, the physics used, every evaluation and wall time.

    `s_ff_guess` [N] and `ratio_guess` (s_sf/s_ff) replace the first guesses (the Fowler scaling
    and 0.3), e.g. with a neighbouring resolution's calibration or an interrupted run's last
    evaluations: at 0.25 mm a sessile theta drop costs about 10 min per evaluation.

    `physics_extra` {key: number}: further Physics keys every film and drop of the fit runs with,
    stored in the result's physics (a candidate model's water, e.g. particle_shifting or
    contact_line_friction); the keys calibrate sets itself are refused."""
    drop_ring_time = RING_TIME if drop_ring_time is None else drop_ring_time
    drop_damp_time = DAMP_TIME if drop_damp_time is None else drop_damp_time
    if not (0.0 < theta < 180.0):
        raise CaseError(f"calibrate: theta = {theta!r} deg; allowed (0, 180)", key="theta", value=repr(theta),
                        allowed="(0, 180) deg")
    if not (sigma > 0.0):
        raise CaseError(f"calibrate: sigma = {sigma!r} N/m; allowed > 0", key="sigma", value=repr(sigma),
                        allowed="> 0 N/m")
    if not (dx > 0.0):
        raise CaseError(f"calibrate: dx = {dx!r} m; allowed > 0", key="dx", value=repr(dx), allowed="> 0 m")
    if not (isinstance(sigma_tol, (int, float)) and 0.0 < sigma_tol < 0.5):
        raise CaseError(f"calibrate: sigma_tol = {sigma_tol!r}; allowed (0, 0.5)", key="sigma_tol",
                        value=repr(sigma_tol), allowed="(0, 0.5)")
    # At least two of measure_film's 50-step chunks: one sample in the averaged second half.
    if not (isinstance(film_steps, int) and film_steps >= 100):
        raise CaseError(f"calibrate: film_steps = {film_steps!r}; allowed an integer >= 100", key="film_steps",
                        value=repr(film_steps), allowed="an integer >= 100")
    if not (isinstance(film_repeats, int) and not isinstance(film_repeats, bool) and 1 <= film_repeats <= 20):
        raise CaseError(f"calibrate: film_repeats = {film_repeats!r}; allowed 1 to 20", key="film_repeats",
                        value=repr(film_repeats), allowed="an integer from 1 to 20")
    if theta_drop not in ("zero-gravity", "sessile"):
        raise CaseError(f"calibrate: theta_drop = {theta_drop!r}; allowed zero-gravity, sessile", key="theta_drop",
                        value=repr(theta_drop), allowed="zero-gravity, sessile")
    for key, value in (("s_ff_guess", s_ff_guess), ("ratio_guess", ratio_guess)):
        if value is not None and not (value > 0.0 and math.isfinite(value)):
            raise CaseError(f"calibrate: {key} = {value!r}; allowed > 0", key=key, value=repr(value), allowed="> 0")
    if theta_drop == "sessile" and not (theta_volume_ml > 0.0):
        raise CaseError(f"calibrate: theta_volume_ml = {theta_volume_ml!r}; allowed > 0", key="theta_volume_ml",
                        value=repr(theta_volume_ml), allowed="> 0 mL")
    extra = dict(physics_extra or {})
    fixed = {"dx", "h_over_dx", "pair_force", "c0", "rho0", "rho_wall", "mu", "s_ff", "s_sf", "body_force"}
    for key in extra:
        if key in fixed:
            raise CaseError(f"calibrate: physics_extra sets {key!r}, which calibrate sets itself (its own argument, or "
                            f"the fit)", key=f"physics.{key}", value=repr(extra[key]),
                            allowed="a physics key other than " + ", ".join(sorted(fixed)))
    if extra and theta_drop != "sessile":
        raise CaseError("calibrate: physics_extra needs theta_drop = 'sessile' (the zero-gravity drop runs the paper's "
                        "low-res set)", key="theta_drop", value=theta_drop, allowed="sessile with physics_extra")
    t_start = time.perf_counter()
    history = {"sigma": [], "theta": []}

    # 1. s_ff -> sigma
    # Fowler: sigma ~ s n^2 h^5 with n = 1/dx^3, so s ~ sigma dx / (h/dx)^5 (measured: h/dx = 2.4
    # needs 6.6 times the s_ff of 3.42 at dx = 0.25 mm, against 5.9 from this scaling).
    s = (REFERENCE_S_FF * (dx / REFERENCE_DX) * (REFERENCE_H_OVER_DX / h_over_dx) ** 5 * sigma
         / REFERENCE_SIGMA.get(profile, 0.2)) if s_ff_guess is None else float(s_ff_guess)
    pts = []
    # One film from the lattice, or the mean of film_repeats films from seeded jittered starts
    # (a stiff c0's film wanders from run to run by more than the tolerance: physics.md s3c).
    seeds = [None] if film_repeats == 1 else list(range(1, film_repeats + 1))
    for it in range(max_iterations):
        phys = _base_physics(dx, h_over_dx, profile, c0, rho0, rho_wall, s, 0.0, **extra)
        members = []
        for seed in seeds:
            try:
                members.append(measure_film(phys, steps=film_steps, jitter_seed=seed))
            except (CaseError, SimulationError) as err:
                raise CaseError(f"calibrate: the film at s_ff = {s:.4e} N did not hold ({err}); try a larger c0",
                                key="c0", value=repr(c0), allowed="a stiffer EOS") from err
        values = np.array([m["sigma_measured"] for m in members])
        got = float(values.mean())
        sem = float(values.std(ddof=1) / np.sqrt(len(values))) if len(values) > 1 else None
        # sigma_std: the spread of the film's samples; with repeats, of the members' means (each
        # member's own in sigma_member_std).
        evaluation = {"s_ff": s, "sigma": got,
                      "sigma_std": members[0]["sigma_std"] if sem is None else float(values.std(ddof=1)),
                      "nn_p01_dx": min(m["nn_p01_dx"] for m in members), "wall_s": sum(m["wall_s"] for m in members)}
        if sem is not None:
            evaluation.update(sigma_members=values.tolist(), sigma_sem=sem,
                              sigma_member_std=[m["sigma_std"] for m in members])
        history["sigma"].append(evaluation)
        spread = (f"{got:.4f} +- {sem:.4f} (standard error of {len(values)} films: "
                  f"{', '.join(f'{v:.4f}' for v in values)})" if sem is not None else
                  f"{got:.4f} +- {members[0]['sigma_std']:.4f}")
        log(f"fracsph calibrate: s_ff = {s:.4e} N -> sigma = {spread} N/m "
            f"(target {sigma:g}), film p01 {evaluation['nn_p01_dx']:.2f} dx, {evaluation['wall_s']:.1f} s")
        pts.append((s, got))
        if abs(got - sigma) <= sigma_tol * sigma:
            break
        if len(pts) >= 2 and pts[-1][1] != pts[-2][1]:
            (s0, g0), (s1, g1) = pts[-2], pts[-1]
            nxt = s1 + (sigma - g1) * (s1 - s0) / (g1 - g0)
            s = nxt if nxt > 0 else s1 * sigma / max(g1, 1e-9)
        else:
            s = s * sigma / max(got, 1e-9) if got > 0 else s * 2.0
    s_ff = pts[-1][0]
    sigma_measured = pts[-1][1]
    sigma_ok = abs(sigma_measured - sigma) <= sigma_tol * sigma

    # 2. s_sf -> theta
    ratio, history["theta"], drop = _fit_wetting(
        theta, s_ff, dx, theta_drop, theta_volume_ml, drop_ring_time, drop_damp_time, drop_free,
        dict(h_over_dx=h_over_dx, pair_force=profile, c0=c0, rho0=rho0, rho_wall=rho_wall, mu=1e-3, **extra),
        0.3 if ratio_guess is None else float(ratio_guess), max_iterations, theta_tol_deg, log)
    theta_measured = history["theta"][-1]["theta_deg"]
    theta_ok = abs(theta_measured - theta) <= theta_tol_deg
    result = {
        "s_ff": s_ff, "s_sf": ratio * s_ff, "ratio_s_sf_over_s_ff": ratio,
        "sigma_target": sigma, "sigma_measured": sigma_measured, "theta_target": theta, "theta_measured": theta_measured,
        "sigma_within_tolerance": bool(sigma_ok), "theta_within_tolerance": bool(theta_ok),
        "tolerances": {"sigma_rel": sigma_tol, "theta_deg": theta_tol_deg},
        "film_p01_dx": history["sigma"][-1]["nn_p01_dx"] if history["sigma"] else None,
        "film": {"steps": film_steps, "repeats": film_repeats, "seeds": None if seeds == [None] else seeds},
        "drop_p01_dx": drop["nn_p01_dx"] if drop else None,
        "physics": {"dx": dx, "h_over_dx": h_over_dx, "pair_force": profile, "c0": c0, "rho0": rho0,
                    "rho_wall": rho_wall, "mu": 1e-3, **extra},
        "theta_drop": theta_drop if theta_drop == "zero-gravity" else f"sessile {theta_volume_ml:g} mL",
        "evaluations": history, "wall_s": time.perf_counter() - t_start,
        "date": datetime.date.today().isoformat(), "core_build": core_build(),
    }
    return result


def calibrate_coating(*, base, theta, dx, theta_tol_deg=2.0, theta_volume_ml=None, drop_ring_time=None,
                      drop_damp_time=None, drop_free=500, ratio_guess=None, max_iterations=6, log=print):
    """The same water on another solid (a coating: the lab's hydrophobic grill, theta ~110 deg):
    the stored calibration `base` at `dx` [m] keeps its s_ff, kernel, EOS and surface tension, and
    s_sf alone is fitted to the contact angle `theta` [deg] on the drop `base` measured its angle
    on (a sessile drop of the same volume, or the zero-gravity drop), by the secant of calibrate's
    step 2. The first guess moves base's s_sf/s_ff by the change in cos(theta) (slope about 1).
    Returns a result of calibrate's shape (its film figures are base's, and `coating_of` names
    base), to store under the coating's name."""
    if not (0.0 < theta < 180.0):
        raise CaseError(f"calibrate_coating: theta = {theta!r} deg; allowed (0, 180)", key="theta",
                        value=repr(theta), allowed="(0, 180) deg")
    ref = entry(base, dx=dx)
    kind = "zero-gravity" if ref.get("theta_drop", "zero-gravity") == "zero-gravity" else "sessile"
    if theta_volume_ml is None:
        theta_volume_ml = float(ref["theta_drop"].split()[1]) if kind == "sessile" else 0.05
    t_start = time.perf_counter()
    q0 = (ref["ratio_s_sf_over_s_ff"] + math.cos(math.radians(theta)) - math.cos(math.radians(ref["theta_target"]))
          if ratio_guess is None else float(ratio_guess))
    ratio, evaluations, drop = _fit_wetting(
        theta, ref["s_ff"], dx, kind, theta_volume_ml, RING_TIME if drop_ring_time is None else drop_ring_time,
        DAMP_TIME if drop_damp_time is None else drop_damp_time, drop_free, dict(ref["physics"]),
        min(max(q0, 0.01), 3.0), max_iterations, theta_tol_deg, log)
    theta_measured = evaluations[-1]["theta_deg"]
    result = {k: ref[k] for k in ("s_ff", "sigma_target", "sigma_measured", "sigma_within_tolerance", "film_p01_dx",
                                  "physics")}
    result.update({
        "s_sf": ratio * ref["s_ff"], "ratio_s_sf_over_s_ff": ratio, "theta_target": theta,
        "theta_measured": theta_measured, "theta_within_tolerance": bool(abs(theta_measured - theta) <= theta_tol_deg),
        "tolerances": {"sigma_rel": ref["tolerances"]["sigma_rel"], "theta_deg": theta_tol_deg},
        "drop_p01_dx": drop["nn_p01_dx"], "coating_of": base,
        "theta_drop": kind if kind == "zero-gravity" else f"sessile {theta_volume_ml:g} mL",
        "evaluations": {"sigma": [], "theta": evaluations}, "wall_s": time.perf_counter() - t_start,
        "date": datetime.date.today().isoformat(), "core_build": core_build(),
        "command": f"fracsph calibrate --coating-of {base} --theta {theta:g} --dx {dx:g}",
    })
    return result


def _fit_wetting(theta, s_ff, dx, theta_drop, theta_volume_ml, ring, damp, free, physics, q, max_iterations,
                 theta_tol_deg, log):
    """Step 2 of calibrate: the secant in (s_sf/s_ff, cos theta) from `q` until the drop's angle
    is within `theta_tol_deg` of `theta` [deg]. Returns (ratio, evaluations, the last drop's row)."""
    target_cos = math.cos(math.radians(theta))
    qpts, evaluations = [], []
    drop = None
    for it in range(max_iterations):
        drop = _theta_drop(theta_drop, q, s_ff, dx, theta, theta_volume_ml, ring, damp, free, physics)
        if drop["status"] != "ran" or drop["theta_deg"] is None:
            raise CaseError(f"calibrate: the {theta_drop} drop at s_sf/s_ff = {q:.3f} gave no angle: "
                            f"{drop.get('message') or 'its height is no Young-Laplace drop of its volume'}",
                            key="s_sf", value=repr(q * s_ff), allowed="a drop that holds")
        got = drop["theta_deg"]
        evaluations.append({"ratio": q, "s_sf": q * s_ff, "theta_deg": got, "theta_std_deg": drop["theta_std_deg"],
                                 "nn_p01_dx": drop["nn_p01_dx"], "wall_s": drop["wall_s"], "drop": theta_drop})
        log(f"fracsph calibrate: s_sf/s_ff = {q:.4f} -> theta = {got:.1f} +- {drop['theta_std_deg']:.1f} deg "
            f"(target {theta:g}, {theta_drop} drop), drop p01 {drop['nn_p01_dx']:.2f} dx, {drop['wall_s']:.1f} s")
        qpts.append((q, math.cos(math.radians(got))))
        if abs(got - theta) <= theta_tol_deg:
            break
        if len(qpts) >= 2 and qpts[-1][1] != qpts[-2][1]:
            (q0, c0_), (q1, c1) = qpts[-2], qpts[-1]
            q = q1 + (target_cos - c1) * (q1 - q0) / (c1 - c0_)
        else:
            q = q + (target_cos - qpts[-1][1]) / 1.0       # measured d cos(theta) / dq ~ 1
        q = min(max(q, 0.01), 3.0)
    return qpts[-1][0], evaluations, drop


def _theta_drop(kind, q, s_ff, dx, theta, volume_ml, ring, damp, free, physics):
    """One evaluation of the angle at s_sf = q s_ff: a row with status, theta_deg, theta_std_deg,
    nn_p01_dx and wall_s."""
    if kind == "zero-gravity":
        return run_ratio(q, dx=dx, ring_time=ring, damp_time=damp, free_steps=free, radius=DROP_CELLS * dx,
                                 gravity=0.0, s_ff=s_ff, c0=physics["c0"], rho0=physics["rho0"],
                                 rho_wall=physics["rho_wall"], h_over_dx=physics["h_over_dx"],
                                 profile=physics["pair_force"])
    row = run_drop(volume_ml, dx, ring_time=ring, damp_time=damp, free_steps=free,
                           physics_kw=dict(physics, dx=dx, s_ff=s_ff, s_sf=q * s_ff), theta_reference=theta)
    if row["status"] == "ran":
        v, hm, hs = volume_ml * 1e-6, row["height_m"], row["height_std_m"]
        row["theta_deg"] = row["theta_apparent_deg"]       # the Young-Laplace angle of its apex height
        # The apex height's spread over the second half of the free steps, as an angle.
        spread = [young_laplace_angle(v, hm + d) for d in (-hs, hs)] if hs > 0 else [None]
        row["theta_std_deg"] = 0.5 * (spread[1] - spread[0]) if None not in spread else 0.0
    return row
