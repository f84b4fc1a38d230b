import os

import pytest

import fracsph


def channel(n_across=8, out=None, output=None, **physics):
    """A small Poiseuille channel (periodic x, z; plates at y = 0 and L); `output` replaces the
    quiet fracsph.Output (or the one writing to `out`)."""
    L = 1e-3
    dx = L / n_across
    w = 5 * dx
    kw = dict(dx=dx, rho0=1000.0, c0=0.02, mu=1e-3, body_force=(1e-4, 0.0, 0.0))
    kw.update(physics)
    sim = fracsph.Simulation(
        physics=fracsph.Physics(**kw),
        domain=fracsph.Domain(lower=(0, -4 * dx, 0), upper=(w, L + 4 * dx, w), periodic=(True, False, True)),
        output=output or (fracsph.Output(directory=str(out), every_steps=5, quiet=True) if out
                          else fracsph.Output(quiet=True)))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(w, L, w))
    sim.add_wall_plate(axis="y", at=0.0, facing=+1)
    sim.add_wall_plate(axis="y", at=L, facing=-1)
    return sim


@pytest.fixture
def make_channel():
    return channel


@pytest.fixture(autouse=True)
def _threads():
    # Same thread count for every test: bitwise comparisons need it.
    fracsph.set_threads(int(os.environ.get("OMP_NUM_THREADS", "2")))
    yield
