"""Solve a scene: plan -> operator -> method -> checks -> result, once down the layers.

:func:`solve` takes the plan (:func:`contactpetsc.plan.make_plan`), solves the normal problem on the
plan's domain (:mod:`contactpetsc.solver.domains`: trimmed, mirror-reduced or the whole blanket;
each builds its operator and runs the plan's method), assembles one
:class:`~contactpetsc.results.Result` on the whole blanket, checks its final state
(:mod:`contactpetsc.solver.checks`) with the displacement recomputed on a route independent of the
method's (:mod:`contactpetsc.solver.verify`), and adds what the scene asks for on top: the friction
summary (with the frictionless comparison solve), the critical slope and the stresses under the
surface, or under a shift the tangential problem at the solved pressure
(:mod:`contactpetsc.solver.tangential`).
"""

import dataclasses
import time

import numpy as np
from mpi4py import MPI

from ..grid import RowLayout
from ..influence import ContactKernel
from ..memory import check_fits, estimate
from ..plan import ROLLING_METHOD, make_plan, trim_coarse_scene
from ..plausibility import input_warnings, result_warnings
from ..results import (
    Result,
    add_edge_extrapolation,
    add_edge_intensity,
    add_friction,
    add_rolling,
    add_tangential,
    summarize,
)
from ..scene import Analysis
from ..subsurface import add_subsurface
from ..summary import MemorySummary
from .checks import check_final_state
from .coupled import solve_rolling_coupled
from .domains import OperatorCache, TrimmedPart, domain_for
from .gap_scale import gap_scale
from .history import solve_history
from .slope import critical_slope
from .tangential import solve_rolling, solve_tangential
from .verify import verify


def solve(scene, comm=None, monitor=None, progress=None, plan=None, start=None):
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
        Default ``MPI.COMM_WORLD``; ``MPI.COMM_SELF`` solves on this process alone.
    monitor : callable, optional
        Called on every rank with each ``IterationRecord`` of the main solve.
    progress : callable, optional
        Called on every rank with a line of text before a long set-up (the
        singular-edge table) and per extra solve of an analysis
        (``analysis.critical_slope``).
    plan : SolvePlan, optional
        Made by :func:`~contactpetsc.plan.make_plan` when not given.
    start : Result, optional
        Of a scene differing in ``[rolling]`` alone (its pressure is this one's:
        :func:`_roll_again`) or in the load alone (:func:`warm_pressure`).

    Returns
    -------
    Result
    """
    comm = MPI.COMM_WORLD if comm is None else comm
    plan = make_plan(scene, comm) if plan is None else plan
    memory = estimate(scene, plan, comm.Get_size())
    # before anything of the blanket's size is allocated
    check_fits(scene, plan, comm, need=memory.bytes)
    if progress is not None and plan.singular_edges:
        _announce_the_table(scene.grid, progress)
    if plan.coupling == "full" and plan.tangential == ROLLING_METHOD:
        result = solve_rolling_coupled(scene, plan, comm, _normal_solver(comm), progress)
        return _finish(result, scene, memory)
    if scene.history or plan.coupling == "full":
        result = solve_history(scene, comm, _normal_solver(comm), monitor, progress)
        # the last state's stresses (nothing without a [subsurface] table)
        add_subsurface(result, progress=progress, keep="xdmf" in scene.output.formats)
        return _finish(result, scene, memory)
    if start is not None and start.summary.rolling is not None:
        return _roll_again(scene, plan, comm, progress, start, memory)
    # the critical-slope trials solve the same blanket and kernel: their operators are built once
    cache = OperatorCache() if plan.critical_slope else None
    result = solve_normal(
        scene, plan, comm, monitor, cache, start=warm_pressure(scene, plan, start, comm)
    )
    result.normal_summary = result.summary
    _add_analyses(result, scene, plan, comm, progress, cache)
    # the stresses under the surface, nothing without a [subsurface] table; the volume kept for an
    # XDMF writer
    add_subsurface(result, progress=progress, keep="xdmf" in scene.output.formats)
    return _finish(result, scene, memory)


def _normal_solver(comm):
    """``solve_normal`` on ``comm``, for the history's states."""
    return lambda state, plan, **options: solve_normal(state, plan, comm, **options)


def _announce_the_table(grid, progress):
    progress(
        f"  singular edge elements: integrating F'' for {grid.nx} x {grid.ny}^2 = "
        f"{grid.nx * grid.ny**2:,} coefficients"
    )


def warm_pressure(scene, plan, start, comm):
    """``start``'s pressure scaled to ``scene``'s load (local rows, flat): the start of a load
    sweep's next solve; None where the plan is not the constrained CG on the whole blanket (a
    symmetry reduction, trimming, friction, a hardness cap: their own starts), or the grids or
    the ranks differ.

    The scaled pressure carries the previous load and contact: over a load curve (a periodic
    rough surface, 12 loads from 50 to 2000 N at 256^2) it saves the nested start's coarse
    solves, about a quarter of each solve's time, for a few more fine iterations."""
    if start is None or start.summary.rolling is not None:
        return None
    usable = (
        plan.method == "cg"
        and not plan.trim
        and not plan.symmetry
        and scene.solver.hardness is None
        and start.grid == scene.grid
        and start.comm.Get_size() == comm.Get_size()
        and start.layout.local_shape == RowLayout.for_comm(scene.grid, comm).local_shape
        and start.scene.normal_force > 0.0
    )
    if not usable:
        return None
    return start.pressure.ravel() * (scene.normal_force / start.scene.normal_force)


def _roll_again(scene, plan, comm, progress, start, memory):
    """Steady rolling of ``scene`` at ``start``'s pressure, the normal solve not repeated (a
    sweep over ``rolling.*`` keys).  The rolling solve takes its nested start all the same: from
    the previous traction the semi-smooth Newton took 9-21 steps where the nested start takes
    5-6 (the sphere at 256^2). Collective."""
    if plan.tangential != ROLLING_METHOD or start.summary.rolling is None:
        raise ValueError("a warm start (start=) applies to steady rolling from a rolling result")
    result = dataclasses.replace(
        start, scene=scene, fields=dict(start.fields), summary=start.normal_summary
    )
    _add_analyses(result, scene, plan, comm, progress, None)
    return _finish(result, scene, memory)


def _finish(result, scene, memory):
    """The warnings and the memory estimate added to the summary."""
    for message in input_warnings(scene) + result_warnings(result.summary):
        result.summary = result.summary.with_warning(message)
    result.summary = dataclasses.replace(result.summary, memory=_memory_summary(memory))
    return result


def _add_analyses(result, scene, plan, comm, progress, cache):
    """The solves beyond the main one that the plan asks for: the frictionless comparison, the
    edge extrapolation's coarser grids, the critical slope's trials. Collective."""
    if plan.tangential == ROLLING_METHOD:
        outcome, operator_name, elapsed, box = solve_rolling(result, plan, comm)
        add_rolling(result, outcome, operator_name, elapsed, box)
        if progress is not None:
            block = result.summary.rolling
            progress(
                f"  rolling: {block.iterations} Newton steps ({block.linear_iterations} GMRES "
                f"iterations), creep force ({block.force[0]:.6g}, {block.force[1]:.6g}) N, stick "
                f"area {block.stick_area:.6g} mm^2 ({block.stick_patches} patches)"
            )
    elif plan.tangential is not None:
        outcome, operator_name, elapsed, box = solve_tangential(result, plan, comm)
        add_tangential(result, outcome, operator_name, elapsed, box)
        if progress is not None:
            block = result.summary.tangential
            progress(
                f"  tangential: {block.iterations} iterations, shift ({block.shift[0]:.6g}, "
                f"{block.shift[1]:.6g}) mm, force ({block.force[0]:.6g}, {block.force[1]:.6g}) N, "
                f"stick area {block.stick_area:.6g} mm^2 ({block.stick_patches} patches)"
            )
    if scene.friction.sliding:
        frictionless = None
        if plan.frictionless_comparison:
            frictionless = _planned(scene, comm, ContactKernel(plan.kernel.k1))
        add_friction(result, plan.kernel, frictionless)
    if plan.edge_extrapolation:
        add_edge_extrapolation(
            result, [_planned(scene_along_y(scene, factor), comm, plan.kernel) for factor in (2, 4)]
        )
    if plan.critical_slope:
        slope = critical_slope(
            scene,
            comm,
            lambda tilted: _planned(tilted, comm, plan.kernel, cache),
            scene.analysis.critical_slope_rtol,
            progress,
        )
        result.summary = dataclasses.replace(
            result.summary, critical_slope=dataclasses.replace(slope, operators_built=cache.built)
        )


def _memory_summary(memory):
    """The summary's ``memory`` block of an estimate (``memory.MemoryEstimate``)."""
    return MemorySummary(
        estimate=memory.bytes,
        process=memory.process,
        peak_stage=memory.peak_stage,
        stages=dict(memory.stages),
        fallback=memory.fallback,
    )


def _planned(scene, comm, kernel, cache=None):
    """A further solve of a scene derived from the main one (same kernel), with a plan of its own.
    Collective."""
    return solve_normal(scene, make_plan(scene, comm, kernel), comm, cache=cache)


def solve_normal(scene, plan, comm, monitor=None, cache=None, extra_gap=None, start=None):
    """One normal-contact solve of ``scene`` as ``plan`` says; returns a checked Result. Collective.

    ``cache`` (an :class:`~contactpetsc.solver.domains.OperatorCache`) lends
    operators already built for the same blanket and kernel.  ``extra_gap`` (local rows) is
    added to the scene's gap: the result's ``initial_gap`` holds it (the coupled traction's gap
    change; :mod:`contactpetsc.solver.coupled` moves it to the displacement).  ``start``: a
    pressure of the local rows (:func:`warm_pressure`) that starts the constrained CG.
    """
    started = time.perf_counter()
    surface = _solve_trimmed(scene, plan, comm, monitor) if plan.trim else None
    if surface is None:
        surface = domain_for(scene, plan, comm, cache, extra_gap).solve(monitor, start)
    timings = surface.timings
    timings["total"] = time.perf_counter() - started
    timings["setup"] = timings["total"] - timings["solve"]
    result = assemble_result(scene, plan, comm, surface)
    checked = verify(scene, plan, comm, result.layout, surface, surface.displacement, cache)
    check_final_state(result, scene.solver, checked)
    return result


def _solve_trimmed(scene, plan, comm, monitor):
    """Trimming: the coarse solve that bounds the approach, the part and its plan, the part solved
    and embedded; None when trimming does not apply or its answer is not the whole blanket's.
    Collective."""
    coarse_scene = trim_coarse_scene(scene)
    coarse = solve_normal(
        coarse_scene, make_plan(coarse_scene, comm, plan.kernel, trim=False), comm
    )
    part = TrimmedPart.open(scene, plan, comm, coarse)
    if part is None:
        return None
    return part.solve(make_plan(part.part_scene, comm, plan.kernel, trim=False), monitor)


def assemble_result(scene, plan, comm, surface):
    """The Result of a solved surface on the whole blanket, with its reduced summary. Collective."""
    layout = RowLayout.for_comm(scene.grid, comm)
    factors = surface.pressure_factors
    unknown = surface.unknown
    pressure = unknown if factors is None else unknown * factors[None, :]
    displacement = surface.displacement
    fields = {
        "pressure": pressure,
        "displacement": displacement,
        "gap": surface.initial_gap + displacement - surface.approach,
        "initial_gap": surface.initial_gap,
        "contact": surface.contact.astype(np.int8),
    }
    if factors is not None:
        fields["pressure_coefficient"] = unknown
    timings = dict(surface.timings, **surface.details)
    result = Result(
        scene,
        layout,
        comm,
        fields,
        surface.approach,
        surface.steps,
        timings,
        surface.operator_name,
        surface.fallback_used,
        load_factors=surface.load_factors,
        method=surface.method,
    )
    result.summary = dataclasses.replace(
        summarize(result, gap_scale(comm, displacement)), plan=plan.summary()
    )
    if plan.singular_edges:
        add_edge_intensity(result, scene.geometry.half_length)
    return result


def scene_along_y(scene, factor):
    """The scene with ``factor`` times fewer patches along y (the same blanket), its analyses
    off."""
    grid = dataclasses.replace(scene.grid, ny=scene.grid.ny // factor)
    return dataclasses.replace(scene, grid=grid, analysis=Analysis())
