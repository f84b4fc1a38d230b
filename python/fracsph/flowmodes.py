"""What the water did on a fracture face: flow modes, trails, arrival, bypass and storage.

The paper's modes (Kordilla et al. 2016, Fig. 5; Noffz et al.): water from a point source runs
down a vertical face as droplets (compact bodies that detach and slide), as a continuous rivulet
(a thread from the inlet), or as both. Per frame, the fluid's connected components (particles
closer than `link`, default 1.5 dx, through scipy's cKDTree, never an O(N^2) search) are
classified:

    rivulet  its top is within `attach` (3 dx) of the inlet and it runs at least
             `rivulet_length` below it: a continuous thread from the inlet;
    droplet  any other component (detached, or a drop still forming at the inlet).

The frame's mode is "rivulet" (a rivulet and nothing else that has detached), "droplet" (no
rivulet) or "mixed" (a rivulet and detached droplets). Trails are the separate paths across the
face: the components' lateral extents (widened by dx), merged where they overlap, counted.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .errors import CaseError


@dataclass
class Component:
    particles: int
    top: float          # highest point along -gravity [m]
    bottom: float       # lowest [m]
    lateral: tuple      # (min, max) across the face [m]
    rivulet: bool

    @property
    def length(self) -> float:
        return self.top - self.bottom


@dataclass
class FlowState:
    mode: str                       # "droplet", "mixed", "rivulet" or "none" (no fluid)
    trails: int
    components: list = field(default_factory=list)

    @property
    def rivulets(self) -> int:
        return sum(c.rivulet for c in self.components)

    @property
    def droplets(self) -> int:
        return sum(not c.rivulet for c in self.components)


def components(positions, link, period=None):
    """Labels (N,) of the connected components of particles closer than `link` [m], and their
    number. `period`: the domain's period [m] per axis (0 or None: not periodic), so that a body
    across a periodic face is one."""
    pts = np.asarray(positions, float).reshape(-1, 3)
    if not (link > 0):
        raise CaseError(f"link = {link!r}: must be > 0 (m)", key="link", value=repr(link), allowed="(0, inf) m")
    n = len(pts)
    if n == 0:
        return np.zeros(0, int), 0
    box = None
    if period is not None and any(period):
        # cKDTree wraps every axis of its box: an open axis gets a box wider than the cloud plus
        # the link, so nothing meets across it.
        pts = pts - pts.min(axis=0)
        box = np.array([float(p) if p else float(np.ptp(pts[:, a])) + 2.0 * link + 1.0 for a, p in enumerate(period)])
        pts = np.mod(pts, box)
    pairs = cKDTree(pts, boxsize=box).query_pairs(link, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    return labels, count


def classify(positions, *, dx, inlet_height, rivulet_length, vertical_axis=2, lateral_axis=1, link=None,
             attach=None) -> FlowState:
    """The flow state of one frame of fluid `positions` (N x 3) [m] on a face; `inlet_height`
    [m] along `vertical_axis` (gravity points to -vertical), `rivulet_length` [m] the run a
    thread must make from the inlet to count as a rivulet."""
    if not (rivulet_length > 0):
        raise CaseError(f"rivulet_length = {rivulet_length!r}: must be > 0 (m)", key="rivulet_length",
                        value=repr(rivulet_length), allowed="(0, inf) m")
    link = 1.5 * dx if link is None else link
    attach = 3.0 * dx if attach is None else attach
    pts = np.asarray(positions, float).reshape(-1, 3)
    labels, count = components(pts, link)
    comps = []
    for k in range(count):
        p = pts[labels == k]
        v, lat = p[:, vertical_axis], p[:, lateral_axis]
        top, bottom = float(v.max()), float(v.min())
        rivulet = top >= inlet_height - attach and inlet_height - bottom >= rivulet_length
        comps.append(Component(len(p), top, bottom, (float(lat.min()), float(lat.max())), bool(rivulet)))
    comps.sort(key=lambda c: -c.top)
    trails = 0
    end = -np.inf
    for lo, hi in sorted((c.lateral[0] - dx, c.lateral[1] + dx) for c in comps):
        if lo > end:
            trails += 1
        end = max(end, hi)
    if not comps:
        mode = "none"
    elif not any(c.rivulet for c in comps):
        mode = "droplet"
    elif all(c.rivulet or c.top >= inlet_height - attach for c in comps):
        mode = "rivulet"
    else:
        mode = "mixed"
    return FlowState(mode, trails, comps)


def first_arrival(scale):
    """The first time [s] with mass on the scale (``Simulation.scale``), or None."""
    t, out = np.asarray(scale["time_s"]), np.asarray(scale["outflow_kg"])
    hit = np.nonzero(out > 0)[0]
    return float(t[hit[0]]) if len(hit) else None


def bypass_ratio(scale):
    """Mass on the scale over mass injected, per row of the scale (0 before anything entered)."""
    out, inj = np.asarray(scale["outflow_kg"]), np.asarray(scale["injected_kg"])
    return np.divide(out, inj, out=np.zeros_like(out), where=inj > 0)


def fracture_mass(positions, masses, *, floor_z, roof_z, face_x=0.0):
    """Fluid mass [kg] inside the horizontal fracture: behind the face (x > face_x) between its
    floor and roof heights (fracsph.scenes.SceneInfo)."""
    p = np.asarray(positions, float).reshape(-1, 3)
    inside = (p[:, 0] > face_x) & (p[:, 2] > floor_z) & (p[:, 2] < roof_z)
    return float(np.sum(np.asarray(masses, float)[inside]))
