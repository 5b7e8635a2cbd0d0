"""PETSc glue: influence operators and the bordered contact system as Mats.

The contact system of one active-set step is eqs. (16) and (15) on the
active patches ``A``::

    [ M_AA   -s 1 ] [ p_A ]   [ -f_A      ]
    [ s w^T    0  ] [  t  ] = [ s P_N / S ]        delta = s t

with ``M = K1 F`` and ``s`` the self-influence of a patch (mm/MPa), which
puts the border on the scale of ``M``'s diagonal.  ``w_j`` is the force per
unit unknown on patch ``j`` (its area, or eq. (29) for singular edge
elements) divided by the mean patch area ``S``: 1 on a uniform blanket.  Inactive patches keep
their place in the vector (the layout is fixed across active-set steps) and
get the rows ``s p_i = 0``: the operator masks them, so one KSP and its work
vectors serve every step.
"""

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc


class _OperatorContext:
    """MatPython context applying an :class:`InfluenceOperator`."""

    def __init__(self, operator):
        self.operator = operator

    def mult(self, mat, x, y):
        y.array[:] = self.operator.apply(x.array_r).ravel()


def operator_mat(operator):
    """A shell PETSc matrix applying ``operator``. Collective."""
    n_local, n = operator.layout.local_size, operator.grid.size
    mat = PETSc.Mat().createPython(
        ((n_local, n), (n_local, n)), _OperatorContext(operator), comm=operator.comm
    )
    mat.setUp()
    return mat


class DenseProduct:
    """``out = A p`` with this rank's rows of ``A`` held in a PETSc ``MATDENSE`` (``MPIDENSE`` under
    MPI).

    ``rows``: shape ``(n_local, n)``.  Collective at construction and in a product.
    """

    def __init__(self, rows, n_local, n, comm):
        mat = PETSc.Mat().createDense(((n_local, n), (n_local, n)), comm=comm)
        mat.setUp()
        mat.getDenseArray()[:, :] = rows
        mat.assemble()
        self.mat = mat
        self._x, self._y = mat.createVecs()

    def __call__(self, pressure, out):
        self._x.array[:] = pressure.ravel()
        self.mat.mult(self._x, self._y)
        out.ravel()[:] = self._y.array_r


def system_sizes(operator):
    """Local and global sizes of the bordered system (``t`` on the last rank)."""
    comm = operator.comm
    last = comm.Get_rank() == comm.Get_size() - 1
    n_local = operator.layout.local_size + (1 if last else 0)
    return n_local, operator.grid.size + 1


class ContactSystem:
    """The bordered contact system as a MatPython context (see module doc).

    Parameters
    ----------
    operator : InfluenceOperator
    scale : float
        ``s``, mm/MPa.
    """

    def __init__(self, operator, scale):
        self.operator = operator
        self.scale = float(scale)
        self.comm = operator.comm
        self.n_local = operator.layout.local_size
        self.owns_approach = self.comm.Get_rank() == self.comm.Get_size() - 1
        self.active = np.ones(self.n_local, dtype=bool)
        self.load_weights = operator.load_factors().ravel() / operator.grid.patch_area
        self._sums = np.zeros(2)
        self._reduced = np.zeros(2)

    def set_active(self, active):
        """Set the local active mask (flat boolean array). Not collective."""
        self.active = np.asarray(active, dtype=bool).ravel().copy()

    def split(self, x_array):
        """``(p_local, t)`` from the local part of a system vector. Collective."""
        pressure = np.where(self.active, x_array[: self.n_local], 0.0)
        self._sums[0] = x_array[self.n_local] if self.owns_approach else 0.0
        self._sums[1] = 0.0
        self.comm.Allreduce(self._sums, self._reduced, op=MPI.SUM)
        return pressure, float(self._reduced[0])

    def mult(self, mat, x, y):
        xa, ya = x.array_r, y.array
        pressure = np.where(self.active, xa[: self.n_local], 0.0)
        self._sums[0] = xa[self.n_local] if self.owns_approach else 0.0
        self._sums[1] = np.dot(pressure, self.load_weights)
        self.comm.Allreduce(self._sums, self._reduced, op=MPI.SUM)
        t, load_sum = self._reduced
        displacement = self.operator.apply(pressure).ravel()
        ya[: self.n_local] = np.where(
            self.active, displacement - self.scale * t, self.scale * xa[: self.n_local]
        )
        if self.owns_approach:
            ya[self.n_local] = self.scale * load_sum

    def mat(self):
        """The PETSc shell matrix. Collective."""
        sizes = system_sizes(self.operator)
        mat = PETSc.Mat().createPython((sizes, sizes), self, comm=self.comm)
        mat.setUp()
        return mat


class FourierPreconditioner:
    """Right preconditioner of the contact system (a MatPython PC context).

    On the active patches it applies the Fourier preconditioner
    (:class:`~contactpetsc.influence.fourier.FourierInverse`) to the masked
    residual; the inactive rows and the approach row (entries of size ``s``)
    are scaled by ``1/s``.

    Parameters
    ----------
    system : ContactSystem
    inverse : FourierInverse
        For the same kernel on the same grid.
    """

    def __init__(self, system, inverse):
        self.system = system
        self.inverse = inverse

    def apply(self, pc, r, z):
        system = self.system
        n = system.n_local
        ra, za = r.array_r, z.array
        masked = np.where(system.active, ra[:n], 0.0)
        approximation = self.inverse.apply(masked).ravel()
        za[:n] = np.where(system.active, approximation, ra[:n] / system.scale)
        if system.owns_approach:
            za[n] = ra[n] / system.scale


def assemble_system(dense_operator, active, scale):
    """The bordered system of one step assembled as a PETSc dense matrix.

    For the direct (LU) solve with the dense operator.  Inactive rows and
    columns become ``s`` on the diagonal.  Collective.
    """
    comm = dense_operator.comm
    n_local, n = system_sizes(dense_operator)
    rows = dense_operator.layout.local_size
    active = np.asarray(active, dtype=bool).ravel()
    active_global = np.concatenate(comm.allgather(active))
    weights = dense_operator.load_factors().ravel() / dense_operator.grid.patch_area
    weights_global = np.concatenate(comm.allgather(weights))
    mat = PETSc.Mat().createDense(((n_local, n), (n_local, n)), comm=comm)
    mat.setUp()
    block = mat.getDenseArray()
    # the rows already assembled in the operator, not recomputed from the kernel
    block[:rows, :-1] = dense_operator.petsc_mat().getDenseArray() * active_global[None, :]
    block[:rows, -1] = -scale
    block[:rows][~active] = 0.0
    start = dense_operator.layout.row_start * dense_operator.grid.ny
    inactive = np.flatnonzero(~active)
    block[inactive, start + inactive] = scale
    if n_local > rows:
        block[rows, :-1] = scale * active_global * weights_global
        block[rows, -1] = 0.0
    mat.assemble()
    return mat
