"""What every iteration method reports: one record per iteration and the outcome.

Neutral on purpose: the active set, the constrained CG and any later method
report the same :class:`IterationRecord`, with what only one method has
(the KSP iterations of an active-set step, its converged reason) in
``counters``.  The command line, the summary and ``summary.json``'s history
read the records without knowing the method.
"""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class IterationRecord:
    """One iteration of a contact method.

    Attributes
    ----------
    iteration : int
        1, 2, ...
    contact_patches : int
        Patches in the contact (active) set the iteration worked on.
    residual : float
        Largest gap on those patches after the iteration, relative to
        ``max(|delta|, max |u|)``: zero for an exact solution on that set.
    left, entered : int
        Patches that left and entered the contact set in this iteration.
    approach : float
        ``delta`` after the iteration, mm.
    wall_time : float
        Seconds.
    method : str
        ``"active-set"``, ``"cg"``, ...
    converged : bool
        True on the last record of a converged solve.
    counters : dict
        Method-specific numbers, e.g. ``ksp_iterations``, ``ksp_residual``
        and ``ksp_reason`` for an active-set step.
    """

    iteration: int
    contact_patches: int
    residual: float
    left: int
    entered: int
    approach: float
    wall_time: float = 0.0
    method: str = ""
    converged: bool = False
    counters: dict = field(default_factory=dict)

    def as_dict(self):
        """A flat dict for JSON: the fields, with the counters beside them."""
        row = {
            name: getattr(self, name)
            for name in (
                "iteration",
                "method",
                "contact_patches",
                "residual",
                "left",
                "entered",
                "approach",
                "wall_time",
                "converged",
            )
        }
        row.update(self.counters)
        return row


@dataclass
class MethodOutcome:
    """What a method returns: local flat arrays on the solved layout, the approach and the records.

    ``counters`` holds method-wide numbers (the constrained CG's
    ``coarse_iterations``; ``preconditioner_applications``).
    """

    pressure: np.ndarray = None
    displacement: np.ndarray = None
    active: np.ndarray = None
    approach: float = 0.0
    steps: list = field(default_factory=list)
    converged: bool = False
    fallback_used: bool = False
    counters: dict = field(default_factory=dict)
