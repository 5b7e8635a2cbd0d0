"""The periodic influence operator: a circular FFT convolution on the blanket itself (issue 29).

A periodic blanket is one period of a surface repeated in x and y; the half-space is loaded by
the pressure repeated likewise.  The operator is diagonal in the blanket's discrete Fourier
basis, with one of two spectra (``grid.periodic``):

* ``"exact"``: the patch-constant pressure of the non-periodic operator, its coefficients summed
  over the periodic images.  A pressure ``p_j`` uniform on each patch has the Fourier
  coefficients ``P(q) S(q)`` at every wavevector ``q`` of the period (``S`` the patch's shape
  factor ``sinc(qx hx/2) sinc(qy hy/2)``), and sampling the displacement at the patch centres
  folds every ``q = q0 + G`` (``G`` a multiple of ``2 pi / h``) onto the grid's ``q0``: the
  eigenvalue is ``lambda(q0) = sum_G (2 / (E* |q|)) S(q)``.  The sum is evaluated exactly (to
  rounding) with ``1/|q| = pi^(-1/2) int_0^inf t^(-1/2) exp(-t |q|^2) dt``: the image sum then
  factorises into ``X(t) Y(t)``, one sum per axis, each summed where it converges fast (over the
  aliases for large ``t``, over the patches' images by Poisson's formula for small ``t``: the
  box blurred by a Gaussian, erf differences), and the integral, with ``t = u^2`` and
  ``s = ln u``, by the trapezoidal rule (exponentially convergent for these analytic integrands
  on the whole line).  The sum over nodes of ``X ⊗ Y`` is one matrix product.
* ``"spectral"``: ``lambda(q0) = 2 / (E* |q0|)`` on the grid's wavevectors alone (``q0`` in
  ``(-pi/h, pi/h]``): the kernel Tamaas and ContactMechanics use, for answers equal to theirs.

The zero mode is 0 in both: a periodic load's mean displacement is not determined (the approach
takes it; the load fixes the mean pressure).  With sliding friction the kernel's Cerruti term
``K2 (cos t F'_x + sin t F'_y)`` adds an imaginary, odd part: ``sum_G 2 pi i K2 (q.d) / |q|^2
S(q)`` (exact, the same factorisation with ``q / |q|^2 = q int exp(-t |q|^2) dt``) or
``2 pi i K2 (q0.d) / |q0|^2`` (spectral), zero on a Nyquist wavenumber of its axis; the spectrum
is then complex and the circulant skew in that part.  Plain numpy and scipy apart from the
transposes; each rank holds its rows and its columns of the spectrum, never the whole blanket.
"""

import math

import numpy as np
import scipy.fft
from scipy.special import erf

from .kernels import TangentialKernel
from .operator import InfluenceOperator
from .transpose import StreamedTranspose

KERNELS = ("exact", "spectral")
# the trapezoidal rule's step in s = ln u (t = u^2), where it starts (u a fraction of the patch)
# and how far beyond the slowest Gaussian it runs (exp(-45))
QUADRATURE_STEP = 0.1
LOWER_FRACTION = 1e-17
UPPER_EXPONENT = 45.0
# rows per block of the y-transforms
BLOCK_ROWS = 256


def grid_wavenumbers(count, spacing):
    """The grid's wavenumbers ``2 pi k / (count h)`` in FFT order (``k`` in ``(-count/2,
    count/2]``; the Nyquist one taken positive)."""
    k = np.fft.fftfreq(count) * count
    if count % 2 == 0:
        k[count // 2] = count // 2
    return 2.0 * math.pi * k / (count * spacing)


def axis_image_sums(t, q0, spacing, order=0):
    """``X(t, q0) = sum_k q^order sinc(q h/2) exp(-t q^2)``, ``q = q0 + 2 pi k / h``, for each ``t``
    (rows) and ``q0`` (columns); ``order`` 0, 1 or 2.

    Summed over the aliases where ``sqrt(t) >= h/2`` (the Gaussian in ``q`` narrow against
    ``2 pi / h``), else by Poisson's formula over the patch's images: the box blurred by the
    Gaussian, ``X0 = 1/2 sum_m [erf((m + 1/2) h / (2 sqrt t)) - erf((m - 1/2) h / (2 sqrt t))]
    cos(q0 m h)``, and its derivatives, ``X1 = sum_m [G((m - 1/2) h) - G((m + 1/2) h)] sin(q0 m
    h)`` and ``X2 = sum_m [G'((m - 1/2) h) - G'((m + 1/2) h)] cos(q0 m h)`` with ``G(x) =
    exp(-x^2 / 4t) / sqrt(4 pi t)`` (``q^n`` times the transform is the transform of ``(-i
    d/dx)^n`` of the blurred box).  Each truncated where its terms fall below 1e-17 of the first.
    """
    t = np.asarray(t, dtype=float)[:, None]
    q0 = np.asarray(q0, dtype=float)[None, :]
    h = spacing
    out = np.empty((t.shape[0], q0.shape[1]))
    large = t[:, 0] >= (0.5 * h) ** 2
    if large.any():
        tl = t[large]
        # exp(-t (2 pi k / h)^2 / 4) < 1e-17 beyond this k (the nearest alias is at least pi/h)
        terms = int(math.ceil(h / (2 * math.pi) * math.sqrt(4 * 40.0 / float(tl.min())))) + 1
        total = np.zeros((tl.shape[0], q0.shape[1]))
        for k in range(-terms, terms + 1):
            q = q0 + 2.0 * math.pi * k / h
            term = np.sinc(q * h / (2.0 * math.pi)) * np.exp(-tl * q * q)
            total += term * q**order if order else term
        out[large] = total
    small = ~large
    if small.any():
        ts = t[small]
        width = 2.0 * np.sqrt(ts)
        # erf differences (and the Gaussians) vanish beyond (m - 1/2) h > 9 width
        images = int(math.ceil(9.0 * float(width.max()) / h + 0.5)) + 1
        total = np.zeros((ts.shape[0], q0.shape[1]))
        for m in range(-images, images + 1):
            if order:
                below, above = (m - 0.5) * h / width, (m + 0.5) * h / width
                low, high = np.exp(-below * below), np.exp(-above * above)
                if order == 2:  # G'(x) = -2 x / width^2 G(x)
                    low, high = -2.0 * below / width * low, -2.0 * above / width * high
                weight = (low - high) / (math.sqrt(math.pi) * width)
                total += weight * (np.sin(q0 * m * h) if order == 1 else np.cos(q0 * m * h))
            else:
                weight = 0.5 * (erf((m + 0.5) * h / width) - erf((m - 0.5) * h / width))
                total += weight * np.cos(q0 * m * h)
        out[small] = total
    return out


def _quadrature(qx, qy, hx, hy):
    """The trapezoidal rule's nodes ``u`` and weights in ``s = ln u`` (:func:`exact_spectrum`)."""
    nonzero = np.abs(np.concatenate([qx, qy]))
    slowest = float(nonzero[nonzero > 0].min()) if np.any(nonzero > 0) else math.pi / min(hx, hy)
    s_low = math.log(min(hx, hy)) + math.log(LOWER_FRACTION)
    s_high = 0.5 * math.log(UPPER_EXPONENT) - math.log(slowest)
    s = s_low + QUADRATURE_STEP * np.arange(int(math.ceil((s_high - s_low) / QUADRATURE_STEP)) + 1)
    u = np.exp(s)
    weights = np.full(u.shape, QUADRATURE_STEP)
    weights[0] *= 0.5
    weights[-1] *= 0.5
    return u, weights


def exact_spectrum(qx, qy, hx, hy, k1):
    """``lambda(qx_i, qy_j)`` of the patch-constant kernel summed over the periodic images,
    ``(len(qx), len(qy))``, mm/MPa (module doc); ``lambda(0, 0) = 0``.

    ``1/|q| = (2 / sqrt(pi)) int_0^inf exp(-u^2 |q|^2) du`` with ``u = e^s``: the trapezoidal rule
    in ``s`` from where ``u`` is ``1e-17`` of the patch (the integrand ``u X Y`` falls as ``e^s``
    there) to where the slowest Gaussian is ``e^-45``."""
    qx, qy = np.asarray(qx, dtype=float), np.asarray(qy, dtype=float)
    u, weights = _quadrature(qx, qy, hx, hy)
    x_sums = axis_image_sums(u * u, qx, hx)
    y_sums = axis_image_sums(u * u, qy, hy)
    integral = (x_sums * (weights * u)[:, None]).T @ y_sums
    # the q = 0 term of the (0, 0) mode is not a term: every other alias of it vanishes
    integral[np.ix_(qx == 0.0, qy == 0.0)] = 0.0
    return (4.0 * math.pi * k1 / math.sqrt(math.pi)) * integral


def exact_cerruti_spectrum(qx, qy, hx, hy, k2, direction):
    """The eigenvalues of the Cerruti term ``K2 (cos t F'_x + sin t F'_y)`` summed over the
    periodic images, complex ``(len(qx), len(qy))``: ``F'_x`` the patch integral of ``x / r^2``
    (offset source - field) has ``sum_G 2 pi i (qx + Gx) / |q + G|^2 S(q + G)``.  With
    ``q / |q|^2 = q int_0^inf exp(-t |q|^2) dt``, ``t = u^2``, the image sum is again a product of
    one sum per axis (:func:`axis_image_sums` of order 1 along the component), integrated as in
    :func:`exact_spectrum`.  Zero at ``q = 0`` and, by the symmetry of the aliases, on the
    Nyquist wavenumber of the component's axis."""
    qx, qy = np.asarray(qx, dtype=float), np.asarray(qy, dtype=float)
    u, weights = _quadrature(qx, qy, hx, hy)
    t = u * u
    nodes = (2.0 * t * weights)[:, None]  # dt = 2 u^2 ds
    integral = np.zeros((qx.size, qy.size))
    cos_t, sin_t = direction
    if cos_t != 0.0:
        along = (axis_image_sums(t, qx, hx, 1) * nodes).T @ axis_image_sums(t, qy, hy)
        along[_nyquist(qx, hx)] = 0.0  # rounding there (the aliases cancel in pairs)
        integral += cos_t * along
    if sin_t != 0.0:
        along = (axis_image_sums(t, qx, hx) * nodes).T @ axis_image_sums(t, qy, hy, 1)
        along[:, _nyquist(qy, hy)] = 0.0
        integral += sin_t * along
    return (2j * math.pi * k2) * integral


def exact_tangential_spectrum(qx, qy, hx, hy, kernel):
    """The eigenvalues of a block of the tangential kernel (a
    :class:`~contactpetsc.influence.kernels.TangentialKernel`) summed over the periodic images,
    ``(len(qx), len(qy))``.  Cerruti's point kernels transform as ``x_i x_j / R^3 -> 2 pi (delta_ij
    - q_i q_j / |q|^2) / |q|``, so that with ``k = 1 / (pi G)``:

    - ``"xx"``: ``2 pi k sum_G S (1/|q| - nu qx^2 / |q|^3)``, ``"yy"`` the same with ``qy^2``,
    - ``"xy"``: ``-2 pi k nu sum_G S qx qy / |q|^3``;

    ``1/|q|^3 = (2 / sqrt(pi)) int_0^inf t^(1/2) exp(-t |q|^2) dt`` factorises the image sums of
    the ``q_i q_j / |q|^3`` parts into :func:`axis_image_sums` of orders 2 and 0 (or 1 and 1), on
    the nodes of :func:`exact_spectrum` (``t = u^2``, ``dt = 2 u^2 ds``).  Zero at ``q = 0``; the
    ``xy`` block zero where either wavenumber is 0 or the Nyquist one (the aliases cancel in
    pairs)."""
    qx, qy = np.asarray(qx, dtype=float), np.asarray(qy, dtype=float)
    nu, compliance = kernel.poisson_ratio, kernel.compliance
    u, weights = _quadrature(qx, qy, hx, hy)
    t = u * u
    # (4 / sqrt(pi)) int u^3 X Y ds: the image sum of q_i q_j / |q|^3
    cubic = (4.0 / math.sqrt(math.pi)) * (u**3 * weights)[:, None]
    if kernel.component == "xy":
        values = (axis_image_sums(t, qx, hx, 1) * cubic).T @ axis_image_sums(t, qy, hy, 1)
        # odd in each wavenumber: zero (not rounding) where one is 0 or the Nyquist one
        values[(qx == 0.0) | _nyquist(qx, hx)] = 0.0
        values[:, (qy == 0.0) | _nyquist(qy, hy)] = 0.0
        return (-2.0 * math.pi * compliance * nu) * values
    values = exact_spectrum(qx, qy, hx, hy, 1.0)
    if nu != 0.0:
        orders = (2, 0) if kernel.component == "xx" else (0, 2)
        across = (axis_image_sums(t, qx, hx, orders[0]) * cubic).T @ axis_image_sums(
            t, qy, hy, orders[1]
        )
        across[np.ix_(qx == 0.0, qy == 0.0)] = 0.0
        values -= (2.0 * math.pi * nu) * across
    return compliance * values


def spectral_tangential_spectrum(qx, qy, hx, hy, kernel):
    """A block of the tangential kernel on the grid's wavevectors alone (the transforms of
    :func:`exact_tangential_spectrum` at ``q0``): ``2 pi k (1/|q| - nu q_i^2 / |q|^3)`` or ``-2 pi k
    nu qx qy / |q|^3``, 0 at ``q = 0`` and (``xy``) on a Nyquist wavenumber."""
    qx = np.asarray(qx, dtype=float)[:, None]
    qy = np.asarray(qy, dtype=float)[None, :]
    magnitude = np.hypot(qx, qy)
    nu, scale = kernel.poisson_ratio, 2.0 * math.pi * kernel.compliance
    with np.errstate(divide="ignore", invalid="ignore"):
        if kernel.component == "xy":
            along_x = np.where(_nyquist(qx, hx), 0.0, qx)
            along_y = np.where(_nyquist(qy, hy), 0.0, qy)
            values = -scale * nu * along_x * along_y / magnitude**3
        else:
            along = qx if kernel.component == "xx" else qy
            values = scale * (1.0 / magnitude - nu * along**2 / magnitude**3)
    values = np.broadcast_to(values, magnitude.shape).copy()
    values[magnitude == 0.0] = 0.0
    return values


def _nyquist(q, spacing):
    """Where the wavenumbers ``q`` are the grid's Nyquist one, ``+-pi / h``."""
    return np.abs(np.abs(q) * spacing / math.pi - 1.0) < 1e-9


def spectral_spectrum(qx, qy, k1):
    """``2 / (E* |q|) = 2 pi K1 / |q|`` on the grid's wavevectors, 0 at ``q = 0``."""
    magnitude = np.hypot(np.asarray(qx, dtype=float)[:, None], np.asarray(qy, dtype=float)[None, :])
    with np.errstate(divide="ignore"):
        values = 2.0 * math.pi * k1 / magnitude
    values[magnitude == 0.0] = 0.0
    return values


def spectral_cerruti_spectrum(qx, qy, hx, hy, k2, direction):
    """``2 pi i K2 (cos t qx + sin t qy) / |q|^2`` on the grid's wavevectors (the Fourier transform
    of the point kernel ``K2 (cos t x + sin t y) / r^2``), 0 at ``q = 0`` and on the Nyquist
    wavenumber of an axis (``pi / h``), where a real circulant's odd part vanishes."""
    qx = np.asarray(qx, dtype=float)[:, None]
    qy = np.asarray(qy, dtype=float)[None, :]
    square = qx * qx + qy * qy
    cos_t, sin_t = direction
    along_x = np.where(_nyquist(qx, hx), 0.0, qx)
    along_y = np.where(_nyquist(qy, hy), 0.0, qy)
    with np.errstate(divide="ignore", invalid="ignore"):
        values = (2j * math.pi * k2) * (cos_t * along_x + sin_t * along_y) / square
    values[np.broadcast_to(square == 0.0, values.shape)] = 0.0
    return values


def _spectrum(grid, kernel, qx, qy):
    """The eigenvalues of ``kernel`` on ``grid`` at ``qx`` (every row) and this rank's ``qy``
    columns: real for the frictionless kernel and the tangential blocks, complex with the
    Cerruti term."""
    hx, hy = grid.patch_size_x, grid.patch_size_y
    if isinstance(kernel, TangentialKernel):
        if grid.periodic == "exact":
            return exact_tangential_spectrum(qx, qy, hx, hy, kernel)
        return spectral_tangential_spectrum(qx, qy, hx, hy, kernel)
    values = 0.0
    if kernel.k1 != 0.0:
        if grid.periodic == "exact":
            values = exact_spectrum(qx, qy, hx, hy, kernel.k1)
        else:
            values = spectral_spectrum(qx, qy, kernel.k1)
    if kernel.k2 != 0.0:
        cerruti = exact_cerruti_spectrum if grid.periodic == "exact" else spectral_cerruti_spectrum
        values = values + cerruti(qx, qy, hx, hy, kernel.k2, kernel.direction)
    return np.broadcast_to(values, (len(qx), len(qy))).copy()


def half_spectrum_weights(columns, ny):
    """How many times each of the real transform's ``columns`` (``ky`` indices) stands in the
    full spectrum of ``ny`` frequencies: 2, except 1 for ``ky = 0`` and the Nyquist one."""
    columns = np.asarray(columns)
    mirrored = (columns == 0) | ((ny % 2 == 0) & (columns == ny // 2))
    return np.where(mirrored, 1.0, 2.0)


def forward_transform(transpose, field, columns):
    """The 2-D transform of ``field`` (this rank's rows) into ``columns`` (its C-contiguous column
    slab of the real transform's half spectrum): the rows' transforms a block of
    ``transpose.block`` rows at a time (on one rank straight into ``columns``, else sent on by the
    streamed ``transpose``), then the columns' in place; no temporary of the slab's size.
    Collective."""

    def rows_hat(lo, hi):
        return scipy.fft.rfft(field[lo:hi], axis=1)

    if transpose.comm.Get_size() == 1:
        for lo in range(0, field.shape[0], transpose.block):
            hi = min(lo + transpose.block, field.shape[0])
            columns[lo:hi] = rows_hat(lo, hi)
    else:
        transpose.forward(rows_hat, columns)
    return _in_place(scipy.fft.fft, columns)


def _in_place(transform, columns):
    """``columns`` (complex, C-contiguous) overwritten by its transform along axis 0."""
    done = transform(columns, axis=0, overwrite_x=True)
    if done.ctypes.data != columns.ctypes.data:  # a scipy that copies anyway: one temporary
        columns[...] = done
    return columns


class PeriodicFFTInfluence(InfluenceOperator):
    """The periodic operator of a frictionless kernel on a uniform periodic blanket (module doc).

    Collective at construction and in :meth:`apply`.  Memory per rank: the real spectrum
    ``nx (ny/2 + 1) / P`` and a complex work array of that size.
    """

    name = "fft"

    def __init__(self, grid, comm, kernel):
        super().__init__(grid, comm, kernel)
        if grid.periodic not in KERNELS:
            raise ValueError(f"grid.periodic must be one of {KERNELS}, got {grid.periodic!r}")
        nx, ny = grid.shape
        self._frequencies_y = ny // 2 + 1
        self._data = StreamedTranspose(comm, (nx, self._frequencies_y), BLOCK_ROWS)
        if (self._data.row_start, self._data.row_count) != (
            self.layout.row_start,
            self.layout.row_count,
        ):
            raise RuntimeError("the transpose's row distribution differs from the layout's")
        self._serial = comm.Get_size() == 1
        columns = slice(self._data.col_start, self._data.col_start + self._data.col_count)
        qx = grid_wavenumbers(nx, grid.patch_size_x)
        qy = np.abs(grid_wavenumbers(ny, grid.patch_size_y)[: self._frequencies_y])[columns]
        self.spectrum = _spectrum(grid, kernel, qx, qy)
        self._work = None
        self._inverse = None
        # each column's count in the full spectrum; T(0, 0), the mean of the spectrum over the
        # period (the odd part's imaginary parts cancel)
        self._weights = half_spectrum_weights(columns.start + np.arange(self._data.col_count), ny)
        local = float(np.sum(np.real(self.spectrum) * self._weights))
        self._self_influence = comm.allreduce(local) / (nx * ny)

    @property
    def self_influence(self):
        """The displacement of a patch per unit pressure on it and its periodic images, less the
        period's mean (the table's ``T(0, 0)``), mm/MPa."""
        return self._self_influence

    @property
    def symmetric(self):
        """The frictionless kernel's circulant is symmetric; the Cerruti term's is skew."""
        return self.kernel.is_even

    def release_work(self):
        self._work = None

    def _buffer(self):
        if self._work is None:
            self._work = np.empty((self.grid.nx, self._data.col_count), dtype=complex)
        return self._work

    def transform(self, field):
        """The 2-D transform of a field of local rows into the work buffer (x-aligned columns:
        :func:`forward_transform`), the spectrum's shape. Collective."""
        return forward_transform(self._data, field, self._buffer())

    def transform_back(self, columns, out):
        """``out`` (local rows) <- the inverse transform of ``columns`` (the spectrum's shape,
        overwritten). Collective."""
        ny = self.grid.ny
        _in_place(scipy.fft.ifft, columns)

        def rows(lo, hi, block):
            out[lo:hi] = scipy.fft.irfft(block, n=ny, axis=1)

        if self._serial:
            for lo in range(0, out.shape[0], BLOCK_ROWS):
                hi = min(lo + BLOCK_ROWS, out.shape[0])
                rows(lo, hi, columns[lo:hi])
        else:
            self._data.backward(columns, rows)

    def _apply(self, pressure, out):
        columns = self.transform(np.asarray(pressure, dtype=float).reshape(self.layout.local_shape))
        columns *= self.spectrum
        self.transform_back(columns, out)

    def solve_circulant(self, displacement, out=None):
        """``K^+ u``: the operator's pseudo-inverse (the zero mode dropped), exact for a periodic
        operator: the Fourier preconditioner of the constrained CG. Collective."""
        if out is None:
            out = np.empty(self.layout.local_shape)
        columns = self.transform(
            np.asarray(displacement, dtype=float).reshape(self.layout.local_shape)
        )
        if self._inverse is None:  # made at the first application, kept: one array per operator
            self._inverse = np.zeros_like(self.spectrum)
            np.divide(1.0, self.spectrum, out=self._inverse, where=self.spectrum != 0.0)
        columns *= self._inverse
        self.transform_back(columns, out)
        return out

    def table_rows(self):
        """This rank's rows of the circulant's offset table ``T(m, n)`` (the response at offset
        ``(m, n)`` to a unit pressure on patch ``(0, 0)``: the inverse transform of the
        spectrum), shape ``(row_count, ny)``. Collective."""
        out = np.empty(self.layout.local_shape)
        self.transform_back(np.ascontiguousarray(self.spectrum, dtype=complex), out)
        return out

    def table_square_sum(self):
        """The sum of the squares of one row of the circulant matrix (Parseval). Collective."""
        nx, ny = self.grid.shape
        # rfft keeps ny//2 + 1 of ny frequencies: the others mirror all but 0 and the Nyquist one
        local = float(np.sum(np.abs(self.spectrum) ** 2 * self._weights)) / (nx * ny)
        return self.comm.allreduce(local)
