"""Runs under mpirun (oversubscribed on small machines): fracsph-run, `fracsph run` and a Python
script on several ranks give the one-rank result (1e-10 dx) in the same frame layout; a 2-rank run
killed with SIGKILL continues bitwise from its checkpoint; a checkpoint written on 2 ranks
continues on 3; SIGTERM under mpirun writes a checkpoint and exits 0; a run without fluid does
not hang; a bad case is reported once, with exit code 2."""
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest

import fracsph
from fracsph import _fracsph

BIN = os.path.dirname(sys.executable)
EXE = os.path.join(BIN, "fracsph-run")
FRACSPH = os.path.join(BIN, "fracsph")
MPIRUN = shutil.which("mpirun")
ENV = dict(os.environ, OMP_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_hwloc_base_binding_policy="none")
DX = 5e-4

pytestmark = pytest.mark.skipif(not (_fracsph.built_with_mpi and MPIRUN),
                                reason="fracsph built without MPI (FRACSPH_WITH_MPI=OFF) or no mpirun")


def mpirun(n, args, **kw):
    return [MPIRUN, "-n", str(n)] + list(args)


def scene(tmp_path, steps=200, every=50, fluid=True, name="case.json"):
    """A cohesive, wetting block sliding over a plate (periodic in x and y). The block is a
    jittered lattice: an exact lattice under cohesion sits on an unstable symmetric state whose
    break-up amplifies round-off 1e4-fold within 25 steps, on one rank between 1 and 2 threads
    as much as between 1 and 3 ranks (measured; see the issue note), which would hide what this
    test measures: the decomposition."""
    n = 6
    sim = fracsph.Simulation(
        physics=fracsph.Physics(dx=DX, rho0=1000.0, c0=1.5, s_ff=8e-6, s_sf=4e-6, body_force=(2.0, 0, -9.81)),
        domain=fracsph.Domain(lower=(0, 0, -4 * DX), upper=(2 * n * DX, n * DX, 4 * n * DX),
                              periodic=(True, True, False)),
        output=fracsph.Output(directory=str(tmp_path / "unused"), every_steps=100, quiet=True,
                              checkpoint_every_steps=every),
        comm=None)
    if fluid:
        rng = np.random.default_rng(7)
        ijk = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
        sim.add_fluid_points((ijk + 0.5 + rng.uniform(-0.05, 0.05, ijk.shape)) * DX, velocity=(0.05, 0.0, 0.0))
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)
    return sim.write_case(tmp_path / name, steps=steps)


def last_frame(out):
    frames = sorted((out / "frames").glob("frame_*.h5"))
    with h5py.File(frames[-1], "r") as f:
        g = f["particles"]
        layout = {k: (g[k].shape, g[k].dtype.str) for k in g}
        return {k: g[k][:] for k in g}, int(f.attrs["step"]), layout


def run(cmd, timeout=300):
    r = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=timeout)
    assert r.returncode == 0, f"{' '.join(cmd)}\n{r.stdout}\n{r.stderr}"
    return r


def assert_close(a, b, what):
    assert np.array_equal(a["id"], b["id"]), f"{what}: frames hold other ids or another order"
    dev = np.abs(a["position"] - b["position"]).max() / DX
    ke = lambda f: 0.5 * np.sum(f["mass"] * np.sum(f["velocity"] ** 2, axis=1))
    rel = abs(ke(a) - ke(b)) / ke(a)
    assert dev <= 1e-10, f"{what}: positions differ by {dev:.3g} dx"
    assert rel <= 1e-10, f"{what}: kinetic energy differs by {rel:.3g}"


def test_executable_and_cli_on_several_ranks_match_one_rank_in_the_same_layout(tmp_path):
    case = scene(tmp_path, steps=100)
    run([EXE, case, "-o", str(tmp_path / "r1"), "-q"])
    run(mpirun(3, [EXE, case, "-o", str(tmp_path / "r3"), "-q"]))
    run(mpirun(2, [FRACSPH, "run", case, "-o", str(tmp_path / "p2"), "-q"]))
    one, step1, layout1 = last_frame(tmp_path / "r1")
    for name in ("r3", "p2"):
        got, step, layout = last_frame(tmp_path / name)
        assert step == step1 == 100
        assert layout == layout1, f"{name}: frame layout differs from the one-rank run"
        assert_close(one, got, name)
    # One set of frames, not one per rank.
    assert sorted(p.name for p in (tmp_path / "r3" / "frames").iterdir()) == \
        sorted(p.name for p in (tmp_path / "r1" / "frames").iterdir())


def test_walls_at_a_periodic_face_sum_their_own_fluid_on_every_rank(tmp_path):
    """Fluid filling a periodic axis over a plate, cut into 3 ranks along it: the rank at the
    periodic face holds the far face's fluid only as images, so an image wall there must sum its
    own neighbours rather than take its original's density (which this rank sums without that
    fluid). Before each wall summed its own row, 5 steps of dt = 1e-5 s put the 3-rank run
    4.3e-9 dx from the 1-rank one; round-off leaves the positions equal to < 1e-12 dx."""
    n = 6
    sim = fracsph.Simulation(
        physics=fracsph.Physics(dx=DX, rho0=1000.0, c0=1.5, s_ff=8e-6, s_sf=4e-6, body_force=(2.0, 0, -9.81)),
        domain=fracsph.Domain(lower=(0, 0, -4 * DX), upper=(4 * n * DX, n * DX, 4 * n * DX),
                              periodic=(True, True, False)),
        time=fracsph.Time(dt=1e-5), output=fracsph.Output(every_steps=5, quiet=True), comm=None)
    sim.add_fluid_block(lower=(0, 0, 0), upper=(4 * n * DX, n * DX, n * DX), velocity=(0.05, 0, 0))
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)
    case = sim.write_case(tmp_path / "case.json", steps=5)
    run([EXE, case, "-o", str(tmp_path / "r1"), "-q"])
    run(mpirun(3, [EXE, case, "-o", str(tmp_path / "r3"), "-q"]))
    one, _, _ = last_frame(tmp_path / "r1")
    three, _, _ = last_frame(tmp_path / "r3")
    assert np.array_equal(one["id"], three["id"])
    assert np.abs(one["position"] - three["position"]).max() / DX < 1e-12


def drop_script_on_one_and_three_ranks(tmp_path, domain, fluid):
    """Writes a Python script of a cohesive, wetting drop on a plate (100 steps; `domain`: its
    fracsph.Domain(...) source, `fluid`: the lines that add its fluid to `sim`), runs it on one
    rank and under mpirun on 3; returns the two runs' gathered fluid (npz)."""
    script = tmp_path / "drop.py"
    script.write_text(textwrap.dedent(f"""
        import sys, numpy as np, fracsph
        sim = fracsph.Simulation(
            physics=fracsph.Physics(dx={DX}, rho0=1000.0, c0=1.5, s_ff=8e-6, s_sf=4e-6, body_force=(0, 0, -9.81)),
            domain={domain},
            output=fracsph.Output(quiet=True))
    """) + textwrap.dedent(fluid) + textwrap.dedent("""
        sim.add_wall_plate(axis="z", at=0.0, facing=+1)
        sim.run(steps=100)
        g = sim.gathered("position", "velocity", "mass", "id")
        if sim.rank == 0:
            np.savez(sys.argv[1], ranks=sim.engine.ranks, local=len(sim.fluid), **g)
    """))
    run([sys.executable, str(script), str(tmp_path / "one.npz")])
    run(mpirun(3, [sys.executable, str(script), str(tmp_path / "three.npz")]))
    return np.load(tmp_path / "one.npz"), np.load(tmp_path / "three.npz")


def test_python_script_under_mpirun_runs_on_comm_world(tmp_path):
    one, three = drop_script_on_one_and_three_ranks(
        tmp_path, "fracsph.Domain(lower=(0, 0, -2e-3), upper=(8e-3, 8e-3, 8e-3), periodic=(False, False, False))",
        "sim.add_fluid_sphere(center=(4e-3, 4e-3, 2e-3), radius=1.5e-3)\n")
    assert int(one["ranks"]) == 1 and int(three["ranks"]) == 3
    assert int(three["local"]) < len(three["id"])          # rank 0 held only its share
    assert_close(one, three, "python on 3 ranks")


def test_a_quarter_drop_with_mirror_planes_on_three_ranks_matches_one_rank(tmp_path):
    # Mirror images cross rank boundaries too: an image is sent to the rank whose box it lands
    # near, reflected (halo.cpp). A cohesive, wetting quarter drop with planes at x = 0, y = 0.
    one, three = drop_script_on_one_and_three_ranks(
        tmp_path, "fracsph.Domain(lower=(0, 0, -2e-3), upper=(5e-3, 5e-3, 6e-3), symmetry_lower=(True, True, False))",
        f"""
        rng = np.random.default_rng(3)
        k = (np.arange(6) + 0.5) * {DX}
        pts = np.stack(np.meshgrid(k, k, k, indexing="ij"), axis=-1).reshape(-1, 3)
        pts = pts[np.linalg.norm(pts, axis=1) < 2.6e-3]
        sim.add_fluid_points(pts + rng.uniform(-0.05, 0.05, pts.shape) * {DX})
        """)
    assert int(three["ranks"]) == 3 and int(three["local"]) < len(three["id"])
    assert_close(one, three, "quarter drop on 3 ranks")


def test_sigkill_on_two_ranks_then_restart_latest_is_bitwise_identical(tmp_path):
    case = scene(tmp_path, steps=400, every=50)
    run(mpirun(2, [EXE, case, "-o", str(tmp_path / "full"), "-q"]))
    reference, step, _ = last_frame(tmp_path / "full")
    assert step == 400
    cut = tmp_path / "cut"
    # Its own session, so the kill reaches mpirun and both ranks at once.
    p = subprocess.Popen(mpirun(2, [EXE, case, "-o", str(cut), "-q"]), env=ENV, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        done = sorted((cut / "checkpoints").glob("checkpoint_*.h5")) if (cut / "checkpoints").exists() else []
        if done and int(done[-1].stem.split("_")[1]) >= 150:
            break
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    if p.returncode == 0:
        pytest.skip("the run finished before it could be killed")
    r = run(mpirun(2, [EXE, case, "-o", str(cut), "--restart", "latest"]))
    assert r.stderr.count("restarting from") == 1       # reported by rank 0 only
    got, step, _ = last_frame(cut)
    assert step == 400
    for k in ("position", "velocity", "density", "pressure", "id"):
        assert np.array_equal(got[k], reference[k]), k


def test_checkpoint_from_two_ranks_continues_on_three(tmp_path):
    case = scene(tmp_path, steps=300, every=100)
    run(mpirun(2, [EXE, case, "-o", str(tmp_path / "full"), "-q"]))
    reference, _, _ = last_frame(tmp_path / "full")
    part = tmp_path / "part"
    run(mpirun(2, [EXE, case, "-o", str(part), "-q", "--steps", "200"]))
    r = run(mpirun(3, [EXE, case, "-o", str(part), "-v", "--restart", "latest", "--steps", "300"]))
    assert "on 3 rank(s)" in r.stderr and "re-cut" in r.stderr
    got, step, _ = last_frame(part)
    assert step == 300
    assert_close(reference, got, "2 -> 3 ranks")


def _children(pid):
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


def test_sigterm_to_every_rank_and_walltime_under_mpirun_write_one_checkpoint_and_exit_0(tmp_path):
    # A batch system ends a job by signalling all of its processes: every rank gets SIGTERM.
    case = scene(tmp_path, steps=10 ** 7, every=10 ** 6)
    out = tmp_path / "term"
    p = subprocess.Popen(mpirun(2, [EXE, case, "-o", str(out), "-q"]), env=ENV, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    ranks = _children(p.pid)
    assert len(ranks) == 2
    for pid in ranks:
        os.kill(pid, signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert err.count("SIGTERM") == 1 and "checkpoint" in err
    assert len(list((out / "checkpoints").glob("checkpoint_*.h5"))) == 1
    r = run(mpirun(2, [EXE, case, "-o", str(tmp_path / "wall"), "-q", "--walltime", "2"]))
    assert "wall-time limit" in r.stderr
    assert len(list((tmp_path / "wall" / "checkpoints").glob("checkpoint_*.h5"))) == 1


def test_four_ranks_without_any_fluid_do_not_hang(tmp_path):
    case = scene(tmp_path, steps=30, fluid=False)
    r = run(mpirun(4, [EXE, case, "-o", str(tmp_path / "dry")]), timeout=120)
    assert "done, 30 steps" in r.stderr


def test_bad_case_under_mpirun_fails_on_every_rank_and_is_reported_once(tmp_path):
    case = scene(tmp_path)
    r = subprocess.run(mpirun(3, [EXE, case, "--walltime", "-1"]), capture_output=True, text=True, env=ENV,
                       timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("--walltime must be > 0 s") == 1


def test_validate_decomposition_quick_writes_its_report(tmp_path):
    from fracsph import validation

    rep = validation.run("decomposition", tmp_path, quick=True, plot=False, ranks=[1, 2])
    assert rep["pass"], rep["runs"]
    assert [r["ranks"] for r in rep["runs"]] == [1, 2]
    two = rep["runs"][1]
    for key in ("max_position_deviation_dx", "kinetic_energy_deviation_rel", "imbalance", "wall_s"):
        assert key in two
    assert two["rebalances"] >= 1 and two["imbalance"] <= 1.05
    assert (tmp_path / "decomposition.json").exists()
    with pytest.raises(fracsph.CaseError, match="--ranks is for decomposition"):
        validation.run("poiseuille", tmp_path, quick=True, plot=False, ranks=[2])


def test_validate_reproducibility_quick_is_bitwise_on_two_ranks_and_two_threads(tmp_path):
    """Reproducible mode (neighbors.reproducible): the small fracture scene with an inlet, outflow
    faces, walls, cohesion and adhesion gives bitwise the same frames on 1 rank x 2 threads and
    2 ranks as on 1 x 1; the default mode's 2-rank run is reported beside it (it parts)."""
    from fracsph import validation

    rep = validation.run("reproducibility", tmp_path, quick=True, plot=False, ranks=[2])
    assert rep["pass"], rep["runs"]
    layouts = {(r["mode"], r["ranks"], r["threads"]): r for r in rep["runs"]}
    assert set(layouts) == {("reproducible", 1, 1), ("reproducible", 1, 2), ("reproducible", 2, 1),
                            ("default", 1, 1), ("default", 2, 1)}
    for k in (("reproducible", 1, 2), ("reproducible", 2, 1)):
        assert layouts[k]["bitwise"] and layouts[k]["max_position_deviation_dx"] == 0.0
        assert len(layouts[k]["deviation_by_step"]) == rep["steps"] // rep["frame_every_steps"] + 1  # every frame
    assert layouts[("reproducible", 1, 1)]["fluid"] > 250  # the drop and what the inlet let in
    assert rep["cost_ratio_reproducible_over_default"] > 0
    assert (tmp_path / "reproducibility.json").exists()


def test_guard_and_bad_input_on_four_ranks_stop_every_rank_with_one_report(tmp_path):
    import json

    case = scene(tmp_path, steps=50)
    doc = json.load(open(case))
    doc["time"]["dt"] = 5e-3                      # far above the stable step: the too-fast guard
    doc["output"]["directory"] = str(tmp_path / "guard")
    bad = tmp_path / "fast.json"
    bad.write_text(json.dumps(doc))
    shutil.copy(tmp_path / "case.h5", tmp_path / "fast.h5")
    r = subprocess.run(mpirun(4, [EXE, str(bad)]), capture_output=True, text=True, env=ENV, timeout=120)
    assert r.returncode == 3, r.stderr
    assert r.stderr.count("FRACSPH-ERROR kind=too-fast") == 1
    dumps = list((tmp_path / "guard").glob("fracsph-guard-rank*-step*-id*.h5"))
    assert len(dumps) == 1 and dumps[0].name in r.stderr
    doc["time"].pop("dt")
    doc["physics"]["c0"] = -1.0                   # bad input: a CaseError on every rank
    bad.write_text(json.dumps(doc))
    r = subprocess.run(mpirun(4, [EXE, str(bad)]), capture_output=True, text=True, env=ENV, timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("physics.c0") >= 1 and r.stderr.count("bad input") == 1


def test_a_sessile_drop_under_mpirun_measures_what_one_rank_measures(tmp_path):
    # The validation's measurements go through Simulation.everywhere (the whole drop on every
    # rank), so a validation runs unchanged under mpirun; only rank 0 writes the report. The drop
    # is damped throughout (mu_ring = 0.05 Pa s): ringing at water's viscosity grows the 1e-13
    # round-off of another summation order into a different apex particle (3e-5 m in 0.08 s,
    # measured), which is chaos, not a decomposition error. A quarter drop (mirror planes, as the
    # sweep runs): the whole drop's lattice and plate are exactly symmetric about its axis, and the
    # symmetric state breaks up at round-off even damped (7e-6 m apart on 1 and 2 ranks, measured);
    # the planes hold the quarter to the symmetry.
    script = tmp_path / "sessile_drop.py"
    script.write_text(textwrap.dedent("""
        import json, sys
        from fracsph import parallel
        from fracsph.measurements import sessile_drops
        row = sessile_drops.run_drop(0.05, 5e-4, ring_time=0.05, damp_time=0.03, free_steps=200, mu_ring=0.05,
                                     symmetry="quarter")
        if parallel.rank(parallel.world()) == 0:
            json.dump(row, open(sys.argv[1], "w"), default=float)
    """))
    run([sys.executable, str(script), str(tmp_path / "one.json")])
    run(mpirun(2, [sys.executable, str(script), str(tmp_path / "two.json")]))
    one, two = (json.load(open(tmp_path / f)) for f in ("one.json", "two.json"))
    assert one["status"] == two["status"] == "ran"
    assert two["fluid_particles"] == one["fluid_particles"]
    assert abs(two["height_m"] - one["height_m"]) <= 1e-10 * one["height_m"]


def test_the_quick_experiment_under_mpirun_records_its_ranks_and_closes_its_balance(tmp_path):
    """`mpirun -n 2 fracsph experiment fracture-intersection --quick`: one report, written by rank
    0, whose run says 2 ranks, and whose mass balance closes to a particle mass."""
    out = tmp_path / "exp"
    r = subprocess.run(mpirun(2, [FRACSPH, "experiment", "fracture-intersection", "--out", str(out), "--quick",
                                  "--no-plot"]), env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.load(open(out / "fracture-intersection.json"))
    (run,) = rep["runs"]
    assert run["ranks"] == 2
    assert run["injected_mass_kg"] > 0 and abs(run["mass_balance_error_kg"]) < run["particle_mass_kg"]
    assert run["simulated_s"] == pytest.approx(0.3)
