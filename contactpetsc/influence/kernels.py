"""Closed-form influence coefficients of a uniformly loaded rectangular patch.

Pure numpy functions, no MPI, no PETSc.  Lengths in mm; the coefficients
returned here are geometric (mm) and are multiplied by the elastic constant
(``K1``, 1/MPa) by the operators.
"""

import numpy as np


def _asinh_term(x, y):
    """``x * asinh(y / |x|)``, continuous and zero on ``x = 0``."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    abs_x = np.abs(x)
    ratio = np.divide(y, abs_x, out=np.zeros(np.broadcast(x, y).shape), where=abs_x > 0)
    return x * np.arcsinh(ratio)


def _four_corners(antiderivative, offset_x, offset_y, half_x, half_y):
    """The integral over a patch of the function whose mixed antiderivative is ``antiderivative``
    (the four-corner sum of eq. (13))."""
    ox = np.asarray(offset_x, dtype=float)
    oy = np.asarray(offset_y, dtype=float)
    g = antiderivative
    return (
        g(ox + half_x, oy + half_y)
        + g(ox - half_x, oy - half_y)
        - g(ox - half_x, oy + half_y)
        - g(ox + half_x, oy - half_y)
    )


def boussinesq_antiderivative(x, y):
    """Mixed antiderivative of ``1/R``, ``R = sqrt(x^2 + y^2)``.

    ``g(x, y) = x asinh(y/|x|) + y asinh(x/|y|)`` satisfies
    ``d^2 g / dx dy = 1/R``.  It differs from the paper's ``f_1`` of eq. (14),
    ``x log(R + y) + y log(R + x)``, by ``x log|x| + y log|y|``, a sum of
    functions of one variable each, which the four-corner sum of eq. (13)
    cancels exactly.  Unlike ``f_1`` it is odd in ``x`` and in ``y`` and is
    free of the ``0 * log 0`` and ``log(R + y)`` cancellation for ``y < 0``.
    """
    return _asinh_term(x, y) + _asinh_term(y, x)


def boussinesq_patch(offset_x, offset_y, half_x, half_y):
    """Influence coefficient ``F_ij`` of eq. (13).

    The integral of ``1/R`` over a patch ``2 half_x * 2 half_y`` whose centre
    lies at ``(offset_x, offset_y)`` from the field point::

        F = int_{ox-A}^{ox+A} int_{oy-B}^{oy+B} dx dy / sqrt(x^2 + y^2)

    evaluated in closed form by the four-corner sum of eq. (13).  The surface
    displacement at the field point due to a uniform pressure ``p`` on the
    patch is ``K1 * F * p``.

    Parameters
    ----------
    offset_x, offset_y : array_like
        Patch centre relative to the field point, mm (broadcast together).
    half_x, half_y : float
        Half sides ``A`` and ``B`` of the patch, mm.

    Returns
    -------
    numpy.ndarray
        ``F`` in mm, even in ``offset_x`` and in ``offset_y``.
    """
    return _four_corners(boussinesq_antiderivative, offset_x, offset_y, half_x, half_y)


def offset_table(kernel, grid):
    """Kernel at every centre-to-centre offset of a uniform grid.

    Returns an array ``T`` of shape ``(2 nx - 1, 2 ny - 1)`` with
    ``T[di + nx - 1, dj + ny - 1] = kernel(di * 2A, dj * 2B, A, B)``, the
    influence of a patch ``(di, dj)`` patches away (source minus field).  The dense operator
    gathers its entries from it, so dense and FFT operators use identical
    coefficients.
    """
    di = np.arange(-(grid.nx - 1), grid.nx) * grid.patch_size_x
    dj = np.arange(-(grid.ny - 1), grid.ny) * grid.patch_size_y
    return kernel(di[:, None], dj[None, :], grid.half_x, grid.half_y)


def cerruti_antiderivative(x, y):
    """Mixed antiderivative of ``x / (x^2 + y^2)``: the paper's ``f_2`` of eq. (22).

    ``f_2 = y log R + x atan(y/x)``; ``x atan(y/x)`` is continuous (zero) on
    ``x = 0`` and ``y log R`` is zero on ``y = 0``.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    r_squared = x * x + y * y
    log_r = 0.5 * np.log(r_squared, out=np.zeros(np.broadcast(x, y).shape), where=r_squared > 0)
    abs_x = np.abs(x)
    angle = np.arctan2(y, abs_x)  # atan(y/|x|): x atan(y/x) = |x| atan(y/|x|)
    return y * log_r + abs_x * angle


def cerruti_patch(offset_x, offset_y, half_x, half_y):
    """Influence coefficient ``F'_ij`` of eqs. (21)-(22).

    The integral of ``x / (x^2 + y^2)`` over a patch ``2 half_x * 2 half_y``
    whose centre lies at ``(offset_x, offset_y)`` from the field point, with
    ``x`` measured from the field point to the loaded point (eq. 21 as printed,
    ``x-bar = x_j - x_i``).  It is odd in ``offset_x`` and even in
    ``offset_y``; ``cerruti_patch(oy, ox, B, A)`` is the same integral of
    ``y / (x^2 + y^2)`` (shear along y).

    With the paper's ``K2`` of eq. (19), ``K2 * F' * p`` is the change of the
    gap at the field point when a traction ``mu p`` in +x acts on body 2
    (and ``-mu p`` on body 1): see :class:`ContactKernel`.
    """
    return _four_corners(cerruti_antiderivative, offset_x, offset_y, half_x, half_y)


class ContactKernel:
    """Gap change at a patch centre per unit pressure on a patch, mm/MPa.

    ``K1 F + K2 (cos(theta) F'_x + sin(theta) F'_y)`` (eqs. (23)-(24), the
    shear term rotated to the sliding direction ``theta``), where ``F'_x`` is
    :func:`cerruti_patch` and ``F'_y`` its transpose.  With ``k2 = 0`` it is
    the frictionless ``K1 F``, even in x and y, and no Cerruti term is
    evaluated.

    Parameters
    ----------
    k1 : float
        ``K1`` of eq. (9), 1/MPa.
    k2 : float
        ``K2`` of eq. (19) (includes ``mu``), 1/MPa.
    direction : tuple of float
        Unit vector ``(cos theta, sin theta)`` of the friction traction on
        body 2.
    """

    def __init__(self, k1, k2=0.0, direction=(1.0, 0.0)):
        self.k1 = float(k1)
        self.k2 = float(k2)
        self.direction = (float(direction[0]), float(direction[1]))

    @property
    def is_even(self):
        """True when the kernel is even in x and y (no friction term)."""
        return self.k2 == 0.0

    @property
    def is_odd(self):
        """True for the Cerruti term alone (``k1 = 0``): odd under ``(x, y) -> (-x, -y)``."""
        return self.k1 == 0.0 and self.k2 != 0.0

    def normal_part(self):
        """``K1 F``: the symmetric (Boussinesq) part."""
        return ContactKernel(self.k1)

    def cerruti_part(self):
        """``K2 F'``: the skew (Cerruti) part; its matrix is antisymmetric on a uniform blanket."""
        return ContactKernel(0.0, self.k2, self.direction)

    def __call__(self, offset_x, offset_y, half_x, half_y):
        value = self.k1 * boussinesq_patch(offset_x, offset_y, half_x, half_y)
        if self.k2 != 0.0:
            cos_t, sin_t = self.direction
            if cos_t != 0.0:
                value = value + self.k2 * cos_t * cerruti_patch(offset_x, offset_y, half_x, half_y)
            if sin_t != 0.0:
                value = value + self.k2 * sin_t * cerruti_patch(offset_y, offset_x, half_y, half_x)
        return value


def _minus_distance(x, y):
    return -np.hypot(x, y)


def tangential_patch(component, offset_x, offset_y, half_x, half_y):
    """The integral of ``x^2 / R^3`` (``"xx"``), ``y^2 / R^3`` (``"yy"``) or ``x y / R^3``
    (``"xy"``) over a patch ``2 half_x * 2 half_y`` centred at ``(offset_x, offset_y)`` from the
    field point, mm^-1 times mm^2: the shape factors of Cerruti's surface displacements.

    Mixed antiderivatives: ``y asinh(x/|y|)`` for ``x^2/R^3`` (``d/dx`` gives ``y/R``, ``d/dy``
    of that ``x^2/R^3``), ``x asinh(y/|x|)`` for ``y^2/R^3`` and ``-R`` for ``x y/R^3``.  The
    three are even under ``(x, y) -> (-x, -y)`` and ``xx + yy`` is :func:`boussinesq_patch`.
    """
    antiderivative = {
        "xx": lambda x, y: _asinh_term(y, x),
        "yy": _asinh_term,
        "xy": _minus_distance,
    }[component]
    return _four_corners(antiderivative, offset_x, offset_y, half_x, half_y)


class TangentialKernel:
    """Relative tangential displacement of the two surfaces per unit traction, mm/MPa: one block of
    Cerruti's surface displacements (Johnson, Contact Mechanics, eq. (3.86a-b) at ``z = 0``).

    A point force ``Q_x`` on a half-space displaces its surface by
    ``u_x = Q_x / (2 pi G) ((1 - nu)/R + nu x^2/R^3)`` and
    ``u_y = Q_x / (2 pi G) nu x y / R^3``.  Summed over the two bodies
    (the traction acts on both, in opposite senses) with Kalker's combined
    constants ``1/G = (1/G1 + 1/G2)/2``, ``nu/G = (nu1/G1 + nu2/G2)/2``:

    - ``"xx"``: ``(F - nu F_yy) / (pi G)`` (``u_x`` per ``q_x``),
    - ``"yy"``: ``(F - nu F_xx) / (pi G)`` (``u_y`` per ``q_y``),
    - ``"xy"``: ``nu F_xy / (pi G)`` (``u_y`` per ``q_x`` and ``u_x`` per ``q_y``),

    with ``F`` :func:`boussinesq_patch` and ``F_..`` :func:`tangential_patch`.
    Each is even under ``(x, y) -> (-x, -y)``, so its matrix on a uniform
    blanket is symmetric and the padded table's spectrum real; at ``nu = 0``
    the ``xx`` and ``yy`` blocks are the frictionless ``K1 F``.

    Parameters
    ----------
    shear_modulus : float
        The combined ``G``, MPa.
    poisson_ratio : float
        The combined ``nu``.
    component : str
        ``"xx"``, ``"yy"`` or ``"xy"``.
    """

    # the spectrum's symmetry, as ContactKernel's (even under a half turn: a real spectrum)
    is_even = True
    is_odd = False

    def __init__(self, shear_modulus, poisson_ratio, component):
        if component not in ("xx", "yy", "xy"):
            raise ValueError(f"component must be 'xx', 'yy' or 'xy', got {component!r}")
        self.shear_modulus = float(shear_modulus)
        self.poisson_ratio = float(poisson_ratio)
        self.component = component
        self.compliance = 1.0 / (np.pi * self.shear_modulus)

    def __call__(self, offset_x, offset_y, half_x, half_y):
        nu, k = self.poisson_ratio, self.compliance
        if self.component == "xy":
            return k * nu * tangential_patch("xy", offset_x, offset_y, half_x, half_y)
        across = "yy" if self.component == "xx" else "xx"
        value = boussinesq_patch(offset_x, offset_y, half_x, half_y)
        if nu != 0.0:
            value = value - nu * tangential_patch(across, offset_x, offset_y, half_x, half_y)
        return k * value
