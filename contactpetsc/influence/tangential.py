"""The tangential influence operator: the relative tangential surface displacement of the two
bodies per unit traction, a 2 x 2 block of scalar operators (issue 26).

``u_x = A_xx q_x + A_xy q_y`` and ``u_y = A_xy q_x + A_yy q_y`` with the blocks of
:class:`~contactpetsc.influence.kernels.TangentialKernel`; each block is an FFT (or dense)
operator of its own.  The FFT product transforms each component once and combines the three
spectra in Fourier space (four transforms, as two scalar products; one more padded buffer), and
the preconditioner inverts the 2 x 2 symbol there.  At ``nu = 0`` the coupling block vanishes and
``A_xx = A_yy``: one block serves both components.  The matrix is symmetric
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
# rows of the padded spectra combined at a time (bounds the temporaries)
SPECTRUM_ROWS = 64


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
        self.shear_modulus = float(shear_modulus)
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
        self._coarse = {}
        # the inverse symbol's 1 / det, made at the first preconditioner application
        self._inverse_determinant = None
        self._spectral = coupled and kind == "fft"
        self._work = np.empty(self.layout.local_shape) if coupled and not self._spectral else None
        # the second padded spectrum of a product in Fourier space
        self._second = np.empty_like(self.xx.work) if self._spectral else None

    def coarse(self, grid):
        """The same bodies' operator on another blanket (nested iteration's coarse one), built
        once: a history's states solve on the same blankets."""
        if grid not in self._coarse:
            self._coarse[grid] = TangentialInfluence(
                self.name, grid, self.comm, self.shear_modulus, self.poisson_ratio
            )
        return self._coarse[grid]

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
        if self._spectral:
            self._in_fourier_space(traction, out, inverse=False)
            return out
        self.xx.apply(traction[0], out=out[0].reshape(local))
        self.yy.apply(traction[1], out=out[1].reshape(local))
        if self.xy is not None:
            work = self._work
            self.xy.apply(traction[1], out=work)
            out[0] += work.ravel()
            self.xy.apply(traction[0], out=work)
            out[1] += work.ravel()
        return out

    def _in_fourier_space(self, field, out, inverse):
        """``out`` = the padded circulant of the 2 x 2 symbol (or its inverse) applied to both
        components: each transformed once, combined a block of spectrum rows at a time.
        Collective."""
        local = self.layout.local_shape
        first = self._second
        first[...] = self.xx.transform(field[0].reshape(local))
        second = self.xx.transform(field[1].reshape(local))
        sxx, syy, sxy = self.xx.spectrum, self.yy.spectrum, self.xy.spectrum
        if inverse and self._inverse_determinant is None:
            self._inverse_determinant = 1.0 / (sxx * syy - sxy * sxy)
        for lo in range(0, first.shape[0], SPECTRUM_ROWS):
            hi = lo + SPECTRUM_ROWS
            a, b = first[lo:hi], second[lo:hi]
            xx, yy, xy = sxx[lo:hi], syy[lo:hi], sxy[lo:hi]
            if inverse:
                scale = self._inverse_determinant[lo:hi]
                xx, yy, xy = yy * scale, xx * scale, -xy * scale
            across = xy * a
            a *= xx
            a += xy * b
            b *= yy
            b += across
        self.xx.transform_back(first, out[0].reshape(local))
        self.xx.transform_back(second, out[1].reshape(local))

    def precondition(self, residual, out=None):
        """The approximate inverse: the inverse of the padded circulant of the 2 x 2 symbol (with
        ``nu = 0`` of each component's), the normal problem's Fourier preconditioner carried to
        two components; the dense blocks' diagonal otherwise. Collective."""
        out = np.empty_like(residual) if out is None else out
        local = self.layout.local_shape
        if self._spectral:
            self._in_fourier_space(residual, out, inverse=True)
            return out
        for k, block in enumerate((self.xx, self.yy)):
            if isinstance(block, FFTInfluence):
                block.solve_circulant(residual[k], out=out[k].reshape(local))
            else:
                out[k] = residual[k] / block.self_influence
        return out
