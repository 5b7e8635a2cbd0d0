"""Influence operators ``u = K p``: dense (assembled) and FFT (matrix-free).

Both have the interface of :class:`~contactpetsc.influence.operator.InfluenceOperator`
and apply a :class:`~contactpetsc.influence.kernels.ContactKernel`.
"""

import numbers

from .kernels import ContactKernel, boussinesq_patch, cerruti_patch
from .operator import InfluenceOperator

OPERATOR_KINDS = ("dense", "fft")


def make_operator(kind, grid, comm, kernel, edge_weight=None, split=False):
    """Build the influence operator ``kind`` ('dense' or 'fft'). Collective.

    ``kernel`` is a :class:`ContactKernel` (or a block of the tangential one,
    :class:`~contactpetsc.influence.kernels.TangentialKernel`), or a number
    ``K1`` (1/MPa) for the frictionless kernel.  With an ``edge_weight``
    (:class:`~contactpetsc.influence.singular.EdgeWeight`) the unknowns are
    the ``p'`` of the singular edge elements (eq. (25)).  With ``split`` a
    coupled kernel is kept as its symmetric and skew parts
    (:class:`~contactpetsc.influence.split.SplitInfluence`).
    """
    if isinstance(kernel, numbers.Real):
        kernel = ContactKernel(kernel)
    if grid.periodic is not None:
        # one period of a periodic surface: the circular convolution, whatever the kind asked
        from .periodic import PeriodicFFTInfluence

        if edge_weight is not None:
            raise ValueError("a periodic blanket has no edge elements")
        if split and not kernel.is_even:
            from .split import SplitInfluence

            normal = PeriodicFFTInfluence(grid, comm, kernel.normal_part())
            cerruti = PeriodicFFTInfluence(grid, comm, kernel.cerruti_part())
            return SplitInfluence(normal, cerruti, kernel)
        return PeriodicFFTInfluence(grid, comm, kernel)
    if split and not kernel.is_even and edge_weight is None:
        from .split import SplitInfluence

        normal = make_operator(kind, grid, comm, kernel.normal_part())
        if kind == "fft":
            from .fft import FFTInfluence

            cerruti = FFTInfluence(grid, comm, kernel.cerruti_part(), share_buffers_with=normal)
        else:
            cerruti = make_operator(kind, grid, comm, kernel.cerruti_part())
        return SplitInfluence(normal, cerruti, kernel)
    if edge_weight is not None:
        if kind not in OPERATOR_KINDS:
            raise ValueError(f"unknown operator kind {kind!r}; allowed: {OPERATOR_KINDS}")
        if kind == "dense":
            from .singular import SingularDenseInfluence

            return SingularDenseInfluence(grid, comm, kernel, edge_weight)
        # O(N log N): far-field convolutions and an exact sparse near part (the nx ny^2 table
        # operator, singular.SingularFFTInfluence, stays as the reference it is tested against)
        from .singular_fast import SingularSplitInfluence

        return SingularSplitInfluence(grid, comm, kernel, edge_weight)
    if kind == "dense":
        from .dense import DenseInfluence

        return DenseInfluence(grid, comm, kernel)
    if kind == "fft":
        from .fft import FFTInfluence

        return FFTInfluence(grid, comm, kernel)
    raise ValueError(f"unknown operator kind {kind!r}; allowed: {OPERATOR_KINDS}")


__all__ = [
    "InfluenceOperator",
    "ContactKernel",
    "make_operator",
    "boussinesq_patch",
    "cerruti_patch",
    "OPERATOR_KINDS",
]
