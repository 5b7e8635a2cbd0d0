"""The tangential influence operator: the relative tangential surface displacement of the two
bodies per unit traction, a 2 x 2 block of scalar operators (issue 26).

``u_x = A_xx q_x + A_xy q_y`` and ``u_y = A_xy q_x + A_yy q_y`` with the blocks of
:class:`~contactpetsc.influence.kernels.TangentialKernel`; each block is an FFT (or dense)
operator of its own.  The FFT product transforms each component once and combines the three
spectra in Fourier space (four transforms, as two scalar products, in the one padded buffer: the
two components' y-transforms in its halves, the x-transforms a block of columns at a time), and
the preconditioner inverts the 2 x 2 symbol there.  At ``nu = 0`` the coupling block vanishes and
``A_xx = A_yy``: one block serves both components.  On a periodic blanket the blocks are
circulants (:class:`~contactpetsc.influence.periodic.PeriodicFFTInfluence` of each block's
periodic spectrum), combined in their unpadded Fourier space the same way, and the
preconditioner is the symbol's pseudo-inverse: exact but for the zero mode, which no displacement
has (a rigid shift's mean).  The matrix is symmetric
and positive definite on a uniform blanket (Cerruti's displacements derive from the elastic
energy).

Tractions and displacements are arrays of shape ``(2, local_size)`` (x and y components of the
rows of the blanket this rank owns).
"""

import numpy as np
import scipy.fft
from mpi4py import MPI

from .dense import DenseInfluence
from .fft import FFTInfluence
from .kernels import TangentialKernel
from .periodic import PeriodicFFTInfluence

KINDS = ("dense", "fft")
# rows of the padded spectra combined at a time (bounds the temporaries)
SPECTRUM_ROWS = 64
# bytes of the two padded column blocks of a product in Fourier space
COLUMN_BYTES = 1 << 22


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
            if grid.periodic is not None:
                # one period: the circular convolution, each block its own transform buffer
                return PeriodicFFTInfluence(grid, comm, kernel)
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
        self._row_norm = None
        self._periodic = grid.periodic is not None
        self._spectral = coupled and (kind == "fft" or self._periodic)
        self._work = np.empty(self.layout.local_shape) if coupled and not self._spectral else None

    def coarse(self, grid):
        """The same bodies' operator on another blanket (nested iteration's coarse one), built
        once: a history's states solve on the same blankets."""
        if grid not in self._coarse:
            self._coarse[grid] = TangentialInfluence(
                self.name, grid, self.comm, self.shear_modulus, self.poisson_ratio
            )
        return self._coarse[grid]

    def release_work(self):
        """Let the padded work buffers go until the next product (a coarse level's between
        the states of a history): the blocks share one (periodic: ``xx``'s and ``yy``'s)."""
        if isinstance(self.xx, FFTInfluence):
            self.xx.release_work()
        elif self._periodic:
            self.xx.release_work()
            self.yy.release_work()

    @property
    def row_norm_bound(self):
        """A bound on the largest 2-norm of a row of the matrix ``[[A_xx, A_xy], [A_xy, A_yy]]``
        (mm/MPa), so that ``max |A d| <= row_norm_bound * |d|_2``: the sums of the squares of
        the ``xx`` (or ``yy``) and the ``xy`` offset tables (a row's coefficients are some of
        them) from their spectra, or the dense rows' own. Made once. Collective."""
        if self._row_norm is None:
            if isinstance(self.xx, (FFTInfluence, PeriodicFFTInfluence)):
                squares = max(self.xx.table_square_sum(), self.yy.table_square_sum())
                if self.xy is not None:
                    squares += self.xy.table_square_sum()
            else:
                rows = [np.sum(block.local_rows() ** 2, axis=1) for block in (self.xx, self.yy)]
                if self.xy is not None:
                    across = np.sum(self.xy.local_rows() ** 2, axis=1)
                    rows = [row + across for row in rows]
                largest = max(float(np.max(row, initial=0.0)) for row in rows)
                squares = self.comm.allreduce(largest, op=MPI.MAX)
            self._row_norm = float(np.sqrt(squares))
        return self._row_norm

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
            self._both_components(traction, out, inverse=False)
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

    def _both_components(self, field, out, inverse):
        """The 2 x 2 symbol (or its inverse) applied to both components: padded
        (:meth:`_in_fourier_space`) or periodic (:meth:`_in_periodic_space`). Collective."""
        if self._periodic:
            self._in_periodic_space(field, out, inverse)
        else:
            self._in_fourier_space(field, out, inverse)

    def _in_periodic_space(self, field, out, inverse):
        """As :meth:`_in_fourier_space` on a periodic blanket: each component's transform (in
        ``xx``'s and ``yy``'s buffers), the symbol combined a block of rows at a time (its
        inverse the pseudo-inverse: the zero mode, where the symbol vanishes, stays zero), each
        transformed back. Collective."""
        local = self.layout.local_shape
        first = self.xx.transform(field[0].reshape(local))
        second = self.yy.transform(field[1].reshape(local))
        for lo in range(0, first.shape[0], SPECTRUM_ROWS):
            rows = slice(lo, lo + SPECTRUM_ROWS)
            _combine(
                first[rows],
                second[rows],
                self.xx.spectrum[rows],
                self.yy.spectrum[rows],
                self.xy.spectrum[rows],
                inverse,
            )
        self.xx.transform_back(first, out[0].reshape(local))
        self.yy.transform_back(second, out[1].reshape(local))

    def _in_fourier_space(self, field, out, inverse):
        """``out`` = the padded circulant of the 2 x 2 symbol (or its inverse) applied to both
        components, in one padded buffer: each component's y-transforms in one half of it, then
        a block of columns at a time padded along x, transformed, combined and transformed back
        (the x-transforms of a column are independent of the others'). Collective."""
        local = self.layout.local_shape
        nx = self.grid.nx
        buffer = self.xx.work
        first, second = buffer[:nx], buffer[nx:]
        self.xx.transform_rows(field[0].reshape(local), first)
        self.xx.transform_rows(field[1].reshape(local), second)
        columns = buffer.shape[1]
        block = max(1, COLUMN_BYTES // (32 * nx))
        for lo in range(0, columns, block):
            hi = min(lo + block, columns)
            a = scipy.fft.fft(first[:, lo:hi], n=2 * nx, axis=0)
            b = scipy.fft.fft(second[:, lo:hi], n=2 * nx, axis=0)
            _combine(
                a,
                b,
                self.xx.spectrum[:, lo:hi],
                self.yy.spectrum[:, lo:hi],
                self.xy.spectrum[:, lo:hi],
                inverse,
            )
            first[:, lo:hi] = scipy.fft.ifft(a, axis=0, overwrite_x=True)[:nx]
            second[:, lo:hi] = scipy.fft.ifft(b, axis=0, overwrite_x=True)[:nx]
        self.xx.transform_rows_back(first, out[0].reshape(local))
        self.xx.transform_rows_back(second, out[1].reshape(local))

    def precondition(self, residual, out=None, diagonal=False):
        """The approximate inverse: the inverse of the padded circulant of the 2 x 2 symbol (with
        ``nu = 0`` of each component's), the normal problem's Fourier preconditioner carried to
        two components; the dense blocks' diagonal otherwise.  ``diagonal``: the inverse of the
        symbol's diagonal blocks alone (the ``xy`` coupling left out: at ``nu = 0.3`` its
        spectrum is 5 % of theirs), which saves the 2 x 2 inversion. Collective."""
        out = np.empty_like(residual) if out is None else out
        local = self.layout.local_shape
        if self._spectral:
            self._both_components(residual, out, inverse="diagonal" if diagonal else True)
            return out
        for k, block in enumerate((self.xx, self.yy)):
            if isinstance(block, (FFTInfluence, PeriodicFFTInfluence)):
                block.solve_circulant(residual[k], out=out[k].reshape(local))
            else:
                out[k] = residual[k] / block.self_influence
        return out

    def precondition_shifted(self, residual, shift, out=None):
        """The inverse of ``(A_xx + A_yy) / 2 + shift I`` for one scalar field ``(local_size,)``:
        the Fourier inverse of the mean of the two diagonal symbols plus ``shift`` (mm/MPa), its
        patches' own stiffness plus ``shift`` for dense blocks.  The stick-slip CG preconditions
        the rim's tangential direction with it, where the rim's curvature adds ``shift`` to the
        operator (:mod:`~contactpetsc.solver.stick_slip`).  Collective."""
        residual = np.asarray(residual, dtype=float).ravel()
        out = np.empty_like(residual) if out is None else out
        xx, yy = self.xx, self.yy
        if not isinstance(xx, (FFTInfluence, PeriodicFFTInfluence)):
            out[...] = residual / (0.5 * (xx.self_influence + yy.self_influence) + shift)
            return out
        local = self.layout.local_shape
        padded = xx.transform(residual.reshape(local))
        for lo in range(0, padded.shape[0], SPECTRUM_ROWS):
            hi = lo + SPECTRUM_ROWS
            symbol = xx.spectrum[lo:hi] + yy.spectrum[lo:hi]
            symbol *= 0.5
            symbol += shift
            padded[lo:hi] *= np.reciprocal(symbol, out=symbol)
        xx.transform_back(padded, out.reshape(local))
        return out


def _combine(a, b, xx, yy, xy, inverse):
    """``(a, b)`` <- the 2 x 2 symbol ``[[xx, xy], [xy, yy]]`` (or its inverse, or with
    ``inverse = "diagonal"`` that of its diagonal) times ``(a, b)``, in place, element by
    element."""
    if inverse == "diagonal":
        # a periodic symbol's zero mode: the pseudo-inverse's 0 (a product with the reciprocal is
        # numpy's complex division by a real, bit for bit, at half its cost)
        a *= _reciprocal(xx)
        b *= _reciprocal(yy)
        return
    if inverse:
        scale = _reciprocal(xx * yy - xy * xy)
        xx, yy, xy = yy * scale, xx * scale, -xy * scale
    across = xy * a
    a *= xx
    a += xy * b
    b *= yy
    b += across


def _reciprocal(values):
    """``1 / values``, 0 where ``values`` is 0 (a periodic symbol's zero mode: the
    pseudo-inverse)."""
    return np.divide(1.0, values, out=np.zeros_like(values), where=values != 0.0)
