"""Inlets through the Python API: a tube and an area source, their bad input, the mass balance,
and the same case through fracsph-run."""
import json
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest

import fracsph

DX = 5e-4


def _plate_scene(out=None, **domain):
    """A strip of a vertical plate (x = 0, facing +x; periodic in y) open at the bottom: the Fig. 5 bench."""
    phys = dict(fracsph.calibrated("water-pmma", dx=DX))
    phys["body_force"] = (0.0, 0.0, -9.81)
    w, h = 16 * DX, 30 * DX
    dom = dict(lower=(-4 * DX, 0.0, 0.0), upper=(w, w, h), periodic=(False, True, False),
               outflow_lower=(False, False, True))
    dom.update(domain)
    output = (fracsph.Output(directory=str(out), every_steps=200, scale_every=0.02, quiet=True) if out
              else fracsph.Output(quiet=True))
    sim = fracsph.Simulation(physics=fracsph.Physics(**phys), domain=fracsph.Domain(**dom), output=output)
    sim.add_wall_plate(axis="x", at=0.0, facing=+1, lower=(0, 0, 0), upper=(0, w, h))
    return sim, w, h


def test_a_tube_inlet_delivers_its_flow_and_the_mass_balance_closes(tmp_path):
    sim, w, h = _plate_scene(tmp_path / "out")
    info = sim.add_tube_inlet(mouth=(3 * DX, w / 2, h - 8 * DX), direction=(0, 0, -1), flow_rate_ml_min=3.0)
    assert info["wall_particles"] > 0 and info["inlet"] == 0
    sim.run(t_end=0.2)
    (row,) = sim.inlets
    rho0 = float(sim.physics.get("rho0"))
    q = 3.0e-6 / 60.0
    assert row["kind"] == "tube" and row["flow_rate_ml_min"] == pytest.approx(3.0)
    assert row["due_mass_kg"] == pytest.approx(rho0 * q * sim.time, rel=1e-12)
    # The driven bore keeps the mouth free: everything due has entered, to within one particle.
    assert row["blocked_steps"] == 0
    assert 0.0 <= row["backlog_kg"] < row["particle_mass_kg"]
    # Entered = in the scene + left through the floor, particle for particle.
    in_scene = float(np.sum(sim.fluid.mass))
    assert in_scene + sim.outflow["mass_kg"] == pytest.approx(row["injected_mass_kg"], rel=1e-12)
    assert len(sim.fluid) + sim.outflow["particles"] == row["emitted"]
    # The digital scale: a row every 0.02 s, the balance closed in each, the same rows in scale.csv.
    scale = sim.scale
    assert len(scale["time_s"]) == int(sim.time / 0.02 + 1e-9) + 1
    assert np.all(np.diff(scale["outflow_kg"]) >= 0)
    assert np.all(np.abs(scale["mass_balance_error_kg"]) < 1e-6 * row["particle_mass_kg"])
    assert scale["injected_kg"][-1] <= row["injected_mass_kg"]
    csv = np.loadtxt(tmp_path / "out" / "scale.csv", delimiter=",", skiprows=2, ndmin=2)
    assert np.array_equal(csv[:, 0], scale["time_s"])
    assert abs(sim.mass_balance_error) < 1e-6 * row["particle_mass_kg"]
    # The frames record it for ParaView and scripts.
    frames = sorted((tmp_path / "out" / "frames").glob("frame_*.h5"))
    with h5py.File(frames[-1], "r") as f:
        assert f.attrs["inlet_injected_mass_kg"] == pytest.approx(row["injected_mass_kg"], rel=1e-12)
        assert "inlet_backlog_kg" in f.attrs
        assert abs(f.attrs["mass_balance_error_kg"]) < 1e-6 * row["particle_mass_kg"]


def test_an_area_source_draws_its_positions_from_its_seed():
    def run(seed):
        sim, w, h = _plate_scene()
        sim.add_area_inlet(center=(4 * DX, w / 2, h - 3 * DX), edge1=(0, 10 * DX, 0), direction=(0, 0, -1),
                           flow_rate_ml_min=6.0, seed=seed)
        sim.run(steps=300)
        return sim.gathered("position", "id"), sim.inlets[0]

    a, ra = run(1)
    b, rb = run(1)
    c, rc = run(2)
    assert ra["emitted"] > 10
    assert np.array_equal(a["id"], b["id"]) and np.array_equal(a["position"], b["position"])
    assert not np.array_equal(a["position"], c["position"])
    assert rb["emitted"] == ra["emitted"]


@pytest.mark.parametrize("kwargs, key", [
    (dict(flow_rate_ml_min=0.0), "flow_rate_ml_min"),
    (dict(flow_rate_ml_min=-2.0), "flow_rate_ml_min"),
    (dict(flow_rate_ml_min=float("nan")), "flow_rate_ml_min"),
    (dict(inner_diameter=1.5 * DX), "inlets[0].inner_diameter"),
    (dict(direction=(0, 0, 0)), "direction"),
    (dict(start=1.0, stop=0.5), "inlets[0].stop"),
    (dict(rate_noise=2.0), "inlets[0].rate_noise"),
])
def test_bad_tube_inlets_are_refused_by_name_before_anything_is_written(tmp_path, kwargs, key):
    sim, w, h = _plate_scene(tmp_path / "out")
    args = dict(mouth=(3 * DX, w / 2, h - 8 * DX), direction=(0, 0, -1), flow_rate_ml_min=2.0)
    args.update(kwargs)
    with pytest.raises(fracsph.CaseError) as err:
        sim.add_tube_inlet(**args)
    assert err.value.key == key
    assert sim.case()["inlets"] == []
    assert not (tmp_path / "out").exists()


def test_a_mouth_outside_the_domain_or_inside_a_wall_is_refused_when_the_engine_is_made(tmp_path):
    sim, w, h = _plate_scene(tmp_path / "out")
    sim.add_tube_inlet(mouth=(3 * DX, w / 2, h + 20 * DX), direction=(0, 0, -1), flow_rate_ml_min=2.0, length=2 * DX)
    with pytest.raises(fracsph.CaseError) as err:
        sim.run(steps=1)
    assert err.value.key in ("inlets[0].center", "particles.position")
    sim, w, h = _plate_scene(tmp_path / "out2")
    sim.add_area_inlet(center=(-2 * DX, w / 2, h / 2), edge1=(0, 4 * DX, 0), direction=(0, 0, -1),
                       flow_rate_ml_min=2.0)
    with pytest.raises(fracsph.CaseError, match="inside a wall") as err:
        sim.run(steps=1)
    assert err.value.key == "inlets[0].center"
    assert not (tmp_path / "out2").exists()


def test_the_case_file_with_an_inlet_runs_the_same_under_fracsph_run(tmp_path):
    sim, w, h = _plate_scene()
    sim.add_tube_inlet(mouth=(3 * DX, w / 2, h - 8 * DX), direction=(0, 0, -1), flow_rate_ml_min=3.0, seed=4,
                       position_jitter=0.1)
    path = sim.write_case(tmp_path / "tube.json", steps=400)
    doc = json.load(open(path))
    assert doc["inlets"][0]["kind"] == "tube" and doc["inlets"][0]["drive_length"] > 0
    sim.run(steps=400)
    here = sim.gathered("position", "id")
    exe = os.path.join(os.path.dirname(sys.executable), "fracsph-run")
    r = subprocess.run([exe, path, "-o", str(tmp_path / "cli"), "-q", "--threads", str(fracsph.get_threads())],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    last = sorted((tmp_path / "cli" / "frames").glob("frame_*.h5"))[-1]
    with h5py.File(last, "r") as f:
        assert f.attrs["step"] == 400
        order = np.argsort(f["particles/id"][:])
        ids, pos = f["particles/id"][:][order], f["particles/position"][:][order]
    assert len(ids) > 0
    assert np.array_equal(ids, here["id"])
    assert np.array_equal(pos, here["position"])
