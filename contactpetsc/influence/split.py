"""The coupled kernel ``K1 F + K2 F'`` kept as its two parts.

On a uniform blanket ``K1 F`` is symmetric positive definite and ``K2 F'``
antisymmetric (``F'`` is odd: eqs. (21)-(22)).  A method that treats the
parts differently (the Cerruti fixed point of :mod:`contactpetsc.solver.fixed_point`
solves with the symmetric part and lags the skew one) gets both; their sum
is the operator of the coupled problem.
"""

from .operator import InfluenceOperator


class SplitInfluence(InfluenceOperator):
    """``u = K1 F p + K2 F' p`` from two influence operators on the same blanket.

    An :class:`~contactpetsc.influence.operator.InfluenceOperator` whose
    product is its parts' (it counts theirs).  Collective in :meth:`apply`.

    Parameters
    ----------
    normal : InfluenceOperator
        ``K1 F`` (symmetric).
    cerruti : InfluenceOperator
        ``K2 F'`` (antisymmetric).
    kernel : ContactKernel
        The coupled kernel (what the two parts sum to).
    """

    symmetric = False  # the skew part

    def __init__(self, normal, cerruti, kernel):  # the parts own the layout and the counters
        self.normal, self.cerruti = normal, cerruti
        self.kernel = kernel
        self.grid, self.comm, self.layout = normal.grid, normal.comm, normal.layout
        self.name = f"{normal.name}-split"

    @property
    def matvec_count(self):
        """Products with either part (a product of the sum counts two)."""
        return self.normal.matvec_count + self.cerruti.matvec_count

    @property
    def self_influence(self):
        return self.normal.self_influence

    def load_factors(self):
        return self.normal.load_factors()

    def pressure_factors(self):
        return None

    def preconditioner_scale(self):
        return None

    def apply(self, pressure, out=None):
        """``(K1 F + K2 F') p`` on the local rows. Collective."""
        out = self.normal.apply(pressure, out)
        out += self.cerruti.apply(pressure)
        return out
