"""Protocols: how a scene is brought to the state a measurement reads.

settle(sim)   the wetting drops' schedule (physics.md s3, s4): RING_TIME [s] at water's viscosity
              MU_RING, then DAMP_TIME [s] in which mu rises geometrically to MU_STATICS, where it
              stays for the measurement. The contact line has hysteresis, so a drop damped from
              the start freezes where it first pins; at water's viscosity alone it rings for ~1e5
              steps (see `settle`). The contact-angle and sessile cases, the Laplace drops and
              the calibration's theta drops all settle this way.
second_half(series), in_second_half(k, n)
              what a measurement averages over a run: its second half. The first half is the
              transient the start leaves (the release from relaxation, the ringing of a settled
              drop, a film's surfaces relaxing); the films, drops and columns read the rest.
QUICK_RING_TIME, QUICK_DAMP_TIME
              the schedule of CI's quick runs: the schedule's shape, not a settled drop.
"""
from __future__ import annotations

from .errors import CaseError

MU_STATICS = 0.05
MU_RING = 1.0e-3
RING_TIME = 0.4
DAMP_TIME = 0.2
QUICK_RING_TIME, QUICK_DAMP_TIME = 0.05, 0.03


def second_half(series):
    """The samples of `series` a measurement averages: from sample len // 2 on."""
    return series[len(series) // 2:]


def in_second_half(k, n):
    """Whether sample k (from 0) of n is one of second_half's."""
    return k >= n // 2


def settle(sim, ring_time=RING_TIME, damp_time=DAMP_TIME, mu_ring=MU_RING, mu_final=MU_STATICS, stages=10,
           start_time=None, progress=None, progress_every=200):
    """Brings a wetting drop to its most stable state: `ring_time` [s] at the low viscosity
    `mu_ring` (water's), then `damp_time` [s] in which mu rises geometrically to `mu_final` in
    `stages` steps, where it stays for the measurement.

    Why not settle at mu_final from the start: the contact line of this model has hysteresis,
    and an overdamped drop freezes at the first pinned state it reaches. Measured on 0.2 mL at
    dx = 0.5 mm, mu = 0.05 Pa s throughout: a drop started as a 35 deg cap froze at 2.39 mm, one
    started at 66.4 deg at 2.76 mm (12 % and 1 % from the Young-Laplace 2.73 mm). Ringing at
    1e-3 Pa s, the two starts end within 0.6 % of each other (2.67 and 2.69 mm after 0.8 s):
    the oscillation shakes the contact line loose, as a vibrated plate does for a real drop
    (the "most stable" angle of vibrated-drop experiments), and the slow rise of mu then lets
    the ringing die without freezing it at a swing.

    The schedule counts from `start_time` [s] (default: the simulation's time now). A simulation
    resumed from a checkpoint part-way (Simulation.resume) and given the schedule's original
    start skips the stages already run and continues the one it was in, at its viscosity.
    `progress(sim, schedule_end)` is called every `progress_every` steps and at each stage's end
    (schedule_end: the time [s] the whole schedule ends at; run_drop prints the drop's ETA from
    it); the steps are the same as without it. Returns the simulation."""
    if not (ring_time >= 0 and damp_time >= 0 and mu_ring > 0 and mu_final > 0 and stages >= 1):
        raise CaseError(f"settle: ring_time = {ring_time!r} s, damp_time = {damp_time!r} s, mu_ring = {mu_ring!r}, "
                        f"mu_final = {mu_final!r} Pa s, stages = {stages!r}", key="settle", value="see message",
                        allowed="times >= 0, viscosities > 0, stages >= 1")
    t = sim.engine.time if start_time is None else float(start_time)
    stage_ends = [t + ring_time] + [t + ring_time + damp_time * k / stages for k in range(1, stages + 1)]
    stage_mus = [mu_ring] + [mu_final if k == stages else mu_ring * (mu_final / mu_ring) ** (k / stages)
                             for k in range(1, stages + 1)]
    for t_end, mu in zip(stage_ends, stage_mus):
        if sim.engine.time < t_end * (1 - 1e-14):     # stages a resumed run has done are skipped
            sim.set_viscosity(mu)
            sim.run(t_end=t_end, every=progress_every,
                    callback=None if progress is None else lambda s: progress(s, stage_ends[-1]))
    sim.set_viscosity(mu_final)      # also where damp_time = 0 ran no stage
    return sim
