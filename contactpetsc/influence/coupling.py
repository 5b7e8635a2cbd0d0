"""The normal-tangential coupling of dissimilar bodies: the gap change of a tangential traction
and the relative tangential displacement of a pressure (issue 26, ``friction.coupling``).

With the traction ``q`` on body 2 (the force body 1 exerts) and the pressure ``p``, the surface
displacements of the two bodies derive from one elastic energy, a quadratic form in ``(p, q)``;
its mixed block is Cerruti's in both directions:

- the gap change of ``q`` is ``N q = kappa (F'_x q_x + F'_y q_y)`` (eqs. (21)-(24) with ``K2``
  without ``mu``: the paper's coupled kernel with ``mu p`` replaced by ``q``);
- the relative tangential displacement (body 2's less body 1's, the one
  :class:`~contactpetsc.influence.tangential.TangentialInfluence` gives) of ``p`` is ``N^T p``,
  and since ``F'`` is odd, ``N^T p = -kappa (F'_x p, F'_y p)``.

``kappa = (1 - 2 nu1)/(4 pi G1) - (1 - 2 nu2)/(4 pi G2)``
(:func:`~contactpetsc.materials.coupling_compliance`).  Boussinesq's check of the sign: a load
``P`` pressing an elastic body 1 (``nu1 = 0``) on a rigid body 2 draws body 1's surface towards
it, ``u_r = -P / (4 pi G1 r)``, and ``N^T`` gives body 2's less body 1's, ``+P / (4 pi G1 r)``
(``tests/test_coupling.py``).
"""

import numpy as np

from . import make_operator
from .fft import FFTInfluence
from .kernels import ContactKernel

KINDS = ("dense", "fft")


class CouplingInfluence:
    """The two Cerruti operators of ``kappa`` on a uniform blanket. Collective.

    Parameters
    ----------
    kind : str
        ``"fft"`` or ``"dense"``.
    grid : Grid
    comm : mpi4py.MPI.Comm
    kappa : float
        :func:`~contactpetsc.materials.coupling_compliance`, 1/MPa (not zero).
    """

    def __init__(self, kind, grid, comm, kappa):
        if kind not in KINDS:
            raise ValueError(f"unknown operator kind {kind!r}; allowed: {KINDS}")
        if not grid.is_uniform:
            raise ValueError("the coupling operator needs a uniform blanket")
        if kappa == 0.0:
            raise ValueError("identical materials (kappa = 0) have no coupling")
        self.kappa = float(kappa)
        self.grid, self.comm = grid, comm
        self.x = make_operator(kind, grid, comm, ContactKernel(0.0, kappa, (1.0, 0.0)))
        along_y = ContactKernel(0.0, kappa, (0.0, 1.0))
        # the two FFT operators share their padded buffers (one product at a time)
        self.y = (
            FFTInfluence(grid, comm, along_y, share_buffers_with=self.x)
            if kind == "fft" and grid.periodic is None
            else make_operator(kind, grid, comm, along_y)
        )
        self.layout = self.x.layout

    @property
    def matvec_count(self):
        return self.x.matvec_count + self.y.matvec_count

    def normal(self, traction):
        """``N q``: the gap change of the traction ``(2, local_size)`` on the local rows, mm
        (flat). Collective."""
        traction = np.asarray(traction, dtype=float)
        out = self.x.apply(np.ascontiguousarray(traction[0])).ravel()
        out += self.y.apply(np.ascontiguousarray(traction[1])).ravel()
        return out

    def tangential(self, pressure):
        """``N^T p``: the relative tangential displacement of the pressure on the local rows,
        ``(2, local_size)``, mm. Collective."""
        pressure = np.ascontiguousarray(np.asarray(pressure, dtype=float).ravel())
        return -np.array([self.x.apply(pressure).ravel(), self.y.apply(pressure).ravel()])
