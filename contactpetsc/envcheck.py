"""Environment self-check: the stack, versions, and one MPI library for everything.

mpi4py, PETSc (through petsc4py), mpi4py-fft and an MPI build of h5py must
all use the same MPI library; two different ones in one process (e.g. a pip
``mpich`` wheel next to the system MPICH, or Debian's Open MPI packages next
to a source-built MPICH stack) give wrong answers or hangs.  The check lists
the MPI library each component links (``ldd`` of its extension module: also
what a component not loaded yet, such as Debian's MPI h5py on one rank,
would load) and the MPI libraries mapped into this process after importing
all of them.
"""

import glob
import os
import re
import shutil
import subprocess
import sys

from .allocator import DECISION as ALLOCATOR
from .errors import EnvironmentCheckError
from .threads import DECISION as BLAS_THREADS


def _output_mode():
    from .io.xdmf import output_mode

    return output_mode()


# the core library of MPICH (libmpich.so), Open MPI (libmpi.so) and vendors
# built on them (Intel MPI, Cray MPICH: libmpi*.so)
_MPI_LIBRARY = re.compile(r"^lib(mpi|mpich)(_[a-z]+)?\.so(\.\d+)*$")
# Open MPI's language bindings beside its core library (C++, Fortran, Java): part of the same MPI
_MPI_BINDINGS = re.compile(r"^libmpi_(cxx|mpifh|usempi[a-z0-9_]*|java)\.so")
# the file scripts/with-env leaves in the environment it made: which stack it is
STACK_FILE = "contactpetsc-stack"


def _core_mpi(paths):
    return (
        None
        if paths is None
        else [path for path in paths if not _MPI_BINDINGS.match(os.path.basename(path))]
    )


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
    """Real paths of the MPI core libraries mapped into this process (not Open MPI's bindings)."""
    return _core_mpi(loaded_libraries(_MPI_LIBRARY, maps))


def linked_mpi_libraries(path, run=subprocess.run):
    """Real paths of the MPI core libraries that the dynamic loader resolves for the shared object
    ``path`` (``ldd``, all dependencies), None if that cannot be told (no ``ldd``, not a shared
    object)."""
    try:
        completed = run(["ldd", path], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    if completed.returncode:
        return None
    found = set()
    for line in completed.stdout.splitlines():
        parts = line.split("=>")
        if len(parts) == 2 and _MPI_LIBRARY.match(parts[0].strip()):
            target = parts[1].split("(")[0].strip()
            if target and target != "not found":
                found.add(os.path.realpath(target))
    return _core_mpi(sorted(found))


def _extension(package, pattern):
    """The first extension module of an installed package matching ``pattern`` (a glob below it), or
    None."""
    import importlib.util

    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    for folder in spec.submodule_search_locations:
        found = sorted(glob.glob(os.path.join(folder, pattern)))
        if found:
            return found[0]
    return None


def component_mpi(run=subprocess.run):
    """``{component: MPI library}`` of the stack's compiled parts: the real path of the MPI core
    library each links, ``none`` (serial h5py), ``through mpi4py`` (mpi4py-fft), or ``unknown``.

    Read from the extension modules' files without importing them: a process that loads two MPIs may
    crash in PETSc's initialisation before any check could speak.
    """

    def linked(path):
        libraries = linked_mpi_libraries(path, run) if path else None
        if libraries is None:
            return "unknown"
        return ", ".join(libraries) or "none"

    report = {
        "mpi4py": linked(_extension("mpi4py", "MPI*.so")),
        "petsc": linked(
            _extension("petsc4py", "lib/PETSc*.so") or _extension("petsc4py", "lib/*/PETSc*.so")
        ),
    }
    # Debian's h5py holds a serial and an MPI build and imports the MPI one under a multi-rank
    # launch (its defs module declares all of HDF5: it links the HDF5 library, and that library the
    # MPI)
    h5_mpi = _extension("h5py._debian_h5py_mpi", "defs*.so")
    if h5_mpi:
        report["h5py"] = f"{linked(h5_mpi)} (Debian's MPI build, loaded under a multi-rank launch)"
    else:
        status = linked(_extension("h5py", "defs*.so"))
        report["h5py"] = "none (serial HDF5)" if status == "none" else status
    report["mpi4py_fft"] = "through mpi4py (its FFTW extension links no MPI)"
    return {f"mpi_of_{component}": library for component, library in report.items()}


def linked_check(report):
    """The message of components that link different MPI libraries (``report``:
    :func:`component_mpi`'s), or None."""
    linked = distinct_mpis(report)
    if len(linked) < 2:
        return None
    return (
        "the components link different MPI libraries, two of which would be loaded in one process: "
        + "; ".join(
            f"{', '.join(components)} -> {library}" for library, components in linked.items()
        )
        + "; use one stack's environment (scripts/with-env, CONTACTPETSC_STACK; README, "
        "'Installation')"
    )


def stack():
    """Which stack this environment is: what ``scripts/with-env`` recorded in it, else a guess from
    where petsc4py is installed."""
    try:
        with open(os.path.join(sys.prefix, STACK_FILE)) as stream:
            return stream.read().strip()
    except OSError:
        pass
    import petsc4py

    where = os.path.realpath(petsc4py.__file__)
    prefix = os.path.realpath(sys.prefix)
    if where.startswith(prefix + os.sep):
        return f"not made by scripts/with-env: petsc4py in this environment ({prefix})"
    return f"not made by scripts/with-env: petsc4py from {os.path.dirname(os.path.dirname(where))}"


def root_note(library_version, environ=os.environ, uid=None):
    """For Open MPI run as root: whether its launcher's two permissions are set (it refuses root
    without)."""
    uid = os.geteuid() if uid is None else uid
    if uid != 0 or "Open MPI" not in library_version:
        return None
    names = ("OMPI_ALLOW_RUN_AS_ROOT", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM")
    missing = [name for name in names if environ.get(name) != "1"]
    if not missing:
        return (
            "running as root: OMPI_ALLOW_RUN_AS_ROOT=1 and OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 are set"
        )
    return (
        "running as root: Open MPI's mpiexec refuses root unless OMPI_ALLOW_RUN_AS_ROOT=1 and "
        f"OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 (not set: {', '.join(missing)}; scripts/with-env sets "
        "them)"
    )


# each MPI's own launcher before the plain ``mpiexec``, which Debian's alternatives switch to
# whichever MPI was installed last (installing Open MPI's packages points it away from a source
# stack's MPICH)
LAUNCHERS = (
    ("Open MPI", ("mpiexec.openmpi", "mpirun.openmpi")),
    ("MPICH", ("mpiexec.mpich", "mpiexec.hydra")),
)


def mpi_launcher(library_version=None, environ=os.environ, which=shutil.which):
    """The ``mpiexec`` of the MPI this process uses: ``CONTACTPETSC_MPIEXEC`` if set, else that
    MPI's own launcher (:data:`LAUNCHERS`, found on ``PATH``), else ``mpiexec``."""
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


def launch_environment():
    """The environment for a job started from this process: Python's view of it (what the process
    started with, and its own changes), not the C environment, where Open MPI's singleton
    ``MPI_Init`` puts ``OMPI_*`` and ``PMIX_*`` variables that make an ``mpiexec`` started under
    them fail without a word."""
    return dict(os.environ)


def petsc_version():
    """The PETSc library's version, ``"major.minor.patch"``. Initialises PETSc (collective)."""
    from petsc4py import PETSc

    return "{}.{}.{}".format(*PETSc.Sys.getVersion())


def environment_report():
    """Versions and the MPI check as a dict. Imports the whole stack."""
    import h5py
    import meshio
    import mpi4py
    import numpy
    import petsc4py
    import scipy
    from mpi4py import MPI

    from ._version import __version__

    report = {
        "contactpetsc": __version__,
        "stack": stack(),
        "python": ".".join(map(str, sys.version_info[:3])),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "h5py": h5py.__version__,
        "meshio": meshio.__version__,
        "mpi4py": mpi4py.__version__,
        "petsc4py": petsc4py.__version__,
        "petsc": petsc_version(),
        "mpi_library_version": MPI.Get_library_version().replace("\0", "").strip().splitlines()[0],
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
    note = root_note(MPI.Get_library_version())
    if note:
        report["mpi_root"] = note
    report.update(component_mpi())
    report["mpi_libraries_loaded"] = loaded_mpi_libraries()
    return report


def distinct_mpis(report):
    """``{MPI core library: [components]}`` of a report's ``mpi_of_*`` entries that name a
    library."""
    libraries = {}
    for key, value in report.items():
        if key.startswith("mpi_of_") and value.startswith("/"):
            for library in value.split(" (")[0].split(", "):
                libraries.setdefault(library, []).append(key[len("mpi_of_") :])
    return libraries


def check_environment():
    """Raise :class:`EnvironmentCheckError` unless exactly one MPI library is loaded."""
    report = environment_report()
    message = linked_check(report)
    if message:
        raise EnvironmentCheckError(message)
    libraries = report["mpi_libraries_loaded"]
    if libraries is not None and len(libraries) != 1:
        raise EnvironmentCheckError(
            f"expected exactly one MPI library in the process, found {len(libraries)}: "
            f"{', '.join(libraries) or 'none'}; rebuild mpi4py, PETSc and petsc4py against one MPI "
            "(README, 'Installation')"
        )
    if str(report["mpi4py_fft"]).startswith("missing"):
        raise EnvironmentCheckError(f"mpi4py-fft is {report['mpi4py_fft']}")
    return report
