"""Elastic constants of the two bodies (stresses in MPa, lengths in mm)."""
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Material:
    """An isotropic linear elastic body, or a rigid one.

    Parameters
    ----------
    young_modulus : float
        Young's modulus ``E``, MPa (``math.inf`` for a rigid body).
    poisson_ratio : float
        Poisson's ratio ``nu`` (``-1 < nu < 0.5``; ignored when rigid).
    """

    young_modulus: float
    poisson_ratio: float = 0.0

    @classmethod
    def rigid(cls):
        return cls(math.inf, 0.0)

    @property
    def is_rigid(self):
        return math.isinf(self.young_modulus)

    @property
    def shear_modulus(self):
        """``G = E / (2 (1 + nu))``, MPa."""
        return self.young_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def boussinesq_compliance(self):
        """``(1 - nu) / (2 pi G)``: one body's term of eq. (9), 1/MPa."""
        if self.is_rigid:
            return 0.0
        return (1.0 - self.poisson_ratio) / (2.0 * math.pi * self.shear_modulus)


def elastic_constant_k1(body1, body2):
    """The elastic constant ``K1`` of eq. (9), 1/MPa.

    ``K1 = (1 - nu1) / (2 pi G1) + (1 - nu2) / (2 pi G2)``.  Since
    ``(1 - nu) / (2 pi G) = (1 - nu^2) / (pi E)``, ``K1 = 1 / (pi E*)`` with the
    contact modulus ``1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2``.
    """
    return body1.boussinesq_compliance + body2.boussinesq_compliance


def contact_modulus(body1, body2):
    """The contact modulus ``E* = 1 / (pi K1)``, MPa."""
    return 1.0 / (math.pi * elastic_constant_k1(body1, body2))
