"""The contract of a method, as code (an operator's is ``influence/operator.py``, a domain's
:class:`~contactpetsc.solver.domains.Domain`).

A **method** (``solver/methods.py`` names them) is built as
``Method(operator, gap, normal_force, settings, preconditioner, monitor)``
and its :meth:`Method.solve` returns a
:class:`~contactpetsc.solver.records.MethodOutcome`, reporting an
:class:`~contactpetsc.solver.records.IterationRecord` per iteration to
``monitor``.  No PETSc here.
"""

import abc


class Method(abc.ABC):
    """An iteration method of the normal (or coupled) contact problem. ``name`` is the plan's and
    summary's."""

    name = "abstract"

    @abc.abstractmethod
    def solve(self):
        """Iterate to the converged state; a :class:`MethodOutcome`, or a ConvergenceError.
        Collective."""
