"""Fields derived from the six stress components at each sample point (no PETSc).

``s`` is a sequence of six arrays in the order ``xx, yy, zz, xy, xz, yz``
(MPa, tension positive).  The principal stresses are the eigenvalues of
the symmetric 3 x 3 tensor by the trigonometric formula (Smith 1961),
vectorised: a handful of array operations instead of a 3 x 3 eigenproblem
per point.  :class:`Deviator` computes its invariants once; von Mises
(``3 size``), Tresca and the principal stresses all follow from them.
"""

import math

import numpy as np


class Deviator:
    """``mean``, ``size`` and (with ``angle=True``) ``angle`` of the stress at each point.

    The principal stresses are ``mean + 2 size cos(angle + 2 pi k / 3)``,
    ``k = 0, 2, 1`` from the largest; ``size = sqrt(J2 / 3)``.
    """

    def __init__(self, s, angle=True):
        xx, yy, zz, xy, xz, yz = s
        self.mean = (xx + yy + zz) * (1.0 / 3.0)
        a, b, c = xx - self.mean, yy - self.mean, zz - self.mean
        off = xy * xy
        off += xz * xz
        off += yz * yz
        square = a * a
        square += b * b
        square += c * c
        square += 2.0 * off
        square *= 1.0 / 6.0
        self.size = np.sqrt(square)
        self.angle = None
        if not angle:
            return
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(self.size > 0.0, 1.0 / self.size, 0.0)
        # det(B) / 2 for B = (S - mean I) / size
        det = a * (b * c - yz * yz) - xy * (xy * c - yz * xz) + xz * (xy * yz - b * xz)
        det *= 0.5 * scale * scale * scale
        self.angle = np.arccos(np.clip(det, -1.0, 1.0)) * (1.0 / 3.0)


def von_mises(s, invariants=None):
    return 3.0 * (Deviator(s, angle=False) if invariants is None else invariants).size


def hydrostatic(s, invariants=None):
    return (s[0] + s[1] + s[2]) / 3.0 if invariants is None else invariants.mean


def principal(s, invariants=None):
    """``(s1, s2, s3)``, ``s1 >= s2 >= s3``, each the shape of a component."""
    invariants = _with_angle(s, invariants)
    mean, size, angle = invariants.mean, invariants.size, invariants.angle
    first = mean + 2.0 * size * np.cos(angle)
    third = mean + 2.0 * size * np.cos(angle + 2.0 * np.pi / 3.0)
    return first, 3.0 * mean - first - third, third


def tresca(s, invariants=None):
    """``s1 - s3 = 2 sqrt(3) size sin(angle + pi / 3)``."""
    invariants = _with_angle(s, invariants)
    out = np.sin(invariants.angle + math.pi / 3.0)
    out *= 2.0 * math.sqrt(3.0)
    out *= invariants.size
    return out


def _with_angle(s, invariants):
    return invariants if invariants is not None and invariants.angle is not None else Deviator(s)
