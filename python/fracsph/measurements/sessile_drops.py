"""A sessile drop under gravity and its apex height (the paper's Fig. 2 drops).

`run_drop(volume_ml, dx)`: the drop with a stored calibration (fracsph.calibrated(CALIBRATION,
dx=)) or given physics, gravity G (9.81 m/s^2) and a 3-layer wall. It starts as the Young-Laplace
drop of its volume at the calibrated angle (fracsph.references.young_laplace_points, at the
cohesive equilibrium density; from the zero-gravity cap a large drop must flatten and its contact
line advance against hysteresis) and settles by fracsph.protocols.settle: it rings at water's
viscosity for `ring_time` (0.4 s), then the viscosity rises to 0.05 Pa s over `damp_time` (0.2 s).
The apex height (highest particle plus half a spacing, above the wall surface) is averaged over
the last `free_steps`, at 0.05 Pa s, and compared with the reference table's height
(fracsph.references.reference_height) at the calibrated angle; the angle it stands at is the
Young-Laplace angle of that height. A quarter drop (symmetry="quarter") runs x, y > 0 with two
mirror planes at a quarter of the cost. With a `work_dir` a drop checkpoints and continues from
its newest checkpoint. The sessile case's sweep and the calibration's sessile theta drop run here.
"""
from __future__ import annotations

import time

import numpy as np

from .. import analysis, geometry
from ..config import DEFAULT_H_OVER_DX, Domain, Output, Physics
from ..errors import CaseError, SimulationError
from ..materials import DEFAULT_CALIBRATION, calibrated
from ..materials import entry as calibration_entry
from ..protocols import DAMP_TIME, MU_RING, RING_TIME, second_half, settle
from ..provenance import core_build
from ..references import G, reference_height, reference_table, young_laplace_angle, young_laplace_points
from ..simulation import Simulation

CALIBRATION = DEFAULT_CALIBRATION
FREE_STEPS = 1000
SYMMETRIES = ("none", "quarter")        # run_drop's symmetry: the whole drop, or a quarter and two mirror planes
CHECKPOINT_EVERY = 500                  # steps between a drop's checkpoints (run_drop's work_dir)
PROGRESS_INTERVAL_S = 300.0             # wall seconds between a checkpointed drop's progress lines


class SessileStart:
    """The start of a sessile drop (sessile_start): its lattice points at the equilibrium spacing,
    the box around it and the plate under it."""

    def __init__(self, eq, volume, points, height, base, domain):
        self.eq, self.spacing, self.volume = eq, eq["spacing"], volume
        self.points, self.height, self.base, self.domain = points, height, base, domain

    def populate(self, sim):
        """Puts the drop and its 3-layer plate (the plane z = 0, facing +z) into `sim`."""
        sim.add_fluid_points(self.points)
        sim.add_wall_plate(axis="z", at=0.0, facing=+1)


def sessile_start(physics, volume_ml, theta_deg, start_shape="young-laplace", quarter=False):
    """The drop of `volume_ml` [mL] started at `theta_deg` on a plate at z = 0, filled at the
    equilibrium spacing of `physics` (the volume at that density): the Young-Laplace drop of that
    angle under gravity, or the zero-gravity spherical cap (start_shape="cap"); `quarter`: the
    quarter x, y > 0 with mirror planes at x = 0 and y = 0. Box: three base radii wide (at least
    12 spacings and 4 h beyond the foot) and 12 h of headroom above the taller of the start and the
    hemisphere of its volume."""
    dx = float(physics.get("dx"))
    eq = analysis.equilibrium_density(physics)
    a = eq["spacing"]
    volume = volume_ml * 1e-6
    if start_shape == "young-laplace":
        pts, h0, base0 = young_laplace_points(volume, theta_deg, a, g=G, quarter=quarter)
    else:
        pts, h0, base0 = geometry.lattice_cap(volume, theta_deg, a, quarter=quarter)
    h = float(physics.get("h_over_dx") or DEFAULT_H_OVER_DX) * dx
    # A whole number of spacings: the plate's lattice, (k + 1/2) dx from the box's side, is
    # then symmetric about the axis, and the quarter drop's plate and its images are it.
    half = np.ceil((max(3.0 * base0, base0 + 12 * dx) + 4 * h) / dx) * dx
    # Headroom: a drop that retracts rises, up to the hemisphere of its volume (90 deg), and
    # a start far from the drop's angle throws spray up at first (0.02 mL at 0.1 mm, started
    # at 75 deg: one particle left through a top 6 h above the start's apex, at 0.35 m/s).
    top = max(h0, (3.0 * volume / (2.0 * np.pi)) ** (1.0 / 3.0)) + 12 * h
    side = 0.0 if quarter else -half
    planes = dict(symmetry_lower=(True, True, False)) if quarter else {}
    domain = Domain(lower=(side, side, -4 * dx), upper=(half, half, top), **planes)
    return SessileStart(eq, volume, pts, h0, base0, domain)


def run_drop(volume_ml, dx, ring_time=RING_TIME, damp_time=DAMP_TIME, free_steps=FREE_STEPS, table=None,
             name=CALIBRATION, start_theta=None, mu_ring=MU_RING, start_shape="young-laplace",
             physics_kw=None, theta_reference=None, work_dir=None, checkpoint_every=None, symmetry="none",
             progress_interval_s=PROGRESS_INTERVAL_S):
    """One drop of `volume_ml` at `dx` with the stored calibration `name`; returns its row.
    `physics_kw` (Physics keywords, with s_ff and s_sf) and `theta_reference` [deg] replace the
    stored calibration and its angle (the calibration's own sessile measurement uses them).
    It starts as the Young-Laplace drop of its volume at `start_theta` [deg] (default: the
    calibrated angle; start_shape="cap": the zero-gravity spherical cap) and settles by
    fracsph.protocols.settle(ring_time, damp_time [s], mu_ring [Pa s]).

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
    that slides off sideways) cannot appear. fluid_particles in the row counts the quarter.

    `progress_interval_s`: wall seconds between a drop's own progress lines (a drop with a
    work_dir tells the steps left in the whole drop and their ETA); None: it tells none, and
    settle runs without its progress calls (the steps are the same either way)."""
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
    row = {"theta_calibrated_deg": theta, "height_reference_m": h_ref, "calibration": name, "core_build": core_build(),
           **drop_identity(volume_ml, dx, kw, start, start_shape, ring_time, damp_time, free_steps, symmetry)}
    t0 = time.perf_counter()
    try:
        start_state = sessile_start(physics, volume_ml, start, start_shape, quarter)
        a, volume, h0 = start_state.spacing, start_state.volume, start_state.height
        if work_dir is None:
            output = Output(quiet=True)
        else:
            output = Output(directory=str(work_dir), checkpoint_every_steps=int(checkpoint_every or CHECKPOINT_EVERY),
                            progress_interval_s=PROGRESS_INTERVAL_S)
        sim = Simulation(physics=physics, domain=start_state.domain, output=output)
        resumed = sim.resume() if work_dir is not None else None
        row["resumed_at_step"] = sim.step       # wall_s counts from there
        if resumed is None:
            start_state.populate(sim)
        else:
            sim.rank == 0 and print(f"fracsph validate sessile: {drop_label(volume_ml, dx)}: "
                                    f"{'; '.join(resumed)}: step {sim.step}, t = {sim.time:.4f} s", flush=True)
        # A drop with a work_dir is a long one: it tells its own ETA (the quiet ones do not).
        telling = work_dir is not None and progress_interval_s is not None
        clock = _DropClock(drop_label(volume_ml, dx), sim, progress_interval_s)
        chunk = max(1, free_steps // 10)      # the measurement: 10 chunks
        tell = (lambda s, t_end: clock.tell(t_end, 10 * chunk)) if telling else None
        settle(sim, ring_time, damp_time, mu_ring=mu_ring, start_time=0.0, progress=tell)
        heights = []
        for k in range(10):
            sim.run(steps=chunk)
            if telling:
                clock.tell(sim.time, (9 - k) * chunk)
            # The whole drop on every rank (under MPI each rank owns a share of it).
            pos = sim.everywhere("position")["position"]
            heights.append(float(pos[:, 2].max()) + 0.5 * a)
        hm = float(np.mean(second_half(heights)))
        if quarter:      # with the images in the planes x = 0 and y = 0: a particle's neighbours across them
            pos = np.concatenate([pos * m for m in ((1, 1, 1), (-1, 1, 1), (1, -1, 1), (-1, -1, 1))])
        nn = analysis.nearest_neighbour_stats(pos)
        n_fluid = sim.engine.fluid_count
        # The settled drop's Laplace and hydrostatic pressure against this c0 (physics.md s5).
        row["density_variation_estimate"] = sim.engine.compressibility()
        row.update(status="ran", particles=n_fluid + sim.engine.n_walls, fluid_particles=n_fluid,
                   active_walls=sim.engine.active_walls, steps=sim.engine.step_count, height_m=hm,
                   height_std_m=float(np.std(second_half(heights))), start_height_m=h0,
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


#: Physics keys drop_identity records on their own (or, gravity, not at all).
_IDENTITY_KEYS = {"dx", "s_ff", "s_sf", "h_over_dx", "body_force"}


def drop_identity(volume_ml, dx, kw, start_theta, start_shape, ring_time, damp_time, free_steps, symmetry):
    """What makes a finished drop reusable, as run_drop records it in its row: the drop, the
    physics it ran with (Physics keywords `kw`), its start, its schedule and its symmetry."""
    return {"volume_ml": volume_ml, "dx": dx, "s_ff": kw["s_ff"], "s_sf": kw["s_sf"],
            "h_over_dx": kw.get("h_over_dx", DEFAULT_H_OVER_DX), "start_shape": start_shape, "start_theta_deg": start_theta,
            "ring_time_s": ring_time, "damp_time_s": damp_time, "free_steps_asked": free_steps, "symmetry": symmetry,
            # The model's other keys, as one string (a resume key is hashable): a calibration with
            # particle shifting or contact-line friction is another water at the same s_ff and s_sf.
            "model": ", ".join(f"{k}={kw[k]!r}" for k in sorted(kw) if k not in _IDENTITY_KEYS)}


def drop_label(volume_ml, dx):
    """How the progress lines and errors name a drop: "0.5 mL at dx = 0.25 mm"."""
    return f"{volume_ml:g} mL at dx = {dx * 1e3:g} mm"
