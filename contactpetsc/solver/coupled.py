"""The normal and tangential problems of dissimilar bodies solved together
(``friction.coupling = "full"``, ``K2 != 0``; issue 26): the Panagiotopoulos process.

Each pass solves the normal problem with the gap changed by the traction's normal displacement
``N q`` (:class:`~contactpetsc.influence.coupling.CouplingInfluence`), then the tangential
problem at that pressure with the pressure's relative tangential displacement ``N^T p`` in its
slip, until neither the pressure nor the traction changes by more than ``COUPLING_RTOL`` of its
largest value between passes.  The fixed point is the coupled problem's solution: its gap
``f + K p + N q - delta`` and its slip both hold the two bodies' whole displacements.  The
passes contract at about ``mu |beta|`` (Dundurs' beta: at most ``mu / 2``): 0.15-0.2 a pass
measured at ``mu |beta|`` 0.16-0.2, 15-17 passes.  Each pass's tangential solve starts from the
nested solve and is only as tight as the passes' change needs (``PASS_RTOL`` of it): at 512^2 a
rigid sphere on a ``nu = 0.1`` half-space took 49.6 s where exact passes warm-started from the
last one took 742 s (Anderson's mixing of the passes saved 1 or 2 of 16 and was left out).

The normal problem is solved on the whole blanket (the plan neither trims nor mirrors a fully
coupled scene: the gap moves with every pass), its operator built once for all passes and
states; the tangential problem on the box around the frictionless contact at the largest normal
force, ``BOX_GROWTH`` of its extent wider on each side.  A pass whose contact reaches the box's
sides stops the passes (:class:`BoxTooSmall`), and the history is solved again on the whole
blanket.  No PETSc here.
"""

import time
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from ..errors import ConvergenceError
from ..grid import RowLayout
from ..plan import BOX_GROWTH, COUPLING_PASSES, PASS_RTOL, coupling_rtol
from ..results import add_rolling
from .domains import OperatorCache
from .tangential import TangentialProblem


@dataclass(frozen=True)
class CouplingPasses:
    """How the Panagiotopoulos process converged: its passes and the last pass's change (of the
    pressure and of the traction, the larger, relative to their largest values)."""

    passes: int
    change: float


class BoxTooSmall(Exception):
    """A pass's contact reached the sides of the tangential problem's box."""


class FullyCoupledStates:
    """The states of a history (or the one state of a scene) under full coupling, each solved by
    passes from the previous one (see the module doc). Collective.

    ``solve_normal(scene, plan, extra_gap=..., cache=...)`` is the pipeline's normal solve; with
    ``whole`` the tangential problem is solved on the whole blanket.
    """

    def __init__(self, scenes, plan, comm, solve_normal, progress=None, whole=False):
        self.plan, self.comm, self.progress = plan, comm, progress
        self.solve_normal = solve_normal
        self.cache = OperatorCache()
        layout = RowLayout.for_comm(scenes[0].grid, comm)
        # the frictionless solve the box was made from: the first pass of that state from rest
        self._frictionless = None
        if whole:
            contact = np.ones(layout.local_size, dtype=bool)
        else:
            largest = max(scenes, key=lambda state: state.normal_force)
            self._frictionless = (largest, solve_normal(largest, plan, cache=self.cache))
            contact = self._frictionless[1].pressure.ravel() > 0.0
        self.problem = TangentialProblem(scenes[-1], plan, layout, comm, contact, growth=BOX_GROWTH)

    def solve(self, state, previous=None, previous_pressure=None, monitor=None):
        """``state`` from ``previous`` (the previous state's outcome, at ``previous_pressure``)
        or from rest: ``(result, outcome)``, the outcome's ``coupling`` its passes; a rolling
        state (``friction.regime = "rolling"``) rolls at each pass's pressure. Collective."""
        traction = None if previous is None else previous.traction
        rtol = self.problem.scene.solver.rtol
        pressure, change, settled = None, np.inf, coupling_rtol(self.problem.scene.solver)
        outcome = None
        for passes in range(1, COUPLING_PASSES + 1):
            lift = None if traction is None else self.problem.gap_change(traction)
            result = self._normal(state, lift)
            if not self.problem.holds(result.pressure):
                raise BoxTooSmall()
            # each pass from the nested start (a warm start from the last pass's traction took
            # half as many iterations again), as loose as the passes' change allows
            outcome = self._tangential(
                state,
                result.pressure,
                previous,
                outcome,
                monitor,
                previous_pressure,
                max(rtol, min(PASS_RTOL, PASS_RTOL * change)),
            )
            change = self._change(pressure, result.pressure, traction, outcome.traction)
            pressure, traction = result.pressure, outcome.traction
            if self.progress is not None:
                self.progress(
                    f"  coupling: pass {passes}: {len(outcome.steps)} "
                    f"{'Newton steps' if state.friction.rolling else 'stick-slip iterations'}, "
                    f"change {change:.2e}"
                )
            if change <= settled:
                break
        else:
            raise ConvergenceError(
                f"the normal and tangential problems of the dissimilar bodies did not settle in "
                f"{COUPLING_PASSES} passes (last change {change:.2e} of the largest values, "
                f"wanted {settled:.0e}); try friction.coupling = 'goodman'",
                [],
            )
        outcome.coupling = CouplingPasses(passes, change)
        _lift_to_displacement(result, lift)
        return result, outcome

    def _tangential(self, state, pressure, previous, last, monitor, previous_pressure, rtol):
        """A pass's tangential solve (``last``: the last pass's outcome, None at the first): the
        shift's state from ``previous``, or steady rolling, under force control from the last
        pass's creepages. Collective."""
        if state.friction.rolling:
            creepage = None if last is None else last.creepage
            return self.problem.roll(pressure, state.rolling, monitor, rtol, creepage)
        load = state.tangential
        return self.problem.solve(
            pressure, load.force, load.shift, previous, monitor, previous_pressure, rtol=rtol
        )

    def _normal(self, state, lift):
        """The normal problem of ``state`` with the gap change ``lift`` (None: frictionless, and
        then the box's solve when it was this state's). Collective."""
        made, self._frictionless = self._frictionless, None
        if lift is None and made is not None and made[0] is state:
            return made[1]
        return self.solve_normal(state, self.plan, extra_gap=lift, cache=self.cache)

    def _change(self, pressure, new_pressure, traction, new_traction):
        """The larger of the pressure's and the traction's changes relative to their largest
        values (infinite at the first pass). Collective."""
        if pressure is None or traction is None:
            return np.inf
        bound = self.problem.scene.friction.coefficient
        local = np.array(
            [
                np.max(np.abs(new_pressure - pressure), initial=0.0),
                np.max(np.abs(new_pressure), initial=0.0),
                np.max(np.abs(new_traction - traction), initial=0.0),
            ]
        )
        largest = np.empty(3)
        self.comm.Allreduce(local, largest, op=MPI.MAX)
        if largest[1] == 0.0:
            return 0.0
        return float(max(largest[0], largest[2] / bound) / largest[1])


def solve_rolling_coupled(scene, plan, comm, solve_normal, progress=None):
    """Steady rolling of dissimilar bodies fully coupled: the passes at the scene's creepages
    (or its force: the creepages found again at each pass's pressure) on the box around the
    frictionless contact, or on the whole blanket when a pass's contact outgrows it; the result
    with its rolling block, whose time is the passes'. Collective."""
    started = time.perf_counter()
    try:
        states = FullyCoupledStates([scene], plan, comm, solve_normal, progress)
        result, outcome = states.solve(scene)
    except BoxTooSmall:
        if progress is not None:
            progress("  coupling: the contact outgrew the tangential box: the whole blanket")
        states = FullyCoupledStates([scene], plan, comm, solve_normal, progress, whole=True)
        result, outcome = states.solve(scene)
    problem = states.problem
    outcome.check = problem.check(outcome)
    elapsed = time.perf_counter() - started
    add_rolling(result, problem.embedded(outcome), problem.kind, elapsed, problem.box)
    return result


def _lift_to_displacement(result, lift):
    """The traction's gap change, solved as part of the initial gap, moved to the displacement:
    the fields then say what the bodies' surfaces did (the gap is unchanged)."""
    if lift is None:
        return
    lift = lift.reshape(result.layout.local_shape)
    result.fields["displacement"] = result.fields["displacement"] + lift
    result.fields["initial_gap"] = result.fields["initial_gap"] - lift
