"""The tangential influence operator: the relative tangential surface displacement of the two
bodies per unit traction, a 2 x 2 block of scalar operators (issue 26).

``u_x = A_xx q_x + A_xy q_y`` and ``u_y = A_xy q_x + A_yy q_y`` with the blocks of
:class:`~contactpetsc.influence.kernels.TangentialKernel`; each block is an FFT (or dense)
operator of its own, the three FFT blocks sharing one work buffer.  At ``nu = 0`` the coupling
block vanishes and ``A_xx = A_yy``: one block serves both components.  The matrix is symmetric
and positive definite on a uniform blanket (Cerruti's displacements derive from the elastic
energy).

Tractions and displacements are arrays of shape ``(2, local_size)`` (x and y components of the
rows of the blanket this rank owns).
"""

import numpy as np

from .dense import DenseInfluence
from .fft import FFTInfluence
from .kernels import TangentialKernel

KINDS = ("dense", "fft")


class TangentialInfluence:
    """``u = A q`` for the traction ``q`` on the local rows, both components. Collective.

    Parameters
    ----------
    kind : str
        ``"fft"`` or ``"dense"``.
    grid : Grid
        A uniform blanket.
    comm : mpi4py.MPI.Comm
    shear_modulus, poisson_ratio : float
        The combined ``G`` (MPa) and ``nu`` (:func:`~contactpetsc.materials.combined_shear_modulus`,
        :func:`~contactpetsc.materials.combined_poisson_ratio`).
    """

    def __init__(self, kind, grid, comm, shear_modulus, poisson_ratio):
        if kind not in KINDS:
            raise ValueError(f"unknown operator kind {kind!r}; allowed: {KINDS}")
        if not grid.is_uniform:
            raise ValueError("the tangential operator needs a uniform blanket")
        self.name = kind
        self.grid = grid
        self.comm = comm
        self.poisson_ratio = float(poisson_ratio)

        def block(component, share=None):
            kernel = TangentialKernel(shear_modulus, poisson_ratio, component)
            if kind == "dense":
                return DenseInfluence(grid, comm, kernel)
            return FFTInfluence(grid, comm, kernel, share_buffers_with=share)

        self.xx = block("xx")
        coupled = self.poisson_ratio != 0.0
        self.yy = block("yy", self.xx) if coupled else self.xx
        self.xy = block("xy", self.xx) if coupled else None
        self.layout = self.xx.layout
        self.matvec_count = 0
        self._work = np.empty(self.layout.local_shape) if coupled else None

    @property
    def blocks(self):
        """The distinct scalar operators."""
        return [self.xx] if self.xy is None else [self.xx, self.yy, self.xy]

    @property
    def diagonal(self):
        """``A_xx`` and ``A_yy`` at a patch on itself, mm/MPa."""
        return self.xx.self_influence, self.yy.self_influence

    def apply(self, traction, out=None):
        """The displacement of both components for a traction ``(2, local_size)``. Collective."""
        traction = np.asarray(traction, dtype=float)
        shape = (2, self.layout.local_size)
        if traction.size != 2 * self.layout.local_size:
            raise ValueError(
                f"traction has {traction.size} values on this rank, the layout owns {shape}"
            )
        traction = traction.reshape(shape)
        out = np.empty(shape) if out is None else out
        local = self.layout.local_shape
        self.matvec_count += 1
        self.xx.apply(traction[0], out=out[0].reshape(local))
        self.yy.apply(traction[1], out=out[1].reshape(local))
        if self.xy is not None:
            work = self._work
            self.xy.apply(traction[1], out=work)
            out[0] += work.ravel()
            self.xy.apply(traction[0], out=work)
            out[1] += work.ravel()
        return out

    def precondition(self, residual, out=None):
        """The inverse of each diagonal block's padded circulant applied to its component (the
        Fourier preconditioner of the normal problem, per component). Collective."""
        out = np.empty_like(residual) if out is None else out
        local = self.layout.local_shape
        for k, block in enumerate((self.xx, self.yy)):
            if isinstance(block, FFTInfluence):
                block.solve_circulant(residual[k], out=out[k].reshape(local))
            else:
                out[k] = residual[k] / block.self_influence
        return out
