"""The tangential problem after the normal one (``friction.regime = "shift"``, issue 26): the
tangential operator of the scene's bodies and the stick-slip method at the solved pressure, on
the part of the blanket that holds the contact.

Decoupled (Goodman's approximation, and exact for ``K2 = 0``): the pressure is the frictionless
problem's and the traction does not change it.  The traction vanishes outside the contact, so
the problem on the contact's bounding box (a margin of ``TRIM_MARGIN`` patches, FFT-friendly
counts: :func:`~contactpetsc.plan.trim_box`) is the whole blanket's exactly, at the cost of the
box.  No PETSc here.
"""

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from ..grid import Grid, RowLayout
from ..influence.coupling import CouplingInfluence
from ..influence.kernels import TangentialKernel
from ..influence.tangential import TangentialInfluence
from ..materials import combined_poisson_ratio, combined_shear_modulus, coupling_compliance
from ..plan import TRIM_MARGIN, tangential_operator, trim_box
from ..summary import RouteCheck
from .gap_scale import largest_magnitude
from .rolling import SteadyRolling, roll_to_force
from .stick_slip import StickSlipCG
from .verify import (
    AGREEMENT,
    contact_lattice,
    periodic_sampled,
    periodic_table,
    sampled_direct,
    values_at,
)


@dataclass
class _Part:
    """The box ``(i0, i1, j0, j1)`` of the blanket that holds the contact, its grid and layout."""

    box: tuple
    grid: Grid
    layout: RowLayout


def contact_part(layout, comm, contact, growth=0.0):
    """The part of the blanket around ``contact`` (local rows, bool), ``growth`` times its larger
    extent wider on each side (and ``TRIM_MARGIN`` patches), or None when it is the whole
    blanket, as it always is on a periodic one (the part's images would load it). Collective."""
    grid = layout.grid
    if grid.periodic is not None:
        return None
    rows = layout.allgather(comm, contact.any(axis=1).astype(np.uint8)).astype(bool)
    columns = np.empty(grid.ny, dtype=np.uint8)
    comm.Allreduce(contact.any(axis=0).astype(np.uint8), columns, op=MPI.MAX)
    columns = columns.astype(bool)
    extent = max(np.count_nonzero(rows), np.count_nonzero(columns))
    margin = TRIM_MARGIN + int(np.ceil(growth * extent))
    box = trim_box(rows, columns, margin=margin, worth=1.0)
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


class TangentialProblem:
    """The tangential problem of ``scene`` on the part of the blanket around ``contact`` (local
    rows, bool; the whole blanket when that is all of it): its operator, built once, and the
    transfers between the blanket's rows and the part's. Collective."""

    def __init__(self, scene, plan, layout, comm, contact, growth=0.0):
        self.scene, self.plan, self.layout, self.comm = scene, plan, layout, comm
        self.part = contact_part(layout, comm, contact.reshape(layout.local_shape), growth)
        self.kind, _ = tangential_operator(scene)
        self.operator = TangentialInfluence(
            self.kind,
            layout.grid if self.part is None else self.part.grid,
            comm,
            combined_shear_modulus(scene.body1, scene.body2),
            combined_poisson_ratio(scene.body1, scene.body2),
        )
        # dissimilar bodies coupled: the pressure's tangential displacement, on the whole blanket
        self.coupling = None
        if plan.coupling is not None:
            self.coupling = CouplingInfluence(
                self.kind, layout.grid, comm, coupling_compliance(scene.body1, scene.body2)
            )

    @property
    def box(self):
        return None if self.part is None else self.part.box

    def gap_change(self, traction):
        """The normal displacement ``N q`` of a traction on the part, on the blanket's local rows
        (flat; dissimilar bodies coupled). Collective."""
        return self.coupling.normal(np.array([self.from_part(part) for part in traction]))

    def holds(self, pressure):
        """Whether the contact of ``pressure`` (the blanket's local rows) lies inside the part,
        off its sides within the blanket (a contact that reaches them may go on beyond).
        Collective."""
        if self.part is None:
            return True
        grid, layout = self.layout.grid, self.layout
        i0, i1, j0, j1 = self.part.box
        inside = np.zeros(layout.local_shape, dtype=bool)
        rows = np.arange(layout.row_start, layout.row_start + layout.row_count)
        low, high = i0 + (i0 > 0), i1 - (i1 < grid.nx)
        left, right = j0 + (j0 > 0), j1 - (j1 < grid.ny)
        inside[(rows >= low) & (rows < high), left:right] = True
        outside = np.asarray(pressure).reshape(layout.local_shape)[~inside] > 0.0
        return not self.comm.allreduce(bool(outside.any()), op=MPI.LOR)

    def to_part(self, values):
        values = np.asarray(values).ravel()
        return values if self.part is None else _to_part(self.layout, self.part, self.comm, values)

    def from_part(self, values, dtype=float):
        if self.part is None:
            return np.asarray(values, dtype=dtype).ravel()
        return _from_part(self.layout, self.part, self.comm, values, dtype)

    def solve(
        self,
        pressure,
        force=None,
        shift=None,
        previous=None,
        monitor=None,
        previous_pressure=None,
        rtol=None,
    ):
        """The state at ``pressure`` (the blanket's local rows) under ``force`` or ``shift``, from
        ``previous`` (a :class:`~contactpetsc.solver.stick_slip.StickSlipOutcome` on the part: the
        slip is the increment since it) at ``previous_pressure`` or from rest; the outcome on the
        part, to ``rtol`` (default ``solver.rtol``).  Started from the nested solve (the coarse
        ones with the same offset), not from the previous state's traction: at 512^2 a history of
        ten states took 12.5 s so and 15.3 s warm (each patch that must stick again restarts the
        conjugacy; 24-42 iterations a state against 24-60). Collective."""
        pressure = np.asarray(pressure).ravel()
        # the previous state's W - A q (read only: the pressure's displacement is added into a new
        # array, the method reads it)
        offset = None if previous is None else previous.offset
        if self.coupling is not None:
            # and the relative tangential displacement of the pressure's change since then
            change = pressure if previous_pressure is None else pressure - previous_pressure.ravel()
            moved = np.array([self.to_part(part) for part in self.coupling.tangential(change)])
            offset = moved if offset is None else offset + moved
        method = StickSlipCG(
            self.operator,
            self.to_part(self.scene.friction.coefficient * pressure),
            force=force,
            shift=shift,
            rtol=self.scene.solver.rtol if rtol is None else rtol,
            max_iterations=self.scene.solver.max_cg_iterations,
            offset=offset,
            preconditioned=self.plan.preconditioner == "fourier",
            monitor=monitor,
        )
        return method.solve()

    def roll(self, pressure, rolling, monitor=None, rtol=None, creepage=None):
        """Steady rolling (``rolling``: the scene's :class:`~contactpetsc.scene.Rolling`) at
        ``pressure`` (the blanket's local rows): the
        :class:`~contactpetsc.solver.rolling.RollingOutcome` on the part, to ``rtol`` (default
        ``solver.rtol``), at the creepages given or (force control) at those found for the
        force (from ``creepage``, a nearby problem's, or zero); the spin about the blanket's
        origin (the part's coordinates are the blanket's).  Dissimilar bodies coupled: the
        pressure's relative tangential displacement ``N^T p`` rolls with the contact, its
        rolling derivative in the slip. Collective."""
        pressure = np.asarray(pressure).ravel()
        rtol = self.scene.solver.rtol if rtol is None else rtol
        displacement = None
        if self.coupling is not None:
            displacement = np.array(
                [self.to_part(part) for part in self.coupling.tangential(pressure)]
            )
        method = SteadyRolling(
            self.operator,
            self.to_part(self.scene.friction.coefficient * pressure),
            rolling.creepage or (0.0, 0.0),
            rolling.spin,
            rtol=rtol,
            monitor=monitor,
            displacement=displacement,
        )
        if rolling.force is not None:
            return roll_to_force(method, rolling.force, rtol, creepage)
        return method.solve()

    def dissipated(self, outcome):
        """``sum q . s dA`` over the part: the energy the step's slip dissipated, N mm.
        Collective."""
        local = float(np.sum(outcome.traction * outcome.slip)) * self.operator.grid.patch_area
        return self.comm.allreduce(local, op=MPI.SUM)

    def check(self, outcome):
        """The displacement of ``outcome``'s traction recomputed by direct sums of the
        coefficients at a lattice of patches over the contact (on a periodic blanket circular
        sums of each block's offset table), against the operator's product (the method's route):
        a :class:`~contactpetsc.summary.RouteCheck` (their largest difference relative to the
        largest displacement, within ``AGREEMENT`` of the route). Collective."""
        operator = self.operator
        grid, layout, comm = operator.grid, operator.layout, self.comm
        traction = outcome.traction
        contact = (outcome.stick | (np.hypot(traction[0], traction[1]) > 0.0)).reshape(
            layout.local_shape
        )
        points = contact_lattice(grid, comm, layout, contact)
        applied = operator.apply(traction)
        shear, nu = operator.shear_modulus, operator.poisson_ratio

        periodic = grid.periodic is not None
        tables = {}  # a periodic block's table, made once for both of its products

        def direct(component, values):
            kernel = TangentialKernel(shear, nu, component)
            if periodic:
                if component not in tables:
                    tables[component] = periodic_table(grid, comm, kernel)
                table = tables[component]
                return periodic_sampled(grid, comm, layout, kernel, values, points, table)
            return sampled_direct(grid, comm, layout, kernel, values, points)

        recomputed = [direct("xx", traction[0]), direct("yy", traction[1])]
        if nu != 0.0:
            recomputed[0] = recomputed[0] + direct("xy", traction[1])
            recomputed[1] = recomputed[1] + direct("xy", traction[0])
        scale = largest_magnitude(comm, applied)
        difference = max(
            float(np.max(np.abs(values_at(comm, layout, applied[k], points) - recomputed[k])))
            for k in (0, 1)
        )
        value = difference / scale if scale > 0 else 0.0
        kind = "periodic-sampled" if periodic else "sampled"
        limit = AGREEMENT[kind]
        return RouteCheck(route=kind, value=value, limit=limit, passed=bool(value <= limit))

    def embedded(self, outcome):
        """``outcome`` with its traction, slip and stick set on the blanket's local rows."""
        return dataclasses.replace(
            outcome,
            traction=np.array([self.from_part(component) for component in outcome.traction]),
            slip=np.array([self.from_part(component) for component in outcome.slip]),
            stick=self.from_part(outcome.stick, dtype=bool),
        )


def solve_tangential(result, plan, comm, monitor=None):
    """Solve the tangential problem of ``result``'s scene at its pressure. Collective.

    Returns ``(outcome, operator name, seconds, box)`` with the
    :class:`~contactpetsc.solver.stick_slip.StickSlipOutcome` on the whole blanket's local rows
    and the part's ``(i0, i1, j0, j1)`` (None: the whole blanket).
    """
    started = time.perf_counter()
    scene = result.scene
    problem = TangentialProblem(scene, plan, result.layout, comm, result.pressure > 0.0)
    load = scene.tangential
    outcome = problem.solve(result.pressure, load.force, load.shift, monitor=monitor)
    # one state: no next state starts from its offset
    outcome.offset = None
    outcome.check = problem.check(outcome)
    outcome = problem.embedded(outcome)
    return outcome, problem.kind, time.perf_counter() - started, problem.box


def solve_rolling(result, plan, comm, monitor=None):
    """Solve steady rolling at ``result``'s pressure (``friction.regime = "rolling"``).
    Collective.

    Returns ``(outcome, operator name, seconds, box)`` as :func:`solve_tangential`, with the
    :class:`~contactpetsc.solver.rolling.RollingOutcome` on the whole blanket's local rows.
    """
    started = time.perf_counter()
    scene = result.scene
    problem = TangentialProblem(scene, plan, result.layout, comm, result.pressure > 0.0)
    outcome = problem.roll(result.pressure, scene.rolling, monitor)
    outcome.check = problem.check(outcome)
    outcome = problem.embedded(outcome)
    return outcome, problem.kind, time.perf_counter() - started, problem.box
