"""Self-affine random surfaces (issue 29): ``geometry.type = "self_affine"``.

The isotropic power spectrum is ``C(q) ∝ q^(-2(1 + H))`` between the roll-off ``q_r = 2 pi /
rolloff_wavelength`` and the short cutoff ``q_s = 2 pi / short_cutoff``, flat at ``C(q_r)`` from
the long cutoff ``q_l = 2 pi / long_cutoff`` (default: the blanket's longest wavelength) up to
``q_r``, zero outside.  Each Fourier coefficient of the blanket's grid has the amplitude
``sqrt(C(|q|))`` and a random phase; the coefficients of the columns ``ky = 0`` and Nyquist are
made Hermitian in ``kx`` so that the surface is real with exactly that spectrum; the Nyquist modes
are left out, and each mode's phase is taken at the first patch centre, so that every grid of a
blanket samples one continuous surface (a finer grid resolves the same one).  The surface is
then scaled so that its rms height, or its rms slope (``sqrt(sum q^2 |h_q|^2)``, the spectral
gradient), is the one asked for, exactly to rounding.

Distributed and independent of the rank count: the random numbers of column ``ky`` come from a
generator seeded with ``(seed, ky)``, each column lies whole on one rank (the transpose's column
slab), every 1-D transform is one column or one row at a time, and the normalisation sums the
columns' sums in a fixed order with ``math.fsum``.  So 1, 2 or 4 ranks give the same surface bit
for bit, and each rank holds its own rows (and its columns of the spectrum) only.
"""

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft

from .errors import SceneError
from .influence.periodic import forward_transform, grid_wavenumbers, half_spectrum_weights
from .influence.transpose import StreamedTranspose


@dataclass(frozen=True)
class SelfAffine:
    """The parameters of a self-affine surface (lengths in mm); one of ``rms_height`` and
    ``rms_slope``."""

    hurst: float
    rolloff_wavelength: float
    short_cutoff: float
    seed: int = 0
    rms_height: float = None
    rms_slope: float = None
    long_cutoff: float = None

    def spectrum(self, q, longest):
        """``sqrt(C(q))`` (unnormalised) at wavenumbers ``q``; ``longest`` the blanket's longest
        wavelength (the default long cutoff)."""
        q = np.asarray(q, dtype=float)
        low = 2 * math.pi / (self.long_cutoff or longest)
        rolloff, short = 2 * math.pi / self.rolloff_wavelength, 2 * math.pi / self.short_cutoff
        power = np.where(
            q < rolloff, 1.0, (np.maximum(q, rolloff) / rolloff) ** (-2 * (1 + self.hurst))
        )
        # below the long cutoff and above the short one: nothing (the tolerance keeps a cutoff on a
        # grid wavenumber)
        inside = (q >= low * (1 - 1e-12)) & (q <= short * (1 + 1e-12)) & (q > 0)
        return np.where(inside, np.sqrt(power), 0.0)


def _column_coefficients(surface, grid, column, qx, qy):
    """The Fourier coefficients of column ``ky = column`` (all ``kx``), random phases seeded by
    ``(seed, column)``; Hermitian in ``kx`` for the real columns 0 and Nyquist."""
    nx, ny = grid.shape
    rng = np.random.default_rng([surface.seed, column])
    amplitude = surface.spectrum(np.hypot(qx, qy[column]), max(grid.size_x, grid.size_y))
    # the phases in the order kx = 0, 1, -1, 2, -2, ...: a finer grid of the same blanket has the
    # coarser one's modes with the same phases (the same surface, resolved further)
    signed = np.zeros(nx, dtype=int)
    signed[1::2] = np.arange(1, (nx + 1) // 2 + 1)[: len(signed[1::2])]
    signed[2::2] = -np.arange(1, nx // 2 + 1)[: len(signed[2::2])]
    if nx % 2 == 0:
        signed[-1] = nx // 2  # the Nyquist mode last (grid_wavenumbers takes it positive)
    phases = np.empty(nx)
    phases[signed % nx] = 2 * math.pi * rng.random(nx)
    # the Nyquist modes are left out (the surface lies below them): then the phase of each mode
    # can be taken at the blanket's first patch centre, so that every grid of the blanket samples
    # one continuous surface
    if nx % 2 == 0:
        amplitude[nx // 2] = 0.0
    if ny % 2 == 0 and column == ny // 2:
        amplitude[:] = 0.0
    values = amplitude * np.exp(1j * phases)
    if column == 0:
        # a real column: c(-kx) = conj(c(kx)), c(0) real, the amplitudes kept
        half = (nx - 1) // 2
        values[nx - half :] = np.conj(values[1 : half + 1][::-1])
        values[0] = amplitude[0] * (1.0 if math.cos(phases[0]) >= 0 else -1.0)
    return values * np.exp(1j * (qx * grid.x[0] + qy[column] * grid.y[0]))


def generate(surface, grid, comm):
    """This rank's rows (``RowLayout``) of the surface heights ``h`` (mm), zero mean. Collective."""
    nx, ny = grid.shape
    frequencies = ny // 2 + 1
    transpose = StreamedTranspose(comm, (nx, frequencies), 64)
    qx = grid_wavenumbers(nx, grid.patch_size_x)
    qy = np.abs(grid_wavenumbers(ny, grid.patch_size_y)[:frequencies])
    first, count = transpose.col_start, transpose.col_count
    columns = np.empty((nx, count), dtype=complex)
    sums = np.zeros((frequencies, 2))  # each column's sum of |c|^2 and of q^2 |c|^2
    weights = half_spectrum_weights(first + np.arange(count), ny)
    for k in range(count):
        column = first + k
        values = _column_coefficients(surface, grid, column, qx, qy)
        power = np.abs(values) ** 2 * weights[k]
        sums[column] = [math.fsum(power), math.fsum(power * (qx**2 + qy[column] ** 2))]
        columns[:, k] = values
    sums = comm.allreduce(sums)  # each row is one rank's, the others zero: exact
    # mean(h^2) = sum |H|^2 / N^2 with h = ifft2(H) (numpy's convention)
    total = float(nx * ny)
    height = math.sqrt(math.fsum(sums[:, 0])) / total
    slope = math.sqrt(math.fsum(sums[:, 1])) / total
    if height == 0.0:  # every rank has the same sums: the same error on every rank
        raise SceneError(
            "geometry.short_cutoff",
            "leaves no mode of the blanket's grid between the long cutoff and it (the band of "
            "wavelengths is narrower than the grid's spacing of wavenumbers): widen it",
        )
    scale = (
        surface.rms_height / height if surface.rms_height is not None else surface.rms_slope / slope
    )
    for k in range(count):  # one column at a time: the same arithmetic on any number of ranks
        columns[:, k] = scipy.fft.ifft(columns[:, k] * scale)
    out = np.empty((transpose.row_count, ny))

    def rows(lo, hi, block):
        for r in range(hi - lo):  # ifft2's 1/N: 1/nx in the columns' ifft, 1/ny here
            out[lo + r] = scipy.fft.irfft(block[r], n=ny)

    if comm.Get_size() == 1:
        rows(0, nx, columns)
    else:
        transpose.backward(columns, rows)
    return out


def rms_slope(rows, grid, comm):
    """The spectral rms slope ``sqrt(sum q^2 |h_q|^2) / N`` of a periodic surface given by this
    rank's rows (``RowLayout``'s) of its heights: the generator's measure (for a surface made
    with ``rms_slope``, that value to rounding). Collective; a column slab of the spectrum a
    rank, no global field."""
    nx, ny = grid.shape
    frequencies = ny // 2 + 1
    transpose = StreamedTranspose(comm, (nx, frequencies), 64)
    columns = np.empty((nx, transpose.col_count), dtype=complex)
    columns = forward_transform(transpose, np.asarray(rows, dtype=float), columns)
    qx = grid_wavenumbers(nx, grid.patch_size_x)
    qy = np.abs(grid_wavenumbers(ny, grid.patch_size_y)[:frequencies])
    qy = qy[transpose.col_start : transpose.col_start + transpose.col_count]
    weights = half_spectrum_weights(transpose.col_start + np.arange(transpose.col_count), ny)
    power = np.abs(columns) ** 2 * weights
    local = float(np.sum(power * (qx[:, None] ** 2 + qy[None, :] ** 2)))
    return math.sqrt(comm.allreduce(local)) / (nx * ny)


def radial_spectrum(heights, size_x, size_y, bins):
    """The radially averaged ``|H(q)|^2 / N^2`` of a whole surface (a test's and a plot's, one
    process): ``(bin centres, means, counts)`` over ``bins`` (edges in 1/mm)."""
    nx, ny = heights.shape
    spectrum = np.abs(np.fft.fft2(heights)) ** 2 / (nx * ny) ** 2
    q = np.hypot(
        grid_wavenumbers(nx, size_x / nx)[:, None], grid_wavenumbers(ny, size_y / ny)[None, :]
    )
    index = np.digitize(q.ravel(), bins) - 1
    valid = (index >= 0) & (index < len(bins) - 1)
    counts = np.bincount(index[valid], minlength=len(bins) - 1)
    sums = np.bincount(index[valid], weights=spectrum.ravel()[valid], minlength=len(bins) - 1)
    with np.errstate(invalid="ignore"):
        return 0.5 * (bins[1:] + bins[:-1]), sums / counts, counts
