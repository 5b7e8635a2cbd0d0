"""Solve a scene: build the operator, run the active-set method, make a Result."""
import dataclasses
import time
import warnings

import numpy as np
from mpi4py import MPI

from ..errors import BlanketTooSmallError, ConvergenceError, SceneError
from ..geometry import gap_on_layout
from ..geometry import QuadraticGap
from ..grid import Grid, RowLayout
from ..influence import ContactKernel, make_operator
from ..influence.dense import FoldedDenseInfluence
from ..influence.singular import EdgeWeight
from ..symmetry import Reduction, allgather_field, global_gap, mirror_axes
from ..materials import elastic_constant_k1, elastic_constant_k2
from ..results import Result, add_edge_intensity, add_friction, summarize
from ..scene import cg_applies
from .active_set import ActiveSetSolver, StepRecord
from .cg import ConstrainedCG
from .slope import critical_slope

__all__ = ["solve", "StepRecord"]


def _edge_patches(layout, physical_edges_x=False, physical_edges_y=False):
    """Local mask of the patches on the blanket's boundary.

    With ``physical_edges_y`` the y-edges are the body's own ends (a finite
    roller), where contact is expected, and do not count; likewise x.
    """
    grid = layout.grid
    rows = np.arange(layout.row_start, layout.row_start + layout.row_count)
    mask = np.zeros(layout.local_shape, dtype=bool)
    if not physical_edges_x:
        mask[(rows == 0) | (rows == grid.nx - 1), :] = True
    if not physical_edges_y:
        mask[:, [0, grid.ny - 1]] = True
    return mask


def _check_edge(result, policy):
    geometry = result.scene.geometry
    edge = _edge_patches(result.layout, getattr(geometry, "physical_edges_x", False),
                         getattr(geometry, "physical_edges_y", False)) & result.contact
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


def contact_kernel(scene):
    """The influence kernel of ``scene``: ``K1 F``, plus ``K2 F'`` with friction.

    The Cerruti term is built only when it changes the gap (``mu > 0`` and
    ``K2 != 0``); identical materials give ``K2 = 0`` exactly.
    """
    k1 = elastic_constant_k1(scene.body1, scene.body2)
    friction = scene.friction
    if friction.coefficient == 0.0:
        return ContactKernel(k1)
    k2 = elastic_constant_k2(scene.body1, scene.body2, friction.coefficient)
    return ContactKernel(k1, k2, friction.direction_vector)


def resolved_method(scene, kernel, reduced=False):
    """``scene.solver.method``, with ``auto`` resolved: constrained CG where it applies, else active set.

    A symmetry-reduced problem (folded, not symmetric as a matrix) uses the active set.
    """
    if scene.solver.method != "auto":
        return scene.solver.method
    if reduced:
        return "active-set"
    reason = cg_applies(scene.solver, scene.grid, scene.edge_elements, not kernel.is_even)
    return "active-set" if reason else "cg"


def symmetry_reduction(scene, kernel, comm):
    """``(reduction, whole_gap)``: the :class:`~contactpetsc.symmetry.Reduction` of ``scene`` or None,
    and the gap on the whole blanket it was decided from (None when not needed). Collective.
    """
    grid = scene.grid
    if (scene.solver.symmetry != "auto" or not kernel.is_even or scene.singular_edges or not grid.is_uniform
            or scene.solver.resolved_operator(grid) != "dense" or scene.solver.method == "cg"):
        return None, None
    whole_gap = global_gap(scene.geometry, grid)
    axes = comm.bcast(mirror_axes(whole_gap), root=0)  # every rank computed the same; agree anyway
    return (Reduction(grid, axes), whole_gap) if axes else (None, None)


def _solve_normal(scene, comm, kernel, monitor):
    """One normal-contact solve with ``kernel``; returns a Result. Collective."""
    started = time.perf_counter()
    grid = scene.grid
    layout = RowLayout.for_comm(grid, comm)
    edge_weight = EdgeWeight(scene.geometry.half_length, grid.y_edges) if scene.singular_edges else None
    reduction, whole_gap = symmetry_reduction(scene, kernel, comm)
    full_gap = gap_on_layout(scene.geometry, layout)
    if reduction is None:
        operator = make_operator(scene.solver.resolved_operator(grid), grid, comm, kernel, edge_weight)
        initial_gap = full_gap
    else:
        operator = FoldedDenseInfluence(reduction, comm, kernel)
        initial_gap = reduction.restrict(whole_gap)[operator.layout.rows]
    method = resolved_method(scene, kernel, reduced=reduction is not None)
    if method == "cg" and scene.solver.petsc_options:
        first = sorted(scene.solver.petsc_options)[0]
        raise SceneError(f"solver.petsc_options.{first}",
                         "PETSc options apply to the KSP of the active-set method, but solver.method resolves "
                         "to 'cg' here: set solver.method = 'active-set'")
    if method == "cg":
        solver = ConstrainedCG(operator, initial_gap, scene.normal_force, scene.solver, monitor)
    else:
        solver = ActiveSetSolver(operator, initial_gap, scene.normal_force, scene.solver, monitor)
    set_up = time.perf_counter()
    outcome = solver.solve()
    solved = time.perf_counter()
    shape = layout.local_shape
    if reduction is not None:
        # unfold the reduced fields onto the whole blanket (these scenes are small: dense operator)
        solved_layout = operator.layout
        for name in ("pressure", "displacement", "active"):
            reduced = allgather_field(comm, solved_layout,
                                      getattr(outcome, name).reshape(solved_layout.local_shape))
            setattr(outcome, name, np.ascontiguousarray(reduction.unfold(reduced)[layout.rows]).ravel())
    unknown = outcome.pressure.reshape(shape)
    factors = operator.pressure_factors()
    pressure = unknown if factors is None else unknown * factors[None, :]
    displacement = outcome.displacement.reshape(shape)
    initial_gap = full_gap
    fields = {"pressure": pressure, "displacement": displacement,
              "gap": initial_gap + displacement - outcome.approach,
              "initial_gap": initial_gap, "contact": outcome.active.reshape(shape).astype(np.int8)}
    if factors is not None:
        fields["pressure_coefficient"] = unknown
    timings = {"setup": set_up - started, "solve": solved - set_up,
               "symmetry": {"axes": list(reduction.axes), "unknowns": reduction.grid.size, "patches": grid.size}
               if reduction is not None else None,
               "total": solved - started, "matvecs": operator.matvec_count,
               "preconditioner_applications": solver.preconditioner_applications,
               "coarse_iterations": getattr(solver, "coarse_iterations", [])}
    # the areas are the load factors unless the unknowns are singular-element coefficients
    load_factors = operator.load_factors() if factors is not None else None
    name, approach, steps, fallback_used = operator.name, outcome.approach, outcome.steps, outcome.fallback_used
    del operator, solver, outcome  # free the operator's spectra before the reductions
    result = Result(scene, layout, comm, fields, approach, steps, timings, name, fallback_used,
                    load_factors=load_factors, method=method)
    largest = max(float(np.max(displacement, initial=0.0)), -float(np.min(displacement, initial=0.0)))
    gap_scale = max(abs(approach), comm.allreduce(largest, op=MPI.MAX))
    result.summary = summarize(result, gap_scale)
    if edge_weight is not None:
        add_edge_intensity(result, edge_weight)
    _check_complementarity(result, 10 * scene.solver.gap_tolerance)
    _check_edge(result, scene.solver.on_edge_contact)
    return result


# trimming: tried from this many patches a side; the coarse grid that bounds the approach; the
# safety factor on that bound; the margin (patches) around the region that can touch; and the
# largest fraction of the blanket worth solving on instead of the whole
TRIM_MIN = 128
TRIM_COARSE = 64
TRIM_SAFETY = 1.1
TRIM_MARGIN = 2
TRIM_WORTH = 0.7


def _trim_box(scene, comm, kernel):
    """The x-rows and y-columns where contact is possible, or None. Collective.

    The contact lies where ``f < delta`` (the displacements are positive).
    ``delta`` is bounded by ``TRIM_SAFETY`` times the approach on a coarse
    grid; the bound is checked after the solve.
    """
    grid, settings = scene.grid, scene.solver
    if (settings.trim != "auto" or not grid.is_uniform or min(grid.nx, grid.ny) < TRIM_MIN or not kernel.is_even
            or scene.singular_edges or not isinstance(scene.geometry, QuadraticGap)
            or settings.resolved_operator(grid) != "fft"):
        return None
    coarse_grid = Grid(TRIM_COARSE, TRIM_COARSE, grid.size_x, grid.size_y, grid.centre_x, grid.centre_y)
    coarse_solver = dataclasses.replace(settings, trim="none", symmetry="none", on_edge_contact="warn",
                                        operator="fft", method="auto", rtol=max(settings.rtol, 1e-8))
    coarse = _solve_normal(dataclasses.replace(scene, grid=coarse_grid, solver=coarse_solver), comm, kernel, None)
    bound = TRIM_SAFETY * coarse.approach
    possible = gap_on_layout(scene.geometry, RowLayout(grid, 0, 1)) < bound
    rows, columns = np.flatnonzero(possible.any(axis=1)), np.flatnonzero(possible.any(axis=0))
    if rows.size == 0:
        return None
    i0, i1 = max(rows[0] - TRIM_MARGIN, 0), min(rows[-1] + 1 + TRIM_MARGIN, grid.nx)
    j0, j1 = max(columns[0] - TRIM_MARGIN, 0), min(columns[-1] + 1 + TRIM_MARGIN, grid.ny)
    # even counts, so that the constrained CG can start from its nested half-grid solution
    i0, i1 = _even_span(i0, i1, grid.nx)
    j0, j1 = _even_span(j0, j1, grid.ny)
    if (i1 - i0) * (j1 - j0) > TRIM_WORTH * grid.size:
        return None
    return (int(i0), int(i1), int(j0), int(j1)), float(bound)


def _even_span(start, stop, count):
    if (stop - start) % 2 == 0:
        return start, stop
    return (start, stop + 1) if stop < count else (start - 1, stop)


def _solve_trimmed(scene, comm, kernel, monitor):
    """Solve on the part of the blanket where contact is possible, then embed; None if not worth it.

    Exact, not an approximation: if the trimmed solution's approach is below
    the bound, every patch outside the part has ``f >= bound > delta`` and a
    positive gap, so the embedded pressures solve the whole blanket's problem
    (whose solution is unique).  Otherwise, or if the contact reaches the
    part's edge, the whole blanket is solved.  Collective.
    """
    started = time.perf_counter()
    trimmed = _trim_box(scene, comm, kernel)
    if trimmed is None:
        return None
    (i0, i1, j0, j1), bound = trimmed
    grid = scene.grid
    part = Grid(i1 - i0, j1 - j0, (i1 - i0) * grid.patch_size_x, (j1 - j0) * grid.patch_size_y,
                grid.x_edges[i0] + 0.5 * (i1 - i0) * grid.patch_size_x,
                grid.y_edges[j0] + 0.5 * (j1 - j0) * grid.patch_size_y)
    solver = dataclasses.replace(scene.solver, trim="none", on_edge_contact="error")
    try:
        inner = _solve_normal(dataclasses.replace(scene, grid=part, solver=solver), comm, kernel, monitor)
    except BlanketTooSmallError:
        return None
    if not inner.approach < bound:
        return None
    layout = RowLayout.for_comm(grid, comm)
    whole = np.zeros(grid.shape)
    whole[i0:i1, j0:j1] = inner.allgather("pressure")
    contact = np.zeros(grid.shape, dtype=np.int8)
    contact[i0:i1, j0:j1] = inner.allgather("contact")
    del inner.fields
    operator = make_operator("fft", grid, comm, kernel)
    pressure = np.ascontiguousarray(whole[layout.rows])
    del whole
    displacement = operator.apply(pressure)
    initial_gap = gap_on_layout(scene.geometry, layout)
    fields = {"pressure": pressure, "displacement": displacement,
              "gap": initial_gap + displacement - inner.approach, "initial_gap": initial_gap,
              "contact": np.ascontiguousarray(contact[layout.rows])}
    del operator
    timings = dict(inner.timings)
    timings["total"] = time.perf_counter() - started
    timings["setup"] = timings["total"] - timings["solve"]
    timings["trim"] = {"rows": [i0, i1], "columns": [j0, j1], "patches": part.size, "of": grid.size,
                       "approach_bound": bound}
    result = Result(scene, layout, comm, fields, inner.approach, inner.steps, timings, inner.operator_name,
                    inner.fallback_used, method=inner.method)
    largest = max(float(np.max(displacement, initial=0.0)), -float(np.min(displacement, initial=0.0)))
    result.summary = summarize(result, max(abs(inner.approach), comm.allreduce(largest, op=MPI.MAX)))
    _check_complementarity(result, 10 * scene.solver.gap_tolerance)
    _check_edge(result, scene.solver.on_edge_contact)
    return result


def solve(scene, comm=None, monitor=None, progress=None):
    """Solve the contact problem of ``scene``. Collective.

    Without friction: the frictionless normal problem (eqs. (15)-(16)).
    With ``friction.coefficient > 0``: the normal problem coupled with the
    Cerruti displacements of the sliding traction (eqs. (23)-(24)); the
    traction field and tangential force are added to the result and, when
    ``friction.compare_frictionless`` and ``K2 != 0``, the frictionless
    problem is solved too for the shifts of the pressure centre and maximum.

    Parameters
    ----------
    scene : Scene
    comm : mpi4py.MPI.Comm, optional
        Default ``MPI.COMM_WORLD``; ``MPI.COMM_SELF`` solves on this process
        alone.
    monitor : callable, optional
        Called on every rank with each active-set :class:`StepRecord`.
    progress : callable, optional
        Called on every rank with a line of text before a long set-up (the
        singular-edge table) and per extra solve of an analysis
        (``analysis.critical_slope``).

    Returns
    -------
    Result
    """
    comm = MPI.COMM_WORLD if comm is None else comm
    kernel = contact_kernel(scene)
    if progress is not None and scene.singular_edges:
        grid = scene.grid
        progress(f"  singular edge elements: integrating F'' for {grid.nx} x {grid.ny}^2 = "
                 f"{grid.nx * grid.ny ** 2:,} coefficients")
    result = _solve_trimmed(scene, comm, kernel, monitor) or _solve_normal(scene, comm, kernel, monitor)
    if scene.friction.coefficient > 0.0:
        frictionless = None
        if scene.friction.compare_frictionless and not kernel.is_even:
            frictionless = _solve_normal(scene, comm, ContactKernel(kernel.k1), None)
        add_friction(result, kernel, frictionless)
    if scene.analysis.critical_slope:
        result.summary["critical_slope"] = critical_slope(
            scene, comm, lambda tilted: _solve_normal(tilted, comm, kernel, None),
            scene.analysis.critical_slope_rtol, progress)
    return result
