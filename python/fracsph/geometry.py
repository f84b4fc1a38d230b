"""Lattice geometry: where fluid and wall particles go.

Every shape fills a simple cubic lattice of spacing dx whose sites sit at lower + (i + 1/2) dx,
so a block [a, b) holds round((b - a)/dx) sites per axis and two blocks that share a face tile
without gaps or overlaps. A wall surface is where a wall block's outer sites end: the first wall
layer is dx/2 behind it and the first fluid layer dx/2 in front of it (physics.md section 4).
All lengths in metres.
"""
from __future__ import annotations

import numpy as np

from .errors import CaseError

_AXES = {"x": 0, "y": 1, "z": 2}


def _vec3(name, v):
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise CaseError(f"{name} = {v!r}: expected three finite numbers (m)", key=name, value=repr(v),
                        allowed="three finite numbers")
    return a


def lattice_block(lower, upper, dx):
    """Sites of the cubic lattice in the box [lower, upper): an (N, 3) array."""
    lo, hi = _vec3("lower", lower), _vec3("upper", upper)
    if not dx > 0:
        raise CaseError(f"dx = {dx!r}: must be > 0 (m)", key="dx", value=repr(dx), allowed="(0, inf)")
    if np.any(hi <= lo):
        raise CaseError(f"upper = {hi.tolist()} must exceed lower = {lo.tolist()} on every axis",
                        key="upper", value=repr(hi.tolist()), allowed="> lower")
    counts = np.rint((hi - lo) / dx).astype(int)
    counts = np.maximum(counts, 1)
    axes = [lo[a] + (np.arange(counts[a]) + 0.5) * dx for a in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([c.ravel() for c in g], axis=1)


def lattice_sphere(center, radius, dx):
    """Lattice sites within `radius` of `center` (lattice anchored at the center)."""
    c = _vec3("center", center)
    if not radius > 0:
        raise CaseError(f"radius = {radius!r}: must be > 0 (m)", key="radius", value=repr(radius),
                        allowed="(0, inf)")
    n = int(np.ceil(radius / dx)) + 1
    pts = lattice_block(c - n * dx, c + n * dx, dx)
    return pts[np.sum((pts - c) ** 2, axis=1) <= radius * radius]


def parse_side(side):
    """'+z' / '-x' style names -> (axis index, sign)."""
    if not (isinstance(side, str) and len(side) == 2 and side[0] in "+-" and side[1] in _AXES):
        raise CaseError(f"side = {side!r}: expected one of +x, -x, +y, -y, +z, -z", key="side",
                        value=repr(side), allowed="+x, -x, +y, -y, +z, -z")
    return _AXES[side[1]], (1 if side[0] == "+" else -1)


def wall_plate(axis, at, facing, lower, upper, dx, layers=3):
    """Wall layers whose surface is the plane `axis` = `at`, fluid on the `facing` side.

    facing = +1: fluid above (layers at at - (k + 1/2) dx); -1: fluid below. `lower` and
    `upper` give the plate's extent in the two other axes (3-vectors; the `axis` entry ignored).
    Returns (points, normals, depths): the surface normal into the fluid and each particle's
    distance behind the surface (used by the no-slip velocity extrapolation).
    """
    a = _AXES[axis] if isinstance(axis, str) else int(axis)
    if int(layers) < 1:
        raise CaseError(f"layers = {layers!r}: must be >= 1", key="layers", value=repr(layers), allowed=">= 1")
    lo, hi = _vec3("lower", lower).copy(), _vec3("upper", upper).copy()
    if facing > 0:
        lo[a], hi[a] = at - layers * dx, at
    else:
        lo[a], hi[a] = at, at + layers * dx
    pts = lattice_block(lo, hi, dx)
    normals = np.zeros_like(pts)
    normals[:, a] = 1.0 if facing > 0 else -1.0
    depth = np.abs(pts[:, a] - at)
    return pts, normals, depth


def wall_box(lower, upper, dx, layers=3, open_sides=("+z",)):
    """A container: `layers` of wall around the inner box [lower, upper), corners filled.

    `open_sides` lists faces left open ('+z' for an open top). Returns (points, normals, depths).
    """
    lo, hi = _vec3("lower", lower), _vec3("upper", upper)
    opened = [parse_side(s) for s in open_sides]
    t = layers * dx
    outer_lo, outer_hi = lo - t, hi + t
    for a, sign in opened:
        if sign > 0:
            outer_hi[a] = hi[a]
        else:
            outer_lo[a] = lo[a]
    pts = lattice_block(outer_lo, outer_hi, dx)
    inside = np.all((pts > lo) & (pts < hi), axis=1)
    pts = pts[~inside]
    # Normal and depth from the closest point of the inner box (exact on faces, radial at edges).
    closest = np.clip(pts, lo, hi)
    gap = closest - pts
    depth = np.linalg.norm(gap, axis=1)
    normals = gap / np.maximum(depth, 1e-300)[:, None]
    return pts, normals, depth


def inlet_basis(direction):
    """Unit vectors (d, e1, e2) of an inlet: d along `direction`, e1 and e2 across it. The same
    construction as the engine's (engine/inlets.cpp): e1 from the axis least aligned with d."""
    d = _vec3("direction", direction)
    norm = np.linalg.norm(d)
    if not norm > 0:
        raise CaseError(f"direction = {direction!r}: must not be zero", key="direction", value=repr(direction),
                        allowed="a non-zero vector")
    d = d / norm
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(d)))] = 1.0
    e1 = axis - np.dot(axis, d) * d
    e1 /= np.linalg.norm(e1)
    return d, e1, np.cross(d, e1)


def tube_wall(mouth, direction, inner_diameter, length, dx, layers=3):
    """Wall particles of a tube that ends at `mouth` [m], open towards `direction`, closed at the
    back: a shell of `layers` layers around the bore (radius inner_diameter/2) over `length` [m],
    and a cap of `layers` layers behind it. The fluid enters one spacing in front of the cap, at
    the emission disc whose centre `center` is returned with (points, normals, depths).

    Shell layer k sits at radius r + (k + 1/2) dx, the cap's at (k + 1/2) dx behind its surface;
    the normals point into the bore (the no-slip extrapolation's), the depths are the distances
    behind the surfaces."""
    d, e1, e2 = inlet_basis(direction)
    mouth = _vec3("mouth", mouth)
    r = 0.5 * float(inner_diameter)
    n_axial = max(1, int(round(float(length) / dx)))
    pts, normals, depth = [], [], []
    for k in range(int(layers)):
        radius = r + (k + 0.5) * dx
        n_around = max(6, int(round(2.0 * np.pi * radius / dx)))
        phi = 2.0 * np.pi * (np.arange(n_around) + 0.5 * (k % 2)) / n_around
        ring = np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2)
        for i in range(n_axial):
            s = -(i + 0.5) * dx
            pts.append(mouth + s * d + radius * ring)
            normals.append(-ring)
            depth.append(np.full(n_around, (k + 0.5) * dx))
    back = mouth - n_axial * dx * d          # the cap's surface
    reach = r + layers * dx
    m = int(np.ceil(reach / dx))
    ij = np.array([(i, j) for i in range(-m, m + 1) for j in range(-m, m + 1) if np.hypot(i, j) * dx <= reach])
    disc = ij[:, :1] * dx * e1 + ij[:, 1:] * dx * e2
    for k in range(int(layers)):
        pts.append(back - (k + 0.5) * dx * d + disc)
        normals.append(np.tile(d, (len(disc), 1)))
        depth.append(np.full(len(disc), (k + 0.5) * dx))
    center = back + 0.5 * dx * d
    return np.concatenate(pts), np.concatenate(normals), np.concatenate(depth), center


def axis_lattice(n, spacing, quarter):
    """Lattice coordinates across the drop's axis, half a spacing off it: +-(k + 1/2) spacing for
    k = 0 .. n, or only the positive ones for a quarter drop (x, y > 0, mirror planes at 0). No
    point lies on a plane (it would coincide with its own image), and the whole drop is the
    quarter and its three mirror images, point for point, so a quarter drop and a whole one
    start from the same particles."""
    k = np.arange(0 if quarter else -n - 1, n + 1)
    return (k + 0.5) * spacing


def lattice_cap(volume, theta_deg, spacing, quarter=False):
    """Lattice points filling the spherical cap of `volume` [m^3] and contact angle theta, base on
    z = 0, axis along z; the lattice is centred on the axis, half a spacing off it (`quarter`:
    only x, y > 0, see axis_lattice)."""
    th = np.radians(theta_deg)
    # V = (pi R^3 / 3)(2 + cos th)(1 - cos th)^2 for a cap of sphere radius R.
    radius = (3 * volume / (np.pi * (2 + np.cos(th)) * (1 - np.cos(th)) ** 2)) ** (1 / 3)
    centre_z = -radius * np.cos(th)
    height = radius + centre_z
    base = radius * np.sin(th) if theta_deg <= 90 else radius
    n = int(np.ceil(base / spacing)) + 1
    xs = axis_lattice(n, spacing, quarter)
    zs = (np.arange(0, int(np.ceil(height / spacing)) + 1) + 0.5) * spacing
    gx, gy, gz = np.meshgrid(xs, xs, zs, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    inside = (pts[:, 0] ** 2 + pts[:, 1] ** 2 + (pts[:, 2] - centre_z) ** 2 <= radius ** 2) & (pts[:, 2] > 0)
    return pts[inside], height, base
