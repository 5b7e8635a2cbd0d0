"""Influence operators ``u = K1 F p``: dense (assembled) and FFT (matrix-free).

Both have the interface of :class:`~contactpetsc.influence.operator.InfluenceOperator`.
"""
from .kernels import boussinesq_patch
from .operator import InfluenceOperator

OPERATOR_KINDS = ("dense", "fft")


def make_operator(kind, grid, comm, elastic_constant, kernel=boussinesq_patch):
    """Build the influence operator ``kind`` ('dense' or 'fft'). Collective."""
    if kind == "dense":
        from .dense import DenseInfluence

        return DenseInfluence(grid, comm, elastic_constant, kernel=kernel)
    if kind == "fft":
        from .fft import FFTInfluence

        return FFTInfluence(grid, comm, elastic_constant, kernel=kernel)
    raise ValueError(f"unknown operator kind {kind!r}; allowed: {OPERATOR_KINDS}")


__all__ = ["InfluenceOperator", "make_operator", "boussinesq_patch", "OPERATOR_KINDS"]
