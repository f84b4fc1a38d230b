"""Mirror planes (domain.symmetry_lower / symmetry_upper): a quarter of a scene symmetric in x
and y, run with mirror planes at x = 0 and y = 0, moves as the same quarter of the whole scene."""
import numpy as np
import pytest

import fracsph
from fracsph import CaseError, Domain, Output, Simulation
from fracsph.measurements import free_drops

DX = 5e-4
RADIUS = 2.5e-3


def _quarter_points(spacing):
    """A lattice half-drop (z > 0) of RADIUS in the quarter x, y > 0, half a spacing off the planes."""
    n = int(np.ceil(RADIUS / spacing)) + 1
    k = (np.arange(n) + 0.5) * spacing
    g = np.stack(np.meshgrid(k, k, k, indexing="ij"), axis=-1).reshape(-1, 3)
    return g[np.linalg.norm(g, axis=1) <= RADIUS]


def _drop_on_plate(quarter, steps):
    """A cohesive drop on a 3-layer plate under gravity (the low-res pair-force set: cohesion,
    adhesion, bounce-back); with `quarter`, only x, y > 0 with mirror planes at x = 0 and y = 0.
    Returns (positions, velocities) of the quarter's particles, by id, after `steps`."""
    physics = free_drops.low_res_physics(DX, body_force=(0.0, 0.0, -9.81))
    q = _quarter_points(DX)
    half = 16 * DX
    lower = (0.0 if quarter else -half, 0.0 if quarter else -half, -4 * DX)
    extra = dict(symmetry_lower=(True, True, False)) if quarter else {}
    sim = Simulation(physics=physics, domain=Domain(lower=lower, upper=(half, half, 12 * DX), **extra),
                     output=Output(quiet=True))
    # The quarter's own points first: ids 0 .. len(q) - 1 are the same particles in both runs.
    pts = q if quarter else np.concatenate([q * s for s in ((1, 1, 1), (-1, 1, 1), (1, -1, 1), (-1, -1, 1))])
    sim.add_fluid_points(pts)
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)
    sim.run(steps=steps)
    g = sim.gathered("position", "velocity")
    return g["position"][:len(q)], g["velocity"][:len(q)], sim


def test_a_quarter_drop_with_two_mirror_planes_moves_as_the_quarter_of_the_whole_drop():
    steps = 150
    xq, vq, quarter = _drop_on_plate(True, steps)
    xf, vf, full = _drop_on_plate(False, steps)
    # The drop has moved: it spread and sank under gravity and adhesion, so a missing or wrong
    # image (the cohesion of the other quarters, the wall beyond the plane) would show.
    start = _quarter_points(DX)
    assert np.abs(xf - start).max() > 0.02 * DX
    assert quarter.engine.n_walls * 4 == pytest.approx(full.engine.n_walls, rel=0.02)
    dev_x = np.abs(xq - xf).max() / DX
    speed = np.abs(vf).max()
    dev_v = np.abs(vq - vf).max() / speed
    assert dev_x < 1e-8, f"positions differ by {dev_x:.3e} dx"
    assert dev_v < 1e-8, f"velocities differ by {dev_v:.3e} of the peak speed {speed:.3e} m/s"
    # The c0 estimate (physics.md s5) sees the whole drop: its images count in its size.
    cq, cf = quarter.engine.compressibility(), full.engine.compressibility()
    assert cq["radius_m"] == pytest.approx(cf["radius_m"], rel=1e-9)
    assert cq["capillary"] == pytest.approx(cf["capillary"], rel=1e-9)


def _folded(position, velocity):
    """Positions and velocities seen through the plane x = 0: a particle at x < 0 as its image."""
    sign = np.where(position[:, 0] < 0, -1.0, 1.0)
    p, v = position.copy(), velocity.copy()
    p[:, 0] *= sign
    v[:, 0] *= sign
    return p, v


def _crossing(mirrored, steps):
    """A block of nearly pressureless fluid (c0 = 0.01 m/s, Mach 10) flying at 0.1 m/s (0.4 dx a
    step) into the plane x = 0, through which it passes: with `mirrored`, the plane is a mirror (the block meets
    its image; each particle that crosses is folded back at a list rebuild); without, the block
    meets an explicit mirror copy flying the other way. Returns the first block's particles."""
    physics = fracsph.Physics(dx=DX, rho0=1000.0, c0=0.01, mu=1e-6)
    k = (np.arange(3) + 0.5) * DX
    block = np.stack(np.meshgrid(k + DX, k + 4 * DX, k + 4 * DX, indexing="ij"), axis=-1).reshape(-1, 3)
    lower = (0.0 if mirrored else -10 * DX, 0.0, 0.0)
    extra = dict(symmetry_lower=(True, False, False)) if mirrored else {}
    sim = Simulation(physics=physics, domain=Domain(lower=lower, upper=(10 * DX,) * 3, **extra), output=Output(quiet=True))
    sim.add_fluid_points(block, velocity=(-0.1, 0.0, 0.0))
    if not mirrored:
        sim.add_fluid_points(block * (-1, 1, 1), velocity=(0.1, 0.0, 0.0))
    sim.run(steps=steps)
    g = sim.gathered("position", "velocity")
    return g["position"][:len(block)], g["velocity"][:len(block)], sim


def test_fluid_that_crosses_a_mirror_plane_is_folded_back_as_its_image():
    xm, vm, mirrored = _crossing(True, 20)
    xw, vw, whole = _crossing(False, 20)
    assert (xw[:, 0] < 0).sum() >= 9, "the explicit block did not pass through the plane"
    assert xm[:, 0].min() >= -0.2 * DX      # folded at the rebuilds (one may be between two)
    assert mirrored.engine.list_rebuilds > 3
    pm, um = _folded(xm, vm)
    pw, uw = _folded(xw, vw)
    assert np.abs(pm - pw).max() / DX < 1e-8
    assert np.abs(um - uw).max() / 0.1 < 1e-8


def test_mirror_planes_are_refused_where_they_cannot_be():
    physics = fracsph.Physics(dx=DX, rho0=1000.0, c0=1.0)
    for faces, key in ((dict(periodic=(True, False, False), symmetry_lower=(True, False, False)), "domain.symmetry_lower"),
                       (dict(outflow_upper=(False, False, True), symmetry_upper=(False, False, True)), "domain.symmetry_upper")):
        with pytest.raises(CaseError) as e:
            Simulation(physics=physics, domain=Domain(lower=(0, 0, 0), upper=(10 * DX,) * 3, **faces))
        assert e.value.key == key
    # Both faces of an axis mirrored: the axis must be at least the ghost reach (images of
    # images are not made).
    narrow = Simulation(physics=physics, domain=Domain(lower=(0, 0, 0), upper=(2 * DX, 10 * DX, 10 * DX),
                                                       symmetry_lower=(True, False, False),
                                                       symmetry_upper=(True, False, False)), output=Output(quiet=True))
    narrow.add_fluid_points([[DX, 5 * DX, 5 * DX]])
    with pytest.raises(CaseError, match="mirrored at both faces"):
        narrow.run(steps=1)
    # A particle on a mirror plane coincides with its own image: refused before the run starts.
    sim = Simulation(physics=physics,
                     domain=Domain(lower=(0, 0, 0), upper=(10 * DX,) * 3, symmetry_lower=(True, False, False)),
                     output=Output(quiet=True))
    sim.add_fluid_points([[0.0, 5 * DX, 5 * DX], [DX, 5 * DX, 5 * DX]])
    with pytest.raises(CaseError) as e:
        sim.run(steps=1)
    assert e.value.key == "particles.position"
    assert "mirror plane" in str(e.value)
