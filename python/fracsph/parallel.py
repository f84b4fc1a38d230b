"""MPI for the Python front end: which communicator a run uses.

A script started by an MPI launcher (``mpirun -n 4 python case.py``, ``mpirun -n 4 fracsph run
case.json``) runs on mpi4py's ``COMM_WORLD`` without being told; a plain ``python case.py`` runs on
one rank and never initialises MPI. Pass ``comm=`` to ``fracsph.Simulation`` to choose another
communicator (a split one, or ``mpi4py.MPI.COMM_SELF`` for one rank per process).

Every rank builds the same scene and hands all particles to the engine; each keeps its share of
the fluid (recursive coordinate bisection over work) and every wall. ``sim.fluid.*`` are this
rank's particles; ``sim.gathered(...)`` collects every rank's, sorted by id, on rank 0. Output
frames and checkpoints are written once, by rank 0, in a layout that does not depend on the rank
count.
"""
from __future__ import annotations

import os
import shutil
import sys

from .errors import CaseError

_LAUNCHER_SIZE_VARIABLES = ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS")


def launched_ranks() -> int:
    """The number of ranks an MPI launcher started this process with (1 without a launcher)."""
    for var in _LAUNCHER_SIZE_VARIABLES:
        value = os.environ.get(var)
        if value and value.isdigit():
            return int(value)
    return 1


def world():
    """mpi4py's COMM_WORLD when started by an MPI launcher with more than one rank, else None."""
    if launched_ranks() <= 1:
        return None
    from mpi4py import MPI

    return MPI.COMM_WORLD if MPI.COMM_WORLD.Get_size() > 1 else None


def rank(comm) -> int:
    """This process's rank in `comm` (0 for None)."""
    return 0 if comm is None else comm.Get_rank()


def barrier(comm) -> None:
    if comm is not None:
        comm.Barrier()


def run_executable() -> str:
    """The path of the C++ front end, fracsph-run: installed next to this Python's executable by
    `pip install .`, else the first on PATH."""
    here = os.path.join(os.path.dirname(sys.executable), "fracsph-run")
    found = here if os.access(here, os.X_OK) else shutil.which("fracsph-run")
    if found is None:
        raise CaseError("fracsph-run was not found next to this Python or on PATH (pip install . installs it)",
                        key="fracsph-run", value=here, allowed="an installed fracsph-run")
    return found


def launch(ranks, command, threads=1):
    """(command, environment) that run `command` (a list) on `ranks` ranks with `threads` OpenMP
    threads each: under mpirun when ranks > 1 (oversubscribed, unbound, allowed as root, so it
    also runs on a small machine), as it is otherwise. For benchmarks and validation cases that
    run each rank count in its own job."""
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    if ranks <= 1:
        return list(command), env
    mpirun = shutil.which("mpirun")
    if mpirun is None:
        raise CaseError(f"{ranks} ranks need mpirun (apt-get install openmpi-bin)", key="ranks",
                        value=str(ranks), allowed="1 without mpirun")
    env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_hwloc_base_binding_policy="none")
    return [mpirun, "-n", str(ranks)] + list(command), env
