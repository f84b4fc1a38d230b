"""The laboratory's scenes (Kordilla, Noffz & Tartakovsky 2016, Fig. 1; Noffz et al.), composed
through the public API: a vertical plate with a tube inlet (the flow-mode bench, Fig. 5) and two
blocks stacked with a horizontal fracture between them (Figs. 6-8).

Coordinates [m]: the blocks' front face, the vertical fracture wall, is the plane x = 0 with the
fluid on the x < 0 side; gravity is -z; the strip is periodic in y (width `width`); z = 0 is the
floor, an outflow face: what reaches it is on the digital scale (``Simulation.scale``). Fluid that
leaves the face and the tube's side of the box (x-) is counted there, apart from the scale.

Only surfaces fluid can reach get wall particles (three layers behind each): the front faces and,
up to the cut `fracture_depth`, the fracture's floor and roof (and optional spacers). Block
interiors get none. The tube's outer wall touches the face, so the water makes a capillary
connection to it as it leaves the tube, as in the lab.

An optional grill (`Grill`) carries the blocks above the scale, as in the lab: bars coated to be
hydrophobic (their own s_sf, from a coating calibration such as `water-grill`, theta 110 deg), so
that water drips through it. Its wall particles carry that s_sf (walls.h5's `s_sf` column).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import geometry
from .config import Domain, Physics
from .errors import CaseError
from .materials import calibrated
from .references import G
from .simulation import Simulation


@dataclass(frozen=True)
class Grill:
    """The lab's grill under the blocks (issue 20 s2): bars of square section `bar` [m] running along
    the face (y, across the periodic strip), one every `cell` [m] along x (the lab's 5 cm cells),
    one of them centred `offset` [m] from the face (negative: in front of it; 0: under the lower
    block's front edge), their undersides `drop` [m] above the scale, coated with the stored
    calibration `coating` (its s_sf; `water-grill`: theta 110 deg on the water-pmma water). The
    strip is narrower than a cell, so the bars across it (along x) are left out. All lengths are
    whole numbers of dx, and a bar's faces lie on lattice planes. The bar's size and the drop are
    not the lab's (not reported): 2 mm and 5 mm are this scene's choice."""
    bar: float = 2e-3
    cell: float = 0.05
    offset: float = 0.0
    drop: float = 5e-3
    coating: str = "water-grill"


@dataclass
class SceneInfo:
    """What a scene is made of: its wall particles by part, the inlet's emission centre (the
    middle tube's, with several) and every inlet's, and the heights of the fracture (None on a
    plate)."""
    wall_particles: dict = field(default_factory=dict)
    fracture_floor_z: float | None = None
    fracture_roof_z: float | None = None
    fracture_depth: float | None = None
    fracture_back: str | None = None
    grill_top_z: float | None = None       # where the blocks stand on the grill (None: on the scale, z = 0)
    grill_s_sf: float | None = None        # the grill's own s_sf [N]
    fracture_volume: float | None = None   # the fracture's open volume [m^3], face to back wall or cut
    inlet: str = "tubes"                   # "tubes" (point-wise) or "diffuse" (the sponge)
    inlet_centers: list = field(default_factory=list)   # every inlet's emission centre

    @property
    def inlet_center(self) -> tuple:
        """The middle inlet's emission centre (the one tube's, or the sponge's), () without one."""
        return self.inlet_centers[len(self.inlet_centers) // 2] if self.inlet_centers else ()

    @property
    def total_wall_particles(self) -> int:
        return int(sum(self.wall_particles.values()))


def _spacings(name, value, dx, minimum=1):
    """value / dx as a whole number >= minimum (the lattice must tile it)."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise CaseError(f"{name} = {value!r}: must be a finite length > 0 (m)", key=name, value=repr(value),
                        allowed="(0, inf) m")
    n = value / dx
    if abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < minimum:
        raise CaseError(f"{name} = {value:g} m is {n:.6g} spacings: it must be a whole number of spacings "
                        f"dx = {dx:g} m, at least {minimum}", key=name, value=repr(value),
                        allowed=f"k dx, k >= {minimum}")
    return int(round(n))


def _skin(patches, dx, layers):
    """Wall sites behind exposed rectangular patches of block faces, each site once.

    A patch is (axis, at, facing, lo, hi): the face axis = at, fluid on the `facing` side (+1/-1),
    spanning [lo, hi] (3-vectors; the axis entry ignored). Sites are the lattice (i + 1/2) dx from
    the origin within `layers` dx behind a patch; normal and depth from the nearest patch."""
    idx = []
    for a, at, facing, lo, hi in patches:
        blo, bhi = np.array(lo, float), np.array(hi, float)
        blo[a], bhi[a] = (at - layers * dx, at) if facing > 0 else (at, at + layers * dx)
        pts = geometry.lattice_block(blo, bhi, dx)
        idx.append(np.rint(pts / dx - 0.5).astype(np.int64))
    idx = np.unique(np.concatenate(idx), axis=0)
    pts = (idx + 0.5) * dx
    best = np.full(len(pts), np.inf)
    normals = np.zeros_like(pts)
    for a, at, facing, lo, hi in patches:
        near = np.clip(pts, np.array(lo, float), np.array(hi, float))
        near[:, a] = at
        gap = near - pts
        dist = np.linalg.norm(gap, axis=1)
        # Only patches the site is behind (on the wall side of the face plane) define its normal.
        behind = (pts[:, a] - at) * facing <= 0
        take = behind & (dist < best)
        best[take] = dist[take]
        normals[take] = gap[take] / np.maximum(dist[take], 1e-300)[:, None]
        flat = take & (dist < 1e-12)
        normals[flat] = 0.0
        normals[flat, a] = facing
    return pts, normals, best


def _spacer(center_xy, diameter, z0, z1, dx, layers):
    """A cylinder of wall sites between z0 and z1 (the fracture's floor and roof), its outer
    `layers` lattice layers, normals radially outward."""
    r = 0.5 * diameter
    lo = np.array([center_xy[0] - r, center_xy[1] - r, z0])
    hi = np.array([center_xy[0] + r, center_xy[1] + r, z1])
    lo[:2] = np.floor(lo[:2] / dx) * dx
    hi[:2] = np.ceil(hi[:2] / dx) * dx
    pts = geometry.lattice_block(lo, hi, dx)
    rho = np.hypot(pts[:, 0] - center_xy[0], pts[:, 1] - center_xy[1])
    keep = (rho <= r) & (rho > r - layers * dx)
    pts, rho = pts[keep], rho[keep]
    normals = np.zeros_like(pts)
    normals[:, 0] = (pts[:, 0] - center_xy[0]) / np.maximum(rho, 1e-300)
    normals[:, 1] = (pts[:, 1] - center_xy[1]) / np.maximum(rho, 1e-300)
    return pts, normals, r - rho


def _grill_bars(grill, dx, x_lo, x_hi, W, layers):
    """Wall sites of the grill's bars within [x_lo, x_hi): each bar's four faces (its top only in
    front of the face x = 0: behind it the block stands on the bar)."""
    n_bar = _spacings("grill.bar", grill.bar, dx, 2)
    n_drop = _spacings("grill.drop", grill.drop, dx, layers + 1)
    n_cell = _spacings("grill.cell", grill.cell, dx, n_bar + 2)
    edge = grill.offset - 0.5 * grill.bar
    if abs(edge / dx - round(edge / dx)) > 1e-6:
        raise CaseError(f"grill.offset = {grill.offset!r}: a bar's faces must lie on lattice planes (offset - bar/2 "
                        f"= {edge:g} m must be a whole number of dx = {dx:g} m)", key="grill.offset",
                        value=repr(grill.offset), allowed="k dx + bar / 2")
    z0, z1 = n_drop * dx, (n_drop + n_bar) * dx
    k_lo = math.floor((x_lo - grill.offset) / (n_cell * dx)) - 1
    k_hi = math.ceil((x_hi - grill.offset) / (n_cell * dx)) + 1
    patches = []
    for k in range(k_lo, k_hi + 1):
        a = round(edge / dx) * dx + k * n_cell * dx
        b = a + n_bar * dx
        if b <= x_lo or a >= x_hi:
            continue
        patches += [(2, z0, -1, (a, 0.0, z0), (b, W, z0)),                   # underside
                    (0, a, -1, (a, 0.0, z0), (a, W, z1)),                    # side facing -x
                    (0, b, +1, (b, 0.0, z0), (b, W, z1))]                    # side facing +x
        if a < 0.0:
            patches.append((2, z1, +1, (a, 0.0, z1), (min(b, 0.0), W, z1)))  # top, in front of the block
    if not patches:
        raise CaseError(f"grill: no bar lies in the scene's x range [{x_lo:g}, {x_hi:g}) m", key="grill.offset",
                        value=repr(grill.offset), allowed="a bar within the scene")
    pts, normals, depth = _skin(patches, dx, layers)
    keep = (pts[:, 0] >= x_lo) & (pts[:, 0] < x_hi)
    return pts[keep], normals[keep], depth[keep], z1


def _physics(dx, calibration, c0, physics_overrides=None):
    kw = dict(calibrated(calibration, dx=dx))
    kw["body_force"] = (0.0, 0.0, -G)
    if c0 is not None:
        kw["c0"] = float(c0)
    kw.update(physics_overrides or {})
    return Physics(**kw)


def fracture_intersection(*, dx=5e-4, flow_rate_ml_min=2.0, upper_height=0.05, lower_height=0.02, aperture=2.5e-3,
                          width=0.02, fracture_depth=0.01, fracture_back="outflow", spacers=(), spacer_diameter=5e-3,
                          inner_diameter=1.5e-3, calibration="water-pmma", c0=None, seed=0, rate_noise=0.0,
                          rate_noise_time=0.1, position_jitter=0.0, output=None, wall_layers=3, physics_overrides=None,
                          grill=None, tubes=1, inlet="tubes", sponge_depth=1e-3):
    """Two blocks stacked with a horizontal fracture of `aperture` [m] (the lab's 2.5 mm spacers):
    the upper block `upper_height` tall above the fracture, the lower `lower_height` below it,
    their front face at x = 0; a tube inlet at the upper block's top edge, against the face,
    delivering `flow_rate_ml_min`. The fracture reaches `fracture_depth` [m] into the blocks
    and ends there in an outflow face (`fracture_back="outflow"`: what enters deeper is gone, as
    into the lab's 20 cm of fracture) or a wall ("closed": it fills). `spacers`: (x, y) centres
    [m] of cylinders of `spacer_diameter` across the fracture. Lengths must be whole numbers of
    dx. `physics_overrides`: Physics keywords that replace the calibration's (e.g. a candidate
    wall_viscosity). `grill`: a Grill the blocks stand on (None: they stand on the scale).
    `tubes`: that many tubes along the top edge, one in the middle of each 1/tubes of the width,
    each delivering `flow_rate_ml_min` (the lab's 15 inlets, Fig. 4, as a periodic strip of
    them); `inlet="diffuse"` puts the lab's sponge there instead: one area source against the
    face across the whole width, `sponge_depth` [m] deep in front of it, delivering all the tubes'
    flow (tubes x flow_rate_ml_min), the particles entering at the tubes' mouth height (1 mm
    deep by default: within the wall's adhesion range, 2 h, so that what enters wets the face
    rather than falling free as a lone particle does).
    Returns (Simulation, SceneInfo)."""
    if fracture_back not in ("outflow", "closed"):
        raise CaseError(f"fracture_back = {fracture_back!r}: must be 'outflow' or 'closed'", key="fracture_back",
                        value=repr(fracture_back), allowed="outflow, closed")
    n_up = _spacings("upper_height", upper_height, dx, 4)
    n_low = _spacings("lower_height", lower_height, dx, wall_layers) if lower_height else 0
    n_ap = _spacings("aperture", aperture, dx, 2) if n_low else 0
    n_w = _spacings("width", width, dx, 4)
    n_fd = _spacings("fracture_depth", fracture_depth, dx, wall_layers + 1)
    if not (isinstance(inner_diameter, (int, float)) and inner_diameter >= 2 * dx):
        raise CaseError(f"inner_diameter = {inner_diameter!r}: the tube's bore must be at least 2 dx = {2 * dx:g} m",
                        key="inner_diameter", value=repr(inner_diameter), allowed=f">= {2 * dx:g} m")
    if isinstance(tubes, bool) or not isinstance(tubes, int) or tubes < 1:
        raise CaseError(f"tubes = {tubes!r}: the number of inlets along the top edge, an integer >= 1", key="tubes",
                        value=repr(tubes), allowed="1, 2, ...")
    if inlet not in ("tubes", "diffuse"):
        raise CaseError(f"inlet = {inlet!r}: must be 'tubes' (point-wise) or 'diffuse' (the sponge)", key="inlet",
                        value=repr(inlet), allowed="tubes, diffuse")
    if inlet == "diffuse" and position_jitter:
        raise CaseError("position_jitter is a tube's; the sponge's positions are random already",
                        key="position_jitter", value=repr(position_jitter), allowed="0 with inlet='diffuse'")
    if grill is not None and not isinstance(grill, Grill):
        raise CaseError(f"grill = {grill!r}: must be a fracsph.scenes.Grill or None", key="grill", value=repr(grill),
                        allowed="Grill(...), None")
    if grill is not None and not n_low:
        raise CaseError("a grill needs the lower block (lower_height > 0): it carries the blocks", key="grill",
                        value=repr(grill), allowed="None")
    r = 0.5 * float(inner_diameter)
    # The blocks stand on the grill's bars, or on the scale (z = 0).
    z_base = (_spacings("grill.drop", grill.drop, dx, wall_layers + 1)
              + _spacings("grill.bar", grill.bar, dx, 2)) * dx if grill is not None else 0.0
    z_f, z_r = z_base + n_low * dx, z_base + (n_low + n_ap) * dx          # fracture floor and roof
    z_top = z_r + n_up * dx
    axis_x = -(r + (wall_layers + 0.5) * dx)            # the tube's outer wall touches the face
    tube_length = 4 * dx
    x_lo = 2 * axis_x - 4 * dx
    x_lo = math.floor(x_lo / dx) * dx
    x_hi = n_fd * dx
    z_hi = z_top + tube_length + (wall_layers + 4) * dx
    domain = Domain(lower=(x_lo, 0.0, 0.0), upper=(x_hi, n_w * dx, z_hi), periodic=(False, True, False),
                    outflow_lower=(True, False, True), outflow_upper=(fracture_back == "outflow", False, False))
    sim = Simulation(physics=_physics(dx, calibration, c0, physics_overrides), domain=domain, output=output)
    W = n_w * dx
    info = SceneInfo()
    patches = [(0, 0.0, -1, (0.0, 0.0, z_r), (0.0, W, z_top)),                      # upper block's front
               (2, z_top, +1, (0.0, 0.0, z_top), (x_hi, W, z_top))]                 # its top (water climbs)
    if n_low:
        patches += [(0, 0.0, -1, (0.0, 0.0, z_base), (0.0, W, z_f)),                # lower block's front
                    (2, z_f, +1, (0.0, 0.0, z_f), (x_hi, W, z_f)),                  # fracture floor
                    (2, z_r, -1, (0.0, 0.0, z_r), (x_hi, W, z_r))]                  # fracture roof
    if grill is not None:
        patches.append((2, z_base, -1, (0.0, 0.0, z_base), (x_hi, W, z_base)))      # lower block's underside
    pts, normals, depth = _skin(patches, dx, wall_layers)
    inside = pts[:, 0] < x_hi
    sim.add_wall_points(pts[inside], normals=normals[inside], depth=depth[inside])
    info.wall_particles["faces"] = int(inside.sum())
    if grill is not None:
        grill_s_sf = float(calibrated(grill.coating, dx=dx)["s_sf"])
        bars = _grill_bars(grill, dx, x_lo, x_hi, W, wall_layers)
        sim.add_wall_points(bars[0], normals=bars[1], depth=bars[2], s_sf=grill_s_sf)
        info.wall_particles["grill"] = len(bars[0])
        info.grill_top_z, info.grill_s_sf = z_base, grill_s_sf
    if n_low and fracture_back == "closed":
        # A wall across the gap at the cut, its surface wall_layers dx before the domain's end.
        back = geometry.wall_plate("x", x_hi - wall_layers * dx, -1, (0, 0, z_f), (0, W, z_r), dx, wall_layers)
        sim.add_wall_points(back[0], normals=back[1], depth=back[2])
        info.wall_particles["fracture back"] = len(back[0])
    for k, c in enumerate(spacers):
        if not n_low:
            raise CaseError("spacers need a fracture (lower_height > 0)", key="spacers", value=repr(spacers),
                            allowed="()")
        sp = _spacer(c, spacer_diameter, z_f, z_r, dx, wall_layers)
        sim.add_wall_points(sp[0], normals=sp[1], depth=sp[2])
        info.wall_particles[f"spacer {k}"] = len(sp[0])
    outside = 2 * (r + wall_layers * dx)            # a tube's outer diameter (geometry.tube_wall)
    if tubes * outside > W + 1e-12:
        raise CaseError(f"tubes = {tubes}: {tubes} tubes of {outside:g} m outside do not fit side by side in the "
                        f"width {W:g} m", key="tubes", value=repr(tubes), allowed=f"<= {int(W // outside)}")
    if inlet == "tubes":
        centers = []
        for k in range(tubes):
            # Each tube its own seed, so that the strip's inlets do not pulse in step.
            tube = sim.add_tube_inlet(mouth=(axis_x, (k + 0.5) * W / tubes, z_top - 2 * dx), direction=(0, 0, -1),
                                      flow_rate_ml_min=flow_rate_ml_min, inner_diameter=inner_diameter,
                                      length=tube_length, wall_layers=wall_layers, seed=seed + 1000 * k,
                                      rate_noise=rate_noise, rate_noise_time=rate_noise_time,
                                      position_jitter=position_jitter)
            info.wall_particles["tube" if tubes == 1 else f"tube {k}"] = tube["wall_particles"]
            centers.append(tuple(float(v) for v in tube["center"]))
        info.inlet_centers = centers
    else:
        n_sp = _spacings("sponge_depth", sponge_depth, dx, 1)
        if n_sp * dx > -x_lo - dx:
            raise CaseError(f"sponge_depth = {sponge_depth:g} m: the sponge must end inside the domain, at most "
                            f"{-x_lo - dx:g} m in front of the face", key="sponge_depth", value=repr(sponge_depth),
                            allowed=f"<= {-x_lo - dx:g} m")
        # The sponge's particles enter against the face (the first fluid layer at x = -dx/2) and
        # n_sp spacings in front of it, at the tubes' emission height.
        z_in = z_top - 2 * dx
        center = (-0.5 * n_sp * dx, 0.5 * W, z_in)
        # Across the periodic width from dx/2 to W - dx/2 (a site on y = W would be y = 0's image).
        sim.add_area_inlet(center=center, edge1=(0.0, W - dx, 0.0), edge2=(n_sp * dx - dx, 0.0, 0.0),
                           direction=(0, 0, -1),
                           flow_rate_ml_min=tubes * flow_rate_ml_min, seed=seed, rate_noise=rate_noise,
                           rate_noise_time=rate_noise_time)
        info.inlet_centers = [center]
    info.inlet = inlet
    if n_low:
        info.fracture_floor_z, info.fracture_roof_z = z_f, z_r
        info.fracture_depth, info.fracture_back = x_hi, fracture_back
        # Its open volume: face to the back wall's surface (closed) or to the cut (outflow).
        reach = x_hi - wall_layers * dx if fracture_back == "closed" else x_hi
        info.fracture_volume = reach * W * n_ap * dx
    return sim, info


def vertical_plate(*, dx=5e-4, flow_rate_ml_min=2.0, height=0.05, width=0.02, **kwargs):
    """The flow-mode bench (Fig. 5): one block's front face `height` tall, a tube at its top edge,
    the floor below it the scale. The same builder as fracture_intersection without the lower
    block; `kwargs` are its (inner_diameter, calibration, c0, seed, rate_noise, output, ...).
    Returns (Simulation, SceneInfo)."""
    return fracture_intersection(dx=dx, flow_rate_ml_min=flow_rate_ml_min, upper_height=height, lower_height=0,
                                 width=width, fracture_depth=(kwargs.pop("wall_layers", 3) + 1) * dx, **kwargs)
