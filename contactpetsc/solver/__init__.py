"""Solve a scene: build the operator, run the active-set method, make a Result."""
import time
import warnings

import numpy as np
from mpi4py import MPI

from ..errors import BlanketTooSmallError, ConvergenceError
from ..geometry import gap_on_layout
from ..grid import RowLayout
from ..influence import make_operator
from ..materials import elastic_constant_k1
from ..results import Result, summarize
from .active_set import ActiveSetSolver, StepRecord

__all__ = ["solve", "StepRecord"]


def _edge_patches(layout):
    """Local mask of the patches on the blanket's boundary."""
    grid = layout.grid
    rows = np.arange(layout.row_start, layout.row_start + layout.row_count)
    mask = np.zeros(layout.local_shape, dtype=bool)
    mask[(rows == 0) | (rows == grid.nx - 1), :] = True
    mask[:, [0, grid.ny - 1]] = True
    return mask


def _check_edge(result, policy):
    edge = _edge_patches(result.layout) & result.contact
    touching = result.comm.allreduce(int(np.count_nonzero(edge)), op=MPI.SUM)
    if touching == 0:
        return
    message = (f"the contact region reaches the edge of the blanket ({touching} boundary patches in "
               f"contact): the blanket is too small and the answer would be truncated; enlarge "
               f"blanket.size_x / blanket.size_y, or set solver.on_edge_contact = 'warn' if the "
               f"edge is a physical edge of the body")
    if policy == "error":
        raise BlanketTooSmallError(message)
    result.summary.setdefault("warnings", []).append(message)
    warnings.warn(message, RuntimeWarning, stacklevel=3)


def _check_complementarity(result, tolerance):
    summary = result.summary
    if summary["relative_penetration"] > tolerance:
        raise ConvergenceError(
            f"the final state penetrates: max gap violation {summary['max_penetration']:.3e} mm "
            f"(relative {summary['relative_penetration']:.2e} > {tolerance:.1e})", result.steps)


def solve(scene, comm=None, monitor=None):
    """Solve the frictionless contact problem of ``scene``. Collective.

    Parameters
    ----------
    scene : Scene
    comm : mpi4py.MPI.Comm, optional
        Default ``MPI.COMM_WORLD``; ``MPI.COMM_SELF`` solves on this process
        alone.
    monitor : callable, optional
        Called on every rank with each active-set :class:`StepRecord`.

    Returns
    -------
    Result
    """
    comm = MPI.COMM_WORLD if comm is None else comm
    started = time.perf_counter()
    grid = scene.grid
    layout = RowLayout.for_comm(grid, comm)
    kind = scene.solver.resolved_operator(grid)
    operator = make_operator(kind, grid, comm, elastic_constant_k1(scene.body1, scene.body2))
    initial_gap = gap_on_layout(scene.geometry, layout)
    solver = ActiveSetSolver(operator, initial_gap, scene.normal_force, scene.solver, monitor)
    set_up = time.perf_counter()
    outcome = solver.solve()
    solved = time.perf_counter()
    shape = layout.local_shape
    pressure = outcome.pressure.reshape(shape)
    displacement = outcome.displacement.reshape(shape)
    gap = initial_gap + displacement - outcome.approach
    contact = outcome.active.reshape(shape)
    fields = {"pressure": pressure, "displacement": displacement, "gap": gap,
              "initial_gap": initial_gap, "contact": contact.astype(np.int8)}
    timings = {"setup": set_up - started, "solve": solved - set_up,
               "total": solved - started, "matvecs": operator.matvec_count}
    result = Result(scene, layout, comm, fields, outcome.approach, outcome.steps, timings,
                    operator.name, outcome.fallback_used)
    gap_scale = max(abs(outcome.approach), comm.allreduce(float(np.max(np.abs(displacement), initial=0.0)),
                                                         op=MPI.MAX))
    result.summary = summarize(result, gap_scale)
    _check_complementarity(result, 10 * scene.solver.gap_tolerance)
    _check_edge(result, scene.solver.on_edge_contact)
    return result
