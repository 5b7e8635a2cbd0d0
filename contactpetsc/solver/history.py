"""A load history under stick and slip (``[[history]]``, issue 26): a sequence of states, each
solved from the previous one's tractions and displacements (the slip is the increment since the
previous state), as Mindlin and Deresiewicz load, unload and reload a contact.

Unless the bodies couple fully (the pressure is then the frictionless problem's at each step's
normal force): every normal problem is solved first, then the tangential problem of each state in
order on one part of the blanket, the box around the union of the contacts (exact: the traction
vanishes outside them).  Fully coupled (``friction.coupling = "full"`` with ``K2 != 0``), each
state is solved by the passes of :mod:`contactpetsc.solver.coupled`, and so is a scene of one
state without a history.  No PETSc here.
"""

import dataclasses
import time

import numpy as np

from ..plan import make_plan
from ..results import add_tangential, tangential_fields, tangential_summary, warn_of_the_floor
from ..scene import Tangential
from ..summary import HistoryStepSummary
from .coupled import BoxTooSmall, FullyCoupledStates
from .tangential import TangentialProblem


def step_scenes(scene):
    """The scene of each state: its normal force and tangential load, no history (the scene
    itself when it has no history)."""
    if not scene.history:
        return [scene]
    return [
        dataclasses.replace(
            scene,
            normal_force=step.normal_force,
            tangential=Tangential(force=step.force, shift=step.shift),
            history=None,
        )
        for step in scene.history
    ]


class DecoupledStates:
    """The states when the traction does not change the pressure: the normal problems solved
    first (one per normal force), the tangential problems on the box around their contacts.
    Collective."""

    def __init__(self, scenes, plan, comm, solve_normal, progress=None):
        self.normals = {}
        for state in scenes:
            if state.normal_force not in self.normals:
                self.normals[state.normal_force] = solve_normal(state, make_plan(state, comm))
                if progress is not None:
                    progress(f"  history: the normal problem at {state.normal_force:.6g} N solved")
        results = list(self.normals.values())
        union = np.zeros(results[0].layout.local_size, dtype=bool)
        for result in results:
            union |= result.pressure.ravel() > 0.0
        self.problem = TangentialProblem(scenes[-1], plan, results[0].layout, comm, union)

    def solve(self, state, previous=None, previous_pressure=None, monitor=None):
        result = self.normals[state.normal_force]
        load = state.tangential
        outcome = self.problem.solve(
            result.pressure, load.force, load.shift, previous, monitor, previous_pressure
        )
        return result, outcome


def solve_history(scene, comm, solve_normal, monitor=None, progress=None):
    """Solve every state of ``scene.history`` (or the scene's one state); the last state's result,
    with the summary's ``history`` (one block a state) when the scene has one.
    ``solve_normal(scene, plan, **options)`` solves a state's normal problem (the pipeline's).
    Collective."""
    scenes = step_scenes(scene)
    plan = make_plan(scenes[-1], comm)
    if plan.coupling != "full":
        states = DecoupledStates(scenes, plan, comm, solve_normal, progress)
        return _solve_states(scene, scenes, states, monitor, progress)
    try:
        states = FullyCoupledStates(scenes, plan, comm, solve_normal, progress)
        return _solve_states(scene, scenes, states, monitor, progress)
    except BoxTooSmall:
        if progress is not None:
            progress("  coupling: the contact outgrew the tangential box: the whole blanket")
        states = FullyCoupledStates(scenes, plan, comm, solve_normal, progress, whole=True)
        return _solve_states(scene, scenes, states, monitor, progress)


def _solve_states(scene, scenes, states, monitor, progress):
    """The states in order, each from the previous one; the last state's result. Collective."""
    problem = states.problem
    previous, pressure, blocks = None, None, []
    # each state's fields for the XDMF time series
    kept = [] if scene.history and "xdmf" in scene.output.formats else None
    for k, state in enumerate(scenes):
        started = time.perf_counter()
        result, outcome = states.solve(state, previous, pressure, monitor)
        elapsed = time.perf_counter() - started
        dissipated = problem.dissipated(outcome)
        embedded = problem.embedded(outcome)
        block = tangential_summary(
            result, embedded, problem.kind, elapsed, problem.box, _control(state)
        )
        if kept is not None:
            kept.append({"pressure": result.pressure, **tangential_fields(result, embedded)})
        normal = result.summary.normal
        blocks.append(
            HistoryStepSummary(
                step=k,
                normal_force=state.normal_force,
                approach=normal.approach,
                max_pressure=normal.max_pressure,
                dissipated_energy=dissipated,
                tangential=block,
            )
        )
        if k + 1 < len(scenes):  # the last state's result warns (add_tangential)
            warn_of_the_floor(result, outcome, k + 1)
        if progress is not None and scene.history:
            progress(_state_line(k, len(scenes), block, dissipated))
        previous, pressure = outcome, result.pressure
    # the last state: no next state starts from its offset
    outcome.offset = None
    # its embedded arrays are the result's (not embedded a second time)
    embedded = dataclasses.replace(embedded, offset=None, check=problem.check(outcome))
    # the last state's own result (another state at its normal force shares the normal one)
    last = dataclasses.replace(result, fields=dict(result.fields), scene=scenes[-1])
    add_tangential(last, embedded, problem.kind, elapsed, problem.box)
    if scene.history:
        last.summary = dataclasses.replace(last.summary, history=blocks)
        last.states = kept
    return last


def _state_line(k, count, block, dissipated):
    return (
        f"  history: state {k + 1}/{count}: {block.iterations} iterations, force "
        f"({block.force[0]:.6g}, {block.force[1]:.6g}) N, shift ({block.shift[0]:.6g}, "
        f"{block.shift[1]:.6g}) mm, stick area {block.stick_area:.6g} mm^2, dissipated "
        f"{dissipated:.6g} N mm"
    )


def _control(state):
    load = state.tangential
    return "force" if load.force is not None else "shift"
