"""The iteration methods, by name: where a new method plugs in.

Each method is a class built as ``Method(operator, gap, normal_force,
settings, preconditioner, monitor)`` whose ``solve()`` returns a
:class:`~contactpetsc.solver.records.MethodOutcome` and reports
:class:`~contactpetsc.solver.records.IterationRecord` s to ``monitor``.
Which method a scene uses is the plan's decision
(:func:`contactpetsc.plan.make_plan`); PETSc is imported only by the
methods that use it, when they are built.
"""


def _constrained_cg():
    from .cg import ConstrainedCG

    return ConstrainedCG


def _active_set():
    from .active_set import ActiveSetSolver

    return ActiveSetSolver


def _fixed_point():
    from .fixed_point import CerrutiFixedPoint

    return CerrutiFixedPoint


METHODS = {"cg": _constrained_cg, "active-set": _active_set, "fixed-point": _fixed_point}


def make_method(
    name, operator, gap, normal_force, settings, preconditioner, monitor=None, **options
):
    """The method ``name`` set up on ``operator`` (collective where the method's set-up is);
    ``options`` go to its constructor (the constrained CG's ``start``)."""
    try:
        method = METHODS[name]()
    except KeyError:
        raise ValueError(f"unknown method {name!r}; allowed: {', '.join(METHODS)}") from None
    return method(operator, gap, normal_force, settings, preconditioner, monitor, **options)
