"""The matrix-free influence operator: a zero-padded FFT convolution.

``u_i = sum_j T(i - j) p_j`` is a discrete linear (not periodic) convolution
of the pressure with the offset table ``T`` of the kernel.  Padding both
axes to twice the blanket turns it into a circular convolution, applied by
FFT with the kernel's spectrum computed once.

The transforms are pruned: the padded rows of zeros are never transformed.
Per matvec (``nx * ny`` blanket, spectra of shape ``(2 nx, ny + 1)``):

1. real FFT along y of the ``nx`` data rows, padded to ``2 ny``;
2. global transpose (mpi4py-fft ``Pencil`` transfer) to x-aligned columns;
3. complex FFT along x padded to ``2 nx``, product with the kernel
   spectrum, inverse FFT, keep the first ``nx`` rows;
4. transpose back and inverse real FFT along y, keep the first ``ny``.

The serial 1-D transforms are scipy.fft's; mpi4py-fft supplies the
distributed transpose (an ``Alltoallw`` with subarray types).  On one rank
the transposes are skipped.
"""

import numpy as np
import scipy.fft

from .operator import InfluenceOperator
from .transpose import StreamedTranspose

# bytes of a block of rows of the y-transforms (bounds their temporary arrays, independent of the
# grid)
BLOCK_BYTES = 1 << 21


def row_block(ny):
    """Rows per block of the y-transforms of rows of ``ny`` values (padded to ``2 ny``, complex
    out)."""
    return max(1, BLOCK_BYTES // (16 * (ny + 1)))


def _padded_offsets(count, spacing):
    """Offsets of the circular (wrap-around) layout of a padded axis.

    Index ``m`` of ``2 count`` holds offset ``m`` for ``m < count`` and
    ``m - 2 count`` for ``m > count``; index ``count`` is never reached by a
    linear convolution of ``count`` points and holds offset ``count`` (any
    value would do; this one keeps the table even).
    """
    m = np.arange(2 * count)
    return np.where(m <= count, m, m - 2 * count) * spacing


class _Workspace:
    """The padded work buffer of the operators on one grid: made when first used, released
    between solves (:meth:`FFTInfluence.release_work`)."""

    def __init__(self, shape):
        self.shape = shape
        self._buffer = None

    @property
    def buffer(self):
        if self._buffer is None:
            self._buffer = np.empty(self.shape, dtype=complex)
        return self._buffer

    def release(self):
        self._buffer = None


class FFTInfluence(InfluenceOperator):
    """The kernel applied by zero-padded FFT convolution (see module doc).

    Collective on ``comm`` at construction and in :meth:`apply`.  Memory per
    rank: the kernel spectrum ``2 nx * (ny + 1) / P`` values (real when the
    kernel is even in x and y, as the frictionless one is; complex with
    friction, which adds no transform) and the padded work array of that
    size; the transposes between ranks stream blocks of rows
    (:class:`~contactpetsc.influence.transpose.StreamedTranspose`).
    """

    name = "fft"

    def __init__(self, grid, comm, kernel, share_buffers_with=None):
        super().__init__(grid, comm, kernel)
        nx, ny = grid.shape
        self._n_freq_y = ny + 1
        self._data = StreamedTranspose(comm, (nx, self._n_freq_y), row_block(ny))
        layout = self.layout
        if (self._data.row_start, self._data.row_count) != (layout.row_start, layout.row_count):
            raise RuntimeError("the transpose's row distribution differs from the layout's")
        self._serial = comm.Get_size() == 1
        # an even kernel has a real spectrum, an odd one (the Cerruti term alone) an imaginary one:
        # either is stored as one real array. Without a kernel (kernel=None) the operator is a
        # padded transform pair (transform, transform_back, work) for callers with spectra of their
        # own
        self._imaginary = kernel is not None and kernel.is_odd
        self.spectrum = self._kernel_spectrum() if kernel is not None else None
        other = share_buffers_with
        if other is not None and other.grid == grid and other.comm is comm:
            # products of two operators on one grid never overlap: one work buffer
            self._workspace = other._workspace
            return
        # the x-transform works in place in one padded buffer, whose first half the
        # transposes fill (and read) a block of rows at a time
        self._workspace = _Workspace((2 * nx, self._data.col_count))

    def _kernel_spectrum(self):
        """2-D spectrum of the padded kernel, x-aligned columns of this rank. Collective.

        Real when the kernel is even, the imaginary part alone when it is odd
        (half the memory and a cheaper product), else complex.
        """
        grid = self.grid
        nx, ny = grid.shape
        offsets_y = _padded_offsets(ny, grid.patch_size_y)

        # the field point is at padded index 0 and the source at m: the
        # circular convolution u_i = sum_j k[i - j] p_j takes offset -(m)
        def rows(first, offsets_x):
            block = self.kernel(-offsets_x[:, None], -offsets_y[None, :], grid.half_x, grid.half_y)
            if self._imaginary:
                # the padded indices nx (x) and ny (y) are their own mirror images and never reached
                # by a linear convolution: 0 there makes the table exactly odd, its spectrum
                # imaginary
                block[:, ny] = 0.0
                block[first + np.arange(block.shape[0]) == nx, :] = 0.0
            return block

        cols_hat = np.empty((2 * nx, self._data.col_count), dtype=complex)
        self._table_transform(rows, cols_hat)
        if self.kernel.is_even:
            return np.ascontiguousarray(cols_hat.real)
        return np.ascontiguousarray(cols_hat.imag) if self._imaginary else cols_hat

    def _table_transform(self, rows, out):
        """``out`` = the 2-D transform of a padded table, x-aligned columns of this rank.
        Collective.

        ``rows(first, offsets_x)`` returns the real rows ``first ..`` of the
        ``2 nx x 2 ny`` padded table whose x-offsets are ``offsets_x`` (the
        circular layout, :func:`_padded_offsets`); each rank makes its own
        rows a block at a time, transforms them along y and sends them on.
        """
        grid = self.grid
        nx, ny = grid.shape
        padded = StreamedTranspose(self.comm, (2 * nx, self._n_freq_y), row_block(ny))
        if (padded.col_start, padded.col_count) != (self._data.col_start, self._data.col_count):
            raise RuntimeError("kernel and data spectra are distributed differently")
        offsets_x = _padded_offsets(nx, grid.patch_size_x)[
            padded.row_start : padded.row_start + padded.row_count
        ]

        def rows_hat(lo, hi):
            return scipy.fft.rfft(rows(padded.row_start + lo, offsets_x[lo:hi]), axis=1)

        if self.comm.Get_size() == 1:
            for lo in range(0, len(offsets_x), row_block(ny)):
                hi = min(lo + row_block(ny), len(offsets_x))
                out[lo:hi] = rows_hat(lo, hi)
        else:
            padded.forward(rows_hat, out)
        self._fft_in_place(out)

    def table_square_sum(self):
        """The sum of the squares of the padded offset table (Parseval on the kernel's spectrum):
        at least the sum of the squares of any row of the operator's matrix. Collective."""
        nx, ny = self.grid.shape
        columns = self._data.col_start + np.arange(self._data.col_count)
        # the real transform along y keeps ny + 1 of 2 ny frequencies: the others mirror these
        weights = np.where((columns == 0) | (columns == ny), 1.0, 2.0)
        local = float(np.sum(np.abs(self.spectrum) ** 2 * weights)) / (4.0 * nx * ny)
        return self.comm.allreduce(local)

    @property
    def work(self):
        """The padded work buffer, complex ``(2 nx, col_count)`` (overwritten by every product;
        made at the first use after :meth:`release_work`)."""
        return self._workspace.buffer

    def release_work(self):
        """Let the work buffer go (shared: for every operator that shares it) until the next
        product: a coarse level's between its solves."""
        self._workspace.release()

    def _apply(self, pressure, out):
        self._convolve(pressure, out, self.spectrum)

    def _convolve(self, field, out, spectrum, inverse=False):
        """``out = restrict(IFFT(spectrum * FFT(pad(field))))``. Collective."""
        padded = self.transform(field)
        if inverse:
            divide_by(padded, spectrum)
        else:
            padded *= spectrum
            if self._imaginary:
                padded *= 1j
        self.transform_back(padded, out)

    def transform(self, field):
        """The padded 2-D transform of a field of local rows, in the work buffer (x-aligned
        columns). Collective.

        With :meth:`transform_back` the two halves of a product, for callers
        that combine several spectra (the far part of
        :class:`~contactpetsc.influence.singular_fast.SingularSplitInfluence`).
        """
        nx = self.grid.nx
        padded = self.work
        self.transform_rows(field, padded[:nx])
        padded[nx:] = 0.0
        self._fft_in_place(padded)
        return padded

    def transform_rows(self, field, out):
        """The first half of :meth:`transform`: the y-transforms of a field of local rows (padded
        to ``2 ny``) into ``out``, complex ``(nx, col_count)`` x-aligned columns (contiguous).
        Collective."""
        ny = self.grid.ny

        # the y-transforms go in blocks of rows, so that their temporaries stay small
        def rows_hat(lo, hi):
            return scipy.fft.rfft(field[lo:hi], n=2 * ny, axis=1)

        if self._serial:
            for lo in range(0, field.shape[0], row_block(ny)):
                hi = min(lo + row_block(ny), field.shape[0])
                out[lo:hi] = rows_hat(lo, hi)
        else:
            self._data.forward(rows_hat, out)

    def transform_back(self, padded, out, conjugated=False):
        """``out`` = the restricted inverse transform of ``padded`` (the work buffer, overwritten).
        Collective.

        ``conjugated``: ``padded`` holds the complex conjugate of the spectrum
        (a caller that forms it as a product saves a pass over it).
        """
        nx, ny = self.grid.shape
        # the inverse transform as conj(FFT(conj(.))) / (2 nx): in place too
        if not conjugated:
            np.conjugate(padded, out=padded)
        self._fft_in_place(padded)
        columns = padded[:nx]
        np.conjugate(columns, out=columns)
        columns *= 1.0 / (2 * nx)
        self.transform_rows_back(columns, out)

    def transform_rows_back(self, columns, out):
        """The last half of :meth:`transform_back`: ``out`` (local rows) = the inverse
        y-transforms of ``columns``, complex ``(nx, col_count)`` x-aligned columns (contiguous,
        overwritten), restricted to ``ny``. Collective."""
        ny = self.grid.ny

        def rows(lo, hi, block):
            out[lo:hi] = scipy.fft.irfft(block, n=2 * ny, axis=1)[:, :ny]

        if self._serial:
            for lo in range(0, out.shape[0], row_block(ny)):
                hi = min(lo + row_block(ny), out.shape[0])
                rows(lo, hi, columns[lo:hi])
        else:
            self._data.backward(columns, rows)

    @staticmethod
    def _fft_in_place(buffer):
        """Complex FFT along axis 0 into ``buffer`` itself (scipy's overwrite_x, checked)."""
        result = scipy.fft.fft(buffer, axis=0, overwrite_x=True)
        if not np.shares_memory(result, buffer):
            buffer[...] = result

    def solve_circulant(self, displacement, out=None):
        """``restrict(C^-1 pad(u))``: the inverse of the padded circulant, restricted. Collective.

        The kernel's padded circulant matrix ``C`` contains the operator as
        its leading block, so this is a spectrally close approximation of the
        operator's inverse (the Boussinesq operator behaves like
        ``2 / (E* |k|)``): the Fourier preconditioner
        (:mod:`contactpetsc.influence.fourier`).  It divides by the kernel's
        spectrum; no second spectrum is stored.
        """
        if self._imaginary:
            raise ValueError("the Cerruti term alone has no circulant inverse to precondition with")
        if out is None:
            out = np.empty(self.layout.local_shape)
        self._convolve(
            np.asarray(displacement, dtype=float).reshape(self.layout.local_shape),
            out,
            self.spectrum,
            inverse=True,
        )
        return out


# the rows of a spectrum whose reciprocal is made at a time (divide_by)
RECIPROCAL_ROWS = 64


def divide_by(values, spectrum):
    """``values /= spectrum`` in place (complex values, a real spectrum with no zeros), as the
    product with the spectrum's reciprocal made a block of rows at a time: numpy divides a
    complex number by a real one as that product, bit for bit, at twice the cost."""
    for lo in range(0, values.shape[0], RECIPROCAL_ROWS):
        hi = lo + RECIPROCAL_ROWS
        values[lo:hi] *= np.reciprocal(spectrum[lo:hi])
