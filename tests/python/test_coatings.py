"""Walls with their own adhesion (a coating: the lab's hydrophobic grill beside the PMMA blocks).

A wall particle may carry its own solid-fluid pair-force strength s_sf in place of physics.s_sf
(`add_wall_points(..., s_sf=)`, `add_wall_plate(..., s_sf=)`); each fluid-wall pair then feels
the wall's s_sf. Checked through the public API on two films, one on a floor plate and one under
a ceiling plate, 30 spacings apart, so that each film feels its own plate alone."""
import h5py
import numpy as np
import pytest

import fracsph
from fracsph import Domain, Physics, Simulation
from fracsph.materials import calibrated

DX = 5e-4
S_SF = calibrated("water-pmma", dx=DX)["s_sf"]


def _two_films(ceiling_s_sf=None, physics_s_sf=S_SF, output=None):
    kw = dict(calibrated("water-pmma", dx=DX), s_sf=physics_s_sf)
    sim = Simulation(physics=Physics(**kw), output=output,
                     domain=Domain(lower=(0, 0, -4 * DX), upper=(8 * DX, 8 * DX, 44 * DX),
                                   periodic=(True, True, False)))
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)
    sim.add_wall_plate(axis="z", at=40 * DX, facing=-1, s_sf=ceiling_s_sf)
    sim.add_fluid_block(lower=(0, 0, 0), upper=(8 * DX, 8 * DX, 4 * DX))
    sim.add_fluid_block(lower=(0, 0, 36 * DX), upper=(8 * DX, 8 * DX, 40 * DX))
    return sim


def _start_accelerations(sim):
    """(z, a) of the fluid at the start, in id order."""
    ids = sim.engine.fluid("id")
    order = np.argsort(ids)
    return sim.engine.fluid("position")[order, 2], sim.engine.fluid("acceleration")[order]


def test_a_walls_own_s_sf_acts_on_its_pairs_alone():
    z, uniform = _start_accelerations(_two_films())
    _, same = _start_accelerations(_two_films(ceiling_s_sf=S_SF))
    _, coated = _start_accelerations(_two_films(ceiling_s_sf=0.25 * S_SF))
    _, quarter = _start_accelerations(_two_films(physics_s_sf=0.25 * S_SF))
    floor, ceiling = z < 20 * DX, z > 20 * DX
    scale = np.abs(uniform).max()
    assert scale > 0
    # A coat of the physics' own s_sf is no coat at all: the same evaluator, bit for bit.
    assert np.array_equal(same, uniform)
    # The floor film feels the floor's s_sf, the ceiling film the ceiling's own.
    assert np.abs(coated[floor] - uniform[floor]).max() <= 1e-12 * scale
    assert np.abs(coated[ceiling] - quarter[ceiling]).max() <= 1e-12 * scale
    # And the coat matters: the ceiling film is held less (z is the wall-normal axis).
    assert np.abs(coated[ceiling, 2] - uniform[ceiling, 2]).max() > 1e-2 * scale


def test_coated_walls_are_written_for_paraview_and_survive_a_restart(tmp_path):
    out = tmp_path / "run"
    sim = _two_films(ceiling_s_sf=0.25 * S_SF,
                     output=fracsph.Output(directory=str(out), every_steps=10, checkpoint_every_steps=10))
    sim.run(steps=20)
    with h5py.File(out / "walls.h5", "r") as f:
        s = f["particles/s_sf"][:].ravel()
        wz = f["particles/position"][:, 2]
    assert np.all(s[wz < 0] == S_SF) and np.all(s[wz > 40 * DX] == 0.25 * S_SF)
    ref = _two_films(ceiling_s_sf=0.25 * S_SF)
    ref.run(steps=20)
    # Composed without the coat: the checkpoint's walls bring their own s_sf back.
    first = sorted((out / "checkpoints").glob("checkpoint_*.h5"))[0]
    resumed = _two_films()
    resumed.resume(str(first))
    assert resumed.engine.step_count == 10
    resumed.run(steps=10)
    a = resumed.gathered("position", "velocity")
    b = ref.gathered("position", "velocity")
    assert np.array_equal(a["position"], b["position"]) and np.array_equal(a["velocity"], b["velocity"])


def test_a_bad_wall_s_sf_is_refused_by_name():
    for bad in (-1e-5, float("nan"), float("inf"), "strong", True):
        with pytest.raises(fracsph.CaseError, match="s_sf") as err:
            _two_films(ceiling_s_sf=bad)
        assert err.value.key == "s_sf"


def test_coated_walls_without_a_pair_force_are_refused():
    sim = _two_films(ceiling_s_sf=0.25 * S_SF)
    sim.physics = Physics(**{**sim.physics.to_dict(), "pair_force": "none"})
    with pytest.raises(fracsph.CaseError, match="pair_force") as err:
        sim.engine
    assert err.value.key == "particles.s_sf"
