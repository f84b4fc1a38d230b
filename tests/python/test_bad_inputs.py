"""Bad inputs: each raises CaseError naming the key, before anything is written."""
import numpy as np
import pytest

import fracsph
from fracsph import CaseError
from fracsph.validation import hydrostatic

OK = dict(dx=1e-4, rho0=1000.0, c0=0.1)


def domain(**kw):
    d = dict(lower=(0, 0, 0), upper=(1e-3, 1e-3, 1e-3), periodic=(True, True, True))
    d.update(kw)
    return fracsph.Domain(**d)


def sim_with_output(tmp_path, **physics):
    kw = dict(OK)
    kw.update(physics)
    return fracsph.Simulation(physics=fracsph.Physics(**kw), domain=domain(),
                              output=fracsph.Output(directory=str(tmp_path / "out"), quiet=True))


BAD_SECTIONS = [
    ("negative dx", lambda: fracsph.Physics(**{**OK, "dx": -1e-4}), "physics.dx"),
    ("zero dx", lambda: fracsph.Physics(**{**OK, "dx": 0.0}), "physics.dx"),
    ("negative density", lambda: fracsph.Physics(**{**OK, "rho0": -1000.0}), "physics.rho0"),
    ("h/dx above 5", lambda: fracsph.Physics(**OK, h_over_dx=6.0), "physics.h_over_dx"),
    ("h/dx at 1", lambda: fracsph.Physics(**OK, h_over_dx=1.0), "physics.h_over_dx"),
    ("misspelled c0", lambda: fracsph.Physics(dx=1e-4, rho0=1000.0, c_0=0.1), "physics.c_0"),
    ("NaN c0", lambda: fracsph.Physics(dx=1e-4, rho0=1000.0, c0=float("nan")), "physics.c0"),
    ("negative viscosity", lambda: fracsph.Physics(**OK, mu=-1.0), "physics.mu"),
    ("gamma below 1", lambda: fracsph.Physics(**OK, gamma=0.5), "physics.gamma"),
    ("misspelled pair-force profile", lambda: fracsph.Physics(**OK, pair_force="litteral"), "physics.pair_force"),
    ("negative cohesion", lambda: fracsph.Physics(**OK, pair_force="literal", s_ff=-1e-5), "physics.s_ff"),
    ("2-vector domain", lambda: fracsph.Domain(lower=(0, 0), upper=(1, 1, 1)), "domain.lower"),
    ("CFL above 1", lambda: fracsph.Time(cfl=1.5), "time.cfl"),
    ("CFL zero", lambda: fracsph.Time(cfl=0.0), "time.cfl"),
    ("skin too large", lambda: fracsph.Neighbors(skin_over_h=2.0), "neighbors.skin_over_h"),
    ("misspelled output key", lambda: fracsph.Output(every_time=1.0, directroy="x"), "output.directroy"),
    ("upper below lower", lambda: fracsph.Simulation(physics=fracsph.Physics(**OK),
                                                    domain=domain(upper=(1e-3, -1e-3, 1e-3))), "domain.upper"),
    ("periodic length not a multiple of the lattice spacing",
     lambda: fracsph.Simulation(physics=fracsph.Physics(**OK), domain=domain(upper=(1.05e-3, 1e-3, 1e-3)))
     .add_fluid_block(lower=(0, 0, 0), upper=(1.05e-3, 1e-3, 1e-3)), "domain.upper"),
    ("physics of the wrong type", lambda: fracsph.Simulation(physics={"dx": 1}, domain=domain()), "physics"),
    ("hydrostatic column jitter of a quarter spacing",
     lambda: hydrostatic.run_cohesive(16, jitter=0.25),
     "jitter"),
]


@pytest.mark.parametrize("name,make,key", BAD_SECTIONS, ids=[b[0] for b in BAD_SECTIONS])
def test_bad_section(name, make, key):
    with pytest.raises(CaseError) as e:
        make()
    assert e.value.key == key
    assert key.split(".")[-1] in str(e.value)


def test_misspelling_suggests_the_key():
    with pytest.raises(CaseError, match="did you mean 'c0'"):
        fracsph.Physics(dx=1e-4, rho0=1000.0, c_0=0.1)


def test_misspelled_choice_suggests_the_value():
    with pytest.raises(CaseError, match="did you mean 'literal'"):
        fracsph.Physics(**OK, pair_force="litteral")


def test_out_of_range_message_names_the_range():
    with pytest.raises(CaseError, match=r"\(1, 5\]"):
        fracsph.Physics(**OK, h_over_dx=7)


def test_fluid_overlapping_a_wall_writes_nothing(tmp_path):
    sim = sim_with_output(tmp_path)
    sim.add_fluid_block(lower=(0, 0, 0), upper=(1e-3, 1e-3, 5e-4))
    sim.add_wall_block(lower=(0, 0, 4.5e-4), upper=(1e-3, 1e-3, 7e-4))   # overlaps the fluid
    with pytest.raises(CaseError, match="overlap"):
        sim.run(steps=1)
    assert not (tmp_path / "out").exists()


def test_fluid_on_the_interstitial_sites_of_a_wall_is_refused(tmp_path):
    """0.87 dx from every wall particle passes the spacing check, but it is inside the wall."""
    sim = sim_with_output(tmp_path)
    sim.add_wall_block(lower=(0, 0, 0), upper=(1e-3, 1e-3, 5e-4))
    sim.add_fluid_points([[1e-4, 1e-4, 2e-4]])     # the centre of a wall lattice cell
    with pytest.raises(CaseError, match="inside a wall at t = 0"):
        sim.run(steps=1)
    assert not (tmp_path / "out").exists()


def test_nan_position_is_refused(tmp_path):
    sim = sim_with_output(tmp_path)
    pts = np.array([[1e-4, 1e-4, 1e-4], [np.nan, 2e-4, 2e-4]])
    with pytest.raises(CaseError):
        sim.add_fluid_points(pts)
    assert not (tmp_path / "out").exists()


def test_particle_outside_domain_is_refused(tmp_path):
    sim = sim_with_output(tmp_path)
    sim.add_fluid_points([[2e-3, 1e-4, 1e-4]])
    with pytest.raises(CaseError, match="inside the domain"):
        sim.run(steps=1)
    assert not (tmp_path / "out").exists()


def test_unwritable_output_folder(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    sim = fracsph.Simulation(physics=fracsph.Physics(**OK), domain=domain(),
                             output=fracsph.Output(directory=str(blocker / "out"), quiet=True))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(1e-3, 1e-3, 1e-3))
    with pytest.raises(CaseError) as e:
        sim.run(steps=1)
    assert e.value.key == "output.directory"


def test_run_needs_a_duration_and_not_two(tmp_path):
    sim = sim_with_output(tmp_path)
    sim.add_fluid_block(lower=(0, 0, 0), upper=(1e-3, 1e-3, 1e-3))
    with pytest.raises(CaseError):
        sim.run()
    with pytest.raises(CaseError):
        sim.run(t_end=1.0, steps=3)
    with pytest.raises(CaseError):
        sim.run(steps=-2)
    assert not (tmp_path / "out").exists()


def test_bad_wall_arguments():
    sim = fracsph.Simulation(physics=fracsph.Physics(**OK), domain=domain())
    with pytest.raises(CaseError):
        sim.add_wall_plate(axis="z", at=0.0, facing=2)
    with pytest.raises(CaseError):
        sim.add_wall_box(lower=(0, 0, 0), upper=(1e-3, 1e-3, 1e-3), open_sides=("top",))


def test_write_case_refuses_an_overlapping_scene(tmp_path):
    sim = fracsph.Simulation(physics=fracsph.Physics(**OK), domain=domain())
    sim.add_fluid_block(lower=(0, 0, 0), upper=(1e-3, 1e-3, 5e-4))
    sim.add_fluid_points([[5e-5, 5e-5, 5e-5 + 1e-6]])
    with pytest.raises(CaseError):
        sim.write_case(tmp_path / "c.json", steps=1)
    assert not list(tmp_path.iterdir())


def test_executable_reports_bad_input_with_exit_code_2(tmp_path):
    import json
    import os
    import subprocess
    import sys

    sim = fracsph.Simulation(physics=fracsph.Physics(**OK), domain=domain())
    sim.add_fluid_block(lower=(0, 0, 0), upper=(1e-3, 1e-3, 1e-3))
    path = sim.write_case(tmp_path / "c.json", steps=1)
    doc = json.load(open(path))
    doc["physics"]["viscosty"] = 1.0
    json.dump(doc, open(path, "w"))
    exe = os.path.join(os.path.dirname(sys.executable), "fracsph-run")
    r = subprocess.run([exe, path, "-o", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 2
    assert "physics.viscosty" in r.stderr
    assert not (tmp_path / "out").exists()


def test_runtime_guard_exit_code_3_and_one_greppable_line(tmp_path, monkeypatch):
    """A time step far above the stability limit: fracsph-run stops with exit code 3 and a
    FRACSPH-ERROR line naming kind, step, time, particle and field; Python raises SimulationError.
    Both write a dump of the offending particle and its neighbours (into the output folder, or the
    working folder when the run has none)."""
    import os
    import subprocess
    import sys

    import h5py

    monkeypatch.chdir(tmp_path)

    def scene():
        sim = fracsph.Simulation(physics=fracsph.Physics(**OK), domain=domain(),
                                 time=fracsph.Time(dt=1e-2), output=fracsph.Output(quiet=True))
        sim.add_fluid_block(lower=(0, 0, 0), upper=(1e-3, 1e-3, 1e-3), velocity=(0.5, 0.2, 0.1))
        return sim

    with pytest.raises(fracsph.SimulationError) as e:
        scene().run(steps=1000)
    report = e.value.report
    assert report["kind"] in ("too-fast", "nonfinite")
    assert report["step"] >= 0
    dumps = sorted(tmp_path.glob("fracsph-guard-*.h5"))
    assert len(dumps) == 1 and str(dumps[0].name) in report["detail"]
    with h5py.File(dumps[0], "r") as f:
        assert f.attrs["guard_kind"] == report["kind"]
        ids = f["particles/id"][:]
        assert report["particle_id"] in ids and len(ids) > 1      # the particle and its neighbours
        assert f["particles/acceleration"].shape == (len(ids), 3)
    # output.dump_directory sends them elsewhere (created if missing)
    sim = fracsph.Simulation(physics=fracsph.Physics(**OK), domain=domain(), time=fracsph.Time(dt=1e-2),
                             output=fracsph.Output(quiet=True, dump_directory=str(tmp_path / "dumps")))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(1e-3, 1e-3, 1e-3), velocity=(0.5, 0.2, 0.1))
    with pytest.raises(fracsph.SimulationError):
        sim.run(steps=1000)
    assert len(list((tmp_path / "dumps").glob("fracsph-guard-*.h5"))) == 1
    path = scene().write_case(tmp_path / "c.json", steps=1000)
    exe = os.path.join(os.path.dirname(sys.executable), "fracsph-run")
    r = subprocess.run([exe, path, "-o", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 3
    lines = [text for text in r.stderr.splitlines() if text.startswith("FRACSPH-ERROR ")]
    assert len(lines) == 1
    for field in ("kind=", "rank=", "step=", "time=", "particle_id=", "field=", "value="):
        assert field in lines[0]
    assert len(list((tmp_path / "out").glob("fracsph-guard-*.h5"))) == 1


@pytest.mark.parametrize("every", [0, -3, 2.5])
def test_a_callback_interval_below_one_step_is_refused(make_channel, every):
    # every = 0 ran no step per call and never returned.
    sim = make_channel()
    with pytest.raises(CaseError) as e:
        sim.run(steps=5, callback=lambda s: None, every=every)
    assert e.value.key == "every" and sim.step == 0


def test_a_guard_on_a_non_finite_value_is_a_simulation_error_with_that_value(tmp_path, monkeypatch):
    """A particle of mass 1e300 (finite and > 0, so accepted) makes accelerations overflow: the
    guard's value is inf or NaN, which JSON cannot carry. The report crosses ranks as bits, so
    Python gets a SimulationError holding the non-finite value (it once got a RuntimeError from
    the JSON parser: 'type must be number, but is null') and fracsph-run exits 3."""
    import math
    import os
    import subprocess
    import sys

    import h5py

    monkeypatch.chdir(tmp_path)  # the guard's dump goes to the working folder
    sim = fracsph.Simulation(physics=fracsph.Physics(**OK), domain=domain(), output=fracsph.Output(quiet=True))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(1e-3, 1e-3, 1e-3))
    path = sim.write_case(tmp_path / "c.json", steps=50)
    with h5py.File(tmp_path / "c.h5", "r+") as f:
        f["particles/mass"][0] = 1e300
    case_json, particles = fracsph._fracsph.load_case(str(path))
    with pytest.raises(fracsph.SimulationError) as e:
        fracsph._fracsph.Engine(case_json, **particles, comm=None)  # the first density pass overflows
    assert e.value.report["kind"] == "nonfinite" and not math.isfinite(e.value.report["value"])
    exe = os.path.join(os.path.dirname(sys.executable), "fracsph-run")
    r = subprocess.run([exe, str(path), "-o", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 3, r.stderr
    assert sum(text.startswith("FRACSPH-ERROR ") for text in r.stderr.splitlines()) == 1
