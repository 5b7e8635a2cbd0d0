"""Exact solutions used as test oracles and for the error report.

Pure functions of numpy and scipy; units mm, N, MPa.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ellipk, elliprd


def _bisect(function, low, high):
    """The root of ``function`` in ``[low, high]`` (a sign change) by bisection to adjacent doubles.

    (Not scipy.optimize: importing it, with scipy.sparse and scipy.linalg,
    adds 15 MB to every process.)
    """
    low_positive = function(low) > 0.0
    if (function(high) > 0.0) == low_positive:
        raise ValueError("no sign change of the function on the interval")
    while True:
        middle = 0.5 * (low + high)
        if not low < middle < high:
            return middle
        if (function(middle) > 0.0) == low_positive:
            low = middle
        else:
            high = middle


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
        m = _bisect(lambda m: curvature_ratio(m) - ratio, 0.0, 1.0 - 1e-15)
    major = (
        normal_force * elliprd(0.0, 1.0 - m, 1.0) / (2.0 * math.pi * contact_modulus * small)
    ) ** (1.0 / 3.0)
    minor = major * math.sqrt(1.0 - m)
    max_pressure = 3.0 * normal_force / (2.0 * math.pi * major * minor)
    approach = max_pressure * minor * ellipk(m) / contact_modulus
    # the major axis lies along the direction of smaller curvature
    if curvature_x <= curvature_y:
        semi_x, semi_y = major, minor
    else:
        semi_x, semi_y = minor, major
    return HertzSolution(semi_x, semi_y, max_pressure, approach, normal_force)


@dataclass(frozen=True)
class SlidingCylinderSolution:
    """Plane-strain contact of a cylinder sliding with Coulomb friction.

    ``p(x) = amplitude (x - x_left)^(1/2 - gamma) (x_right - x)^(1/2 + gamma)``
    on ``[x_left, x_right]``, zero outside; ``gamma = 0`` is the 2-D Hertz
    (ellipse) solution.
    """

    x_left: float
    x_right: float
    gamma: float
    amplitude: float
    line_load: float

    def pressure(self, x):
        x = np.asarray(x, dtype=float)
        inside = (x > self.x_left) & (x < self.x_right)
        left = np.where(inside, x - self.x_left, 0.0)
        right = np.where(inside, self.x_right - x, 0.0)
        return np.where(
            inside, self.amplitude * left ** (0.5 - self.gamma) * right ** (0.5 + self.gamma), 0.0
        )

    @property
    def peak_location(self):
        """Where ``p`` is largest (``x_left + (1/2 - gamma) * width``)."""
        return self.x_left + (0.5 - self.gamma) * (self.x_right - self.x_left)


def sliding_cylinder_plane(line_load, radius, contact_modulus, kappa):
    """Closed-form plane solution for a sliding cylinder (full sliding).

    The gap ``f = x^2 / (2R)``; the friction traction ``mu p`` acts on body 2
    in +x.  The surface conditions give the singular integral equation
    (Johnson, *Contact Mechanics*, 1985, eqs. 2.25 and 7.1-7.3)::

        (1/pi) PV int p(s) / (s - x) ds + kappa p(x) = -E* x / (2R),
        kappa = mu * beta  (Dundurs' beta, materials.dundurs_beta)

    whose solution bounded at both ends is (Muskhelishvili's method; e.g.
    Hills, Nowell & Sackfield, *Mechanics of Elastic Contacts*, 1993, ch. 8)::

        p = (E*/(2R)) cos(pi gamma) (x - x1)^(1/2 - gamma) (x2 - x)^(1/2 + gamma),
        tan(pi gamma) = kappa,
        (1/2 - gamma) x1 + (1/2 + gamma) x2 = 0,
        P' = (pi E* / (4R)) (x2 - x1)^2 (1/4 - gamma^2).

    For ``kappa > 0`` the contact and the pressure peak shift to -x, against
    the friction force on body 2.

    Parameters
    ----------
    line_load : float
        Load per unit length ``P'``, N/mm.
    radius : float
        Relative radius ``R``, mm.
    contact_modulus : float
        ``E*``, MPa.
    kappa : float
        ``mu * beta``.
    """
    gamma = math.atan(kappa) / math.pi
    width = math.sqrt(4.0 * radius * line_load / (math.pi * contact_modulus * (0.25 - gamma**2)))
    x_left = -(0.5 + gamma) * width
    x_right = (0.5 - gamma) * width
    amplitude = contact_modulus / (2.0 * radius) * math.cos(math.pi * gamma)
    return SlidingCylinderSolution(x_left, x_right, gamma, amplitude, line_load)


def hertz_sphere_axis_stresses(z, a, p0, nu):
    """Stresses on the axis below a Hertz circular contact (Huber 1904; Johnson eq. (3.45)).

    ``z``: depths (mm); ``a``: contact radius; ``p0``: maximum pressure;
    ``nu``: Poisson's ratio of the body.  Returns ``(sigma_z, sigma_r,
    tau)``, ``tau = (sigma_r - sigma_z) / 2`` the maximum shear (sigma_r =
    sigma_theta on the axis), MPa, tension positive::

        sigma_z = -p0 / (1 + z^2/a^2)
        sigma_r = -p0 [(1 + nu) (1 - (z/a) atan(a/z)) - 1 / (2 (1 + z^2/a^2))]
    """
    ratio = np.asarray(z, dtype=float) / a
    with np.errstate(divide="ignore", invalid="ignore"):
        term = np.where(ratio > 0.0, ratio * np.arctan2(1.0, ratio), 0.0)
    sigma_z = -p0 / (1.0 + ratio**2)
    sigma_r = -p0 * ((1.0 + nu) * (1.0 - term) - 0.5 / (1.0 + ratio**2))
    return sigma_z, sigma_r, 0.5 * (sigma_r - sigma_z)


def point_load_displacement(x, y, z, nu, load):
    """Boussinesq (normal P, into the body) plus Cerruti (tangential Q_x, Q_y) displacements, times
    4 pi G.

    The classical point-load solutions (Johnson, Contact Mechanics, eqs. (3.19), (3.34)); the Q_y
    field is the Q_x field with x and y exchanged. Works for complex arguments (complex-step
    derivatives).
    """
    P, Qx, Qy = load
    rho = np.sqrt(x * x + y * y + z * z)
    rz = rho + z
    c = 1.0 - 2.0 * nu

    def cerruti(a, b):  # along a, the other in-plane coordinate b
        ua = 1 / rho + a * a / rho**3 + c * (1 / rz - a * a / (rho * rz**2))
        ub = a * b / rho**3 - c * a * b / (rho * rz**2)
        uz = a * z / rho**3 + c * a / (rho * rz)
        return ua, ub, uz

    ux = P * (x * z / rho**3 - c * x / (rho * rz))
    uy = P * (y * z / rho**3 - c * y / (rho * rz))
    uz = P * (z * z / rho**3 + 2 * (1 - nu) / rho)
    a, b, w = cerruti(x, y)
    ux, uy, uz = ux + Qx * a, uy + Qx * b, uz + Qx * w
    a, b, w = cerruti(y, x)
    return ux + Qy * b, uy + Qy * a, uz + Qy * w


def point_load_stress(x, y, z, nu, load):
    """Stress (order xx, yy, zz, xy, xz, yz) of a unit point load: Hooke's law on complex-step
    gradients."""
    step = 1e-30
    x, y, z = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, z)))
    gradient = np.empty((3, 3) + x.shape)  # gradient[i, j] = d u_i / d x_j
    for j in range(3):
        shifted = [np.asarray(v, dtype=complex) for v in (x, y, z)]
        shifted[j] = shifted[j] + 1j * step
        for i, u in enumerate(point_load_displacement(*shifted, nu, load)):
            gradient[i, j] = u.imag / step
    gradient /= 4 * np.pi  # G = 1
    lam = 2 * nu / (1 - 2 * nu)
    trace = gradient[0, 0] + gradient[1, 1] + gradient[2, 2]
    strain = 0.5 * (gradient + np.swapaxes(gradient, 0, 1))
    s = 2 * strain
    return np.array(
        [
            s[0, 0] + lam * trace,
            s[1, 1] + lam * trace,
            s[2, 2] + lam * trace,
            s[0, 1],
            s[0, 2],
            s[1, 2],
        ]
    )


def hertz_traction_stress(x0, y0, z, a, p0, mu, nu, angles=256, order=24):
    """Stress (the order of :func:`point_load_stress`, MPa) at (x0, y0, z), (x0, y0) inside the
    contact, of the Hertz pressure p0 sqrt(1 - r^2/a^2) and the shear mu p along +x on the body's
    surface, by quadrature of the point-load fields (the exact field of Hamilton's (1983) closed
    form, computed independently of the patch coefficients): polar coordinates about the field
    point's projection (inside the contact), Gauss panels graded geometrically towards it (width of
    the point-load kernel: z) and a square-root substitution at the contact's edge, the trapezoidal
    rule in the angle (smooth and periodic)."""
    if not x0 * x0 + y0 * y0 < a * a:
        raise ValueError(
            f"the quadrature is about a point inside the contact: (x0, y0) = ({x0}, {y0}), a = {a}"
        )
    psi = (np.arange(angles) + 0.5) * 2 * np.pi / angles
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    toward = x0 * cos_p + y0 * sin_p
    # the ray's exit from the contact
    reach = -toward + np.sqrt(toward**2 - (x0 * x0 + y0 * y0 - a * a))
    nodes, weights = np.polynomial.legendre.leggauss(order)
    z_scale = max(z, 1e-7 * a)
    s_parts, w_parts = [], []
    for k in range(angles):
        s_hi = reach[k]
        breaks = [0.0]
        width = z_scale / 4
        while width < s_hi / 2:
            breaks.append(width)
            width *= 2
        breaks.append(s_hi / 2)
        lo, hi = np.array(breaks[:-1])[:, None], np.array(breaks[1:])[:, None]
        s = (0.5 * (hi - lo) * nodes + 0.5 * (hi + lo)).ravel()
        w = (0.5 * (hi - lo) * weights).ravel()
        # the last half: s = s_hi - (s_hi / 2) u^2, u in [0, 1] (removes the square root of p)
        u = 0.5 * (nodes + 1.0)
        s = np.concatenate([s, s_hi - 0.5 * s_hi * u * u])
        w = np.concatenate([w, 0.5 * weights * s_hi * u])
        s_parts.append(s)
        w_parts.append(w)
    total = np.zeros(6)
    for k in range(angles):
        s, w = s_parts[k], w_parts[k]
        xi, eta = x0 + s * cos_p[k], y0 + s * sin_p[k]
        pressure = p0 * np.sqrt(np.clip(1.0 - (xi * xi + eta * eta) / (a * a), 0.0, None))
        kernel = point_load_stress(
            x0 - xi, y0 - eta, np.full_like(s, z_scale if z == 0 else z), nu, (1.0, mu, 0.0)
        )
        total += kernel @ (pressure * w * s)
    return total * (2 * np.pi / angles)


def sliding_sphere_edge_von_mises(a, p0, mu, nu, epsilons=(1e-4, 1e-5), angles=256):
    """The limit r -> a at the trailing edge (x = -a, y = 0, on the surface) of the von Mises stress
    of :func:`hertz_traction_stress`, and the values at ``x = -a (1 - eps)`` it is extrapolated
    from.

    Near the edge the field goes like ``V0 - C sqrt(eps)``: the limit ``V0`` from the last two of
    ``epsilons``. Above mu = 0.3 that limit is the field's largest von Mises stress (a cusp).
    """
    values = []
    for eps in epsilons:
        xx, yy, zz, xy, xz, yz = hertz_traction_stress(
            -(1.0 - eps) * a, 0.0, 0.0, a, p0, mu, nu, angles=angles
        )
        values.append(
            math.sqrt(
                0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2)
                + 3.0 * (xy * xy + xz * xz + yz * yz)
            )
        )
    far, near = math.sqrt(epsilons[-2]), math.sqrt(epsilons[-1])
    return values[-1] + (values[-1] - values[-2]) * near / (far - near), values


def mindlin_shift(force, coefficient, normal_force, radius, body1, body2):
    """Mindlin's rigid shift (mm) of two spheres of contact radius ``radius`` (mm) under a
    tangential ``force`` below ``coefficient * normal_force`` (N), loaded from rest at constant
    normal force: ``3 mu P / (16 a) ((2 - nu1)/G1 + (2 - nu2)/G2) (1 - (1 - Q/(mu P))^(2/3))``
    (Mindlin 1949; Johnson, Contact Mechanics, eq. (7.42)).  ``body1``, ``body2``:
    :class:`~contactpetsc.materials.Material` (a rigid one adds nothing).  It neglects the
    traction across the force that ``nu != 0`` gives (the exact solution's differs by a fraction
    of a percent)."""
    compliance = sum(
        0.0 if body.is_rigid else (2.0 - body.poisson_ratio) / body.shear_modulus
        for body in (body1, body2)
    )
    limit = coefficient * normal_force
    return 3.0 * limit / (16.0 * radius) * compliance * (1.0 - (1.0 - force / limit) ** (2.0 / 3.0))


def cattaneo_stick_radius(force, coefficient, normal_force, radius):
    """The radius of the stick circle ``c = a (1 - Q/(mu P))^(1/3)`` (Cattaneo 1938), mm."""
    return radius * (1.0 - force / (coefficient * normal_force)) ** (1.0 / 3.0)


def cattaneo_traction(r, radius, stick_radius, coefficient, max_pressure):
    """Cattaneo's traction (MPa) at the distances ``r`` (mm) from the centre: ``mu p0
    sqrt(1 - r^2/a^2)`` minus ``mu p0 (c/a) sqrt(1 - r^2/c^2)`` inside the stick circle, zero
    outside the contact."""
    r = np.asarray(r, dtype=float)
    a, c = radius, stick_radius
    outer = np.sqrt(np.clip(1.0 - (r / a) ** 2, 0.0, None))
    inner = (c / a) * np.sqrt(np.clip(1.0 - (r / c) ** 2, 0.0, None)) if c > 0 else 0.0
    return coefficient * max_pressure * (outer - inner)
