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


def cerruti_compliance(material):
    """``(1 - 2 nu) / (4 pi G)``: one body's term of eq. (19) without ``mu``, 1/MPa."""
    if material.is_rigid:
        return 0.0
    return (1.0 - 2.0 * material.poisson_ratio) / (4.0 * math.pi * material.shear_modulus)


def coupling_compliance(body1, body2):
    """``kappa = (1 - 2 nu1) / (4 pi G1) - (1 - 2 nu2) / (4 pi G2)``, 1/MPa: ``K2`` of eq. (19)
    without ``mu``, the normal-tangential coupling of the two bodies (zero for identical
    materials; issue 26's Cerruti operators)."""
    return cerruti_compliance(body1) - cerruti_compliance(body2)


def elastic_constant_k2(body1, body2, friction_coefficient):
    """The elastic constant ``K2`` of eq. (19), 1/MPa.

    ``K2 = mu (1 - 2 nu1) / (4 pi G1) - mu (1 - 2 nu2) / (4 pi G2)``: zero for
    identical materials, ``-mu (1 - 2 nu2)/(4 pi G2)`` when body 1 is rigid.
    ``K2 / K1 = -mu beta`` with Dundurs' second parameter ``beta`` (see
    :func:`dundurs_beta`).
    """
    return friction_coefficient * coupling_compliance(body1, body2)


def dundurs_beta(body1, body2):
    """Dundurs' ``beta = [(1-2nu2)/G2 - (1-2nu1)/G1] / [2 ((1-nu1)/G1 + (1-nu2)/G2)]``.

    For a rigid body 1 on an elastic body 2, ``beta = (1 - 2 nu) / (2 (1 - nu))``.
    The sign is chosen so that friction on body 2 in +x shifts the pressure to
    -x when ``beta > 0`` (see :func:`contactpetsc.reference.sliding_cylinder_plane`).
    """
    return (cerruti_compliance(body2) - cerruti_compliance(body1)) / elastic_constant_k1(
        body1, body2
    )


def combined_shear_modulus(body1, body2):
    """The combined shear modulus ``G`` of the tangential problem, ``2/G = 1/G1 + 1/G2`` (MPa;
    Kalker's, as CONTACT's user guide defines it; a rigid body adds nothing)."""
    compliance = sum(0.0 if body.is_rigid else 1.0 / body.shear_modulus for body in (body1, body2))
    return 2.0 / compliance


def combined_poisson_ratio(body1, body2):
    """The combined Poisson ratio ``nu = G/2 (nu1/G1 + nu2/G2)`` with :func:`combined_shear_modulus`
    ``G``."""
    weighted = sum(
        0.0 if body.is_rigid else body.poisson_ratio / body.shear_modulus for body in (body1, body2)
    )
    return 0.5 * combined_shear_modulus(body1, body2) * weighted
