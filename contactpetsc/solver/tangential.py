"""The tangential problem after the normal one (``friction.regime = "shift"``, issue 26): the
tangential operator of the scene's bodies and the stick-slip method at the solved pressure, on
the part of the blanket that holds the contact.

Decoupled (Goodman's approximation, and exact for ``K2 = 0``): the pressure is the frictionless
problem's and the traction does not change it.  The traction vanishes outside the contact, so
the problem on the contact's bounding box (a margin of ``TRIM_MARGIN`` patches, FFT-friendly
counts: :func:`~contactpetsc.plan.trim_box`) is the whole blanket's exactly, at the cost of the
box.  No PETSc here.
"""

import time
from dataclasses import dataclass

import numpy as np

from ..grid import Grid, RowLayout
from ..influence.tangential import TangentialInfluence
from ..materials import combined_poisson_ratio, combined_shear_modulus
from ..plan import trim_box
from .stick_slip import StickSlipCG


def tangential_operator_kind(scene):
    """``"dense"`` when the scene names the dense operator, else ``"fft"`` (the dense blocks are
    three matrices of the blanket's size squared), and why."""
    if scene.solver.operator == "dense":
        return "dense", "solver.operator = 'dense'"
    return "fft", "three FFT blocks (x, y and their coupling), whatever the normal operator"


@dataclass
class _Part:
    """The box ``(i0, i1, j0, j1)`` of the blanket that holds the contact, its grid and layout."""

    box: tuple
    grid: Grid
    layout: RowLayout


def contact_part(layout, comm, contact):
    """The part of the blanket around ``contact`` (local rows, bool), or None when it is the whole
    blanket. Collective."""
    from mpi4py import MPI

    grid = layout.grid
    rows = layout.allgather(comm, contact.any(axis=1).astype(np.uint8))
    columns = np.empty(grid.ny, dtype=np.uint8)
    comm.Allreduce(contact.any(axis=0).astype(np.uint8), columns, op=MPI.MAX)
    box = trim_box(rows.astype(bool), columns.astype(bool), worth=1.0)
    if box is None or box == (0, grid.nx, 0, grid.ny):
        return None
    i0, i1, j0, j1 = box
    part_grid = Grid(
        i1 - i0,
        j1 - j0,
        (i1 - i0) * grid.patch_size_x,
        (j1 - j0) * grid.patch_size_y,
        grid.x_edges[i0] + 0.5 * (i1 - i0) * grid.patch_size_x,
        grid.y_edges[j0] + 0.5 * (j1 - j0) * grid.patch_size_y,
    )
    return _Part(box, part_grid, RowLayout.for_comm(part_grid, comm))


def _to_part(layout, part, comm, values):
    """``values`` (the blanket's local rows) on the part's local rows, flat. Collective."""
    i0, _, j0, j1 = part.box
    first = part.layout.row_start
    rows = layout.fetch_rows(
        comm, values.reshape(layout.local_shape), i0 + first, i0 + first + part.layout.row_count
    )
    return np.ascontiguousarray(rows[:, j0:j1]).ravel()


def _from_part(layout, part, comm, values, dtype=float):
    """The part's ``values`` (its local rows) on the blanket's local rows, zero outside the part,
    flat. Collective."""
    i0, i1, j0, j1 = part.box
    first, last = layout.row_start, layout.row_start + layout.row_count
    low, high = max(first, i0), min(last, i1)
    wanted = (low - i0, high - i0) if high > low else (0, 0)
    rows = part.layout.fetch_rows(
        comm, np.asarray(values).reshape(part.layout.local_shape), *wanted
    )
    whole = np.zeros(layout.local_shape, dtype=dtype)
    if rows.shape[0]:
        whole[low - first : high - first, j0:j1] = rows
    return whole.ravel()


def solve_tangential(result, plan, comm, monitor=None):
    """Solve the tangential problem of ``result``'s scene at its pressure. Collective.

    Returns ``(outcome, operator name, seconds, box)`` with the
    :class:`~contactpetsc.solver.stick_slip.StickSlipOutcome` on the whole blanket's local rows
    and the part's ``(i0, i1, j0, j1)`` (None: the whole blanket).
    """
    started = time.perf_counter()
    scene, layout = result.scene, result.layout
    kind, _ = tangential_operator_kind(scene)
    bound = scene.friction.coefficient * result.pressure.ravel()
    part = contact_part(layout, comm, (bound > 0.0).reshape(layout.local_shape))
    grid = result.grid if part is None else part.grid
    if part is not None:
        bound = _to_part(layout, part, comm, bound)
    operator = TangentialInfluence(
        kind,
        grid,
        comm,
        combined_shear_modulus(scene.body1, scene.body2),
        combined_poisson_ratio(scene.body1, scene.body2),
    )
    load = scene.tangential
    method = StickSlipCG(
        operator,
        bound,
        force=load.force,
        shift=load.shift,
        rtol=scene.solver.rtol,
        max_iterations=scene.solver.max_cg_iterations,
        preconditioned=plan.preconditioner == "fourier",
        monitor=monitor,
    )
    outcome = method.solve()
    del operator, method
    if part is not None:
        outcome.traction = np.array(
            [_from_part(layout, part, comm, component) for component in outcome.traction]
        )
        outcome.slip = np.array(
            [_from_part(layout, part, comm, component) for component in outcome.slip]
        )
        outcome.stick = _from_part(layout, part, comm, outcome.stick, dtype=bool)
    return outcome, kind, time.perf_counter() - started, None if part is None else part.box
