"""Square-root singular edge elements for a roller's flat ends (eqs. (25)-(30)).

Near the sharp ends ``y = +-l`` of a finite roller the pressure is singular
like the inverse square root of the distance to the edge.  The paper writes

    p(x, y) = p'(x, y) l / sqrt(l^2 - y^2)                       (25), (30)

with ``p'`` constant on each patch, so that the unknowns are the smooth
``p'_j``.  The influence coefficient becomes (eq. (26))

    F''_ij = int_{y_j - B}^{y_j + B} w(eta) k(x_j - x_i, eta - y_i) d eta,
    w(eta) = l / sqrt(l^2 - eta^2),
    k(ox, oy) = int_{ox - A}^{ox + A} d xi / sqrt(xi^2 + oy^2),

and the equilibrium row is eq. (29).  The paper's change of variable
``eta = -l cos u`` turns ``w(eta) d eta`` into ``l du``, which removes the
edge singularity from the integrand: ``F''_ij = l int k(ox, -l cos u - y_i) du``
over ``u`` in ``[u_{j-1/2}, u_{j+1/2}]``.  What is left is the logarithmic
singularity of ``k`` at ``oy = 0`` in the field point's own column; the
interval is split there and each piece is integrated with the tanh-sinh
(double exponential) rule, which is exact to round-off for integrands
analytic inside the interval with integrable endpoint singularities
(Takahasi & Mori, Publ. RIMS 9 (1974) 721).  The paper's 16-point
Gauss-Legendre rule would leave errors of order 1e-3 in the self-influence.

``F''`` is translation invariant in x only.  Its table ``T[|di|, i_y, j_y]``
(``nx * ny^2`` values) serves the dense operator directly and, transformed
along x, the FFT operator: a real FFT along x, then at each x-frequency a
dense ``ny x ny`` product, then the inverse FFT.  Both apply the same table,
so they agree to round-off.
"""

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.fft

from ..grid import block_distribution
from .dense import AssembledMatrix
from .operator import InfluenceOperator
from .transpose import Transpose

# tanh-sinh step and truncation: nodes where the weight is below 1e-20 of
# the interval are dropped (|k h| <= 3.4)
TANH_SINH_STEP = 1.0 / 8.0
TANH_SINH_HALF_COUNT = 28


def tanh_sinh_rule(step=TANH_SINH_STEP, half_count=TANH_SINH_HALF_COUNT):
    """Nodes and weights of the tanh-sinh rule on ``[0, 1]``.

    Returns ``(near, from_lower, weights)``: ``near[k]`` is the distance of
    node ``k`` from its nearer endpoint (accurate even when it is 1e-18),
    ``from_lower[k]`` says which endpoint that is, and ``sum(weights * g)``
    approximates ``int_0^1 g``.
    """
    k = np.arange(-half_count, half_count + 1) * step
    s = 0.5 * math.pi * np.sinh(k)
    # node t in [0, 1]: t = 1 / (1 + exp(-2 s)); 1 - t = 1 / (1 + exp(2 s))
    near = np.where(s < 0, 1.0 / (1.0 + np.exp(-2.0 * s)), 1.0 / (1.0 + np.exp(2.0 * s)))
    weights = step * 0.5 * math.pi * np.cosh(k) / np.cosh(s) ** 2 * 0.5
    return near, s < 0, weights


def strip_integral(offset_x, offset_y, half_x):
    """``k(ox, oy) = int_{ox-A}^{ox+A} d xi / sqrt(xi^2 + oy^2)`` (the log of eq. (26)).

    Logarithmically infinite at ``oy = 0`` when ``|ox| < A``; callers never
    evaluate it there.
    """
    ox = np.asarray(offset_x, dtype=float)
    abs_y = np.abs(np.asarray(offset_y, dtype=float))
    return np.arcsinh((ox + half_x) / abs_y) - np.arcsinh((ox - half_x) / abs_y)


@dataclass(frozen=True)
class EdgeWeight:
    """The weight ``w(y) = l / sqrt(l^2 - y^2)`` of eq. (25) on a blanket's y-patches.

    ``y_edges`` are the patch boundaries, from ``-l`` to ``l``.
    """

    half_length: float
    y_edges: np.ndarray

    @cached_property
    def angles(self):
        """``u = arccos(-y / l)`` at the patch boundaries, from 0 to pi."""
        ratio = np.clip(-self.y_edges / self.half_length, -1.0, 1.0)
        angles = np.arccos(ratio)
        angles[0], angles[-1] = 0.0, math.pi
        return angles

    @property
    def centres(self):
        return 0.5 * (self.y_edges[1:] + self.y_edges[:-1])

    def at_centres(self):
        """``w`` at the patch centres (``p = p' w``), shape ``(ny,)``."""
        half, y = self.half_length, self.centres
        return half / np.sqrt((half - y) * (half + y))

    def integrals(self):
        """``int w dy`` over each patch, ``l (u_{j+1/2} - u_{j-1/2})`` (eq. (29)), mm."""
        return self.half_length * np.diff(self.angles)

    def means(self):
        """Mean of ``w`` over each patch."""
        return self.integrals() / np.diff(self.y_edges)


def singular_coefficients(grid, weight, rows, index_i, index_j, rule=None):
    """Geometric ``F''`` of the y-patch pairs ``(index_i[k], index_j[k])`` at the x-offsets ``rows``
    (``|di|``).

    Returns shape ``(len(rows), len(index_i))``: the displacement at the
    centre of y-patch ``i`` from a unit ``p'`` on y-patch ``j``, ``m``
    patches away along x (mm; times ``K1`` it is the operator's coefficient),
    by the tanh-sinh rule in the paper's angle (see the module doc).
    """
    near, from_lower, weights = tanh_sinh_rule() if rule is None else rule
    half = weight.half_length
    angles = weight.angles
    field_angle = np.arccos(np.clip(-grid.y / half, -1.0, 1.0))
    index_i, index_j = np.asarray(index_i), np.asarray(index_j)
    # the pieces of each pair: split at the field point's own angle when it lies inside patch j (i
    # == j)
    same = index_i == index_j
    pair = np.concatenate([np.arange(len(index_i)), np.flatnonzero(same)])
    piece_i, piece_j = index_i[pair], index_j[pair]
    second = np.zeros(len(pair), dtype=bool)
    second[len(index_i) :] = True
    lower = np.where(second, field_angle[piece_i], angles[piece_j])
    upper = np.where(same[pair] & ~second, field_angle[piece_i], angles[piece_j + 1])
    lower, upper = lower[:, None], upper[:, None]
    length = upper - lower
    # angle of each node relative to the field point's angle, accurately
    # near an endpoint that coincides with it
    start = np.where(from_lower[None, :], lower, upper) - field_angle[piece_i][:, None]
    step = np.where(from_lower[None, :], 1.0, -1.0) * length * near[None, :]
    relative = start + step
    node = field_angle[piece_i][:, None] + relative
    # eta - y_i = -l (cos u - cos u*) = 2 l sin((u + u*)/2) sin((u - u*)/2)
    offset_y = (
        2.0 * half * np.sin(0.5 * (node + field_angle[piece_i][:, None])) * np.sin(0.5 * relative)
    )
    offset_y = np.where(offset_y == 0.0, np.finfo(float).tiny, offset_y)
    node_weights = half * length * weights[None, :]
    values = np.zeros((len(rows), len(index_i)))
    for position, m in enumerate(rows):
        pieces = (strip_integral(m * grid.patch_size_x, offset_y, grid.half_x) * node_weights).sum(
            axis=1
        )
        np.add.at(values[position], pair, pieces)
    return values


def singular_table(grid, weight, rows, rule=None):
    """Geometric ``F''`` for x-offsets ``rows`` (indices ``|di|``), shape ``(len(rows), ny, ny)``.

    ``T[m, i, j]``: :func:`singular_coefficients` of every pair.
    """
    ny = grid.ny
    index_i, index_j = np.divmod(np.arange(ny * ny), ny)
    return singular_coefficients(grid, weight, rows, index_i, index_j, rule).reshape(
        len(rows), ny, ny
    )


def full_singular_table(grid, weight, comm):
    """:func:`singular_table` for every x-offset ``0 .. nx-1``, on every rank. Collective.

    The offsets are shared out over the ranks and the slabs gathered.
    """
    size, rank = comm.Get_size(), comm.Get_rank()
    start, count = block_distribution(grid.nx, size, rank)
    local = singular_table(grid, weight, range(start, start + count))
    counts = [block_distribution(grid.nx, size, r)[1] * grid.ny * grid.ny for r in range(size)]
    table = np.empty((grid.nx, grid.ny, grid.ny))
    comm.Allgatherv(np.ascontiguousarray(local).ravel(), (table.ravel(), counts))
    return table


class EdgeElementFactors:
    """What the singular edge elements' unknown ``p'`` means, for any operator that applies ``F''``.

    Mixin of an :class:`InfluenceOperator` with ``weight`` (an :class:`EdgeWeight`).
    """

    symmetric = False  # the weight belongs to the source patch

    def load_factors(self):
        """``2A int w dy`` per patch (eq. (29)), mm^2."""
        return np.broadcast_to(
            self.grid.patch_size_x * self.weight.integrals()[None, :], self.layout.local_shape
        ).copy()

    def pressure_factors(self):
        return self.weight.at_centres()

    def preconditioner_scale(self):
        """``1 / mean(w)`` per patch: ``F'' ~ F diag(mean w)``, so the unweighted inverse is
        scaled."""
        return (
            np.broadcast_to(1.0 / self.weight.means()[None, :], self.layout.local_shape)
            .ravel()
            .copy()
        )


class FrequencySlabs:
    """A field of x-row slabs transformed along x (padded to ``2 nx``) into slabs of x-frequencies,
    and back.

    The operators that are translation invariant in x only multiply each
    x-frequency's ``ny`` values by a matrix: these slabs hold every y for
    this rank's frequencies (``row_start``, ``row_count`` of ``nx + 1``).
    Collective in both transforms.
    """

    def __init__(self, comm, layout):
        nx, ny = layout.grid.shape
        self.nx = nx
        self._serial = comm.Get_size() == 1
        self._space = Transpose(comm, (nx, ny), dtype=np.float64)
        self._freq = Transpose(comm, (nx + 1, ny))
        if (self._space.row_start, self._space.row_count) != (layout.row_start, layout.row_count):
            raise RuntimeError(
                "mpi4py-fft's row distribution differs from contactpetsc's block distribution"
            )
        if self._space.col_count != self._freq.col_count:
            raise RuntimeError("space and frequency columns are distributed differently")
        self.row_start, self.row_count = self._freq.row_start, self._freq.row_count
        cols = self._space.col_count
        self._freq_cols = np.empty((nx + 1, cols), dtype=complex)
        if self._serial:
            # one rank: the column slab is the field itself, the frequency slab the columns'
            # transform
            self._cols = None
            self.frequencies = self._freq_cols
        else:
            self._cols = np.empty((nx, cols))
            self.frequencies = np.empty((self.row_count, ny), dtype=complex)

    def forward(self, field):
        """``self.frequencies`` = the x-transform of ``field`` (local rows) on this rank's
        frequencies."""
        field = np.ascontiguousarray(field, dtype=float)
        columns = field if self._serial else self._space.rows_to_columns(field, self._cols)
        self._freq_cols[...] = scipy.fft.rfft(columns, n=2 * self.nx, axis=0)
        if not self._serial:
            self._freq.columns_to_rows(self._freq_cols, self.frequencies)
        return self.frequencies

    def backward(self, out):
        """``out`` (local rows) = the restricted inverse x-transform of ``self.frequencies``."""
        if self._serial:
            out[...] = scipy.fft.irfft(self._freq_cols, n=2 * self.nx, axis=0)[: self.nx]
            return out
        self._freq.rows_to_columns(self.frequencies, self._freq_cols)
        self._cols[...] = scipy.fft.irfft(self._freq_cols, n=2 * self.nx, axis=0)[: self.nx]
        if out.flags.c_contiguous and out.dtype == np.float64:
            return self._space.columns_to_rows(self._cols, out)
        out[...] = self._space.columns_to_rows(self._cols, np.empty(out.shape))
        return out


class _SingularOperator(EdgeElementFactors, InfluenceOperator):
    """Shared part of the table operators: the unknown is ``p'``, the coefficients the full
    table."""

    def __init__(self, grid, comm, kernel, weight):
        if not kernel.is_even:
            raise ValueError("singular edge elements apply to frictionless contact only")
        if not grid.is_uniform:
            raise ValueError("singular edge elements need a uniform blanket")
        super().__init__(grid, comm, kernel)
        self.weight = weight
        self.table = kernel.k1 * full_singular_table(grid, weight, comm)

    @property
    def self_influence(self):
        return float(np.mean(np.diagonal(self.table[0])))


class SingularDenseInfluence(AssembledMatrix, _SingularOperator):
    """``K1 F''`` assembled as a PETSc dense matrix (rows distributed)."""

    name = "dense-singular"

    def __init__(self, grid, comm, kernel, weight):
        super().__init__(grid, comm, kernel, weight)
        self._assemble()

    def local_rows(self):
        grid, layout = self.grid, self.layout
        rows_x = np.arange(layout.row_start, layout.row_start + layout.row_count)
        di = np.abs(np.arange(grid.nx)[None, :] - rows_x[:, None])
        iy = np.arange(grid.ny)
        block = self.table[di[:, None, :, None], iy[None, :, None, None], iy[None, None, None, :]]
        return block.reshape(layout.local_size, grid.size)


class SingularFFTInfluence(_SingularOperator):
    """``K1 F''`` applied by FFT along x and dense ``ny x ny`` products along y (the table
    operator).

    Per matvec: the x-transform into slabs of x-frequencies
    (:class:`FrequencySlabs`), each frequency's ``ny`` values times the
    table's ``ny x ny`` spectrum, and back.  Memory per rank:
    ``(nx + 1) ny^2 / P`` reals for the spectrum.  The reference of the
    O(N log N) operator (:mod:`contactpetsc.influence.singular_fast`).  Collective.
    """

    name = "fft-singular-table"

    def __init__(self, grid, comm, kernel, weight):
        super().__init__(grid, comm, kernel, weight)
        nx = grid.nx
        self._slabs = FrequencySlabs(comm, self.layout)
        # circular layout of the x-offsets: index m holds |offset| min(m, 2nx - m);
        # index nx is never reached by a linear convolution (0 keeps it even)
        m = np.arange(2 * nx)
        wrapped = np.minimum(m, 2 * nx - m)
        circular = np.where(
            (wrapped < nx)[:, None, None], self.table[np.minimum(wrapped, nx - 1)], 0.0
        )
        start, count = self._slabs.row_start, self._slabs.row_count
        # an even sequence has a real spectrum
        self.spectrum = np.ascontiguousarray(
            scipy.fft.rfft(circular, axis=0).real[start : start + count]
        )

    def _apply(self, pressure, out):
        frequencies = self._slabs.forward(pressure)
        parts = frequencies.view(float).reshape(frequencies.shape + (2,))
        frequencies.view(float).reshape(parts.shape)[...] = np.matmul(self.spectrum, parts)
        self._slabs.backward(out)
