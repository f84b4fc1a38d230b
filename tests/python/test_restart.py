"""Checkpoint and restart through fracsph-run and `fracsph run`: bitwise continuation after
SIGKILL, SIGTERM and --walltime exit 0 with a checkpoint, damaged checkpoints are refused."""
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import fracsph

EXE = os.path.join(os.path.dirname(sys.executable), "fracsph-run")
FRACSPH = os.path.join(os.path.dirname(sys.executable), "fracsph")
ENV = dict(os.environ, OMP_NUM_THREADS="1")


def write_scene(tmp_path, steps=400, every=50):
    dx = 5e-4
    n = 6
    sim = fracsph.Simulation(
        physics=fracsph.Physics(dx=dx, rho0=1000.0, c0=1.5, s_ff=8e-6, s_sf=4e-6, body_force=(0, 0, -9.81)),
        domain=fracsph.Domain(lower=(0, 0, -4 * dx), upper=(n * dx, n * dx, 4 * n * dx), periodic=(True, True, False)),
        output=fracsph.Output(directory=str(tmp_path / "unused"), every_steps=100, quiet=True,
                              checkpoint_every_steps=every))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(n * dx, n * dx, n * dx), velocity=(0.01, 0.0, 0.0))
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)
    return sim.write_case(tmp_path / "case.json", steps=steps)


def last_frame(out):
    frames = sorted((out / "frames").glob("frame_*.h5"))
    with h5py.File(frames[-1], "r") as f:
        order = np.argsort(f["particles/id"][:])
        return {k: f[f"particles/{k}"][:][order] for k in ("position", "velocity", "density", "pressure")}, \
            int(f.attrs["step"])


def test_sigkill_then_restart_latest_is_bitwise_identical(tmp_path):
    case = write_scene(tmp_path)
    full = tmp_path / "full"
    subprocess.run([EXE, case, "-o", str(full), "-q"], check=True, env=ENV)
    reference, step = last_frame(full)
    assert step == 400

    cut = tmp_path / "cut"
    p = subprocess.Popen([EXE, case, "-o", str(cut), "-q"], env=ENV)
    deadline = time.time() + 60
    while time.time() < deadline:     # kill it once a checkpoint beyond step 100 exists
        done = sorted((cut / "checkpoints").glob("checkpoint_*.h5")) if (cut / "checkpoints").exists() else []
        if done and int(done[-1].stem.split("_")[1]) >= 150:
            break
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    if p.returncode == 0:
        pytest.skip("the run finished before it could be killed (machine too fast for this test)")
    r = subprocess.run([EXE, case, "-o", str(cut), "--restart", "latest"], capture_output=True, text=True, env=ENV)
    assert r.returncode == 0, r.stderr
    assert "restarting from" in r.stderr
    got, step = last_frame(cut)
    assert step == 400
    for k in reference:
        assert np.array_equal(got[k], reference[k]), k


def test_sigterm_and_walltime_write_a_checkpoint_and_exit_0(tmp_path):
    case = write_scene(tmp_path, steps=10 ** 7, every=10 ** 6)
    out = tmp_path / "term"
    p = subprocess.Popen([EXE, case, "-o", str(out), "-q"], env=ENV, stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    assert "SIGTERM" in err and "checkpoint" in err
    assert len(list((out / "checkpoints").glob("checkpoint_*.h5"))) == 1

    # Ctrl-C is the same, through either front end: stop at a step, checkpoint, exit 0.
    for name, command in (("fracsph-run", [EXE]), ("fracsph run", [FRACSPH, "run"])):
        out_int = tmp_path / ("int-exe" if name == "fracsph-run" else "int-python")
        p = subprocess.Popen(command + [case, "-o", str(out_int), "-q"], env=ENV, stderr=subprocess.PIPE, text=True)
        time.sleep(1.5 if name == "fracsph-run" else 4.0)        # the Python front end imports first
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        assert p.returncode == 0, (name, err)
        assert "SIGINT (Ctrl-C)" in err and "checkpoint" in err, (name, err)
        assert len(list((out_int / "checkpoints").glob("checkpoint_*.h5"))) == 1

    out2 = tmp_path / "wall"
    r = subprocess.run([FRACSPH, "run", case, "-o", str(out2), "-q", "--walltime", "1"], capture_output=True,
                       text=True, env=ENV, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "wall-time limit" in r.stderr
    cps = sorted((out2 / "checkpoints").glob("checkpoint_*.h5"))
    assert len(cps) == 1
    # ... and the Python front end continues it (a few steps, then stops on its wall time again)
    r = subprocess.run([FRACSPH, "run", case, "-o", str(out2), "-q", "--walltime", "1", "--restart", "latest"],
                       capture_output=True, text=True, env=ENV, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "restarting from" in r.stderr
    later = sorted((out2 / "checkpoints").glob("checkpoint_*.h5"))
    assert int(later[-1].stem.split("_")[1]) > int(cps[0].stem.split("_")[1])


def test_a_damaged_checkpoint_is_refused_and_the_previous_used(tmp_path):
    case = write_scene(tmp_path, steps=200, every=50)
    out = tmp_path / "dmg"
    subprocess.run([EXE, case, "-o", str(out), "-q", "--steps", "150"], check=True, env=ENV)
    cps = sorted((out / "checkpoints").glob("checkpoint_*.h5"))
    assert [c.name for c in cps] == ["checkpoint_000000000100.h5", "checkpoint_000000000150.h5"]
    with open(cps[-1], "r+b") as f:     # truncate the newest
        f.truncate(os.path.getsize(cps[-1]) // 3)
    r = subprocess.run([EXE, case, "-o", str(out), "--restart", "latest"], capture_output=True, text=True, env=ENV)
    assert r.returncode == 0, r.stderr
    assert "checkpoint_000000000150.h5 refused" in r.stderr
    assert "restarting from" in r.stderr and "checkpoint_000000000100.h5" in r.stderr
    # the continued run wrote 150 and 200 and kept those two
    assert [c.name for c in sorted((out / "checkpoints").glob("checkpoint_*.h5"))] == [
        "checkpoint_000000000150.h5", "checkpoint_000000000200.h5"]
    # a case with other physics is refused
    bad = tmp_path / "other.json"
    import json

    doc = json.load(open(case))
    doc["physics"]["c0"] = 2.0
    if not os.path.isabs(doc["particles"]):
        doc["particles"] = os.path.join(os.path.dirname(case), doc["particles"])
    json.dump(doc, open(bad, "w"))
    r = subprocess.run([EXE, str(bad), "-o", str(out), "--restart", "latest"], capture_output=True, text=True, env=ENV)
    assert r.returncode == 2 and "another 'physics' section" in r.stderr


def test_a_bad_walltime_is_refused_before_anything_is_written(tmp_path):
    case = write_scene(tmp_path, steps=10)
    for cmd in ([EXE, case, "-o", str(tmp_path / "a"), "--walltime", "0"],
                [FRACSPH, "run", case, "-o", str(tmp_path / "b"), "--walltime", "-1"]):
        r = subprocess.run(cmd, capture_output=True, text=True, env=ENV)
        assert r.returncode == 2 and "--walltime must be > 0 s" in r.stderr
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def _drop_on_wall(out_dir, s_ff=None):
    """A 5-spacing hemisphere on a plate with the shipped 0.5 mm calibration, checkpointing every
    20 steps and keeping every checkpoint."""
    dx = 5e-4
    kw = dict(fracsph.calibrated("water-pmma", dx=dx), body_force=(0.0, 0.0, -9.81))
    if s_ff is not None:
        kw["s_ff"] = s_ff
    half, r = 12 * dx, 5 * dx
    sim = fracsph.Simulation(physics=fracsph.Physics(**kw),
                             domain=fracsph.Domain(lower=(-half, -half, -4 * dx), upper=(half, half, 3 * r)),
                             output=fracsph.Output(directory=str(out_dir), quiet=True, checkpoint_every_steps=20,
                                                   checkpoint_keep=1000))
    return sim, r, dx


def _compose(sim, r, dx):
    g = (np.arange(-r, r + 1e-12, dx) + 0.5 * dx)[:-1]
    pts = np.array([(x, y, z) for x in g for y in g for z in g if z > 0 and x * x + y * y + z * z < r * r])
    sim.add_fluid_points(pts)
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)


SCHEDULE = dict(ring_time=4e-3, damp_time=6e-3, stages=3)


def test_python_resume_continues_a_viscosity_schedule_bitwise(tmp_path):
    """Simulation.resume + protocols.settle(start_time=0): a drop whose settling schedule is cut
    in its damping stages continues from its checkpoint, at that stage's viscosity, to the state
    the uninterrupted run reaches, bitwise; without a checkpoint resume() says None, and a
    checkpoint of other physics is refused."""
    from fracsph import protocols

    whole, r, dx = _drop_on_wall(tmp_path / "whole")
    assert whole.resume() is None                   # nothing to continue yet
    _compose(whole, r, dx)
    protocols.settle(whole, start_time=0.0, **SCHEDULE)
    end = whole.engine.step_count
    ref = whole.gathered("position", "velocity")
    cps = sorted((tmp_path / "whole" / "checkpoints").glob("checkpoint_*.h5"))
    # 3/4 of the way is in the second of the three damping stages (ringing ends at 40 %): a
    # viscosity that is neither the ringing nor the final one.
    cut = cps[len(cps) * 3 // 4]
    (tmp_path / "cut" / "checkpoints").mkdir(parents=True)
    os.link(cut, tmp_path / "cut" / "checkpoints" / cut.name)
    part, _, _ = _drop_on_wall(tmp_path / "cut")
    notes = part.resume()
    assert any(cut.name in n for n in notes), notes
    mu_at_cut = float(part.physics.get("mu"))
    assert protocols.MU_RING < mu_at_cut < protocols.MU_STATICS, mu_at_cut
    protocols.settle(part, start_time=0.0, **SCHEDULE)
    assert part.engine.step_count == end
    assert float(part.physics.get("mu")) == protocols.MU_STATICS
    now = part.gathered("position", "velocity")
    assert np.array_equal(now["position"], ref["position"]) and np.array_equal(now["velocity"], ref["velocity"])

    other, _, _ = _drop_on_wall(tmp_path / "cut", s_ff=1.01 * fracsph.calibrated("water-pmma", dx=dx)["s_ff"])
    with pytest.raises(fracsph.CaseError, match="physics.s_ff"):
        other.resume()
