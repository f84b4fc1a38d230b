"""Scale beyond this machine (issue 21 s4): the SLURM job chain of scripts/slurm/fracture-20cm.sbatch
run here on a tiny scene, with sbatch replaced by a recorder; and the cost model's quick report."""
import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

from fracsph import _fracsph, cli

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "slurm" / "fracture-20cm.sbatch"


def _chain_job(tmp_path, walltime_s):
    shims = tmp_path / "shims"
    shims.mkdir(exist_ok=True)
    (shims / "sbatch").write_text('#!/bin/sh\necho "$@" >> "$SBATCH_CALLS"\n')
    (shims / "sbatch").chmod(0o755)
    run = shutil.which("fracsph-run")
    assert run, "fracsph-run is installed with the package"
    env = {**os.environ, "PATH": os.pathsep.join([str(shims), os.path.dirname(sys.executable),
                                                  os.path.dirname(run), os.environ["PATH"]]),
           "RUN_DIR": str(tmp_path / "run"), "DX": "5e-4", "HEIGHT": "0.01", "T_END": "0.4", "FRAME_EVERY": "0.1",
           "CHECKPOINT_EVERY": "100000", "MPIRUN": "", "WALLTIME_S": str(walltime_s), "FRACSPH_SBATCH": str(SCRIPT),
           "SBATCH_CALLS": str(tmp_path / "sbatch-calls"), "OMP_NUM_THREADS": "1", "PYTHON": sys.executable}
    env.pop("SLURM_JOB_ID", None)
    return subprocess.run(["bash", str(SCRIPT)], env=env, capture_output=True, text=True, timeout=600)


def test_the_job_chain_checkpoints_at_its_wall_time_resubmits_and_the_next_job_finishes_the_run(tmp_path):
    first = _chain_job(tmp_path, 0.001)        # stops after its first step, with a checkpoint
    assert first.returncode == 0, first.stderr[-3000:]
    run = tmp_path / "run"
    assert (run / "case.json").exists() and list((run / "out" / "checkpoints").glob("checkpoint_*.h5"))
    assert "continue with --restart latest" in (run / "job-local.log").read_text()
    assert (tmp_path / "sbatch-calls").read_text().split() == [str(SCRIPT)]
    second = _chain_job(tmp_path, 600)
    assert second.returncode == 0, second.stderr[-3000:]
    assert "done after 2 job(s)" in second.stdout
    assert (tmp_path / "sbatch-calls").read_text().split() == [str(SCRIPT)]     # no third job
    assert (run / "chain_jobs").read_text().strip() == "2"
    import h5py

    last = sorted((run / "out" / "frames").glob("frame_*.h5"))[-1]
    with h5py.File(last, "r") as f:
        assert float(f.attrs["time"]) == pytest.approx(0.4)


def test_a_chain_longer_than_max_jobs_stops(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "chain_jobs").write_text("30\n")
    job = _chain_job(tmp_path, 600)
    assert job.returncode == 3 and "30 jobs in this chain" in job.stderr
    assert not (tmp_path / "run" / "case.json").exists()


@pytest.mark.skipif(not (_fracsph.built_with_mpi and shutil.which("mpirun")),
                    reason="the cost model's 2-rank tank needs MPI (FRACSPH_WITH_MPI) and mpirun")
def test_the_quick_cost_model_fits_its_parts_and_prices_the_paper_s_runs(tmp_path):
    """fracsph bench cost-model --quick: the measured parts (start-of-run steps, a scene run, the
    cohesive tank on 1 thread, 2 threads and 2 ranks) and the paper's runs priced by the model's
    formula: core-hours = N S(dx) T / (R E(p)) / 3600."""
    assert cli.main(["bench", "cost-model", "--quick", "--out", str(tmp_path)]) == 0
    rep = json.load(open(tmp_path / "cost-model.json"))
    assert rep["core_build"] and (tmp_path / "cost-model.png").exists()
    m = rep["model"]
    assert m["rate_particle_steps_per_core_s"] > 0 and 0 < m["efficiency_2_ranks"] and m["kappa"] >= 0
    (run,) = rep["scene_runs"]
    assert run["steps"] > 0 and run["mean_fluid"] > 0 and run["fluid_particle_steps_per_core_s"] > 0
    assert set(rep["tank"]) == {"1 rank", "2 threads", "2 ranks"} and rep["tank"]["2 ranks"]["ranks"] == 2
    assert rep["tank"]["2 ranks"]["remote_ghosts"] > 0
    effs = [m["efficiency"][p] for p in ("2", "16", "64", "256")]
    assert effs == sorted(effs, reverse=True) and all(0 < e <= 1 for e in effs)
    for pr in rep["paper_runs"]:
        expected = pr["particles"] * pr["steps"] / (m["rate_particle_steps_per_core_s"] * pr["efficiency"]) / 3600
        assert pr["core_hours"] == pytest.approx(expected, rel=1e-9)
    at = {pr["dx"]: pr["steps"] / pr["simulated_s"] for pr in rep["paper_runs"]}
    assert at[1e-4] > at[5e-4]          # a finer spacing takes shorter steps
