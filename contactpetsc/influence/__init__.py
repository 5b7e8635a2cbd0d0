"""Influence operators ``u = K p``: dense (assembled) and FFT (matrix-free).

Both have the interface of :class:`~contactpetsc.influence.operator.InfluenceOperator`
and apply a :class:`~contactpetsc.influence.kernels.ContactKernel`.
"""
from .kernels import ContactKernel, boussinesq_patch, cerruti_patch
from .operator import InfluenceOperator

OPERATOR_KINDS = ("dense", "fft")


def make_operator(kind, grid, comm, kernel):
    """Build the influence operator ``kind`` ('dense' or 'fft'). Collective.

    ``kernel`` is a :class:`ContactKernel`, or a number ``K1`` (1/MPa) for
    the frictionless kernel.
    """
    if not isinstance(kernel, ContactKernel):
        kernel = ContactKernel(kernel)
    if kind == "dense":
        from .dense import DenseInfluence

        return DenseInfluence(grid, comm, kernel)
    if kind == "fft":
        from .fft import FFTInfluence

        return FFTInfluence(grid, comm, kernel)
    raise ValueError(f"unknown operator kind {kind!r}; allowed: {OPERATOR_KINDS}")


__all__ = ["InfluenceOperator", "ContactKernel", "make_operator", "boussinesq_patch", "cerruti_patch",
           "OPERATOR_KINDS"]
