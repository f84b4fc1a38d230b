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

Across frames, `FlowTracker` follows the bodies by their particle ids (merges, splits, detachment
from the inlet, arrival at and crossing of the fracture) and gives each droplet's volume [m^3]
and downward speed [m/s], and the run's summary (time in each mode, the events).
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


def _frame(pts, *, dx, inlet_height, rivulet_length, vertical_axis, lateral_axis, link, attach, period=None):
    """One frame's components: (labels (N,), count, per-component arrays in label order, FlowState).
    Sorting by label and reducing each run: O(N log N), however many components."""
    if not (rivulet_length > 0):
        raise CaseError(f"rivulet_length = {rivulet_length!r}: must be > 0 (m)", key="rivulet_length",
                        value=repr(rivulet_length), allowed="(0, inf) m")
    link = 1.5 * dx if link is None else link
    attach = 3.0 * dx if attach is None else attach
    labels, count = components(pts, link, period)
    stats = {"particles": np.bincount(labels, minlength=count)}
    width = float(period[lateral_axis]) if period is not None and period[lateral_axis] else 0.0
    if count:
        order = np.argsort(labels, kind="stable")
        starts = np.searchsorted(labels[order], np.arange(count))
        v, lat = pts[order, vertical_axis], pts[order, lateral_axis]
        if width:
            # A body across the periodic face: its lateral coordinates unwrapped about its circular
            # mean, so that its extent is its own width, not the strip's.
            phase = 2.0 * np.pi * lat / width
            centre = np.arctan2(np.bincount(labels[order], np.sin(phase), count),
                                np.bincount(labels[order], np.cos(phase), count)) * width / (2.0 * np.pi)
            c = centre[labels[order]]
            lat = c + np.mod(lat - c + 0.5 * width, width) - 0.5 * width
        stats.update(top=np.maximum.reduceat(v, starts), bottom=np.minimum.reduceat(v, starts),
                     lat_lo=np.minimum.reduceat(lat, starts), lat_hi=np.maximum.reduceat(lat, starts))
    else:
        stats.update({k: np.zeros(0) for k in ("top", "bottom", "lat_lo", "lat_hi")})
    stats["rivulet"] = (stats["top"] >= inlet_height - attach) & (inlet_height - stats["bottom"] >= rivulet_length)
    comps = [Component(int(stats["particles"][k]), float(stats["top"][k]), float(stats["bottom"][k]),
                       (float(stats["lat_lo"][k]), float(stats["lat_hi"][k])), bool(stats["rivulet"][k]))
             for k in range(count)]
    comps.sort(key=lambda c: -c.top)
    trails = 0
    end = -np.inf
    spans = sorted((c.lateral[0] - dx, c.lateral[1] + dx) for c in comps)
    for lo, hi in spans:
        if lo > end:
            trails += 1
        end = max(end, hi)
    if width and trails > 1 and end - width >= spans[0][0]:
        trails -= 1   # the last path runs on across the periodic face into the first
    if not comps:
        mode = "none"
    elif not any(c.rivulet for c in comps):
        mode = "droplet"
    elif all(c.rivulet or c.top >= inlet_height - attach for c in comps):
        mode = "rivulet"
    else:
        mode = "mixed"
    return labels, count, stats, FlowState(mode, trails, comps)


def classify(positions, *, dx, inlet_height, rivulet_length, vertical_axis=2, lateral_axis=1, link=None,
             attach=None, period=None) -> FlowState:
    """The flow state of one frame of fluid `positions` (N x 3) [m] on a face; `inlet_height`
    [m] along `vertical_axis` (gravity points to -vertical), `rivulet_length` [m] the run a
    thread must make from the inlet to count as a rivulet. `period`: the domain's period per axis
    [m] (0: not periodic), so that a body across a periodic face is one body."""
    pts = np.asarray(positions, float).reshape(-1, 3)
    return _frame(pts, dx=dx, inlet_height=inlet_height, rivulet_length=rivulet_length, vertical_axis=vertical_axis,
                  lateral_axis=lateral_axis, link=link, attach=attach, period=period)[3]


def first_arrival(scale):
    """The first time [s] with mass on the scale (``Simulation.scale``), or None."""
    t, out = np.asarray(scale["time_s"]), np.asarray(scale["outflow_kg"])
    hit = np.nonzero(out > 0)[0]
    return float(t[hit[0]]) if len(hit) else None


def bypass_ratio(scale):
    """Mass on the scale over mass injected, per row of the scale (0 before anything entered)."""
    out, inj = np.asarray(scale["outflow_kg"]), np.asarray(scale["injected_kg"])
    return np.divide(out, inj, out=np.zeros_like(out), where=inj > 0)


def late_bypass_ratio(scale, share=0.4):
    """The bypass ratio of the run's last `share` of time: the scale's gain over the mass injected
    in that window (a least-squares slope of each). The laboratory's ratio is over 90 s, mostly
    steady flow; a short run's whole-run ratio still carries the filling of the fracture, this
    one less so. None when the window holds fewer than 3 rows or nothing was injected in it."""
    t = np.asarray(scale["time_s"], float)
    if len(t) < 3:
        return None
    late = t >= t[-1] - share * (t[-1] - t[0])
    if late.sum() < 3:
        return None
    gain = np.polyfit(t[late], np.asarray(scale["outflow_kg"], float)[late], 1)[0]
    fed = np.polyfit(t[late], np.asarray(scale["injected_kg"], float)[late], 1)[0]
    return float(gain / fed) if fed > 0 else None


def fill_time(history, capacity_kg, share=0.9):
    """The first time [s] the fracture holds `share` of `capacity_kg` ([[t, kg], ...] per frame);
    None if it never does or has no capacity (an outflow face at its back)."""
    if not capacity_kg:
        return None
    return next((float(t) for t, m in history if m >= share * capacity_kg), None)


def steady_state_time(scale, share=0.9, window_s=1.0):
    """The time t [s] from which on every window [t', t' + window_s] (t' >= t) sees the scale gain
    at least `share` of the mass injected over it: inflow = outflow for good, the paper's steady
    state (a lone burst of drops does not make it). Resolved to (1 - share) window_s: a step from
    nothing to all of the inflow at t0 reads t0 - (1 - share) window_s. None if the run ends
    before a full window holds, or some later window fails."""
    t = np.asarray(scale["time_s"], float)
    out, fed = np.asarray(scale["outflow_kg"], float), np.asarray(scale["injected_kg"], float)
    ends = np.searchsorted(t, t + window_s - 1e-9)
    full = ends < len(t)
    if not full.any():
        return None
    i = np.nonzero(full)[0]
    j = ends[i]
    holds = (fed[j] > fed[i]) & (out[j] - out[i] >= share * (fed[j] - fed[i]))
    if not holds[-1]:
        return None
    # The first window of the last unbroken run of windows that hold, to the run's last full window.
    failed = np.nonzero(~holds)[0]
    first = 0 if len(failed) == 0 else failed[-1] + 1
    return float(t[i[first]])


def fracture_mass(positions, masses, *, floor_z, roof_z, face_x=0.0):
    """Fluid mass [kg] inside the horizontal fracture: behind the face (x > face_x) between its
    floor and roof heights (fracsph.scenes.SceneInfo)."""
    p = np.asarray(positions, float).reshape(-1, 3)
    inside = (p[:, 0] > face_x) & (p[:, 2] > floor_z) & (p[:, 2] < roof_z)
    return float(np.sum(np.asarray(masses, float)[inside]))


class _Track:
    """One body followed across frames (FlowTracker's bookkeeping)."""

    def __init__(self, number, split_from=None, attached=False):
        self.number = number
        self.split_from = split_from
        self.merged_from = []
        self.merged_into = None
        self.attached_ever = attached   # touched the inlet, or split from a body that did
        self.times, self.volumes, self.away, self.sliding = [], [], [], []
        self.rivulet = False
        self.at_inlet_last = False
        self.speeds = []                # (dt, downward displacement) over its sliding intervals
        self.particle_speeds = []       # mass-weighted mean downward particle velocity, frames sliding
        self.detached_s = self.reached_s = self.entered_s = self.crossed_s = self.pulled_back_s = None
        self.crossed_ids = self.returned_s = None    # its particles 2 dx below the floor; back above it


class FlowTracker:
    """The bodies of fluid followed across a run's frames (the paper's Fig. 8 event): each frame's
    components (`classify`'s) are matched to the previous frame's by their particle ids, a body
    continuing the one that shares most of its ids when that one also sends most of its ids to
    it; otherwise it is a new track, split from the body it took most ids from. A body two or
    more bodies went into is a merge, one body going into two or more a split. Components of
    fewer than `min_particles` are spray, not followed. Per frame O(N log N): the components'
    k-d tree, and sorted ids.

        tracker = FlowTracker(dx=5e-4, rho0=930.0, inlet_height=z_in, rivulet_length=0.025,
                              fracture=(floor_z, roof_z))
        for path in frames:
            state = tracker.add_frame(analysis.read_frame(path))   # classify's FlowState
        tracker.tracks(), tracker.summary()

    Heights along `vertical_axis` (gravity to -vertical) [m]; the face x = `face_x`, water in
    front of it (x < face_x), the fracture behind it between its floor and roof heights. A body
    is at the inlet while its top is within `attach` (3 dx) of `inlet_height`, away from it
    (a moving droplet) when it is not a rivulet and not at the inlet; it detached when it went
    away having been at the inlet (or split from a body that was)."""

    def __init__(self, *, dx, rho0, inlet_height, rivulet_length, fracture=None, face_x=0.0, vertical_axis=2,
                 lateral_axis=1, link=None, attach=None, min_particles=3, period=None, min_droplet_ml=0.002):
        if not (rho0 > 0):
            raise CaseError(f"rho0 = {rho0!r}: must be > 0 (kg/m^3)", key="rho0", value=repr(rho0),
                            allowed="(0, inf) kg/m^3")
        if not (dx > 0):
            raise CaseError(f"dx = {dx!r}: must be > 0 (m)", key="dx", value=repr(dx), allowed="(0, inf) m")
        if fracture is not None and not (fracture[0] < fracture[1]):
            raise CaseError(f"fracture = {fracture!r}: (floor, roof) heights with floor < roof (m)", key="fracture",
                            value=repr(fracture), allowed="floor < roof")
        self.dx, self.rho0 = float(dx), float(rho0)
        self.inlet_height, self.rivulet_length = float(inlet_height), float(rivulet_length)
        self.fracture = None if fracture is None else (float(fracture[0]), float(fracture[1]))
        self.face_x, self.vertical_axis, self.lateral_axis = float(face_x), int(vertical_axis), int(lateral_axis)
        self.link = 1.5 * dx if link is None else float(link)
        self.attach = 3.0 * dx if attach is None else float(attach)
        self.min_particles = max(1, int(min_particles))
        self.period = period
        # The summary's droplet statistics leave out smaller bodies: residues pinned on the face
        # and spray (0.002 mL is 16 particles at dx = 0.5 mm; on the main job they were half the
        # bodies and pulled the median volume to 0.0005 mL).
        self.min_droplet_m3 = float(min_droplet_ml) * 1e-6
        self._tracks = []
        self._prev = None               # the last frame: sorted ids, their labels, positions, track per label
        self._history = []              # (t, mode, trails) per frame
        self._events = []
        # The paper's Fig. 8 event at the particles: the ids seen below the fracture's floor (on
        # the lower block's face), and those of them seen back above it later (pulled back up).
        self._below_ids = np.zeros(0, np.int64)
        self._returned_ids = np.zeros(0, np.int64)
        self._returned = []             # per frame with new returns: t, particles, mass, the body they are in
        self._fracture_mass = []        # per frame (with a fracture): t, the fluid mass in the fracture [kg]

    def add_frame(self, frame):
        """One frame as `analysis.read_frame` returns it (its "position", "id", "mass" and
        "velocity" datasets, its time attribute); fluid only where it has a "kind" dataset."""
        keep = None if "kind" not in frame else np.asarray(frame["kind"]) == 0
        pick = (lambda a: a) if keep is None else (lambda a: np.asarray(a)[keep])
        return self.add(float(frame["attrs"]["time"]), pick(frame["position"]), pick(frame["id"]),
                        masses=pick(frame["mass"]) if "mass" in frame else None,
                        velocities=pick(frame["velocity"]) if "velocity" in frame else None)

    def add(self, time, positions, ids, masses=None, velocities=None) -> FlowState:
        """The next frame at `time` [s] (after the last one): positions (N, 3) [m], particle ids
        (N,), masses (N,) [kg] (None: rho0 dx^3 each), velocities (N, 3) [m/s] or None. Returns
        the frame's FlowState (what `classify` gives)."""
        t = float(time)
        if self._history and not t > self._history[-1][0]:
            raise CaseError(f"frame time {t!r} s is not after the last one ({self._history[-1][0]!r} s)", key="time",
                            value=repr(t), allowed="increasing times")
        pts = np.asarray(positions, float).reshape(-1, 3)
        ids = np.asarray(ids).astype(np.int64).reshape(-1)
        n = len(pts)
        if len(ids) != n:
            raise CaseError(f"{len(ids)} ids for {n} positions", key="ids", value=str(len(ids)), allowed=str(n))
        mass = np.full(n, self.rho0 * self.dx ** 3) if masses is None else np.asarray(masses, float).reshape(-1)
        labels, count, st, state = _frame(pts, dx=self.dx, inlet_height=self.inlet_height,
                                          rivulet_length=self.rivulet_length, vertical_axis=self.vertical_axis,
                                          lateral_axis=self.lateral_axis, link=self.link, attach=self.attach,
                                          period=self.period)
        self._history.append((t, state.mode, state.trails))
        up = self.vertical_axis
        comp_mass = np.bincount(labels, weights=mass, minlength=count)
        down_v = None
        if velocities is not None and n:
            vel = np.asarray(velocities, float).reshape(-1, 3)
            down_v = np.bincount(labels, weights=-mass * vel[:, up], minlength=count) / comp_mass
        inside = np.zeros(count, bool)
        if self.fracture is not None and n:
            fin = (pts[:, 0] > self.face_x) & (pts[:, up] > self.fracture[0]) & (pts[:, up] < self.fracture[1])
            inside = np.bincount(labels, weights=fin.astype(float), minlength=count) > 0
            self._fracture_mass.append([t, float(mass[fin].sum())])      # fracture_mass's sum, from the same mask
        elif self.fracture is not None:
            self._fracture_mass.append([t, 0.0])
        followed = st["particles"] >= self.min_particles
        lab = np.where(followed[labels], labels, -1) if n else labels
        track_of = np.full(count, -1)
        pred, succ, cont = np.full(count, -1), None, np.full(count, -1)
        dz_shared = np.zeros(count)
        if self._prev is not None:
            p_ids, p_lab, p_pos, p_track = self._prev
            succ = np.full(len(p_track), -1)
            if n and len(p_ids):
                at = np.minimum(np.searchsorted(p_ids, ids), len(p_ids) - 1)
                hit = (p_ids[at] == ids) & (lab >= 0)
                hit[hit] &= p_lab[at[hit]] >= 0
                old, new = p_lab[at[hit]], lab[hit]
                code, inverse, shared = np.unique(old * count + new, return_inverse=True, return_counts=True)
                po, pn = code // count, code % count
                # Each pair's shared particles: their mass-weighted displacement along the vertical.
                dz = pts[hit, up] - p_pos[at[hit], up]
                pair_dz = (np.bincount(inverse, weights=mass[hit] * dz, minlength=len(code))
                           / np.bincount(inverse, weights=mass[hit], minlength=len(code)))
                ok = shared >= self.min_particles
                po, pn, shared, pair_dz = po[ok], pn[ok], shared[ok], pair_dz[ok]
                # The pair sharing most ids (ties: the lower label), for each new and each old body.
                best_new = np.lexsort((po, -shared, pn))
                first = np.r_[True, pn[best_new][1:] != pn[best_new][:-1]] if len(pn) else np.zeros(0, bool)
                pred[pn[best_new][first]] = po[best_new][first]
                pair_of_new = np.full(count, -1)
                pair_of_new[pn[best_new][first]] = best_new[first]
                best_old = np.lexsort((pn, -shared, po))
                first = np.r_[True, po[best_old][1:] != po[best_old][:-1]] if len(po) else np.zeros(0, bool)
                succ[po[best_old][first]] = pn[best_old][first]
                for j in np.nonzero(pred >= 0)[0]:
                    if succ[pred[j]] == j:
                        cont[j] = pred[j]
                        dz_shared[j] = pair_dz[pair_of_new[j]]
            t_prev = self._history[-2][0]
        for j in np.nonzero(followed)[0]:
            if cont[j] >= 0:
                track_of[j] = p_track[cont[j]]
            else:
                parent = None if pred[j] < 0 else self._tracks[p_track[pred[j]]]
                tr = _Track(len(self._tracks), split_from=None if parent is None else parent.number,
                            attached=parent is not None and parent.at_inlet_last)
                self._tracks.append(tr)
                track_of[j] = tr.number
        if self._prev is not None:
            continued = set(cont[cont >= 0].tolist())
            into, kids = {}, {}           # new body: the old bodies that sent it most of their ids; old: its pieces
            for i, tn in enumerate(p_track):
                if tn < 0:
                    continue
                if succ[i] >= 0:
                    into.setdefault(int(succ[i]), set()).add(i)
                if i not in continued and succ[i] >= 0:    # ended: into a body another continues, or gone
                    self._tracks[tn].merged_into = int(track_of[succ[i]])
            for j in np.nonzero(followed)[0]:
                sources = into.get(int(j), set()) | ({int(pred[j])} if pred[j] >= 0 else set())
                others = sorted({int(p_track[i]) for i in sources} - {int(track_of[j])})
                if len(sources) >= 2 and others:
                    self._tracks[track_of[j]].merged_from.extend(others)
                    self._events.append({"t_s": t, "event": "merge", "track": int(track_of[j]), "from": others})
                if pred[j] >= 0 and cont[j] != pred[j]:
                    kids.setdefault(int(pred[j]), []).append(int(track_of[j]))
            for i in sorted(kids):
                self._events.append({"t_s": t, "event": "split", "track": int(p_track[i]), "into": sorted(kids[i])})
        def members(j):
            """Component j's particle ids and heights."""
            mine = labels == j
            return ids[mine], pts[mine, up]

        for j in np.nonzero(followed)[0]:
            tr = self._tracks[track_of[j]]
            self._observe(tr, t, j, st, comp_mass, down_v, inside, members)
            if cont[j] >= 0 and (tr.away[-1] or tr.away[-2]) and tr.sliding[-1] and tr.sliding[-2]:
                tr.speeds.append((t - t_prev, -float(dz_shared[j])))
        if self.fracture is not None and n:
            self._watch_return(t, pts[:, up], ids, mass, lab, track_of)
        order = np.argsort(ids, kind="stable")
        self._prev = (ids[order], lab[order], pts[order], track_of)
        return state

    def _watch_return(self, t, height, ids, mass, lab, track_of):
        """Fluid that crossed the fracture's floor plane and came back (Kordilla et al. 2016 Fig. 8:
        a merged drop starts to bypass the fracture and capillarity pulls it back). A particle is
        below once it is 2 dx under the floor, back once it is 1 dx over it: the hysteresis keeps
        a particle sitting at the lower block's edge from counting."""
        floor = self.fracture[0]
        below = ids[height < floor - 2.0 * self.dx]
        back = (height > floor + self.dx) & np.isin(ids, self._below_ids) & ~np.isin(ids, self._returned_ids)
        if back.any():
            bodies = lab[back][lab[back] >= 0]
            body = int(track_of[np.bincount(bodies).argmax()]) if len(bodies) else None
            self._returned.append({"t_s": t, "particles": int(back.sum()), "mass_kg": float(mass[back].sum()),
                                   "track": body})
            self._returned_ids = np.union1d(self._returned_ids, ids[back])
        self._below_ids = np.union1d(self._below_ids, below)

    def _observe(self, tr, t, j, st, comp_mass, down_v, inside, members):
        top, bottom, rivulet = float(st["top"][j]), float(st["bottom"][j]), bool(st["rivulet"][j])
        at_inlet = top >= self.inlet_height - self.attach
        away = not rivulet and not at_inlet
        off = self.fracture is None or bottom >= self.fracture[1] or top <= self.fracture[0]
        tr.times.append(t)
        tr.volumes.append(float(comp_mass[j]) / self.rho0)
        tr.away.append(away)
        tr.sliding.append(off)      # on a face, not at the fracture: an interval's speed counts
        tr.rivulet = tr.rivulet or rivulet
        tr.at_inlet_last = at_inlet
        if down_v is not None and away and off:
            tr.particle_speeds.append(float(down_v[j]))
        if at_inlet:
            tr.attached_ever = True
        elif tr.attached_ever and tr.detached_s is None:
            tr.detached_s = t
            self._events.append({"t_s": t, "event": "detach", "track": tr.number})
        if self.fracture is None:
            return
        floor, roof = self.fracture
        if bottom < roof and tr.reached_s is None:
            tr.reached_s = t
            self._events.append({"t_s": t, "event": "reach_fracture", "track": tr.number})
        if inside[j] and tr.entered_s is None:
            tr.entered_s = t
            self._events.append({"t_s": t, "event": "enter_fracture", "track": tr.number})
        if bottom < floor and tr.crossed_s is None:
            tr.crossed_s = t
            self._events.append({"t_s": t, "event": "cross_fracture", "track": tr.number})
        if tr.reached_s is not None and tr.pulled_back_s is None and bottom >= roof + self.dx:
            tr.pulled_back_s = t
            self._events.append({"t_s": t, "event": "pulled_back", "track": tr.number})
        if bottom < floor - 2.0 * self.dx and tr.crossed_ids is None:
            body_ids, z = members(j)
            tr.crossed_ids = np.sort(body_ids[z < floor - 2.0 * self.dx])
        # Back wholly above the floor, and most of the particles it had 2 dx under the floor are
        # back in it above floor + dx: the body started to bypass and was pulled back (Fig. 8).
        # A body whose lower part snapped off and fell on keeps its upper part, not those.
        if tr.crossed_ids is not None and tr.returned_s is None and bottom > floor + self.dx:
            body_ids, z = members(j)
            back = np.isin(tr.crossed_ids, body_ids[z > floor + self.dx]).sum()
            if back >= 0.5 * len(tr.crossed_ids):
                tr.returned_s = t
                self._events.append({"t_s": t, "event": "returned_across_fracture", "track": tr.number})

    def _held(self, tr):
        """Reached the fracture and neither it nor what it merged into was seen below its floor."""
        if tr.reached_s is None:
            return False
        seen = set()
        while tr is not None and tr.number not in seen:
            if tr.crossed_s is not None:
                return False
            seen.add(tr.number)
            tr = None if tr.merged_into is None else self._tracks[tr.merged_into]
        return True

    @staticmethod
    def _speed(tr):
        """Downward centroid speed [m/s] over its sliding intervals, and the fastest interval's."""
        dt = sum(r[0] for r in tr.speeds)
        if not tr.speeds or not dt > 0:
            return None, None
        return sum(r[1] for r in tr.speeds) / dt, max(r[1] / r[0] for r in tr.speeds)

    def tracks(self):
        """Per track (in the order they appeared), a dict: "track" (its number), "seen_s" [first,
        last] [s], "frames", "volume_m3" (when first seen away from the inlet, else when last
        seen) and "volume_ml", "max_volume_m3", "speed_m_s" (downward speed of its centroid,
        from the displacement of the particles it kept between frames, over its sliding
        intervals: away from the inlet at one end at least, and clear of the fracture's heights
        at both; None without one), "max_speed_m_s" (its fastest such interval's),
        "particle_speed_m_s" (mean downward particle velocity over the frames it was away and
        clear of the fracture, None without one or without velocities), "rivulet" (a rivulet in some
        frame), "away" (seen away from the inlet), "detached_s", "split_from", "merged_from",
        "merged_into", "end" ("merged", "gone": not seen again, e.g. left through an outflow
        face, or "last frame"), and with a fracture "reached_fracture_s" (its bottom below the
        roof), "entered_fracture_s" (fluid of it behind the face between floor and roof),
        "crossed_fracture_s" (its bottom below the floor), "pulled_back_s" (back wholly above
        roof + dx after reaching it), "returned_across_fracture_s" (its bottom 2 dx below the
        floor, then wholly above floor + dx with most of the particles it had down there: the
        paper's Fig. 8 event) and
        "held" (reached, and neither it nor what it merged into crossed)."""
        last_t = self._history[-1][0] if self._history else None
        out = []
        for tr in self._tracks:
            first_away = tr.away.index(True) if True in tr.away else len(tr.volumes) - 1
            speed, top_speed = self._speed(tr)
            row = {"track": tr.number, "seen_s": [tr.times[0], tr.times[-1]], "frames": len(tr.times),
                   "volume_m3": tr.volumes[first_away], "volume_ml": tr.volumes[first_away] * 1e6,
                   "max_volume_m3": max(tr.volumes), "speed_m_s": speed, "max_speed_m_s": top_speed,
                   "particle_speed_m_s": float(np.mean(tr.particle_speeds)) if tr.particle_speeds else None,
                   "rivulet": tr.rivulet, "away": any(tr.away), "detached_s": tr.detached_s,
                   "split_from": tr.split_from, "merged_from": list(tr.merged_from), "merged_into": tr.merged_into,
                   "end": "merged" if tr.merged_into is not None else ("last frame" if tr.times[-1] == last_t
                                                                       else "gone")}
            if self.fracture is not None:
                row.update(reached_fracture_s=tr.reached_s, entered_fracture_s=tr.entered_s,
                           crossed_fracture_s=tr.crossed_s, pulled_back_s=tr.pulled_back_s,
                           returned_across_fracture_s=tr.returned_s, held=self._held(tr))
            out.append(row)
        return out

    def returned_fluid(self):
        """The fluid that crossed the fracture's floor plane and came back above it (the paper's
        Fig. 8 event, particle by particle): "particles", "mass_kg", "first_s" (None if none),
        "returns" ([{"t_s", "particles", "mass_kg", "track"}, ...]: the frames where some came
        back, and the body most of them were in)."""
        r = self._returned
        return {"particles": int(sum(e["particles"] for e in r)), "mass_kg": float(sum(e["mass_kg"] for e in r)),
                "first_s": r[0]["t_s"] if r else None, "returns": list(r)}

    def fracture_mass_history(self):
        """[[time [s], fluid mass inside the fracture [kg]], ...] per frame (fracture_mass of each
        frame; empty without a fracture)."""
        return [list(r) for r in self._fracture_mass]

    def history(self):
        """[[time [s], mode, trails], ...]: the frames added so far, in order."""
        return [[t, mode, trails] for t, mode, trails in self._history]

    def kept(self, tracks=None):
        """The numbers of the tracks a report keeps: rivulets and bodies of at least `min_droplet_ml`
        (residues and spray left out). `tracks`: tracks() when already made."""
        return {t["track"] for t in (self.tracks() if tracks is None else tracks)
                if t["rivulet"] or t["max_volume_m3"] >= self.min_droplet_m3}

    def summary(self):
        """The run: "frames", "time_s" [first, last], "mode_time_s" (time in each mode, a frame's
        mode holding from midway after the previous frame to midway before the next),
        "final_mode", "max_trails", "final_trails", "tracks", "detached_droplets" (bodies that
        left the inlet), "away_droplets" (droplet bodies seen away from it of at least
        `min_droplet_ml`, what the volumes and speeds are over), "residues" (the smaller ones),
        "droplet_volume_m3" / "droplet_volume_ml" / "droplet_speed_m_s" /
        "droplet_particle_speed_m_s" ({"median", "max"} over the away droplets that have one, or
        None), and with a fracture "first_reach_fracture_s", "first_enter_fracture_s",
        "first_cross_fracture_s" (of any body followed), "held_droplets", "crossing_droplets";
        "events" ({"t_s", "event", "track", ...} in time order: detach, merge ("from"), split
        ("into"), reach_fracture, enter_fracture, cross_fracture, pulled_back,
        returned_across_fracture), "returned_fluid" (returned_fluid()). All as the frames
        saw it: a body that crosses and leaves between two frames is not seen crossing (the
        scale's first arrival is the sure one)."""
        h = self._history
        times = np.array([r[0] for r in h])
        mode_time = {m: 0.0 for m in ("droplet", "mixed", "rivulet", "none")}
        if len(h) > 1:
            mid = 0.5 * (times[1:] + times[:-1])
            span = np.diff(np.r_[times[0], mid, times[-1]])
            for (_, mode, _), dt in zip(h, span):
                mode_time[mode] += float(dt)
        rows = self.tracks()
        away = [r for r in rows if r["away"] and not r["rivulet"]]
        drops = [r for r in away if r["max_volume_m3"] >= self.min_droplet_m3]

        def stat(values):
            values = [v for v in values if v is not None]
            return {"median": float(np.median(values)), "max": float(np.max(values))} if values else None

        vol = stat(r["volume_m3"] for r in drops)
        out = {"frames": len(h), "time_s": [float(times[0]), float(times[-1])] if len(h) else None,
               "mode_time_s": mode_time, "final_mode": h[-1][1] if h else None,
               "max_trails": max((r[2] for r in h), default=0), "final_trails": h[-1][2] if h else 0,
               "tracks": len(rows), "detached_droplets": sum(r["detached_s"] is not None for r in rows),
               "away_droplets": len(drops), "residues": len(away) - len(drops), "droplet_volume_m3": vol,
               "droplet_volume_ml": None if vol is None else {k: v * 1e6 for k, v in vol.items()},
               "droplet_speed_m_s": stat(r["speed_m_s"] for r in drops),
               "droplet_particle_speed_m_s": stat(r["particle_speed_m_s"] for r in drops)}
        if self.fracture is not None:
            first = lambda key: min((r[key] for r in rows if r[key] is not None), default=None)
            out.update(first_reach_fracture_s=first("reached_fracture_s"),
                       first_enter_fracture_s=first("entered_fracture_s"),
                       first_cross_fracture_s=first("crossed_fracture_s"),
                       held_droplets=sum(r["held"] for r in drops),
                       crossing_droplets=sum(r["crossed_fracture_s"] is not None for r in drops),
                       returned_fluid=self.returned_fluid())
        out["events"] = sorted(self._events, key=lambda e: e["t_s"])
        return out
