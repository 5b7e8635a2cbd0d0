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
    ox = np.asarray(offset_x, dtype=float)
    oy = np.asarray(offset_y, dtype=float)
    g = boussinesq_antiderivative
    return (g(ox + half_x, oy + half_y) + g(ox - half_x, oy - half_y)
            - g(ox - half_x, oy + half_y) - g(ox + half_x, oy - half_y))


def offset_table(kernel, grid):
    """Kernel at every centre-to-centre offset of a uniform grid.

    Returns an array ``T`` of shape ``(2 nx - 1, 2 ny - 1)`` with
    ``T[di + nx - 1, dj + ny - 1] = kernel(di * 2A, dj * 2B, A, B)``, the
    influence of a patch ``(di, dj)`` patches away.  The dense operator
    gathers its entries from it, so dense and FFT operators use identical
    coefficients.
    """
    di = np.arange(-(grid.nx - 1), grid.nx) * grid.patch_size_x
    dj = np.arange(-(grid.ny - 1), grid.ny) * grid.patch_size_y
    return kernel(di[:, None], dj[None, :], grid.half_x, grid.half_y)
