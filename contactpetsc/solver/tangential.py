"""The tangential problem after the normal one (``friction.regime = "shift"``, issue 26): the
tangential operator of the scene's bodies and the stick-slip method at the solved pressure.

Decoupled (Goodman's approximation, and exact for ``K2 = 0``): the pressure is the frictionless
problem's and the traction does not change it.  No PETSc here.
"""

import time

from ..influence.tangential import TangentialInfluence
from ..materials import combined_poisson_ratio, combined_shear_modulus
from .stick_slip import StickSlipCG


def tangential_operator_kind(scene):
    """``"dense"`` when the scene names the dense operator, else ``"fft"`` (the dense blocks are
    three matrices of the blanket's size squared), and why."""
    if scene.solver.operator == "dense":
        return "dense", "solver.operator = 'dense'"
    return "fft", "three FFT blocks (x, y and their coupling), whatever the normal operator"


def solve_tangential(result, plan, comm, monitor=None):
    """Solve the tangential problem of ``result``'s scene at its pressure. Collective.

    Returns ``(outcome, operator name, seconds)`` with the
    :class:`~contactpetsc.solver.stick_slip.StickSlipOutcome`.
    """
    started = time.perf_counter()
    scene = result.scene
    kind, _ = tangential_operator_kind(scene)
    operator = TangentialInfluence(
        kind,
        result.grid,
        comm,
        combined_shear_modulus(scene.body1, scene.body2),
        combined_poisson_ratio(scene.body1, scene.body2),
    )
    bound = scene.friction.coefficient * result.pressure.ravel()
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
    return outcome, kind, time.perf_counter() - started
