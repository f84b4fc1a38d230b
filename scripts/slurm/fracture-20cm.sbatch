#!/bin/bash
# The paper's Fig. 8 run on a cluster (Kordilla, Noffz & Tartakovsky 2016, s3.3): 2 mL/min from a
# 1.5 mm tube down a 20 cm PMMA block, across a 2.5 mm horizontal fracture and down the block below,
# at dx = 0.1 mm, 5 s of flow, with `mpirun fracsph-run` on 256 ranks. Each job runs until its
# wall-time limit is near, writes a checkpoint (fracsph-run --walltime), and submits the next job,
# which continues from it (--restart latest; on any rank count) until the run is done.
#
#   sbatch scripts/slurm/fracture-20cm.sbatch                  # from the repository, fracsph installed
#   RUN_DIR=/scratch/me/f20 T_END=5 sbatch scripts/slurm/fracture-20cm.sbatch
#
# Cost (fracsph bench cost-model, docs/validation/cost-model/): about 4.4 million particles at this
# spacing, 5 s of flow; read the report's `paper_runs` for the core-hours on this build, and size
# --nodes and --time from it. Memory: every rank holds all wall particles (about 200 bytes each:
# 0.3 GB per rank for 1.5 million walls), so 64 ranks per node need about 20 GB of walls per node.
#
# Settings (environment, with defaults): RUN_DIR ($SLURM_SUBMIT_DIR/fracsph-20cm), DX (1e-4 m),
# HEIGHT (0.2 m, the upper block), FLOW_RATE (2.0 mL/min), T_END (5.0 s), FRAME_EVERY (0.05 s),
# CHECKPOINT_EVERY (20000 steps), MARGIN_S (900 s kept for the last checkpoint and the start),
# MAX_JOBS (30: a chain longer than this stops), MPIRUN ("mpirun"; "srun" works too, "" runs
# one process), FRACSPH_VENV (a virtual environment to activate, e.g. the repository's .venv),
# PYTHON (python3), WALLTIME_S (this job's budget for fracsph-run; default: the job's time left
# minus MARGIN_S; a job without a limit runs without one). The next job is submitted with this
# job's nodes, tasks, time limit, account and partition, so options given to the first sbatch
# carry on.
# The chain's jobs log to RUN_DIR/job-<id>.log; the run's frames, scale.csv and checkpoints are in
# RUN_DIR/out (HDF5 + XDMF for ParaView).
#SBATCH --job-name=fracsph-20cm
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=64
#SBATCH --cpus-per-task=1
#SBATCH --time=24:00:00
#SBATCH --output=fracsph-20cm-%j.out
set -euo pipefail

RUN_DIR=$(realpath -m "${RUN_DIR:-${SLURM_SUBMIT_DIR:-$PWD}/fracsph-20cm}")
export RUN_DIR      # the next job of the chain (sbatch exports the environment) runs in the same folder
DX=${DX:-1e-4}
HEIGHT=${HEIGHT:-0.2}
FLOW_RATE=${FLOW_RATE:-2.0}
T_END=${T_END:-5.0}
FRAME_EVERY=${FRAME_EVERY:-0.05}
CHECKPOINT_EVERY=${CHECKPOINT_EVERY:-20000}
MARGIN_S=${MARGIN_S:-900}
MAX_JOBS=${MAX_JOBS:-30}
MPIRUN=${MPIRUN-mpirun}
PYTHON=${PYTHON:-python3}
user_omp=${OMP_NUM_THREADS:-}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-${SLURM_CPUS_PER_TASK:-1}}
if [ -n "${FRACSPH_VENV:-}" ]; then
  set +u      # some activate scripts read unset variables
  # shellcheck disable=SC1091
  . "$FRACSPH_VENV/bin/activate"
  set -u
fi
command -v fracsph-run >/dev/null || { echo "fracsph-run not found: pip install fracsph, or set FRACSPH_VENV" >&2; exit 2; }

# The script to submit next: the file sbatch was given (sbatch runs a copy of it), as an
# absolute path, resolved before the cd below.
self=${FRACSPH_SBATCH:-}
if [ -z "$self" ] && [ -n "${SLURM_JOB_ID:-}" ]; then
  self=$(scontrol show job "$SLURM_JOB_ID" | sed -n 's/^ *Command=\([^ ]*\).*/\1/p')
fi
if [ -n "$self" ]; then
  self=$(cd "${SLURM_SUBMIT_DIR:-.}" && realpath -e "$self" 2>/dev/null || true)
fi

mkdir -p "$RUN_DIR"
cd "$RUN_DIR"
job=${SLURM_JOB_ID:-local}
log="job-$job.log"
count=$(( $(cat chain_jobs 2>/dev/null || echo 0) + 1 ))
echo "$count" > chain_jobs
if [ "$count" -gt "$MAX_JOBS" ]; then
  echo "fracsph-20cm: $MAX_JOBS jobs in this chain already (RUN_DIR/chain_jobs); not running another" >&2
  exit 3
fi

# The case, written once by the first job (the whole case is checked before a file is written).
if [ ! -f case.json ]; then
  "$PYTHON" - "$DX" "$HEIGHT" "$FLOW_RATE" "$T_END" "$FRAME_EVERY" "$CHECKPOINT_EVERY" <<'PY'
import sys

from fracsph import Output, scenes

dx, height, q, t_end, frame_every, checkpoint_every = (float(v) for v in sys.argv[1:7])
sim, info = scenes.fracture_intersection(
    dx=dx, upper_height=height, flow_rate_ml_min=q,
    output=Output(directory="out", every_time=frame_every, scale_every=min(0.01, frame_every),
                  checkpoint_every_steps=int(checkpoint_every), progress_interval_s=60.0))
sim.write_case("case.json", t_end=t_end)
print(f"fracsph-20cm: case.json written: dx = {dx:g} m, {height:g} m block, {q:g} mL/min, t_end = {t_end:g} s, "
      f"{info.total_wall_particles} wall particles")
PY
fi

# This job's budget: the time SLURM gives it, less the margin for the last checkpoint.
if [ -z "${WALLTIME_S:-}" ]; then
  if [ -z "${SLURM_JOB_ID:-}" ]; then
    echo "fracsph-20cm: not in a SLURM job: set WALLTIME_S (seconds) to run it by hand" >&2
    exit 2
  fi
  left=$(squeue -h -j "$SLURM_JOB_ID" -o %L)          # [days-]hh:mm:ss, mm:ss, ss or UNLIMITED
  WALLTIME_S=$("$PYTHON" - "$left" "$MARGIN_S" <<'PY'
import sys
text, margin = sys.argv[1].strip(), float(sys.argv[2])
if not text[:1].isdigit():          # UNLIMITED, NOT_SET, INVALID: no limit to stop for
    print("inf")
    sys.exit(0)
days, _, clock = text.rpartition("-")
parts = [float(p) for p in clock.split(":")]
seconds = sum(v * 60 ** k for k, v in enumerate(reversed(parts))) + 86400 * float(days or 0)
if seconds <= margin:
    sys.exit(f"fracsph-20cm: {seconds:.0f} s left, under MARGIN_S = {margin:.0f} s")
print(f"{seconds - margin:.0f}")
PY
)
fi

restart=()
if compgen -G "out/checkpoints/checkpoint_*.h5" >/dev/null; then
  restart=(--restart latest)
fi
limit=()
if [ "$WALLTIME_S" != "inf" ]; then
  limit=(--walltime "$WALLTIME_S")
fi
echo "fracsph-20cm: job $count of the chain ($job): ${restart[*]:-from the start}, wall-time budget $WALLTIME_S s"
rc=0
# shellcheck disable=SC2086
$MPIRUN fracsph-run case.json -o out ${limit[@]+"${limit[@]}"} ${restart[@]+"${restart[@]}"} 2>&1 | tee "$log" || rc=$?
if [ "$rc" -ne 0 ]; then
  echo "fracsph-20cm: fracsph-run exited $rc (see $RUN_DIR/$log); not resubmitting" >&2
  exit "$rc"
fi
if grep -q ": done, " "$log"; then
  echo "fracsph-20cm: done after $count job(s); results in $RUN_DIR/out"
  exit 0
fi
if grep -q "continue with --restart latest" "$log"; then
  if [ -z "$self" ]; then
    echo "fracsph-20cm: stopped for the wall time; submit this script again to continue (FRACSPH_SBATCH unset)" >&2
    exit 0
  fi
  # The next job as this one: its nodes, tasks, time limit, account and partition; the
  # OpenMP threads of its own allocation unless the user set them.
  next=()
  [ -n "${SLURM_JOB_NUM_NODES:-}" ] && next+=(--nodes="$SLURM_JOB_NUM_NODES")
  [ -n "${SLURM_NTASKS:-}" ] && next+=(--ntasks="$SLURM_NTASKS")
  [ -n "${SLURM_JOB_ID:-}" ] && next+=(--time="$(squeue -h -j "$SLURM_JOB_ID" -o %l)")
  [ -n "${SLURM_JOB_ACCOUNT:-}" ] && next+=(--account="$SLURM_JOB_ACCOUNT")
  [ -n "${SLURM_JOB_PARTITION:-}" ] && next+=(--partition="$SLURM_JOB_PARTITION")
  echo "fracsph-20cm: stopped for the wall time with a checkpoint; submitting $self ${next[*]:-}"
  if [ -z "$user_omp" ]; then
    env -u OMP_NUM_THREADS sbatch ${next[@]+"${next[@]}"} "$self"
  else
    sbatch ${next[@]+"${next[@]}"} "$self"
  fi
  exit 0
fi
echo "fracsph-20cm: fracsph-run neither finished nor checkpointed (see $RUN_DIR/$log); not resubmitting" >&2
exit 1
