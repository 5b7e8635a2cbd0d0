"""contactpetsc: non-Hertzian elastic contact on PETSc.

Units: lengths in mm, forces in N, stresses in MPa (N/mm^2).

    >>> import contactpetsc
    >>> scene = contactpetsc.load_scene("configs/hertz.toml")
    >>> result = contactpetsc.solve(scene)
    >>> result.summary.normal.max_pressure

PETSc is imported on first use, so that the command line can initialise it
with its options first.
"""

# first, before numpy loads its BLAS: one BLAS thread per rank under mpirun (see threads.py)
from . import threads  # noqa: F401  isort: skip

# large arrays are returned to the system when freed (see allocator.py)
from . import allocator  # noqa: F401  isort: skip
from ._version import __version__
from .errors import (
    BlanketTooSmallError,
    ContactPetscError,
    ConvergenceError,
    EnvironmentCheckError,
    SceneError,
)
from .scene import load_scene, scene_from_dict, scene_from_text


def solve(scene, comm=None, monitor=None, progress=None, plan=None):
    """Solve ``scene`` (see :func:`contactpetsc.solver.solve`). Collective."""
    from .solver import solve as _solve

    return _solve(scene, comm=comm, monitor=monitor, progress=progress, plan=plan)


def write_result(result, settings=None, progress=None):
    """Write the outputs of ``result`` (see :func:`contactpetsc.io.write_result`). Collective.

    With a ``[subsurface]`` table and XDMF output this writes the volume file
    of the stresses under the surface too (the solve computed them).
    """
    from .io import write_result as _write

    return _write(result, settings, progress)


__all__ = [
    "__version__",
    "load_scene",
    "scene_from_text",
    "scene_from_dict",
    "solve",
    "write_result",
    "ContactPetscError",
    "SceneError",
    "ConvergenceError",
    "BlanketTooSmallError",
    "EnvironmentCheckError",
]
