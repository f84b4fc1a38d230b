"""The pairing and agitation watches on the scenes they are for: a stiff cohesive drop that pairs,
one that boils, a collapsing column without a pair force."""
import pytest

import fracsph


def _pairing_drop(neighbors, dump_directory=""):
    """A drop that pairs: c0 = 20 m/s with the h = 3.42 dx calibration at 0.5 mm
    (water-pmma-h3.42), not the default one: with its shorter kernel the same stiff drop boils
    instead (the agitation watch's test below)."""
    from fracsph import Physics
    from fracsph.measurements import free_drops

    physics = Physics(**{**fracsph.calibrated("water-pmma-h3.42", dx=5e-4), "c0": 20.0})
    return free_drops.free_drop(physics, 2.5e-3, dump_directory=dump_directory, neighbors=neighbors)[0]


def test_a_stiff_eos_drop_is_stopped_by_the_pairing_watch_with_a_dump(tmp_path):
    # 20 % of the drop paired from step 10 on (measured), so the watch stops it 200 steps later.
    from fracsph import Neighbors, SimulationError

    sim = _pairing_drop(Neighbors(collapse_action="stop"), dump_directory=str(tmp_path))
    with pytest.raises(SimulationError, match="FRACSPH-ERROR kind=collapse") as err:
        sim.run(steps=300)
    assert "dump" in str(err.value)
    assert list(tmp_path.glob("fracsph-guard-rank0-step*-id*.h5"))


def test_the_pairing_watch_only_warns_by_default(capfd):
    from fracsph import Neighbors

    sim = _pairing_drop(Neighbors())
    sim.engine.set_quiet(False)
    sim.run(steps=300)                            # no exception: the default action is a warning
    assert sim.engine.collapsed_fraction > 0.01
    err = capfd.readouterr().err
    # It says what it knows: where the paired fluid is, that the scene has a pair force, the EOS.
    assert "warning" in err and "in the bulk" in err and "has a pair force (literal_core" in err
    assert "c0 = 20 m/s" in err and "lower physics.c0 or s_ff" in err


def _column(pressure_floor):
    """A quasi-2-D water column (10 x 20 spacings, 4 deep and periodic) collapsing on a floor
    against a wall, with no pair force: the tensile instability's scene."""
    from fracsph import Domain, Physics, Simulation

    dx = 1e-3
    physics = Physics(dx=dx, rho0=1000.0, c0=3.0, mu=1e-3, h_over_dx=2.4, body_force=(0.0, 0.0, -9.81),
                      pressure_floor=pressure_floor)
    sim = Simulation(physics=physics, domain=Domain(lower=(-3 * dx, 0, -3 * dx), upper=(0.04, 4 * dx, 0.03),
                                                    periodic=(False, True, False)))
    sim.add_wall_plate(axis=2, at=0.0, facing=1, lower=(-3 * dx, 0, -3 * dx), upper=(0.04, 4 * dx, 0))
    sim.add_wall_plate(axis=0, at=0.0, facing=1, lower=(-3 * dx, 0, 0), upper=(0, 4 * dx, 0.03))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(10 * dx, 4 * dx, 20 * dx))
    sim.engine.set_quiet(False)
    return sim


def test_the_pairing_warning_of_a_scene_without_pair_force_names_the_pressure_floor(capfd):
    # Measured: the watch warned at step 280 (9 % paired), 19 % by step 400; with the EOS
    # clamped at 0 Pa, none.
    sim = _column(None)
    sim.run(steps=400)
    err = capfd.readouterr().err
    assert "has no pair force" in err and "no pressure floor" in err and "physics.pressure_floor = 0" in err
    assert "pair force (" not in err
    clamped = _column(0.0)
    clamped.run(steps=400)
    assert clamped.engine.collapsed_fraction < sim.engine.collapsed_fraction


def test_a_boiling_drop_is_stopped_by_the_agitation_watch_and_a_calm_one_is_not(tmp_path):
    """A drop at rest with a short kernel (h = 2.4 dx, the water-pmma calibration made at it:
    s_ff 4.959e-5 N) and a stiff EOS (c0 = 20 m/s) boils: its particles move against their
    neighbours at ~0.3 of the capillary speed of one spacing for good (measured), and never pair
    for long. The agitation watch stops it; the same drop at c0 = 1.5 m/s stays near 0.05."""
    from fracsph import Neighbors, Physics
    from fracsph.measurements import free_drops

    def drop(c0, action):
        physics = Physics(dx=5e-4, h_over_dx=2.4, rho0=930.0, rho_wall=1000.0, c0=c0, mu=1e-3,
                          pair_force="literal_core", s_ff=4.959e-5)
        sim = free_drops.free_drop(physics, 2.5e-3, dump_directory=str(tmp_path),
                                   neighbors=Neighbors(agitation_action=action))[0]
        sim.relax(steps=500, every=10)             # the stability table's start (unrelaxed, it splashes apart)
        return sim

    calm = drop(1.5, "stop")
    calm.run(steps=1500)                           # no exception
    assert 0 < calm.engine.agitation < 0.15
    boiling = drop(20.0, "stop")
    with pytest.raises(fracsph.SimulationError, match="kind=agitation") as err:
        boiling.run(steps=5000)
    assert err.value.report["step"] >= 1500 and "boils" in str(err.value) and "dump" in str(err.value)
    assert list(tmp_path.glob("fracsph-guard-rank0-step*-id*.h5"))


def _stirred_drop(loudness_at, steps, seed, dump_directory=""):
    """A free drop of the shipped water stirred every step with random velocities whose RMS is
    loudness_at(step) in units of what the watch reads per m/s (measured on the first check),
    watched every step with persistence 50 and the agitation action "stop" (no Mach guard); the
    Simulation after `steps` stirred steps (or the SimulationError of a stop)."""
    import numpy as np

    from fracsph import Neighbors, Physics
    from fracsph.measurements import free_drops

    physics = Physics(**fracsph.calibrated("water-pmma", dx=5e-4))
    watch = Neighbors(agitation_action="stop", agitation_persist_steps=50, watch_every_steps=1, mach_limit=0.0)
    sim = free_drops.free_drop(physics, 2.5e-3, dump_directory=dump_directory, neighbors=watch)[0]
    rng = np.random.default_rng(seed)
    n = sim.engine.n_fluid

    def stir(rms_m_s):
        sim.set_fluid_velocity(rms_m_s / np.sqrt(3.0) * rng.normal(size=(n, 3)))
        sim.run(steps=1)

    stir(0.01)
    per_m_s = sim.engine.agitation / 0.01          # u'/u_c per m/s of RMS stirring (the first check's own)
    for k in range(steps):
        stir(loudness_at(k) / per_m_s)
    return sim


def test_the_agitation_watch_lets_a_dying_ring_pass_and_stops_a_sustained_one(tmp_path):
    """Boiling is agitation that stays; a start that rings (a lattice released at a stiff c0) is
    loud but dying. A drop stirred every step with random velocities, watched every step
    (the mean's time constant is then ~20 steps), persistence 50 steps: held at 1 u_c it is
    stopped once the persistence has passed; started at 16 u_c and halved every 10 steps, it is
    above the limit for ~80 steps (measured 77), longer than the persistence, but always below
    0.7 of its largest mean of the last 50 steps once it has been loud for 50, so it runs on (a
    count without that rule stops it)."""
    with pytest.raises(fracsph.SimulationError, match="kind=agitation") as err:
        _stirred_drop(lambda step: 1.0, 200, 7, str(tmp_path))
    assert 50 <= err.value.report["step"] <= 100
    ring = _stirred_drop(lambda step: 16.0 * 0.5 ** (step / 10.0), 200, 7, str(tmp_path))
    assert ring.engine.agitation < 0.25


def test_the_agitation_watchs_peak_leaves_its_window(tmp_path):
    """The recent peak is that of the last persist steps only: a loud start (stirred 20 times as
    hard for 20 steps: the mean peaks near 4 u_c) followed by a steady boil (stirred at 1.5: the
    mean settles near 0.5 u_c, twice the limit and an eighth of the early peak) is stopped once the
    early peak has left the window (a peak kept for the whole run would let the boil run on)."""
    with pytest.raises(fracsph.SimulationError, match="kind=agitation") as err:
        _stirred_drop(lambda step: 20.0 if step < 20 else 1.5, 400, 11, str(tmp_path))
    assert err.value.report["step"] > 70          # not before the early peak has left the window
