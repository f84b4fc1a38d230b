"""Wetting: the contact angle of small sessile drops against s_sf / s_ff (physics.md s3, s4).

Each row is a drop of fracsph.measurements.contact_angles (`run_ratio`): radius 2.5 mm (5 lattice
spacings at dx = 0.5 mm, the paper's low-res set), half a spacing above a 3-layer wall without
gravity (Bond number 0, so the static drop is exactly a spherical cap), settled by
fracsph.protocols.settle (RING_TIME at water's viscosity, then a rise of mu to MU_STATICS = 0.05
Pa s over DAMP_TIME; the contact line has hysteresis, so a drop damped from the start freezes
where it first pins; at water's viscosity alone it rings for ~1e5 steps), its angle averaged over
`free_steps` at MU_STATICS from the height of its centroid (`measure_angle`, there).

error_rel of a run says how far the drop is from the spherical cap the angle assumes: the apex
height (highest particle plus half a spacing) against the height of the cap of that angle and
volume. The table must fall monotonically with s_sf / s_ff (within 1 degree of noise), and the
ratio giving 65 degrees is interpolated from it.
"""
from __future__ import annotations

from ..measurements.contact_angles import FREE_STEPS, RADIUS, run_ratio
from ..measurements.free_drops import LOW_RES
from ..protocols import DAMP_TIME, MU_RING, MU_STATICS, QUICK_DAMP_TIME, QUICK_RING_TIME, RING_TIME
from . import report

RATIOS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
THETA_TARGET = 65.0


def ratio_for_angle(runs, theta=THETA_TARGET):
    """s_sf / s_ff giving `theta` by linear interpolation in a table that falls with the ratio."""
    pts = sorted((r["ratio_s_sf_over_s_ff"], r["theta_deg"]) for r in runs if r["status"] == "ran")
    for (x0, t0), (x1, t1) in zip(pts, pts[1:]):
        if (t0 - theta) * (t1 - theta) <= 0 and t0 != t1:
            return float(x0 + (theta - t0) * (x1 - x0) / (t1 - t0))
    return None


def contact_angle(out_dir, quick=False, plot=True, ratios=RATIOS, run=run_ratio):
    """A drop at each s_sf / s_ff of `ratios` (0.3 in the quick run); `run` settles and measures
    one (contact_angles.run_ratio)."""
    ratios = (0.3,) if quick else ratios
    ring, damp = (QUICK_RING_TIME, QUICK_DAMP_TIME) if quick else (RING_TIME, DAMP_TIME)
    free = 100 if quick else FREE_STEPS
    runs = []
    for q in ratios:
        r = run(q, ring_time=ring, damp_time=damp, free_steps=free, dump_directory=out_dir)
        runs.append(r)
        report.progress("contact-angle", f"s_sf/s_ff = {q:g}", r, lambda r: (
            f"theta = {r['theta_deg']:.1f} +- {r['theta_std_deg']:.1f} deg, {r['fluid_particles']} fluid particles, "
            f"{r['steps']} steps, {r['wall_s']:.1f} s, cap error {r['error_rel']:.3f}, nn p01 {r['nn_p01_dx']:.2f} dx"))
    ran = [r for r in runs if r["status"] == "ran"]
    thetas = [r["theta_deg"] for r in ran]
    monotone = len(ran) == len(runs) and all(b <= a + 1.0 for a, b in zip(thetas, thetas[1:]))  # 1 deg noise
    q65 = ratio_for_angle(runs)
    rep = {"case": "contact-angle", "setup": {"radius_m": RADIUS, "dx": LOW_RES["dx"], "ring_time_s": ring, "damp_time_s": damp,
                                              "mu_ring_pa_s": MU_RING, "mu_pa_s": MU_STATICS,
                                              "free_steps": free, "gravity_m_s2": 0.0, "parameters": "low-res set"},
           "runs": runs, "monotone": bool(monotone), "ratio_for_65_deg": q65, "quick": quick,
           "pass": bool(monotone and (quick or q65 is not None))}
    print(f"theta falls monotonically with s_sf/s_ff: {monotone}; s_sf/s_ff for {THETA_TARGET:g} deg: {q65}")

    def figure(path):
        fig, (a, b) = report.panels(2, (10, 4))
        a.plot([r["ratio_s_sf_over_s_ff"] for r in ran], thetas, "o-")
        a.axhline(THETA_TARGET, color="k", lw=0.8)
        report.label(a, "s_sf / s_ff", "contact angle [deg]", "spherical-cap angle of small sessile drops", legend=False)
        b.plot([r["wall_s"] for r in ran], [r["theta_std_deg"] for r in ran], "o")
        report.label(b, "wall time [s]", "angle fluctuation [deg]", legend=False)
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot, columns=["ratio_s_sf_over_s_ff", "theta_deg", "theta_std_deg",
                                                                "error_rel", "steps", "wall_s"])
