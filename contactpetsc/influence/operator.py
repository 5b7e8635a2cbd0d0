"""The interface shared by the dense and FFT influence operators."""

import numpy as np

from ..grid import RowLayout


class InfluenceOperator:
    """Surface displacement ``u = K p`` of a pressure field on a blanket.

    ``K`` is the matrix of a :class:`~contactpetsc.influence.kernels.ContactKernel`
    at the centre-to-centre offsets: ``K1 F`` (eqs. (9), (13)) without
    friction, ``K1 F + K2 F'`` (eqs. (23)-(24)) with it.  Pressures and
    displacements are the rows of the blanket that this rank owns
    (:class:`~contactpetsc.grid.RowLayout`), shape ``(row_count, ny)`` or
    flat; ``u`` is the change of the gap (mm).

    Subclasses implement ``_apply`` (no checks); the public :meth:`apply`
    checks its input, as scipy's ``LinearOperator.matvec`` does, and counts
    the product (``matvec_count``).  :meth:`petsc_mat` wraps any operator
    in a PETSc shell matrix (an assembled operator returns its own Mat);
    :attr:`symmetric` says whether ``K`` equals its transpose.  Every
    operator passes one contract test (``tests/test_operator_contract.py``:
    equality with an independently assembled matrix, the symmetry claimed,
    the PETSc Mat's product, the counter).

    Parameters
    ----------
    grid : Grid
    comm : mpi4py.MPI.Comm
    kernel : ContactKernel
        ``kernel(offset_x, offset_y, half_x, half_y)`` in mm/MPa, with an
        ``is_even`` attribute.
    """

    name = "abstract"

    def __init__(self, grid, comm, kernel):
        self.grid = grid
        self.comm = comm
        self.layout = RowLayout.for_comm(grid, comm)
        self.kernel = kernel
        self.matvec_count = 0

    @property
    def symmetric(self):
        """True when ``K = K^T``: an even kernel on a uniform blanket (the source patch's sides are
        the field's). The constrained CG needs it."""
        return bool(self.kernel.is_even and self.grid.is_uniform)

    @property
    def self_influence(self):
        """Displacement at a patch centre per unit pressure on a mean-sized patch, mm/MPa."""
        return float(self.kernel(0.0, 0.0, self.grid.half_x, self.grid.half_y))

    def load_factors(self):
        """Force on each local patch per unit of its unknown, shape ``(row_count, ny)``, mm^2.

        The patch area for piecewise-constant pressure; the equilibrium row
        of the contact system is ``sum_j load_factor_j p_j = P_N``.
        """
        return self.grid.areas(self.layout.rows)

    def preconditioner_scale(self):
        """Local factors applied after the Fourier preconditioner's inverse (flat), or None for
        1."""
        return None

    def pressure_factors(self):
        """Pressure at the patch centres per unit unknown, shape ``(ny,)``, or None for 1."""
        return None

    def apply(self, pressure, out=None):
        """Displacement (mm) of the local rows for a pressure (MPa). Collective.

        Parameters
        ----------
        pressure : array_like
            Local rows, shape ``(row_count, ny)`` or ``(row_count * ny,)``.
        out : numpy.ndarray, optional
            Where to write the result, shape ``(row_count, ny)``.
        """
        pressure = np.asarray(pressure, dtype=float)
        if pressure.size != self.layout.local_size:
            raise ValueError(
                f"pressure has {pressure.size} values on this rank, the layout owns "
                f"{self.layout.local_size}"
            )
        if out is None:
            out = np.empty(self.layout.local_shape)
        self.matvec_count += 1
        self._apply(pressure.reshape(self.layout.local_shape), out)
        return out

    def _apply(self, pressure, out):
        raise NotImplementedError

    def petsc_mat(self):
        """The operator as a PETSc matrix of size ``nx*ny``: a shell matrix applying it.
        Collective."""
        from .petsc import operator_mat

        return operator_mat(self)
