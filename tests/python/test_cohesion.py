"""The pair force through the public API: a free cohesive drop stays together and conserves
momentum; without the pair force the same particles are not held."""
import numpy as np
import pytest

import fracsph


def drop(pair_force="literal", s_ff=3.0e-5, steps=300):
    dx = 5e-4
    r = 4 * dx
    box = 24 * dx
    sim = fracsph.Simulation(
        physics=fracsph.Physics(dx=dx, rho0=930.0, c0=1.5, mu=1e-3, pair_force=pair_force, s_ff=s_ff),
        domain=fracsph.Domain(lower=(0, 0, 0), upper=(box, box, box), periodic=(True, True, True)),
        output=fracsph.Output(quiet=True))
    sim.add_fluid_sphere(center=(box / 2,) * 3, radius=r)
    p0 = (sim.particles()["mass"][:, None] * sim.particles()["velocity"]).sum(axis=0)
    sim.run(steps=steps)
    return sim, p0


def test_cohesive_drop_holds_together_and_conserves_momentum():
    sim, p0 = drop()
    pos = sim.fluid.position
    centre = pos.mean(axis=0)
    radius = np.sqrt(((pos - centre) ** 2).sum(axis=1)).max()
    assert radius < 8 * 5e-4                       # started at 4 dx: still a drop
    p = (sim.fluid.mass[:, None] * sim.fluid.velocity).sum(axis=0)
    assert np.all(np.abs(p - p0) < 1e-15)
    assert sim.engine.pair_force_pairs > 0
    est = sim.engine.pair_force_estimates()
    assert est["sigma_pair_n_m"] > 0 and est["cohesive_pressure_pa"] < 0


def test_without_pair_force_the_drop_does_not_cohere_the_same_way():
    with_force, _ = drop()
    without, _ = drop(pair_force="none", s_ff=0.0)
    spread = lambda s: np.std(s.fluid.position, axis=0).mean()
    assert spread(with_force) < spread(without)


def test_per_particle_virials_are_diagonals_that_add_up_to_the_engine_totals():
    """The (n, 3) per-particle shares (xx, yy, zz) of each force's virial add up to the engine's
    totals component by component: the column's normal stress and the Laplace drop's pressure are
    read from them."""
    sim, _ = drop(steps=50)
    e = sim.engine
    totals = e.virial()
    for key, shares in (("pressure", e.pressure_virial_per_particle()), ("pair", e.pair_virial_per_particle())):
        assert shares.shape == (e.n_fluid, 3)
        np.testing.assert_allclose(shares.sum(axis=0), totals[key], rtol=1e-10)
        assert np.all(np.abs(shares.sum(axis=0)) > 0)


def _block(c0, velocity=(0.0, 0.0, 0.0)):
    dx = 5e-4
    box = 24 * dx
    sim = fracsph.Simulation(
        physics=fracsph.Physics(dx=dx, rho0=930.0, c0=c0, mu=1e-3, pair_force="literal_core", s_ff=1e-5,
                                surface_tension_hint=0.07, body_force=(0.0, 0.0, -9.81)),
        domain=fracsph.Domain(lower=(0, 0, 0), upper=(box, box, box)),
        output=fracsph.Output(quiet=False))
    # 8 x 8 x 4 layers: 4 x 4 x 2 mm of fluid.
    sim.add_fluid_block(lower=(8 * dx, 8 * dx, 8 * dx), upper=(16 * dx, 16 * dx, 12 * dx), spacing=dx,
                        velocity=velocity)
    sim.run(steps=0)
    return sim


def test_the_compressibility_estimate_is_the_formula_and_a_soft_c0_is_warned_about(capfd):
    """physics.md s5: |d rho|/rho ~ max(v^2, g L, 2 sigma / (rho0 R)) / c0^2, with L the fluid's
    height along g, R half its largest extent and sigma the hint."""
    soft = _block(1.0).engine.compressibility()
    assert soft["radius_m"] == pytest.approx(2e-3) and soft["height_m"] == pytest.approx(2e-3)
    assert soft["sigma_n_m"] == 0.07
    assert soft["capillary"] == pytest.approx(2 * 0.07 / (930.0 * 2e-3))          # c0 = 1 m/s: 7.5 %
    assert soft["hydrostatic"] == pytest.approx(9.81 * 2e-3)
    assert soft["kinetic"] == 0.0 and soft["worst"] == soft["capillary"]
    err = capfd.readouterr().err
    assert "c0 = 1 m/s is soft" in err and "surface tension" in err
    stiff = _block(10.0, velocity=(0.5, 0.0, 0.0)).engine.compressibility()
    assert stiff["capillary"] == pytest.approx(soft["capillary"] / 100)
    assert stiff["kinetic"] == pytest.approx(0.25 / 100)
    assert "soft" not in capfd.readouterr().err


def test_equilibrium_density_is_bisected_once_per_physics_in_a_process():
    """equilibrium_density keeps its answer by physics, arguments and thread count: the same
    question again bisects nothing (nothing new is kept) and gives the same numbers; another
    physics, target pressure or thread count is bisected afresh; a caller changing its answer
    changes nothing kept."""
    from fracsph import analysis

    phys = fracsph.Physics(dx=5e-4, h_over_dx=2.4, rho0=930.0, c0=1.5, pair_force="literal_core", s_ff=2.0e-5)
    first = analysis.equilibrium_density(phys)
    kept = len(analysis._EQUILIBRIA)
    again = analysis.equilibrium_density(fracsph.Physics(**phys.to_dict()))
    assert again == first and len(analysis._EQUILIBRIA) == kept
    again["spacing"] = -1.0
    assert analysis.equilibrium_density(phys) == first
    squeezed = analysis.equilibrium_density(phys, pressure_pa=50.0)
    assert len(analysis._EQUILIBRIA) == kept + 1 and squeezed["spacing"] < first["spacing"]
    threads = fracsph.get_threads()
    fracsph.set_threads(1 if threads > 1 else 2)
    try:
        other = analysis.equilibrium_density(phys)
    finally:
        fracsph.set_threads(threads)
    assert len(analysis._EQUILIBRIA) == kept + 2
    assert other["spacing"] == pytest.approx(first["spacing"], abs=1e-4 * 5e-4)
