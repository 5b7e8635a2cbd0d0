"""The final displacement recomputed on a route independent of the method's (issue 25, item 4).

The post-solve checks measure the gap ``f + u - delta``.  If ``u`` came
from the method's own operator, an operator error (a wrong coefficient, a
wrong fold of the mirror images, a wrong part embedded) would give a state
that satisfies them and is wrong.  Here the solved unknowns on the whole
blanket are multiplied again by an operator built afresh, on a route the
method did not take:

======================================  =========================================================
the method's operator                   the check's route
======================================  =========================================================
FFT, dense or folded, up to 4096        ``direct``: the kernel's offsets summed row by row
patches (any graded blanket)            (no matrix kept, no FFT)
dense or folded, larger, uniform        ``fft``: the whole-blanket FFT convolution, and the direct
FFT, larger                             sum at ``SAMPLES`` patches across the contact (the FFT
                                        alone would be the method's formula rebuilt: not its
                                        coefficients or its domain, but its route)
singular fast, table of at most 2^20    ``table``: the ``nx ny^2`` table applied by FFT along x
singular fast, larger                   ``fast``: the fast operator rebuilt (its formula is held
                                        by the operator contract test against the table)
singular dense or table                 ``fast``: far-field convolutions and the exact near part
======================================  =========================================================

Two routes agree to rounding (``AGREEMENT``; the fast singular operator to
its Gauss rule's bound).  No PETSc; collective.
"""
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from ..influence import make_operator
from ..influence.kernels import offset_table
from .gap_scale import gap_scale, largest_magnitude, rounding_floor

# the direct sum's limit: ny^2 kernel values a pair of rows, (nx ny)^2 in all
DIRECT_PATCHES = 4096
# the singular table route's limit: (nx ny^2) coefficients integrated, about a second
TABLE_VALUES = 1 << 20
# the fft route's direct sums: a SAMPLES x SAMPLES lattice over the patches in contact
SAMPLES = 5
# two routes' products agree to this, relative to the largest displacement (the fast singular operator's
# Gauss rule is good to 1e-10 of the table's coefficients)
AGREEMENT = {"direct": 1e-12, "fft": 1e-12, "table": 1e-10, "fast": 1e-10}


def route(scene, plan):
    """The check's route for a solve of ``scene`` as ``plan`` says (see the module doc)."""
    grid = scene.grid
    if plan.singular_edges:
        if plan.operator == "fft" and grid.nx * grid.ny ** 2 <= TABLE_VALUES:
            return "table"
        return "fast"
    if grid.size <= DIRECT_PATCHES or not grid.is_uniform:
        return "direct"
    return "fft"


def recomputed_displacement(scene, plan, comm, layout, unknown):
    """``K unknown`` on the local rows of the whole blanket, on the check's route, and the route. Collective."""
    kind = route(scene, plan)
    if kind == "direct":
        return direct_product(scene.grid, comm, layout, plan.kernel, unknown), kind
    weight = None
    if plan.singular_edges:
        from ..influence.singular import EdgeWeight, SingularFFTInfluence

        weight = EdgeWeight(scene.geometry.half_length, scene.grid.y_edges)
        if kind == "table":
            return SingularFFTInfluence(scene.grid, comm, plan.kernel, weight).apply(unknown), kind
    return make_operator("fft", scene.grid, comm, plan.kernel, weight).apply(unknown), kind


def sampled_direct(grid, comm, layout, kernel, unknown, points):
    """``K unknown`` at the global patches ``points`` (``(i, j)`` pairs) by direct sums, on every rank.

    Each rank sums its own rows' sources (one contiguous block of the
    offset table a point) and the sums are reduced: no rank holds more than
    its rows.  Uniform blanket.  Collective.
    """
    table = offset_table(kernel, grid)
    unknown = np.asarray(unknown, dtype=float).reshape(layout.local_shape)
    first, last = layout.row_start, layout.row_start + layout.row_count
    sums = np.array([np.vdot(table[first - i + grid.nx - 1:last - i + grid.nx - 1, grid.ny - 1 - j:2 * grid.ny - 1 - j],
                             unknown) for i, j in points])
    return comm.allreduce(sums, op=MPI.SUM)


def contact_lattice(grid, comm, layout, contact):
    """``SAMPLES`` x ``SAMPLES`` global patches spread over the bounding box of ``contact``. Collective."""
    rows = np.flatnonzero(contact.any(axis=1)) + layout.row_start
    columns = np.flatnonzero(contact.any(axis=0))
    box = np.array([rows.min(initial=grid.nx), -rows.max(initial=-1), columns.min(initial=grid.ny),
                    -columns.max(initial=-1)], dtype=np.int64)
    reduced = np.empty_like(box)
    comm.Allreduce(box, reduced, op=MPI.MIN)
    low_i, high_i, low_j, high_j = reduced * np.array([1, -1, 1, -1])
    if high_i < low_i:  # no contact: the whole blanket
        low_i, high_i, low_j, high_j = 0, grid.nx - 1, 0, grid.ny - 1
    along_i = np.unique(np.linspace(low_i, high_i, SAMPLES).round().astype(int))
    along_j = np.unique(np.linspace(low_j, high_j, SAMPLES).round().astype(int))
    return [(int(i), int(j)) for i in along_i for j in along_j]


def _at(comm, layout, values, points):
    """The local ``values`` at the global ``points``, on every rank. Collective."""
    values = np.asarray(values).reshape(layout.local_shape)
    first, last = layout.row_start, layout.row_start + layout.row_count
    local = np.array([values[i - first, j] if first <= i < last else 0.0 for i, j in points])
    return comm.allreduce(local, op=MPI.SUM)


def direct_product(grid, comm, layout, kernel, unknown):
    """``u_i = sum_j K(x_j - x_i, y_j - y_i, A_j, B_j) p_j`` on the local rows, summed directly. Collective.

    The ranks' rows of unknowns pass round a ring (``P - 1`` exchanges):
    each rank adds the sums over one rank's source rows at a time to its
    own field rows, and no rank holds more rows than two ranks' at once.
    The kernel's values for one field row and one block of source rows are
    used once and dropped.
    """
    size, rank = comm.Get_size(), comm.Get_rank()
    starts = comm.allgather(layout.row_start)
    block = np.ascontiguousarray(np.asarray(unknown, dtype=float).reshape(layout.local_shape))
    out = np.zeros(layout.local_shape)
    table = offset_table(kernel, grid) if grid.is_uniform else None
    for shift in range(size):
        source = (rank + shift) % size
        if shift:
            block = comm.sendrecv(block, dest=(rank - 1) % size, source=(rank + 1) % size)
        if block.shape[0]:
            _add_block(grid, kernel, table, layout, starts[source], block, out)
    return out


def _add_block(grid, kernel, table, layout, first, block, out):
    """``out`` (the local field rows) += the sums over the source rows ``first ...`` holding ``block``, one
    field patch at a time (a contiguous block of the offset table, or the kernel at its offsets)."""
    last, ny = first + block.shape[0], grid.ny
    half_x, half_y = 0.5 * grid.sides_x[first:last, None], 0.5 * grid.sides_y[None, :]
    for local, row in enumerate(range(layout.row_start, layout.row_start + layout.row_count)):
        if table is not None:
            # source (k, l) seen from field (row, j): table index (k - row + nx - 1, l - j + ny - 1)
            rows = table[first - row + grid.nx - 1:last - row + grid.nx - 1]
            out[local] += [np.vdot(rows[:, ny - 1 - j:2 * ny - 1 - j], block) for j in range(ny)]
            continue
        offset_x = (grid.x[first:last] - grid.x[row])[:, None]
        out[local] += [np.vdot(kernel(offset_x, (grid.y - y)[None, :], half_x, half_y), block) for y in grid.y]


@dataclass(frozen=True)
class Verification:
    """The final state measured with the recomputed displacement, relative to its largest value.

    ``disagreement``: ``max |u_method - u_check|``; ``contact_gap``: the
    largest ``|f + u - delta|`` on the contact; ``penetration``: the largest
    ``-(f + u - delta)`` anywhere; ``floor``: the rounding of ``f + u -
    delta`` on the contact (:func:`~contactpetsc.solver.gap_scale.rounding_floor`),
    below which no gap can be measured.  The gap is the method's, less its
    smallest value, with the method's approach to it: no offset's rounding.
    """

    route: str
    disagreement: float
    contact_gap: float
    penetration: float
    floor: float


def verify(scene, plan, comm, layout, surface, displacement):
    """The :class:`Verification` of a solved ``surface`` (whole-blanket local rows) whose method gave
    ``displacement``. Collective."""
    checked, kind = recomputed_displacement(scene, plan, comm, layout, surface.unknown)
    scale = gap_scale(comm, checked)
    gap = surface.initial_gap - surface.gap_offset  # exact where the offset dominates (Sterbenz)
    approach = surface.approach_less_offset
    if approach is None:
        approach = surface.approach - surface.gap_offset
    contact = np.asarray(surface.contact, dtype=bool)
    magnitude = comm.allreduce(float(np.max(np.abs(gap), where=contact, initial=0.0)), op=MPI.MAX)
    gap = gap + checked
    gap -= approach
    contact_gap = comm.allreduce(float(np.max(np.abs(gap), where=contact, initial=0.0)), op=MPI.MAX)
    penetration = comm.allreduce(max(-float(np.min(gap, initial=0.0)), 0.0), op=MPI.MAX)
    difference = largest_magnitude(comm, np.asarray(displacement) - checked)
    del gap, checked
    if kind == "fft" and not plan.singular_edges:
        points = contact_lattice(scene.grid, comm, layout, contact)
        direct = sampled_direct(scene.grid, comm, layout, plan.kernel, surface.unknown, points)
        difference = max(difference, float(np.max(np.abs(_at(comm, layout, displacement, points) - direct))))

    def relative(value):
        return value / scale if scale > 0 else 0.0

    return Verification(route=kind, disagreement=relative(difference), contact_gap=relative(contact_gap),
                        penetration=relative(penetration), floor=relative(rounding_floor(magnitude, scale)))
