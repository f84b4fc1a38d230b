"""The paper's Fig. 2: apex heights of sessile drops from 0.005 to 2 mL on a horizontal wall.

Each drop uses the calibrated parameters at its resolution (fracsph.calibrated(CALIBRATION, dx=),
made by `fracsph calibrate --sigma 0.07 --theta 65 --dx DX --store water-pmma`), gravity 9.81
m/s^2 and a 3-layer wall. It starts as the Young-Laplace drop of its volume at the calibrated
angle (young_laplace_points, at the cohesive equilibrium density; from the zero-gravity cap a
large drop must flatten and its contact line advance against hysteresis) and settles by
validation.wetting.settle: it rings at water's viscosity for `ring_time` (0.4 s), then
the viscosity rises to 0.05 Pa s over `damp_time` (0.2 s). The contact line has hysteresis, and
a drop damped from the start froze wherever it first pinned (0.2 mL at dx = 0.5 mm: 2.39 or
2.76 mm from a 35 or a 66 deg start); ringing first, the two starts end within 0.6 %. The apex
height (highest particle plus half a spacing, above the wall surface) is averaged over the
last `free_steps`, at 0.05 Pa s.

The sweep runs each drop as a quarter (run_drop's symmetry="quarter"): the fluid and plate in
x, y > 0 with mirror planes at x = 0 and y = 0 (domain.symmetry_lower), whose images are the
other three quarters. The drop is axisymmetric, so nothing is lost but the modes that break the
symmetry, and the cost falls fourfold (the 2 mL drop at 0.25 mm: 31 701 fluid particles instead
of 126 837). symmetry="none" runs whole drops; both start from the same particles (the lattice
is half a spacing off the axis).

The reference is sessile_drop_heights.csv (shipped with the package: the project's axisymmetric
Young-Laplace reference heights at rho 930 kg/m^3, sigma 0.07 N/m), interpolated linearly in theta to the angle the calibration measured.
error_rel = |H - H_ref| / H_ref; the bar is 5 % for every drop at the finer resolution. The plot is
Fig. 2: height against volume with the puddle limit 2 lambda_c sin(theta / 2),
lambda_c = sqrt(sigma / (rho g)).
"""
from __future__ import annotations

import csv
import hashlib
import math
import os
import shutil
import time

import numpy as np

from .. import Domain, Output, Physics, Simulation
from .. import analysis, geometry
from ..materials import calibrated, entry as calibration_entry
from ..errors import CaseError, SimulationError
from . import report, wetting

CALIBRATION = "water-pmma"
VOLUMES_ML = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0)
RESOLUTIONS = (5e-4, 2.5e-4)
FREE_STEPS = 1000
BAR = 0.05
G = 9.81
RHO_TABLE, SIGMA_TABLE = 930.0, 0.07     # the reference table's liquid (sessile_drop_heights.csv)
QUICK_RING, QUICK_DAMP = 0.05, 0.03     # the CI run: the schedule's shape, not a settled drop
SYMMETRIES = ("none", "quarter")        # run_drop's symmetry: the whole drop, or a quarter and two mirror planes
CHECKPOINT_EVERY = 500                  # steps between a drop's checkpoints (run_drop's work_dir)
PROGRESS_INTERVAL_S = 300.0             # wall seconds between a checkpointed drop's progress lines

def reference_table(path=None):
    """Rows of the reference CSV as dicts of floats."""
    if path is None:
        here = os.path.dirname(os.path.abspath(__file__))
        candidates = [os.environ.get("FRACSPH_SESSILE_REFERENCE", ""), os.path.join(here, "sessile_drop_heights.csv")]
        path = next((c for c in candidates if c and os.path.exists(c)), None)
        if path is None:
            raise CaseError("sessile: reference table sessile_drop_heights.csv not found; set "
                            "FRACSPH_SESSILE_REFERENCE", key="FRACSPH_SESSILE_REFERENCE", value="unset",
                            allowed="path of sessile_drop_heights.csv")
    with open(path) as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def reference_height(table, volume_ml, theta_deg):
    """Apex height [m] for `volume_ml` at `theta_deg`, interpolated linearly in theta between the
    table's angles (the volumes must be in the table), for the table's liquid of rho 930 kg/m^3
    and sigma 0.07 N/m (it lists two others too)."""
    thetas = sorted({r["theta_deg"] for r in table})
    if not thetas[0] <= theta_deg <= thetas[-1]:
        raise CaseError(f"sessile: theta = {theta_deg:.1f} deg outside the reference table "
                        f"[{thetas[0]:g}, {thetas[-1]:g}]", key="theta", value=f"{theta_deg:.1f}",
                        allowed=f"[{thetas[0]:g}, {thetas[-1]:g}] deg")

    def at(th):
        rows = [r for r in table if r["theta_deg"] == th and abs(r["volume_mL"] - volume_ml) < 1e-12
                and r.get("rho_kg_m3", RHO_TABLE) == RHO_TABLE and r.get("sigma_N_m", SIGMA_TABLE) == SIGMA_TABLE]
        if not rows:
            raise CaseError(f"sessile: no reference row for {volume_ml} mL at {th} deg", key="volume_mL",
                            value=repr(volume_ml), allowed="the table's volumes")
        return rows[0]["height_mm"] * 1e-3

    lo = max(t for t in thetas if t <= theta_deg)
    hi = min(t for t in thetas if t >= theta_deg)
    if lo == hi:
        return at(lo)
    w = (theta_deg - lo) / (hi - lo)
    return (1 - w) * at(lo) + w * at(hi)


def _bracketed_root(f, lo, hi, xtol, f_lo=None, f_hi=None):
    """A root of the continuous f in [lo, hi], where f(lo) <= 0 <= f(hi), to a bracket narrower
    than xtol: regula falsi with the Illinois modification (the end that stays is weighted by 1/2
    each time it stays again), which converges superlinearly where plain regula falsi would
    creep from one end. f_lo, f_hi: f at the ends, if known. Returns (x, f(x)): its last
    evaluation, or an end where f is 0."""
    f_lo = f(lo) if f_lo is None else f_lo
    f_hi = f(hi) if f_hi is None else f_hi
    if not (f_lo <= 0.0 <= f_hi):
        raise ValueError(f"_bracketed_root: f({lo}) = {f_lo}, f({hi}) = {f_hi}: no sign change")
    if f_lo == 0.0 or f_hi == 0.0:
        return (lo, f_lo) if f_lo == 0.0 else (hi, f_hi)
    stayed = 0                   # -1: lo stayed last time, +1: hi stayed
    while True:
        x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not (lo < x < hi):    # round-off at a bracket of a few ulps
            x = 0.5 * (lo + hi)
        fx = f(x)
        if fx == 0.0:
            return x, fx
        if fx < 0.0:
            lo, f_lo = x, fx
            if stayed == +1:
                f_hi *= 0.5
            stayed = +1
        else:
            hi, f_hi = x, fx
            if stayed == -1:
                f_lo *= 0.5
            stayed = -1
        if hi - lo < xtol:
            return x, fx


def young_laplace_drop(volume, theta_deg, rho=RHO_TABLE, sigma=SIGMA_TABLE, g=G, ds_over_l=2e-3):
    """The axisymmetric sessile drop of `volume` [m^3] at contact angle `theta_deg` under gravity
    g [m/s^2]: (apex height [m], base radius [m], profile as arrays (r, depth below the apex)).

    Young-Laplace from the apex, in arc length s along the meridian with tangent angle phi:
    dr/ds = cos phi, dzeta/ds = sin phi, dphi/ds = 2/b + zeta/l_c^2 - sin(phi)/r, l_c^2 =
    sigma/(rho g), b the apex radius of curvature; integrated (RK4, step ds_over_l min(b, l_c))
    until phi = theta, and b found so that the volume pi int r^2 dzeta matches. It reproduces
    every row of sessile_drop_heights.csv (heights and base radii, three liquids) within 1e-4
    (test_young_laplace_drop_reproduces_the_reference_table checks 27 of them)."""
    if not (0 < theta_deg < 180 and volume > 0):
        raise CaseError(f"young_laplace_drop: volume = {volume!r} m^3, theta = {theta_deg!r} deg", key="theta",
                        value=repr(theta_deg), allowed="volume > 0, 0 < theta < 180 deg")
    th = math.radians(theta_deg)
    inv_lc2 = rho * g / sigma if g > 0 else 0.0
    lc = math.sqrt(sigma / (rho * g)) if g > 0 else math.inf
    sin, cos = math.sin, math.cos

    def shoot(b):
        # RK4 written out on scalars with math's sin and cos: a drop's root takes ~10 shots of
        # ~1000 steps, young_laplace_angle ~10 roots (numpy's scalar functions and tuples made
        # a whole run_drop's solves cost 15 s of its 19 s for 0.005 mL at 0.5 mm).
        ds = ds_over_l * min(b, lc)
        h2, h6 = 0.5 * ds, ds / 6.0
        # sin(phi)/r -> 1/b at the apex, r = 0: only the first stage is there. tiny scales with the
        # step, not with b: a wide puddle's b of 1e16 m would take every r for the apex.
        curv, tiny = 2.0 / b, 1e-12 * ds

        def dphi(r, zeta, phi):
            return curv + zeta * inv_lc2 - (1.0 / b if r < tiny else sin(phi) / r)

        r = zeta = phi = vol = 0.0
        rs, zs = [0.0], [0.0]
        while phi < th:
            c1, s1 = cos(phi), sin(phi)
            p1 = dphi(r, zeta, phi)
            c2, s2 = cos(phi + h2 * p1), sin(phi + h2 * p1)
            p2 = dphi(r + h2 * c1, zeta + h2 * s1, phi + h2 * p1)
            c3, s3 = cos(phi + h2 * p2), sin(phi + h2 * p2)
            p3 = dphi(r + h2 * c2, zeta + h2 * s2, phi + h2 * p2)
            c4, s4 = cos(phi + ds * p3), sin(phi + ds * p3)
            p4 = dphi(r + ds * c3, zeta + ds * s3, phi + ds * p3)
            dr, dz, dp = h6 * (c1 + 2 * c2 + 2 * c3 + c4), h6 * (s1 + 2 * s2 + 2 * s3 + s4), h6 * (p1 + 2 * p2 + 2 * p3 + p4)
            if phi + dp > th:            # the last step ends on the contact angle
                w = (th - phi) / dp
                dr, dz, dp = dr * w, dz * w, th - phi
            vol += math.pi * (r + 0.5 * dr) ** 2 * dz
            r, zeta, phi = r + dr, zeta + dz, phi + dp
            rs.append(r)
            zs.append(zeta)
        return vol, rs, zs

    # The root in log b of log(volume(b) / volume), to a bracket of 1e-10 (relative in b): the
    # volume is monotone in b, about as b^3 for small drops, so in logs it is nearly a line and
    # the root takes ~10 shots (the bisection it replaced took 34). The bracket starts at 1 um
    # and 10 m and widens by 1e3 while it holds no root: a wide puddle at a small angle has a
    # flat top, and its b grows exponentially with its radius (2 mL at 1 deg, 117 mm in base
    # radius, has b = 4e16 m).
    last = {}

    def excess(log_b):
        vol, rs, zs = shoot(math.exp(log_b))
        last.update(log_b=log_b, rs=rs, zs=zs)
        return math.log(vol / volume)

    lo, hi, widen = math.log(1e-6), math.log(10.0), math.log(1e3)
    f_lo, f_hi = excess(lo), excess(hi)
    while f_hi < 0.0 or f_lo > 0.0:
        if hi > math.log(1e100) or lo < math.log(1e-100):
            raise CaseError(f"young_laplace_drop: no drop of {volume!r} m^3 at {theta_deg!r} deg has an apex radius "
                            "between 1e-100 and 1e100 m", key="volume", value=repr(volume),
                            allowed="a drop the meridian integration can reach")
        if f_hi < 0.0:
            lo, f_lo, hi = hi, f_hi, hi + widen
            f_hi = excess(hi)
        else:
            hi, f_hi, lo = lo, f_lo, lo - widen
            f_lo = excess(lo)
    log_b, _ = _bracketed_root(excess, lo, hi, 1e-10, f_lo, f_hi)
    if last["log_b"] != log_b:      # the root is a bracket end evaluated before the last shot
        excess(log_b)
    rs, zs = np.array(last["rs"]), np.array(last["zs"])
    return float(zs[-1]), float(rs[-1]), (rs, zs)


def young_laplace_points(volume, theta_deg, spacing, rho=RHO_TABLE, sigma=SIGMA_TABLE, g=G, quarter=False):
    """Lattice points filling the Young-Laplace drop of `volume` [m^3] (base on z = 0, axis along
    z, lattice centred on the axis, half a spacing off it; `quarter`: only x, y > 0, see
    geometry.axis_lattice); returns (points, apex height, base radius)."""
    height, base, (rs, zs) = young_laplace_drop(volume, theta_deg, rho, sigma, g)
    n = int(np.ceil(max(rs.max(), base) / spacing)) + 1
    xs = geometry.axis_lattice(n, spacing, quarter)
    zl = (np.arange(0, int(np.ceil(height / spacing)) + 1) + 0.5) * spacing
    gx, gy, gz = np.meshgrid(xs, xs, zl, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    depth = height - pts[:, 2]
    # r_max at each depth: the meridian is single-valued in depth (dzeta/ds = sin phi > 0).
    inside = (depth >= 0) & (np.hypot(pts[:, 0], pts[:, 1]) <= np.interp(depth, zs, rs))
    return pts[inside], height, base


def young_laplace_angle(volume, height, rho=RHO_TABLE, sigma=SIGMA_TABLE, g=G):
    """The contact angle [deg] of the Young-Laplace drop of `volume` [m^3] whose apex is `height`
    [m] high (the root in theta of young_laplace_drop's height, to 1e-4 deg; the height rises
    monotonically with the angle); None if no drop of that volume is that high. It says which
    angle a drop stands at: the angle of this model depends on a drop's size in spacings.
    (Inverting the reference table piecewise linearly in theta instead read up to 0.5 deg high
    between its 65 and 90 deg rows.)"""
    lo, hi = 1.0, 179.0
    try:
        flattest = young_laplace_drop(volume, lo, rho, sigma, g)[0]
    except CaseError:       # a puddle too wide to integrate (b > 1e100 m): lower than any drop measured
        flattest = 0.0
    if not flattest < height < young_laplace_drop(volume, hi, rho, sigma, g)[0]:
        return None
    theta, _ = _bracketed_root(lambda t: young_laplace_drop(volume, t, rho, sigma, g)[0] / height - 1.0, lo, hi, 1e-4)
    return theta


def run_drop(volume_ml, dx, ring_time=wetting.RING_TIME, damp_time=wetting.DAMP_TIME, free_steps=FREE_STEPS, table=None,
             name=CALIBRATION, start_theta=None, mu_ring=wetting.MU_RING, start_shape="young-laplace",
             physics_kw=None, theta_reference=None, work_dir=None, checkpoint_every=None, symmetry="none"):
    """One drop of `volume_ml` at `dx` with the stored calibration `name`; returns its row.
    `physics_kw` (Physics keywords, with s_ff and s_sf) and `theta_reference` [deg] replace the
    stored calibration and its angle (the calibration's own sessile measurement uses them).
    It starts as the Young-Laplace drop of its volume at `start_theta` [deg] (default: the
    calibrated angle; start_shape="cap": the zero-gravity spherical cap) and settles by
    wetting.settle(ring_time, damp_time [s], mu_ring [Pa s]).

    Why the Young-Laplace start: from the zero-gravity cap, gravity must flatten a large drop and
    its contact line must advance far, against the contact line's hysteresis. Measured on 0.2 mL
    at 0.25 mm (h = 2.4 dx): from the cap (3.64 mm high) it ended at 2.94 mm, from the
    Young-Laplace drop (2.74 mm, the reference) at 2.87 mm; at 0.5 mm (shipped model) the two
    starts end within 1 % from 0.05 mL up. Whether an end state depends on the start is checked
    by starting at other angles (start_theta).

    `work_dir`: a folder for this drop's frames (fracsph.xdmf for ParaView, one frame per stage of
    the schedule) and its restart checkpoints, one every `checkpoint_every` steps (default
    CHECKPOINT_EVERY). A drop killed part-way continues from its newest checkpoint when it is run
    again with the same work_dir: a 2 mL puddle at 0.25 mm takes hours. A checkpoint written
    with other physics is refused (Simulation.resume). The settling schedule continues where it
    was; a drop cut in its measurement (the last `free_steps`) measures them again from there.

    `symmetry`: "none" runs the whole drop; "quarter" runs the quarter x, y > 0 with mirror planes
    at x = 0 and y = 0 (domain.symmetry_lower), a quarter of the particles and of the cost. The
    drop and its wall are axisymmetric, so the images stand for the other three quarters exactly:
    over 150 steps a quarter drop moves as the same quarter of the whole one to 3e-12 dx
    (tests/python/test_symmetry.py). What it gives up: modes that break the symmetry (a drop
    that slides off sideways) cannot appear. fluid_particles in the row counts the quarter."""
    if start_shape not in ("young-laplace", "cap"):
        raise CaseError(f"sessile: start_shape = {start_shape!r}", key="start_shape", value=repr(start_shape),
                        allowed="young-laplace, cap")
    if symmetry not in SYMMETRIES:
        raise CaseError(f"sessile: symmetry = {symmetry!r}", key="symmetry", value=repr(symmetry),
                        allowed=", ".join(SYMMETRIES))
    quarter = symmetry == "quarter"
    if physics_kw is None:
        entry = calibration_entry(name, dx=dx)
        kw = calibrated(name, dx=dx)
        theta = entry["theta_measured"]
    else:
        kw = dict(physics_kw)
        theta = float(theta_reference)
        name = "(given physics)"
    kw["body_force"] = (0.0, 0.0, -G)
    physics = Physics(**kw)
    start = theta if start_theta is None else float(start_theta)
    table = table or reference_table()
    h_ref = reference_height(table, volume_ml, theta)
    row = {"theta_calibrated_deg": theta, "height_reference_m": h_ref, "calibration": name, "core_build": report.core_build(),
           **_schedule(volume_ml, dx, kw, start, start_shape, ring_time, damp_time, free_steps, symmetry)}
    t0 = time.perf_counter()
    try:
        eq = analysis.equilibrium_density(physics)
        a = eq["spacing"]
        volume = volume_ml * 1e-6      # filled at the equilibrium spacing: the volume at that density
        if start_shape == "young-laplace":
            pts, h0, base0 = young_laplace_points(volume, start, a, g=G, quarter=quarter)
        else:
            pts, h0, base0 = geometry.lattice_cap(volume, start, a, quarter=quarter)
        h = float(kw.get("h_over_dx", 3.42)) * dx
        # A whole number of spacings: the plate's lattice, (k + 1/2) dx from the box's side, is
        # then symmetric about the axis, and the quarter drop's plate and its images are it.
        half = np.ceil((max(3.0 * base0, base0 + 12 * dx) + 4 * h) / dx) * dx
        # Headroom: a drop that retracts rises, up to the hemisphere of its volume (90 deg), and
        # a start far from the drop's angle throws spray up at first (0.02 mL at 0.1 mm, started
        # at 75 deg: one particle left through a top 6 h above the start's apex, at 0.35 m/s).
        top = max(h0, (3.0 * volume / (2.0 * np.pi)) ** (1.0 / 3.0)) + 12 * h
        if work_dir is None:
            output = Output(quiet=True)
        else:
            output = Output(directory=str(work_dir), checkpoint_every_steps=int(checkpoint_every or CHECKPOINT_EVERY),
                            progress_interval_s=PROGRESS_INTERVAL_S)
        side = 0.0 if quarter else -half
        planes = dict(symmetry_lower=(True, True, False)) if quarter else {}
        sim = Simulation(physics=physics, domain=Domain(lower=(side, side, -4 * dx), upper=(half, half, top), **planes),
                         output=output)
        resumed = sim.resume() if work_dir is not None else None
        row["resumed_at_step"] = sim.step       # wall_s counts from there
        if resumed is None:
            sim.add_fluid_points(pts)
            sim.add_wall_plate(axis="z", at=0.0, facing=+1)
        else:
            sim.rank == 0 and print(f"fracsph validate sessile: {drop_label(volume_ml, dx)}: "
                                    f"{'; '.join(resumed)}: step {sim.step}, t = {sim.time:.4f} s", flush=True)
        # A drop with a work_dir is a long one: it tells its own ETA (the quiet ones do not).
        clock = _DropClock(drop_label(volume_ml, dx), sim, PROGRESS_INTERVAL_S)
        chunk = max(1, free_steps // 10)      # the measurement: 10 chunks
        tell = (lambda s, t_end: clock.tell(t_end, 10 * chunk)) if work_dir is not None else None
        wetting.settle(sim, ring_time, damp_time, mu_ring=mu_ring, start_time=0.0, progress=tell)
        heights = []
        for k in range(10):
            sim.run(steps=chunk)
            if work_dir is not None:
                clock.tell(sim.time, (9 - k) * chunk)
            # The whole drop on every rank (under MPI each rank owns a share of it).
            pos = sim.everywhere("position")["position"]
            heights.append(float(pos[:, 2].max()) + 0.5 * a)
        hm = float(np.mean(heights[len(heights) // 2:]))
        if quarter:      # with the images in the planes x = 0 and y = 0: a particle's neighbours across them
            pos = np.concatenate([pos * m for m in ((1, 1, 1), (-1, 1, 1), (1, -1, 1), (-1, -1, 1))])
        nn = analysis.nearest_neighbour_stats(pos)
        n_fluid = sim.engine.fluid_count
        # The settled drop's Laplace and hydrostatic pressure against this c0 (physics.md s5).
        row["density_variation_estimate"] = sim.engine.compressibility()
        row.update(status="ran", particles=n_fluid + sim.engine.n_walls, fluid_particles=n_fluid,
                   active_walls=sim.engine.active_walls, steps=sim.engine.step_count, height_m=hm,
                   height_std_m=float(np.std(heights[len(heights) // 2:])), start_height_m=h0,
                   error_rel=float(abs(hm - h_ref) / h_ref), nn_p01_dx=nn["p01"] / dx,
                   theta_apparent_deg=young_laplace_angle(volume, hm))
    except (CaseError, SimulationError) as err:
        row.update(status="stopped", message=str(err), steps=0, error_rel=None)
    row["wall_s"] = time.perf_counter() - t0
    if row.get("resumed_at_step") and row.get("steps"):
        # This run did steps - resumed_at_step of them; the whole drop at the same rate:
        row["wall_s_total_estimate"] = row["wall_s"] * row["steps"] / (row["steps"] - row["resumed_at_step"])
    return row


class _DropClock:
    """The drop's own progress line: a drop is several runs (settle's ring and damp stages, then
    the measurement's chunks), and the engine's progress line gives the ETA of the run it is in
    (at 0.25 mm the 2 mL drop's ring stage ends about 13 000 steps before the drop does).
    Called every few hundred steps, tell(schedule_end, free_left) prints, at most every
    `interval` wall seconds, the steps left, (schedule_end - t) / dt + free_left with this
    process's mean dt, and their ETA at its rate so far. An estimate: dt varies (the ringing
    start, the viscous limit)."""

    def __init__(self, label, sim, interval):
        self.label, self.sim, self.interval = label, sim, interval
        self.t0 = self.last = time.perf_counter()
        self.step0, self.time0 = sim.step, sim.time

    def tell(self, schedule_end, free_left):
        now = time.perf_counter()
        if now - self.last < self.interval or self.sim.rank != 0:
            return
        e = self.sim.engine
        done = e.step_count - self.step0
        if done <= 0:
            return
        # The mean dt so far: the last step of a run is cut to land on its end time.
        mean_dt = (e.time - self.time0) / done
        left = max(0.0, (schedule_end - e.time) / mean_dt) + max(0, free_left)
        eta = f", ETA {left * (now - self.t0) / done:.0f} s"
        print(f"fracsph validate sessile: {self.label}: step {e.step_count}, t = {e.time:.4f} s, about "
              f"{left:.0f} steps left in this drop{eta}", flush=True)
        self.last = now


def _schedule(volume_ml, dx, kw, start_theta, start_shape, ring_time, damp_time, free_steps, symmetry):
    """What makes a finished drop reusable, as run_drop records it in its row: the drop, the
    physics it ran with (Physics keywords `kw`), its start, its schedule and its symmetry."""
    return {"volume_ml": volume_ml, "dx": dx, "s_ff": kw["s_ff"], "s_sf": kw["s_sf"],
            "h_over_dx": kw.get("h_over_dx", 3.42), "start_shape": start_shape, "start_theta_deg": start_theta,
            "ring_time_s": ring_time, "damp_time_s": damp_time, "free_steps_asked": free_steps, "symmetry": symmetry}


_RESUME_FIELDS = tuple(_schedule(0, 0, {"s_ff": 0, "s_sf": 0}, 0, "", 0, 0, 0, ""))


def _resume_key(row):
    """The key of a finished drop's row (report.Resumable): its _schedule fields."""
    return tuple(row.get(k) for k in _RESUME_FIELDS)


def drop_label(volume_ml, dx):
    """How the progress lines and errors name a drop: "0.5 mL at dx = 0.25 mm"."""
    return f"{volume_ml:g} mL at dx = {dx * 1e3:g} mm"


def drop_dir(out_dir, key):
    """DIR/drops/<volume>ml-<dx>mm-<hash of the resume key>: one drop's frames and checkpoints.
    The hash keeps a drop of another calibration or schedule from continuing this one's."""
    digest = hashlib.sha1(repr(key).encode()).hexdigest()[:10]
    volume_ml, dx = key[0], key[1]
    return os.path.join(out_dir, "drops", f"{volume_ml:g}ml-{dx * 1e3:g}mm-{digest}")


def sessile(out_dir, quick=False, plot=True, volumes=VOLUMES_ML, resolutions=RESOLUTIONS, workers=1,
            symmetry="quarter"):
    """Every drop of `volumes` [mL] at every spacing of `resolutions` [m]. The finished drops are
    kept in DIR/sessile.partial.json (report.Resumable): the 0.25 mm puddles take hours, and a
    later run in the same DIR runs only the drops not done with the same calibration and
    schedule. A drop in progress writes a checkpoint every CHECKPOINT_EVERY steps into
    drop_dir(DIR, key) and continues from it (the frames stay there, for ParaView).

    `workers` > 1 runs the drops in that many processes, each with 1/workers of this process's
    threads, the costliest first (drop_cost) so that the 2 mL drop at 0.25 mm, half of the
    sweep, starts at once and the others fill the remaining workers (on two cores the sweep
    takes about as long as that drop). This process keeps the rows and writes the report. Not
    under mpirun: there each drop already runs on every rank.

    `symmetry` (run_drop): "quarter", the default, runs each drop as a quarter with two mirror
    planes, at a quarter of the cost; "none" runs whole drops."""
    from .. import parallel

    if quick:
        volumes, resolutions = (0.05,), (5e-4,)
    if not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise CaseError(f"sessile: workers = {workers!r}", key="workers", value=repr(workers), allowed="an integer >= 1")
    if workers > 1 and parallel.launched_ranks() > 1:
        raise CaseError(f"sessile: workers = {workers} under mpirun with {parallel.launched_ranks()} ranks",
                        key="workers", value=str(workers), allowed="1 under mpirun (each drop runs on every rank)")
    table = reference_table()
    ring, damp = (QUICK_RING, QUICK_DAMP) if quick else (wetting.RING_TIME, wetting.DAMP_TIME)
    free = 200 if quick else FREE_STEPS
    kept = report.Resumable(out_dir, "sessile", _resume_key, enabled=not quick)
    todo = []
    for dx in resolutions:
        kw, theta = calibrated(CALIBRATION, dx=dx), calibration_entry(CALIBRATION, dx=dx)["theta_measured"]
        for v in volumes:
            key = _resume_key(_schedule(v, dx, kw, theta, "young-laplace", ring, damp, free, symmetry))
            if kept.get(key) is None:
                todo.append((v, dx, None if quick else drop_dir(out_dir, key)))

    def finished(v, dx, work, r):
        kept.add(r)
        if work is not None and r["status"] == "ran":      # its row is kept: the restart files are not needed
            shutil.rmtree(os.path.join(work, "checkpoints"), ignore_errors=True)
        report.progress("sessile", drop_label(v, dx), r, lambda r: (
            f"height {r['height_m'] * 1e3:.3f} mm (reference {r['height_reference_m'] * 1e3:.3f} mm at "
            f"{r['theta_calibrated_deg']:.1f} deg), error {r['error_rel']:.3f}, stands at "
            f"{r['theta_apparent_deg'] or float('nan'):.1f} deg, {r['fluid_particles']} fluid "
            f"particles{' (a quarter drop)' if r.get('symmetry') == 'quarter' else ''}, {r['steps']} steps, "
            f"{r['wall_s']:.0f} s"))

    drop_kw = {"ring_time": ring, "damp_time": damp, "free_steps": free, "symmetry": symmetry}
    if workers == 1 or len(todo) <= 1:
        for v, dx, work in todo:
            finished(v, dx, work, run_drop(v, dx, table=table, work_dir=work, **drop_kw))
    else:
        _run_in_workers(sorted(todo, key=lambda t: -drop_cost(t[0], t[1], ring + damp, symmetry)), workers, drop_kw,
                        finished)
    runs = sorted(kept.runs, key=lambda r: (-r["dx"], r["volume_ml"]))
    rep = write_report(out_dir, runs, quick=quick, plot=plot, table=table)
    kept.finish()
    return rep


def drop_cost(volume_ml, dx, schedule_time, symmetry="none"):
    """A number proportional to a drop's cost in fluid particle-steps, to order the work
    (sessile's workers): particles V / dx^3 (a quarter of them for a quarter drop) times steps
    schedule_time c0 / h (the acoustic dt limit is a fixed fraction of h / c0). The 2 mL drop
    at 0.25 mm is about half of the sweep: every other drop together costs 1.02 times as much."""
    kw = calibrated(CALIBRATION, dx=dx)
    h = float(kw.get("h_over_dx", 3.42)) * dx
    share = 0.25 if symmetry == "quarter" else 1.0
    return share * volume_ml * 1e-6 / dx ** 3 * schedule_time * float(kw.get("c0", 1.5)) / h


def _drop_in_worker(v, dx, work, drop_kw, threads, results):
    """One drop in a spawned process: its row, or the error it raised, goes to `results`. The
    process dies with its parent (Linux PR_SET_PDEATHSIG): a sweep killed by a batch system
    leaves no drop writing into DIR/drops behind it."""
    try:
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))     # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):      # not Linux: the parent's terminate() still stops it
        pass
    from .. import set_threads

    set_threads(threads)
    try:
        results.put((v, dx, run_drop(v, dx, work_dir=work, **drop_kw), None))
    except BaseException as err:            # a bug: run_drop turns guards and CaseErrors into rows
        results.put((v, dx, None, f"{type(err).__name__}: {err}"))


def _run_in_workers(todo, workers, drop_kw, finished):
    """Runs the drops `todo` [(volume, dx, work_dir)] in `workers` spawned processes, in that
    order, with 1/workers of this process's threads each, and hands each row to
    finished(v, dx, work, row) here as it comes. One process per drop, spawned, not forked (a
    forked OpenMP runtime can hang in the child): a drop that raises or whose process dies
    (killed, out of memory) is named and the others go on; the error is raised at the end.
    Ctrl-C or SIGTERM here terminates every running drop at once (a SIGTERM sent to this
    process alone does not reach them); each continues from its last checkpoint when the sweep
    is run again."""
    import multiprocessing
    import queue
    import signal
    import threading

    from .. import get_threads

    workers = min(workers, len(todo))
    threads = max(1, get_threads() // workers)
    ctx = multiprocessing.get_context("spawn")
    results = ctx.Queue()
    waiting, running, failures = list(todo), {}, []

    def terminate(signum, frame):
        raise SystemExit(f"fracsph validate sessile: signal {signum}: the running drops are stopped")

    main_thread = threading.current_thread() is threading.main_thread()    # signal() works there only
    previous = signal.signal(signal.SIGTERM, terminate) if main_thread else None
    try:
        while waiting or running:
            while waiting and len(running) < workers:
                v, dx, work = waiting.pop(0)
                proc = ctx.Process(target=_drop_in_worker, args=(v, dx, work, drop_kw, threads, results), daemon=True)
                proc.start()
                running[(v, dx)] = (proc, work)
            try:
                v, dx, row, error = results.get(timeout=5.0)
            except queue.Empty:
                for key, (proc, work) in list(running.items()):
                    # Died without a word: killed, or out of memory (exit code 0: its row is queued).
                    if not proc.is_alive() and proc.exitcode != 0:
                        del running[key]
                        failures.append(f"{drop_label(*key)}: its process ended with "
                                        f"exit code {proc.exitcode} and no result")
                continue
            proc, work = running.pop((v, dx))
            proc.join()
            if error is not None:
                failures.append(f"{drop_label(v, dx)}: {error}")
            else:
                finished(v, dx, work, row)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
        for proc, _ in running.values():
            proc.terminate()
        for proc, _ in running.values():
            proc.join()
    if failures:
        raise RuntimeError("fracsph validate sessile: " + "; ".join(failures))


def write_report(out_dir, runs, quick=False, plot=True, table=None):
    """Writes DIR/sessile.json and .png for `runs` (rows of run_drop, any volumes and
    resolutions); the bar applies to the finest resolution among them. Returns the report."""
    table = table or reference_table()
    resolutions = sorted({r["dx"] for r in runs}, reverse=True)
    volumes = sorted({r["volume_ml"] for r in runs})
    finest = min(resolutions)
    fine = [r for r in runs if r["dx"] == finest]
    # A drop that ran at a coarser spacing but not at the finest is missing there (a merge of an
    # unfinished sweep): the bar is for every drop at the finest resolution.
    missing = sorted(set(volumes) - {r["volume_ml"] for r in fine})
    passed = bool(fine) and not missing and all(r["status"] == "ran" and r["error_rel"] <= BAR for r in fine)
    rep = {"case": "sessile", "calibration": CALIBRATION, "bars": {"height_rel_at_finest": BAR},
           "setup": {"volumes_ml": volumes, "resolutions_m": resolutions, "ring_time_s": wetting.RING_TIME,
                     "damp_time_s": wetting.DAMP_TIME, "mu_ring_pa_s": wetting.MU_RING, "mu_pa_s": wetting.MU_STATICS,
                     "free_steps": FREE_STEPS, "gravity_m_s2": G,
                     "symmetry": sorted({r.get("symmetry") or "none" for r in runs})},
           "runs": runs, "size_dependence": {f"{dx:g}": angle_against_size(runs, dx) for dx in resolutions},
           "missing_at_finest_ml": missing, "quick": quick, "pass": passed,
           # The cores that ran the rows (report.core_build; rows from before it was recorded say
           # so): a merged report of one build lists one.
           "core_builds": sorted({r.get("core_build") or "unrecorded" for r in runs})}

    def figure(path):
        import matplotlib.pyplot as plt

        fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
        vv = np.array(sorted({row["volume_mL"] for row in table}))
        lam = np.sqrt(0.07 / (930 * G))
        for dx in resolutions:
            rs = [r for r in runs if r["dx"] == dx and r["status"] == "ran"]
            theta = next((r["theta_calibrated_deg"] for r in rs), 65.0)
            line, = a.semilogx([r["volume_ml"] for r in rs], [r["height_m"] * 1e3 for r in rs], "o",
                               label=f"fracsph dx = {dx * 1e3:g} mm")
            a.semilogx(vv, [reference_height(table, v, theta) * 1e3 for v in vv], "-", color=line.get_color(), lw=0.8,
                       label=f"Young-Laplace at {theta:.1f} deg (calibrated at {dx * 1e3:g} mm)")
            a.axhline(2 * lam * np.sin(np.radians(theta) / 2) * 1e3, color=line.get_color(), ls=":", lw=0.8,
                      label="puddle limit 2 lambda_c sin(theta/2)")
            b.loglog([r.get("wall_s_total_estimate", r["wall_s"]) for r in rs], [max(r["error_rel"], 1e-4) for r in rs], "o", label=f"dx = {dx * 1e3:g} mm")
        a.set_xlabel("drop volume [mL]")
        a.set_ylabel("apex height [mm]")
        a.set_title("sessile drops (paper Fig. 2)")
        a.legend(fontsize=6)
        b.axhline(BAR, color="k", lw=0.8)
        b.set_xlabel("wall time [s]")
        b.set_ylabel("|H - H_ref| / H_ref")
        b.legend(fontsize=7)
        report.save_figure(fig, path)

    report.write(out_dir, "sessile", rep, figure if plot else None)
    print(f"pass = {rep['pass']}")
    return rep


def angle_against_size(runs, dx, min_height_dx=3.0):
    """How the angle a drop stands at depends on its size at spacing `dx` [m]: for each drop of
    `runs` at that dx that ran and is at least `min_height_dx` spacings high (lower drops are
    films a few particles thick, with no angle to speak of), the base radius of the Young-Laplace
    drop at its apparent angle; and the least-squares fit of the modified Young equation
    cos theta(r) = cos theta_inf - tau / (sigma r) (a line tension tau [N]) over them.

    This model's contact line acts as a negative line tension: at 0.25 mm with the h = 2.4 dx
    calibration at c0 = 1.5 m/s the Fig. 2 drops of 0.005-0.5 mL fit theta_inf = 64.9 deg and
    tau = -1.4e-5 N, so the 0.005 mL drop (1.8 mm base radius, 7 spacings; 3.7 spacings high)
    stood 7 deg below a wide one, and its apex 7 % below the reference. With the shipped one (c0 =
    2.5 m/s, theta read on the 0.02 mL drop) they fit 66.1 deg and -5.1e-6 N, and the 0.005 mL
    drop stands 3.8 deg below theta_inf, its apex 3.2 % low (issue 3's notes). Returns {theta_inf_deg, line_tension_n, drops:
    [{volume_ml, base_radius_m, base_radius_dx, height_dx, theta_apparent_deg}]}; the fit needs
    three drops (else theta_inf_deg and line_tension_n are None)."""
    drops = []
    for r in runs:
        if r["dx"] != dx or r.get("status") != "ran" or r.get("theta_apparent_deg") is None:
            continue
        if r["height_m"] < min_height_dx * dx:
            continue
        base = young_laplace_drop(r["volume_ml"] * 1e-6, r["theta_apparent_deg"])[1]
        drops.append({"volume_ml": r["volume_ml"], "base_radius_m": base, "base_radius_dx": base / dx,
                      "height_dx": r["height_m"] / dx, "theta_apparent_deg": r["theta_apparent_deg"]})
    fit = {"theta_inf_deg": None, "line_tension_n": None}
    if len(drops) >= 3:
        inv_r = np.array([1.0 / d["base_radius_m"] for d in drops])
        cos_t = np.cos(np.radians([d["theta_apparent_deg"] for d in drops]))
        slope, cos_inf = np.polyfit(inv_r, cos_t, 1)
        fit = {"theta_inf_deg": float(np.degrees(np.arccos(np.clip(cos_inf, -1, 1)))),
               "line_tension_n": float(-slope * SIGMA_TABLE)}
    return {**fit, "min_height_dx": min_height_dx, "sigma_n_m": SIGMA_TABLE, "drops": drops}


def merge(out_dir, paths, plot=True):
    """One report from the runs of several sessile.json files (drops run in separate jobs, the
    large ones under mpirun, say); a drop in several files keeps its last row."""
    import json

    rows = {}
    for path in paths:
        with open(path) as f:
            for r in json.load(f)["runs"]:
                rows[(r["dx"], r["volume_ml"])] = r
    return write_report(out_dir, [rows[k] for k in sorted(rows, key=lambda k: (-k[0], k[1]))], plot=plot)

