"""References: the analytic and tabulated shapes the measurements are compared with.

Spherical cap (no gravity, Bond number 0: the exact static drop)
    cap_angle_deg(height, volume)        the angle of a cap of that height and volume
    cap_centroid_ratio(theta)            its centroid height over V^(1/3), monotonic in theta
    cap_angle_from_centroid(zc, volume)  the angle of the cap whose centroid is zc above its base
Young-Laplace (the axisymmetric sessile drop under gravity)
    young_laplace_drop(volume, theta)    apex height, base radius and meridian profile
    young_laplace_points(volume, theta, spacing)   lattice points filling that drop
    young_laplace_angle(volume, height)  the angle of the drop of that volume and apex height
Reference tables
    reference_table()                    sessile_drop_heights.csv (shipped beside this module:
                                         the project's axisymmetric Young-Laplace apex heights
                                         and base radii for three liquids)
    reference_height(table, volume_ml, theta)   its apex height, interpolated linearly in theta,
                                         for the table's liquid RHO_TABLE, SIGMA_TABLE under G
"""
from __future__ import annotations

import csv
import math
import os

import numpy as np

from . import geometry
from .errors import CaseError

G = 9.81   # standard gravity [m/s^2]: the one value every scene and reference of fracsph uses
RHO_TABLE, SIGMA_TABLE = 930.0, 0.07     # the reference table's liquid (sessile_drop_heights.csv)


def cap_angle_deg(height, volume):
    """Contact angle [deg] of a spherical cap of `height` and `volume`."""
    a2 = (6.0 * volume / (np.pi * height) - height * height) / 3.0
    if a2 <= 0:
        return 180.0
    return float(np.degrees(2.0 * np.arctan(height / np.sqrt(a2))))


def cap_centroid_ratio(theta_deg):
    """Centroid height above the base over V^(1/3) of a spherical cap of contact angle theta.
    With c = cos(theta), sphere radius R: z_c / R = 3 (1 + c)^2 / (4 (2 + c)) - c and
    V = (pi R^3 / 3)(2 + c)(1 - c)^2. It rises monotonically from 0 (a film) to 0.62 (a sphere)."""
    c = np.cos(np.radians(theta_deg))
    zc_over_r = 3 * (1 + c) ** 2 / (4 * (2 + c)) - c
    v_over_r3 = np.pi / 3 * (2 + c) * (1 - c) ** 2
    return zc_over_r / v_over_r3 ** (1 / 3)


def cap_angle_from_centroid(centroid_height, volume):
    """Contact angle [deg] of the spherical cap whose centroid is `centroid_height` above its base."""
    target = centroid_height / volume ** (1 / 3)
    lo, hi = 0.5, 179.5
    if target <= cap_centroid_ratio(lo):
        return lo
    if target >= cap_centroid_ratio(hi):
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if cap_centroid_ratio(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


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
