"""Singular edge elements in O(N log N) time and O(N) memory (issue 11).

The coefficient of eq. (26), ``F''_ij = int_{patch j} w(eta) k(ox, eta - y_i) d eta``
(``w = l / sqrt(l^2 - eta^2)``, ``k`` the x-integral over the source patch,
:func:`~contactpetsc.influence.singular.strip_integral`), is split by where
its integrand is smooth:

* **far** (source patch ``j`` not at the ends, and ``|i - j| > r`` or
  ``|di| > m0``): ``w k`` is analytic on the source patch, so a ``G``-point
  Gauss-Legendre rule in ``y`` is exact to round-off (the nearest singularity
  is ``2r - 1`` half-widths away, the error about ``(4r)^(-2G)``).  With
  fixed nodes ``y_j + B t_g`` this is, for each ``g``, a plain 2-D
  convolution of ``p'_j B lambda_g w(y_j + B t_g)`` with the kernel
  ``k(ox, oy + B t_g)`` (zero on the exact part's offsets): ``G`` zero-padded
  FFT operators (:class:`~contactpetsc.influence.fft.FFTInfluence`);
* **exact** (the rest): the y-band ``|i - j| <= r`` at x-offsets
  ``|di| <= m0`` by the table's own tanh-sinh rule
  (:func:`~contactpetsc.influence.singular.singular_coefficients`), and the
  ``n0`` source columns at each end (``w`` singular) for every field point,
  by Gauss-Legendre in the paper's angle ``u`` (``w d eta = l du``) where the
  pair is not in the band.  This part is translation invariant in x: applied
  by FFT along x and, per x-frequency, a sparse product of ``2r + 1 + 2 n0``
  entries a row (the slabs of :class:`~contactpetsc.influence.singular.SingularFFTInfluence`).

Set-up ``O(nx ny (G + (r + n0)))`` kernel evaluations, memory ``G / 2`` complex
spectra of the padded blanket plus ``(nx + 1) ceil(ny / 2) (2r + 1 + 2 n0)``
reals (the blanket is symmetric about ``y = 0``: the upper rows' coefficients
are their mirror rows'),
a product ``G`` FFT pairs plus the sparse product.  Same coefficients as
the table operator to about 1e-13 (tested against it to 1e-10).
"""

import math

import numpy as np
import scipy.fft

from .fft import FFTInfluence
from .operator import InfluenceOperator
from .singular import EdgeElementFactors, FrequencySlabs, singular_coefficients, strip_integral
from .transpose import Transpose

# Gauss points of the far part (in y) and of the end columns (in u); half-width of the exact
# band in y (patches) and its reach in x (patches, at least as far as the band in y in mm);
# source columns at each end taken exactly
FAR_POINTS = 4
END_POINTS = 10
BAND = 4
END_COLUMNS = 4


class _ShiftedStrip:
    """The kernel ``k(ox, oy + B t)`` of one far Gauss node, zero on the exact part's offsets."""

    is_even = False
    is_odd = False

    def __init__(self, shift, reach_x, reach_y):
        self.shift, self.reach_x, self.reach_y = shift, reach_x, reach_y

    def __call__(self, offset_x, offset_y, half_x, half_y):
        offset_x, offset_y = np.broadcast_arrays(
            np.asarray(offset_x, float), np.asarray(offset_y, float)
        )
        values = strip_integral(offset_x, offset_y + self.shift, half_x)
        near = (np.abs(offset_x) <= self.reach_x) & (np.abs(offset_y) <= self.reach_y)
        return np.where(near, 0.0, values)


def _slots(ny, band, end_columns):
    """Source columns of each field row's exact part: ``(columns, valid)``, shape
    ``(ny, 2 band + 1 + 2 n0)``.

    The band ``i - band .. i + band`` (within the blanket) and the end
    columns not already in it; unused slots are marked invalid.  The rows
    of the upper half take the mirror image of the lower half's layout
    (``columns[ny - 1 - i] = ny - 1 - columns[i]``), so that the blanket's
    symmetry about ``y = 0`` maps each slot of a row onto the same slot of
    its mirror row (the coefficients are stored for the lower half only).
    """
    ends = np.concatenate(
        [np.arange(min(end_columns, ny)), np.arange(max(ny - end_columns, end_columns), ny)]
    )
    rows = []
    for i in range(_lower_rows(ny)):
        band_columns = [j for j in range(i - band, i + band + 1) if 0 <= j < ny]
        rows.append(band_columns + [int(j) for j in ends if abs(j - i) > band])
    width = max(len(row) for row in rows)
    lower = np.array([row + [row[0]] * (width - len(row)) for row in rows])
    lower_valid = np.array([[k < len(row) for k in range(width)] for row in rows])
    upper = _mirror_rows(ny)
    columns = np.concatenate([lower, ny - 1 - lower[upper]])
    valid = np.concatenate([lower_valid, lower_valid[upper]])
    return columns, valid


def _lower_rows(ny):
    """The rows whose coefficients are stored: ``0 .. ceil(ny / 2) - 1``."""
    return (ny + 1) // 2


def _mirror_rows(ny):
    """For the upper rows ``ceil(ny / 2) .. ny - 1``, their mirror rows ``ny - 1 - i``
    (descending)."""
    return np.arange(ny - 1 - _lower_rows(ny), -1, -1)


class SingularSplitInfluence(EdgeElementFactors, InfluenceOperator):
    """``K1 F''`` as far-field convolutions plus an exact sparse near part (see module doc).
    Collective.

    Parameters
    ----------
    grid : Grid
        Uniform; y-edges from ``-l`` to ``l``.
    kernel : ContactKernel
        Frictionless.
    weight : EdgeWeight
    """

    name = "fft-singular"

    def __init__(self, grid, comm, kernel, weight):
        if not kernel.is_even:
            raise ValueError("singular edge elements apply to frictionless contact only")
        super().__init__(grid, comm, kernel)
        edges = np.asarray(weight.y_edges, dtype=float)
        if not np.allclose(edges, -edges[::-1], rtol=0.0, atol=1e-12 * weight.half_length):
            raise ValueError(
                "the fast singular-edge operator needs y-patches symmetric about y = 0"
            )
        self.weight = weight
        nx, ny = grid.shape
        self.band = min(BAND, ny - 1)
        # the band's reach along x: at least BAND patches, and as far in mm as it reaches in y
        self.reach = min(
            nx - 1, max(BAND, math.ceil(self.band * grid.patch_size_y / grid.patch_size_x))
        )
        self.columns, valid = _slots(ny, self.band, END_COLUMNS)
        self._set_up_near(valid)
        self._set_up_far()

    # -- set-up ---------------------------------------------------------
    def _exact_slot(self, slot, valid, rows):
        """``K1 F''[m, i, columns[i, slot]]`` for every x-offset ``m`` and the lower rows ``i`` in
        ``rows``.

        Shape ``(nx, len(rows))``.

        Tanh-sinh (the table's rule) in the band at x-offsets up to the
        reach; Gauss in the angle ``u`` (``w d eta = l du``) for the end
        columns elsewhere; zero where the far part takes over (an interior
        source beyond the reach) and on unused slots.
        """
        grid, weight = self.grid, self.weight
        nx, ny = grid.shape
        index_i, index_j = rows, self.columns[rows, slot]
        valid = valid[rows]
        entries = np.zeros((nx, len(rows)))
        band = np.flatnonzero((np.abs(index_i - index_j) <= self.band) & valid[:, slot])
        entries[: self.reach + 1, band] = singular_coefficients(
            grid, weight, range(self.reach + 1), index_i[band], index_j[band]
        )
        ends = np.flatnonzero(
            ((index_j < END_COLUMNS) | (index_j >= ny - END_COLUMNS)) & valid[:, slot]
        )
        if ends.size:
            nodes, node_weights = np.polynomial.legendre.leggauss(END_POINTS)
            low, high = weight.angles[index_j[ends]], weight.angles[index_j[ends] + 1]
            u = 0.5 * (low + high)[:, None] + 0.5 * (high - low)[:, None] * nodes[None, :]
            offset_y = -weight.half_length * np.cos(u) - grid.y[index_i[ends]][:, None]
            factor = weight.half_length * 0.5 * (high - low)[:, None] * node_weights[None, :]
            band_exact = np.isin(ends, band)
            for m in range(nx):
                gauss = (strip_integral(m * grid.patch_size_x, offset_y, grid.half_x) * factor).sum(
                    axis=1
                )
                entries[m, ends] = (
                    np.where(band_exact, entries[m, ends], gauss) if m <= self.reach else gauss
                )
        return self.kernel.k1 * entries

    def _set_up_near(self, valid):
        """The x-spectrum of the exact part on this rank's x-frequencies (real: the sequence is even
        in x).

        One slot at a time: only the spectrum, ``(nx + 1) ceil(ny / 2) / P``
        reals a slot and rank (the lower rows; the upper ones are their
        mirror images), is kept.  Each rank computes the coefficients of its
        share of the rows for every x-offset, transforms them along x and
        sends them to the owners of the frequencies: no rank evaluates (or
        holds) the whole slot.
        """
        nx, ny = self.grid.shape
        lower = _lower_rows(ny)
        self._slabs = FrequencySlabs(self.comm, self.layout)
        split = Transpose(self.comm, (nx + 1, lower), dtype=np.float64)
        start, count = self._slabs.row_start, self._slabs.row_count
        if (split.row_start, split.row_count) != (start, count):
            raise RuntimeError(
                "the near part's frequencies are distributed differently from the slabs'"
            )
        mine = np.arange(split.col_start, split.col_start + split.col_count)
        m = np.arange(2 * nx)
        wrapped = np.minimum(m, 2 * nx - m)
        self.near_spectrum = np.empty((self.columns.shape[1], count, lower))
        diagonal = np.minimum(mine, self.band)  # the slot of j = i
        # each lower row stands for itself and its mirror row (the middle row of an odd count for
        # itself)
        multiplicity = np.where(mine == ny - 1 - mine, 1.0, 2.0)
        self_sum = 0.0
        for slot in range(self.columns.shape[1]):
            exact = self._exact_slot(slot, valid, mine)
            self_sum += float(np.sum((exact[0] * multiplicity)[diagonal == slot]))
            circular = np.where((wrapped < nx)[:, None], exact[np.minimum(wrapped, nx - 1)], 0.0)
            spectrum = np.ascontiguousarray(scipy.fft.rfft(circular, axis=0).real)
            split.columns_to_rows(spectrum, self.near_spectrum[slot])
        self._self_influence = self.comm.allreduce(self_sum) / ny

    def _set_up_far(self):
        """The far Gauss nodes' spectra and input factors ``B lambda_g w(y_j + B t_g)``.

        ``k`` is even in both offsets, so the kernel of the node ``-t`` is the
        y-mirror of that of ``+t`` and its spectrum the conjugate: one FFT
        operator (one spectrum) serves each pair of nodes.
        """
        grid, weight = self.grid, self.weight
        nodes, node_weights = np.polynomial.legendre.leggauss(FAR_POINTS)
        reach_x = (self.reach + 0.5) * grid.patch_size_x
        reach_y = (self.band + 0.5) * grid.patch_size_y
        interior = np.ones(grid.ny, dtype=bool)
        interior[:END_COLUMNS], interior[grid.ny - END_COLUMNS :] = False, False
        half = weight.half_length

        def factors(t, node_weight):
            eta = grid.y + grid.half_y * t
            return np.where(
                interior,
                grid.half_y * node_weight * half / np.sqrt((half - eta) * (half + eta)),
                0.0,
            )

        self.far, self.far_factors = [], []
        for t, node_weight in zip(nodes, node_weights, strict=True):
            if t < 0.0:
                continue  # the mirror of a positive node
            share = self.far[0] if self.far else None
            operator = FFTInfluence(
                grid,
                self.comm,
                _ShiftedStrip(grid.half_y * t, reach_x, reach_y),
                share_buffers_with=share,
            )
            operator.spectrum *= self.kernel.k1
            mirror = factors(-t, node_weight) if t > 0.0 else None
            self.far.append(operator)
            self.far_factors.append((factors(t, node_weight), mirror))
        self._far_sum = np.empty_like(self.far[0].work)

    # -- the interface ----------------------------------------------------
    @property
    def self_influence(self):
        return self._self_influence

    @property
    def fft_buffers(self):
        """An FFT operator on this grid whose work buffers others may share (the Fourier
        preconditioner)."""
        return self.far[0]

    def _apply(self, pressure, out):
        self._apply_near(pressure, out)
        # the far part: G forward transforms summed against their spectra, one inverse
        engine, first = self.far[0], True
        for operator, (factors, mirror_factors) in zip(self.far, self.far_factors, strict=True):
            for spectrum, node_factors in ((operator.spectrum, factors), (None, mirror_factors)):
                if node_factors is None:
                    continue
                padded = engine.transform(pressure * node_factors[None, :])
                if spectrum is None:
                    np.conjugate(padded, out=padded)  # conj(s) * P = conj(s * conj(P))
                    padded *= operator.spectrum
                    np.conjugate(padded, out=padded)
                else:
                    padded *= spectrum
                if first:
                    self._far_sum[...] = padded
                    first = False
                else:
                    self._far_sum += padded
        padded[...] = self._far_sum
        far = np.empty_like(out)
        engine.transform_back(padded, far)
        out += far

    def _apply_near(self, pressure, out):
        frequencies = self._slabs.forward(pressure)
        lower = _lower_rows(self.grid.ny)
        product = np.zeros_like(frequencies)
        low, high = product[:, :lower], product[:, lower:]
        for slot, spectrum in enumerate(self.near_spectrum):
            columns = self.columns[:, slot]
            low += spectrum * frequencies[:, columns[:lower]]
            if high.shape[1]:
                # the upper rows: the lower rows' coefficients in mirror order
                high += spectrum[:, high.shape[1] - 1 :: -1] * frequencies[:, columns[lower:]]
        frequencies[...] = product
        self._slabs.backward(out)
