"""Exact solutions used as test oracles and for the error report.

Pure functions of numpy and scipy; units mm, N, MPa.
"""
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipk, elliprd


@dataclass(frozen=True)
class HertzSolution:
    """The Hertz solution of two quadratic bodies in frictionless contact.

    ``p(x, y) = max_pressure * sqrt(1 - (x/semi_axis_x)^2 - (y/semi_axis_y)^2)``
    inside the ellipse, zero outside.
    """

    semi_axis_x: float
    semi_axis_y: float
    max_pressure: float
    approach: float
    normal_force: float

    @property
    def contact_area(self):
        return math.pi * self.semi_axis_x * self.semi_axis_y

    def pressure(self, x, y):
        """Exact pressure at ``(x, y)``, MPa (broadcast)."""
        s = 1.0 - (np.asarray(x) / self.semi_axis_x) ** 2 - (np.asarray(y) / self.semi_axis_y) ** 2
        return self.max_pressure * np.sqrt(np.clip(s, 0.0, None))


def hertz_elliptic(curvature_x, curvature_y, normal_force, contact_modulus):
    """Hertz contact of the gap ``f = curvature_x x^2 + curvature_y y^2``.

    The elliptic-integral solution (Johnson, *Contact Mechanics*, 1985,
    sec. 4.2).  With ``a >= b`` the semi-axes along the smaller and the larger
    curvature ``A <= B``, ``m = e^2 = 1 - (b/a)^2`` and the complete elliptic
    integrals ``K(m)``, ``E(m)``::

        A / B   = (K - E) / (E / (1 - m) - K)
        a^3     = 3 P (K - E) / (2 pi E* m A)
        p0      = 3 P / (2 pi a b),    delta = p0 b K / E*

    The differences ``K - E = (m/3) R_D(0, 1-m, 1)`` and
    ``E - (1-m) K = (m (1-m)/3) R_D(0, 1, 1-m)`` are evaluated with Carlson's
    symmetric integral ``R_D`` (DLMF 19.25.1), so there is no cancellation as
    ``m -> 0`` and the circular case needs no special branch.

    Parameters
    ----------
    curvature_x, curvature_y : float
        ``1/(2 Rx)`` and ``1/(2 Ry)`` of the relative gap, 1/mm (both > 0).
    normal_force : float
        Total load ``P``, N.
    contact_modulus : float
        ``E* = 1/(pi K1)``, MPa.

    Returns
    -------
    HertzSolution
    """
    if not (curvature_x > 0 and curvature_y > 0):
        raise ValueError("Hertz contact needs two positive curvatures")
    small, large = sorted((curvature_x, curvature_y))
    ratio = small / large

    def curvature_ratio(m):
        return elliprd(0.0, 1.0 - m, 1.0) / elliprd(0.0, 1.0, 1.0 - m)

    if ratio == 1.0:
        m = 0.0
    else:
        m = brentq(lambda m: curvature_ratio(m) - ratio, 0.0, 1.0 - 1e-15,
                   xtol=1e-300, rtol=1e-15, maxiter=500)
    major = (normal_force * elliprd(0.0, 1.0 - m, 1.0)
             / (2.0 * math.pi * contact_modulus * small)) ** (1.0 / 3.0)
    minor = major * math.sqrt(1.0 - m)
    max_pressure = 3.0 * normal_force / (2.0 * math.pi * major * minor)
    approach = max_pressure * minor * ellipk(m) / contact_modulus
    # the major axis lies along the direction of smaller curvature
    if curvature_x <= curvature_y:
        semi_x, semi_y = major, minor
    else:
        semi_x, semi_y = minor, major
    return HertzSolution(semi_x, semi_y, max_pressure, approach, normal_force)
