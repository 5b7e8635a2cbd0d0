"""Fields derived from the six stress components at each sample point (no PETSc).

``s`` is a sequence of six arrays in the order ``xx, yy, zz, xy, xz, yz``
(MPa, tension positive).  The principal stresses are the eigenvalues of
the symmetric 3 x 3 tensor by the trigonometric formula (Smith 1961),
vectorised: a handful of array operations instead of a 3 x 3 eigenproblem
per point.
"""
import numpy as np


def von_mises(s):
    xx, yy, zz, xy, xz, yz = s
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3.0 * (xy ** 2 + xz ** 2 + yz ** 2))


def hydrostatic(s):
    return (s[0] + s[1] + s[2]) / 3.0


def principal(s):
    """``(s1, s2, s3)``, ``s1 >= s2 >= s3``, each the shape of a component."""
    xx, yy, zz, xy, xz, yz = s
    mean = (xx + yy + zz) / 3.0
    a, b, c = xx - mean, yy - mean, zz - mean
    off = xy ** 2 + xz ** 2 + yz ** 2
    size = np.sqrt((a * a + b * b + c * c + 2.0 * off) / 6.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(size > 0.0, 1.0 / size, 0.0)
    # det(B) / 2 for B = (S - mean I) / size
    det = (a * (b * c - yz * yz) - xy * (xy * c - yz * xz) + xz * (xy * yz - b * xz)) * scale ** 3
    angle = np.arccos(np.clip(0.5 * det, -1.0, 1.0)) / 3.0
    first = mean + 2.0 * size * np.cos(angle)
    third = mean + 2.0 * size * np.cos(angle + 2.0 * np.pi / 3.0)
    return first, 3.0 * mean - first - third, third


def tresca(principal_stresses):
    return principal_stresses[0] - principal_stresses[2]
