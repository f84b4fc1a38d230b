"""The one run procedure of both front ends (cpp/include/fracsph/app/run_case.hpp): `fracsph run`
and `fracsph-run` do the same with a case, and the procedure leaves no signal handler behind in
the process that called it."""
import os
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest

import fracsph

EXE = os.path.join(os.path.dirname(sys.executable), "fracsph-run")
FRACSPH = os.path.join(os.path.dirname(sys.executable), "fracsph")
ENV = dict(os.environ, OMP_NUM_THREADS="1")


def small_case(tmp_path, steps=30):
    dx = 5e-4
    n = 5
    sim = fracsph.Simulation(
        physics=fracsph.Physics(dx=dx, rho0=1000.0, c0=1.5, s_ff=8e-6, s_sf=4e-6, body_force=(0, 0, -9.81)),
        domain=fracsph.Domain(lower=(0, 0, -4 * dx), upper=(n * dx, n * dx, 4 * n * dx), periodic=(True, True, False)),
        output=fracsph.Output(directory=str(tmp_path / "unused"), every_steps=10, quiet=True))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(n * dx, n * dx, n * dx), velocity=(0.01, 0.0, 0.0))
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)
    return sim.write_case(tmp_path / "case.json", steps=steps)


def last_frame_state(out):
    frame = sorted((out / "frames").glob("frame_*.h5"))[-1]
    with h5py.File(frame, "r") as f:
        order = np.argsort(f["particles/id"][:])
        return frame.name, {k: f[f"particles/{k}"][:][order] for k in ("position", "velocity", "density", "pressure")}


def test_both_front_ends_write_the_same_run(tmp_path):
    case = small_case(tmp_path)
    for name, command in (("exe", [EXE]), ("python", [FRACSPH, "run"])):
        r = subprocess.run(command + [case, "-o", str(tmp_path / name), "-q"], env=ENV, capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, (name, r.stderr)
    exe_frame, exe = last_frame_state(tmp_path / "exe")
    py_frame, py = last_frame_state(tmp_path / "python")
    assert exe_frame == py_frame
    for key in exe:
        assert np.array_equal(exe[key], py[key]), key


def test_the_run_procedure_leaves_pythons_signal_handlers_in_place(tmp_path):
    # While it runs, SIGINT and SIGTERM ask it to stop at a step's end; after it returns, Ctrl-C
    # is Python's KeyboardInterrupt again and SIGTERM ends the process, as before the call.
    case = small_case(tmp_path, steps=5)
    script = "\n".join([
        "import os, signal, time",
        "from fracsph import _fracsph",
        f"assert _fracsph.run_case_file({str(case)!r}, out_dir={str(tmp_path / 'out')!r}, quiet=True) == 0",
        "try:",
        "    os.kill(os.getpid(), signal.SIGINT)",
        "    time.sleep(2)",
        "except KeyboardInterrupt:",
        "    print('KeyboardInterrupt', flush=True)",
        "os.kill(os.getpid(), signal.SIGTERM)",
        "time.sleep(5)",
        "print('survived SIGTERM', flush=True)",
    ])
    r = subprocess.run([sys.executable, "-c", script], env=ENV, capture_output=True, text=True, timeout=120)
    assert "KeyboardInterrupt" in r.stdout, r.stdout + r.stderr
    assert "survived SIGTERM" not in r.stdout
    assert r.returncode == -signal.SIGTERM, r.stderr


def test_a_bad_wall_time_is_refused_before_the_case_is_read(tmp_path):
    # The case file does not exist: the wall-time check comes first, and names --walltime.
    with pytest.raises(fracsph.CaseError, match="--walltime"):
        fracsph._fracsph.run_case_file(str(tmp_path / "absent.json"), walltime_s=0.0)


def test_the_options_change_the_case_before_it_is_judged(tmp_path):
    """A case with a checkpoint interval and no output folder is refused alone (checkpoints need
    a folder) but runs with -o, in both front ends: the options are applied to the document
    before it is validated; and --steps replaces the case's duration."""
    import json

    case = small_case(tmp_path, steps=30)
    doc = json.load(open(case))
    doc["output"].update(directory="", checkpoint_every_steps=10)
    json.dump(doc, open(case, "w"))
    r = subprocess.run([EXE, case, "-q"], env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "output.checkpoint_every_steps" in r.stderr
    for name, command in (("exe", [EXE]), ("python", [FRACSPH, "run"])):
        out = tmp_path / name
        r = subprocess.run(command + [case, "-o", str(out), "-q", "--steps", "20"], env=ENV, capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, (name, r.stderr)
        assert sorted(p.name for p in (out / "checkpoints").glob("*.h5")) == [
            "checkpoint_000000000010.h5", "checkpoint_000000000020.h5"]
        assert last_frame_state(out)[0] == "frame_000002.h5"  # frames at steps 0, 10, 20: the run stopped at 20
