"""Environment self-check: versions, and one MPI library for everything.

mpi4py, PETSc (through petsc4py) and mpi4py-fft must all use the same MPI
library; two different ones in one process (e.g. a pip ``mpich`` wheel next
to the system MPICH) give wrong answers or hangs.  The check lists the MPI
libraries mapped into this process after importing all of them.
"""
import os
import re
import shutil

from .allocator import DECISION as ALLOCATOR
from .errors import EnvironmentCheckError
from .threads import DECISION as BLAS_THREADS


def _output_mode():
    from .io.xdmf import output_mode

    return output_mode()


# the core library of MPICH (libmpich.so), Open MPI (libmpi.so) and vendors
# built on them (Intel MPI, Cray MPICH: libmpi*.so)
_MPI_LIBRARY = re.compile(r"^lib(mpi|mpich)(_[a-z]+)?\.so(\.\d+)*$")


def loaded_libraries(pattern, maps="/proc/self/maps"):
    """Real paths of the shared libraries mapped into this process whose file
    name matches the regular expression ``pattern`` (None if unknown)."""
    pattern = re.compile(pattern) if isinstance(pattern, str) else pattern
    found = set()
    try:
        with open(maps) as stream:
            for line in stream:
                parts = line.split()
                if len(parts) >= 6 and pattern.match(os.path.basename(parts[5])):
                    found.add(os.path.realpath(parts[5]))
    except OSError:
        return None
    return sorted(found)


def loaded_mpi_libraries(maps="/proc/self/maps"):
    """Real paths of the MPI core libraries mapped into this process."""
    return loaded_libraries(_MPI_LIBRARY, maps)


# each MPI's own launcher before the plain ``mpiexec``, which Debian's alternatives switch to whichever MPI
# was installed last (installing Open MPI's packages points it away from a source stack's MPICH)
LAUNCHERS = (("Open MPI", ("mpiexec.openmpi", "mpirun.openmpi")), ("MPICH", ("mpiexec.mpich", "mpiexec.hydra")))


def mpi_launcher(library_version=None, environ=os.environ, which=shutil.which):
    """The ``mpiexec`` of the MPI this process uses: ``CONTACTPETSC_MPIEXEC`` if set, else that MPI's own
    launcher (:data:`LAUNCHERS`, found on ``PATH``), else ``mpiexec``."""
    if environ.get("CONTACTPETSC_MPIEXEC"):
        return environ["CONTACTPETSC_MPIEXEC"]
    if library_version is None:
        from mpi4py import MPI

        library_version = MPI.Get_library_version()
    for vendor, names in LAUNCHERS:
        if vendor in library_version:
            for name in names:
                path = which(name)
                if path:
                    return path
    return which("mpiexec") or "mpiexec"


def environment_report():
    """Versions and the MPI check as a dict. Imports the whole stack."""
    import h5py
    import meshio
    import mpi4py
    import numpy
    import petsc4py
    import scipy
    from mpi4py import MPI
    from petsc4py import PETSc

    from ._version import __version__

    report = {
        "contactpetsc": __version__,
        "python": ".".join(map(str, __import__("sys").version_info[:3])),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "h5py": h5py.__version__,
        "meshio": meshio.__version__,
        "mpi4py": mpi4py.__version__,
        "petsc4py": petsc4py.__version__,
        "petsc": "{}.{}.{}".format(*PETSc.Sys.getVersion()),
        "mpi_library_version": MPI.Get_library_version().strip().splitlines()[0],
        "mpi_launcher": mpi_launcher(MPI.Get_library_version()),
        "mpi_ranks": MPI.COMM_WORLD.Get_size(),
        "blas_threads": BLAS_THREADS,
        "allocator": ALLOCATOR,
        "parallel_output": _output_mode(),
    }
    try:
        import mpi4py_fft

        report["mpi4py_fft"] = mpi4py_fft.__version__
    except ImportError as error:
        report["mpi4py_fft"] = f"missing ({error})"
    report["mpi_libraries_loaded"] = loaded_mpi_libraries()
    return report


def check_environment():
    """Raise :class:`EnvironmentCheckError` unless exactly one MPI library is loaded."""
    report = environment_report()
    libraries = report["mpi_libraries_loaded"]
    if libraries is not None and len(libraries) != 1:
        raise EnvironmentCheckError(
            f"expected exactly one MPI library in the process, found {len(libraries)}: "
            f"{', '.join(libraries) or 'none'}; rebuild mpi4py, PETSc and petsc4py against one MPI "
            f"(README, 'Installation')")
    if str(report["mpi4py_fft"]).startswith("missing"):
        raise EnvironmentCheckError(f"mpi4py-fft is {report['mpi4py_fft']}")
    return report
