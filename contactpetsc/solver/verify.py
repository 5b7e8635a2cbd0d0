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
dense, larger, uniform                  ``fft``: the whole-blanket FFT convolution
FFT, larger                             ``sampled``: direct sums at a ``SAMPLES`` x ``SAMPLES``
                                        lattice over the contact, each rank its rows' share;
                                        the gaps are the method's own whole-blanket FFT
                                        product's (a trimmed part's is a new whole-blanket
                                        product): a second FFT would be the same route, at
                                        the memory of a second operator
singular, table of at most 2^20         ``table``: the ``nx ny^2`` table applied by FFT along x
singular, larger                        ``singular-sampled``: the exact ``F''`` integrals of
                                        the lattice's columns, summed directly
periodic (its circular FFT)             ``periodic-sampled``: direct circular sums of the
                                        offset table (a fresh operator's) at the lattice
======================================  =========================================================

Two routes agree to rounding (``AGREEMENT``; the fast singular operator to
its Gauss rule's bound).  Beyond the fields of the result a check holds at
most two arrays of the local rows (the gap and the recomputed displacement).
No PETSc; collective.
"""

from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from ..hardness import plastic_patches
from ..influence import make_operator
from ..influence.kernels import offset_table
from .gap_scale import gap_scale, largest_magnitude, rounding_floor

# the direct sum's limit: ny^2 kernel values a pair of rows, (nx ny)^2 in all
DIRECT_PATCHES = 4096
# the singular table route's limit: (nx ny^2) coefficients integrated, about a second
TABLE_VALUES = 1 << 20
# the sampled routes' direct sums: a SAMPLES x SAMPLES lattice over the patches in contact, the
# kernel's values evaluated BLOCK_VALUES at a time
SAMPLES = 5
BLOCK_VALUES = 1 << 20
# two routes' products agree to this, relative to the largest displacement (the fast singular
# operator's Gauss rule is good to 1e-10 of the table's coefficients)
AGREEMENT = {
    "direct": 1e-12,
    "fft": 1e-12,
    "sampled": 1e-12,
    "table": 1e-10,
    "singular-sampled": 1e-10,
    "periodic-sampled": 1e-12,
}


def route(scene, plan):
    """The check's route for a solve of ``scene`` as ``plan`` says (see the module doc)."""
    grid = scene.grid
    if grid.periodic is not None:
        return "periodic-sampled"
    if plan.singular_edges:
        return "table" if grid.nx * grid.ny**2 <= TABLE_VALUES else "singular-sampled"
    if grid.size <= DIRECT_PATCHES or not grid.is_uniform:
        return "direct"
    return "fft" if plan.operator == "dense" else "sampled"


def recomputed_displacement(scene, plan, comm, layout, unknown, cache=None):
    """``K unknown`` on the local rows of the whole blanket on the check's route (None for the
    sampled routes), and the route. ``cache`` (``domains.OperatorCache``) lends a check operator
    built for an earlier solve of the same blanket and kernel (the critical-slope trials).
    Collective."""
    kind = route(scene, plan)
    if kind == "direct":
        return direct_product(scene.grid, comm, layout, plan.kernel, unknown), kind
    if kind not in ("fft", "table"):
        return None, kind

    def build():
        if kind == "fft":
            return make_operator("fft", scene.grid, comm, plan.kernel)
        from ..influence.singular import SingularFFTInfluence

        return SingularFFTInfluence(scene.grid, comm, plan.kernel, _edge_weight(scene))

    kernel = plan.kernel
    key = (
        "check",
        kind,
        scene.grid,
        getattr(scene.geometry, "half_length", None),
        kernel.k1,
        kernel.k2,
        kernel.direction,
    )
    operator = build() if cache is None else cache.get(key, build, counted=False)
    return operator.apply(unknown), kind


def _edge_weight(scene):
    from ..influence.singular import EdgeWeight

    return EdgeWeight(scene.geometry.half_length, scene.grid.y_edges)


def sampled_singular(grid, comm, layout, kernel, weight, unknown, points):
    """``K1 F'' p'`` at the global patches ``points`` by direct sums of the exact ``F''`` integrals,
    on every rank: for each sampled y-column its coefficients to every source patch at every
    x-offset (``nx ny`` integrals), each rank summing its own rows. Collective."""
    from ..influence.singular import singular_coefficients

    unknown = np.asarray(unknown, dtype=float).reshape(layout.local_shape)
    rows = np.arange(layout.row_start, layout.row_start + layout.row_count)
    sources = np.arange(grid.ny)
    coefficients = {
        j: kernel.k1
        * singular_coefficients(grid, weight, range(grid.nx), np.full(grid.ny, j), sources)
        for j in sorted({j for _, j in points})
    }
    sums = np.array([np.vdot(coefficients[j][np.abs(rows - i)], unknown) for i, j in points])
    return comm.allreduce(sums, op=MPI.SUM)


def sampled_direct(grid, comm, layout, kernel, unknown, points):
    """``K unknown`` at the global patches ``points`` (``(i, j)`` pairs) by direct sums, on every
    rank.

    Each rank sums its own rows' sources: for each sampled row the kernel
    at the offsets from its rows (a block of at most ``BLOCK_VALUES``
    values at a time, every y-offset), shared by the row's sampled
    columns; the sums are reduced.  Uniform blanket.  Collective.
    """
    unknown = np.asarray(unknown, dtype=float).reshape(layout.local_shape)
    ny = grid.ny
    offset_y = np.arange(-(ny - 1), ny) * grid.patch_size_y
    step = max(1, BLOCK_VALUES // (2 * ny))
    sums = np.zeros(len(points))
    for i in sorted({i for i, _ in points}):
        wanted = [(index, j) for index, (row, j) in enumerate(points) if row == i]
        for start in range(0, layout.row_count, step):
            rows = slice(start, min(start + step, layout.row_count))
            offset_x = layout.local_x()[rows] - grid.x[i]
            block = kernel(offset_x[:, None], offset_y[None, :], grid.half_x, grid.half_y)
            # source column l seen from field column j: offset index l - j + ny - 1
            for index, j in wanted:
                sums[index] += np.vdot(block[:, ny - 1 - j : 2 * ny - 1 - j], unknown[rows])
    return comm.allreduce(sums, op=MPI.SUM)


def periodic_sampled(grid, comm, layout, kernel, unknown, points, table=None):
    """The periodic operator's product at the global patches ``points`` by direct circular sums
    ``u_ij = sum_kl T((i - k) mod nx, (j - l) mod ny) p_kl``, on every rank.

    The offset table ``T`` comes from a periodic operator built afresh (its spectrum's inverse
    transform, a rank's rows: ``table``, when one was made for another product of the same
    kernel); its rows pass round a ring of the ranks (``P - 1`` exchanges), and each rank adds the
    terms of its own rows of ``p`` that each block of table rows reaches.  No FFT product and no
    rank holds more than two ranks' rows of the table.  Collective."""
    unknown = np.asarray(unknown, dtype=float).reshape(layout.local_shape)
    if table is None:
        table = periodic_table(grid, comm, kernel)
    size, rank = comm.Get_size(), comm.Get_rank()
    starts = comm.allgather(layout.row_start)
    own = np.arange(layout.row_start, layout.row_start + layout.row_count)
    columns = np.arange(grid.ny)
    sums = np.zeros(len(points))
    for shift in range(size):
        source = (rank + shift) % size
        if shift:
            table = comm.sendrecv(table, dest=(rank - 1) % size, source=(rank + 1) % size)
        offsets = starts[source] + np.arange(table.shape[0])
        for index, (i, j) in enumerate(points):
            rows = (i - offsets) % grid.nx  # the source row each table row reaches from row i
            mine = (rows >= own[0]) & (rows <= own[-1]) if own.size else np.zeros(0, bool)
            if np.any(mine):
                block = table[np.ix_(np.flatnonzero(mine), (j - columns) % grid.ny)]
                sums[index] += np.vdot(block, unknown[rows[mine] - layout.row_start])
    return comm.allreduce(sums, op=MPI.SUM)


def periodic_table(grid, comm, kernel):
    """This rank's rows of the offset table of ``kernel``'s periodic operator, built afresh
    (:func:`periodic_sampled`). Collective."""
    return make_operator("fft", grid, comm, kernel).table_rows()


def contact_lattice(grid, comm, layout, contact):
    """``SAMPLES`` x ``SAMPLES`` global patches spread over the bounding box of ``contact``.
    Collective."""
    rows = np.flatnonzero(contact.any(axis=1)) + layout.row_start
    columns = np.flatnonzero(contact.any(axis=0))
    box = np.array(
        [
            rows.min(initial=grid.nx),
            -rows.max(initial=-1),
            columns.min(initial=grid.ny),
            -columns.max(initial=-1),
        ],
        dtype=np.int64,
    )
    reduced = np.empty_like(box)
    comm.Allreduce(box, reduced, op=MPI.MIN)
    low_i, high_i, low_j, high_j = reduced * np.array([1, -1, 1, -1])
    if high_i < low_i:  # no contact: the whole blanket
        low_i, high_i, low_j, high_j = 0, grid.nx - 1, 0, grid.ny - 1
    along_i = np.unique(np.linspace(low_i, high_i, SAMPLES).round().astype(int))
    along_j = np.unique(np.linspace(low_j, high_j, SAMPLES).round().astype(int))
    return [(int(i), int(j)) for i in along_i for j in along_j]


def values_at(comm, layout, values, points):
    """The local ``values`` at the global ``points``, on every rank. Collective."""
    values = np.asarray(values).reshape(layout.local_shape)
    first, last = layout.row_start, layout.row_start + layout.row_count
    local = np.array([values[i - first, j] if first <= i < last else 0.0 for i, j in points])
    return comm.allreduce(local, op=MPI.SUM)


def direct_product(grid, comm, layout, kernel, unknown):
    """``u_i = sum_j K(x_j - x_i, y_j - y_i, A_j, B_j) p_j`` on the local rows, summed directly.
    Collective.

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
    """``out`` (the local field rows) += the sums over the source rows ``first ...`` holding
    ``block``, one field patch at a time (a contiguous block of the offset table, or the kernel at
    its offsets)."""
    last, ny = first + block.shape[0], grid.ny
    half_x, half_y = 0.5 * grid.sides_x[first:last, None], 0.5 * grid.sides_y[None, :]
    for local, row in enumerate(range(layout.row_start, layout.row_start + layout.row_count)):
        if table is not None:
            # source (k, l) seen from field (row, j): table index (k - row + nx - 1, l - j + ny - 1)
            rows = table[first - row + grid.nx - 1 : last - row + grid.nx - 1]
            out[local] += [np.vdot(rows[:, ny - 1 - j : 2 * ny - 1 - j], block) for j in range(ny)]
            continue
        offset_x = (grid.x[first:last] - grid.x[row])[:, None]
        out[local] += [
            np.vdot(kernel(offset_x, (grid.y - y)[None, :], half_x, half_y), block) for y in grid.y
        ]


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


def verify(scene, plan, comm, layout, surface, displacement, cache=None):
    """The :class:`Verification` of a solved ``surface`` (whole-blanket local rows) whose method
    gave ``displacement``; ``cache`` as for :func:`recomputed_displacement`. Collective."""
    checked, kind = recomputed_displacement(scene, plan, comm, layout, surface.unknown, cache)
    measured = displacement if checked is None else checked
    scale = gap_scale(comm, measured)
    approach = surface.approach_less_offset
    contact = np.asarray(surface.contact, dtype=bool)
    plastic = plastic_patches(scene, surface.unknown, contact.shape)
    gap = surface.initial_gap - surface.gap_offset  # exact where the offset dominates (Sterbenz)
    magnitude = _largest_on(comm, gap, contact)
    gap += measured
    gap -= approach
    contact_gap = _largest_on(comm, gap, contact & ~plastic)
    # at the cap (materials.hardness) the surfaces may overlap, not open
    opening = comm.allreduce(float(np.max(gap, where=plastic, initial=0.0)), op=MPI.MAX)
    contact_gap = max(contact_gap, opening)
    penetration = comm.allreduce(
        max(-float(np.min(gap, where=~plastic, initial=0.0)), 0.0), op=MPI.MAX
    )
    del gap
    difference = 0.0
    if checked is not None:
        checked -= displacement
        difference = largest_magnitude(comm, checked)
        del checked
    else:
        points = contact_lattice(scene.grid, comm, layout, contact)
        if kind == "sampled":
            direct = sampled_direct(scene.grid, comm, layout, plan.kernel, surface.unknown, points)
        elif kind == "periodic-sampled":
            direct = periodic_sampled(
                scene.grid, comm, layout, plan.kernel, surface.unknown, points
            )
        else:
            direct = sampled_singular(
                scene.grid, comm, layout, plan.kernel, _edge_weight(scene), surface.unknown, points
            )
        difference = float(np.max(np.abs(values_at(comm, layout, displacement, points) - direct)))

    def relative(value):
        return value / scale if scale > 0 else 0.0

    return Verification(
        route=kind,
        disagreement=relative(difference),
        contact_gap=relative(contact_gap),
        penetration=relative(penetration),
        floor=relative(rounding_floor(magnitude, scale)),
    )


def _largest_on(comm, values, mask):
    """``max |values|`` where ``mask``, over all ranks (no temporary array). Collective."""
    local = max(
        float(np.max(values, where=mask, initial=0.0)),
        -float(np.min(values, where=mask, initial=0.0)),
    )
    return comm.allreduce(local, op=MPI.MAX)
