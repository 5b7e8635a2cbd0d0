"""One BLAS thread per MPI rank by default.

Under ``mpirun`` every rank is already a process on its own core; a BLAS
library that starts a thread pool per rank oversubscribes the cores (measured
here: OpenBLAS spent 28.7 s of CPU for 21.7 s wall on one rank at 2048^2 and
starved two-rank runs).  When the process was started by an MPI launcher with
more than one rank and the user has set none of the thread variables, they
are set to 1 before numpy (and its BLAS) loads: this module is imported first
by ``contactpetsc/__init__.py``.  Setting any of them yourself (e.g.
``OPENBLAS_NUM_THREADS=4``) keeps your choice for all of them; importing numpy
before contactpetsc leaves the BLAS as it was started.
"""

import os

THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
)
# world sizes that MPICH (hydra, PMI), Open MPI and Slurm's launchers put into the environment
LAUNCHER_SIZES = (
    "PMI_SIZE",
    "OMPI_COMM_WORLD_SIZE",
    "PMIX_SIZE",
    "MPI_LOCALNRANKS",
    "SLURM_NTASKS",
)


def launcher_world_size(environ=os.environ):
    """The number of ranks an MPI launcher announced, or 1."""
    for name in LAUNCHER_SIZES:
        try:
            return max(1, int(environ[name]))
        except (KeyError, ValueError):
            continue
    return 1


def pin_threads(environ=os.environ):
    """Set the BLAS/OpenMP thread variables to 1 under a multi-rank launch, unless the user set one.

    Returns what was decided (for ``contactpetsc info``).
    """
    if launcher_world_size(environ) <= 1:
        return "not under a multi-rank MPI launch: the BLAS keeps its own thread count"
    chosen = [name for name in THREAD_VARIABLES if name in environ]
    if chosen:
        return f"set by the user: {', '.join(f'{name}={environ[name]}' for name in chosen)}"
    for name in THREAD_VARIABLES:
        environ[name] = "1"
    return "one BLAS thread per rank (contactpetsc's default under MPI)"


DECISION = pin_threads()
