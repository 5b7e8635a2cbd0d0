"""Scene-given PETSc options: push under the solver prefix, detect unused ones."""

import ctypes

import numpy as np
from petsc4py import PETSc

from ..option_rules import PREFIX


class ScopedOptions:
    """Insert options under ``prefix`` for the life of a ``with`` block.

    Options already in the database (from the command line or
    ``PETSC_OPTIONS``) win over the scene's; only what was inserted here is
    removed afterwards (the DOLFINx ``LinearProblem`` pattern).
    """

    def __init__(self, options, prefix=PREFIX):
        self.options = dict(options)
        self.prefix = prefix
        self.inserted = []

    def __enter__(self):
        database = PETSc.Options()
        for name, value in self.options.items():
            full = self.prefix + name
            if not database.hasName(full):
                database[full] = value
                self.inserted.append(full)
        return self

    def __exit__(self, *exc):
        database = PETSc.Options()
        for full in self.inserted:
            database.delValue(full)
        return False


def _petsc_library():
    """The PETSc library that petsc4py loaded (found in the process's maps)."""
    from ..envcheck import loaded_libraries

    paths = loaded_libraries(r"^libpetsc(_[A-Za-z0-9]+)*\.(so|dylib)")  # Debian: libpetsc_real.so
    return ctypes.CDLL(paths[0]) if paths else None


def unused_options(prefix=PREFIX):
    """Names (without dash) of options under ``prefix`` that PETSc never read.

    Uses ``PetscOptionsLeftGet``, which petsc4py does not wrap.  Returns
    ``None`` if the PETSc library cannot be found.  Not collective.
    """
    library = _petsc_library()
    if library is None:
        return None
    int_type = ctypes.c_int64 if np.dtype(PETSc.IntType).itemsize == 8 else ctypes.c_int32
    count = int_type(0)
    names = ctypes.POINTER(ctypes.c_char_p)()
    values = ctypes.POINTER(ctypes.c_char_p)()
    if library.PetscOptionsLeftGet(
        None, ctypes.byref(count), ctypes.byref(names), ctypes.byref(values)
    ):
        return None
    left = [names[i].decode() for i in range(count.value)]
    library.PetscOptionsLeftRestore(
        None, ctypes.byref(count), ctypes.byref(names), ctypes.byref(values)
    )
    return [name for name in left if name.startswith(prefix)]
