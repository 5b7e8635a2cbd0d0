"""Solving a scene: the pipeline (:mod:`.pipeline`), its domains, methods, records and checks.

See ``docs/architecture.md`` for the layers.
"""

from ..plan import contact_kernel
from .pipeline import solve, solve_normal
from .records import IterationRecord, MethodOutcome

__all__ = ["solve", "solve_normal", "contact_kernel", "IterationRecord", "MethodOutcome"]
