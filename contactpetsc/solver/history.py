"""A load history under stick and slip (``[[history]]``, issue 26): a sequence of states, each
solved from the previous one's tractions and displacements (the slip is the increment since the
previous state), as Mindlin and Deresiewicz load, unload and reload a contact.

Decoupled (the pressure is the frictionless problem's at each step's normal force): every normal
problem is solved first, then the tangential problem of each state in order on one part of the
blanket, the box around the union of the contacts (exact: the traction vanishes outside them).
No PETSc here.
"""

import dataclasses
import time

import numpy as np

from ..plan import make_plan
from ..results import add_tangential, tangential_summary
from ..scene import Tangential
from ..summary import HistoryStepSummary
from .tangential import TangentialProblem


def step_scenes(scene):
    """The scene of each state: its normal force and tangential load, no history."""
    return [
        dataclasses.replace(
            scene,
            normal_force=step.normal_force,
            tangential=Tangential(force=step.force, shift=step.shift),
            history=None,
        )
        for step in scene.history
    ]


def solve_history(scene, comm, solve_normal, monitor=None, progress=None):
    """Solve every state of ``scene.history``; the last state's result with the summary's
    ``history`` (one block a state). ``solve_normal(scene, plan)`` solves a state's normal problem
    (the pipeline's). Collective."""
    scenes = step_scenes(scene)
    # a state's pressure depends on its normal force alone (decoupled): one solve for each force
    solved = {}
    for state in scenes:
        if state.normal_force not in solved:
            solved[state.normal_force] = solve_normal(state, make_plan(state, comm))
            if progress is not None:
                progress(f"  history: the normal problem at {state.normal_force:.6g} N solved")
    normals = [solved[state.normal_force] for state in scenes]
    union = np.zeros(normals[0].layout.local_size, dtype=bool)
    for result in normals:
        union |= result.pressure.ravel() > 0.0
    plan = make_plan(scenes[-1], comm)
    problem = TangentialProblem(scene, plan, normals[0].layout, comm, union)
    previous, blocks, outcome = None, [], None
    for k, (state, result) in enumerate(zip(scenes, normals, strict=True)):
        started = time.perf_counter()
        load = state.tangential
        outcome = problem.solve(result.pressure, load.force, load.shift, previous, monitor)
        elapsed = time.perf_counter() - started
        dissipated = problem.dissipated(outcome)
        embedded = problem.embedded(outcome)
        block = tangential_summary(
            result, embedded, problem.kind, elapsed, problem.box, _control(load)
        )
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
        if progress is not None:
            progress(
                f"  history: state {k + 1}/{len(scenes)}: {block.iterations} iterations, force "
                f"({block.force[0]:.6g}, {block.force[1]:.6g}) N, shift ({block.shift[0]:.6g}, "
                f"{block.shift[1]:.6g}) mm, stick area {block.stick_area:.6g} mm^2, dissipated "
                f"{dissipated:.6g} N mm"
            )
        previous = outcome
    outcome.check = problem.check(outcome)
    # the last state's own result (another state at its normal force shares the normal one)
    last = dataclasses.replace(normals[-1], fields=dict(normals[-1].fields), scene=scenes[-1])
    add_tangential(
        last, problem.embedded(outcome), problem.kind, blocks[-1].tangential.time, problem.box
    )
    last.summary = dataclasses.replace(last.summary, history=blocks)
    return last


def _control(load):
    return "force" if load.force is not None else "shift"
