"""Constrained conjugate gradients for frictionless normal contact (issue 5).

The method of Polonsky & Keer (Wear 231 (1999) 206), load-controlled: a
conjugate-gradient iteration on the pressures of the current contact set,
with the approach eliminated by projecting the gap residual to zero mean on
that set, negative pressures clipped to zero, and out-of-contact points
that penetrate re-entered along the gradient (which restarts the conjugacy).
Like Vollebregt's bound-constrained CG (J. Optim. Theory Appl. 162 (2014)
931) it is preconditioned: the residual is multiplied by the inverse of the
padded kernel's circulant (the kernel's Fourier symbol, about ``E*|k|/2``),
masked to the contact set and projected to zero mean.  With that the
iteration count hardly grows with the grid.

The iteration starts from the solution on the grid with half the patches
along each axis (nested iteration, recursively down to 64 x 64), so the
fine grid mostly adjusts the contact boundary: 17 fine iterations on 256^2
and 18 on 2048^2 for the Hertz case.

Per iteration: one product with the influence operator (``K t``), one
preconditioner application, and one more product (``K p``) only when
clipping or re-entry changed the pressures other than along ``t``;
otherwise ``K p`` is updated from ``K t``.  The final displacement is
recomputed exactly.

It needs a symmetric positive definite operator: the frictionless kernel
on a uniform blanket with constant patches (the singular elements'
``F''`` and graded blankets are collocated, not symmetric: they use the
active-set method).
"""
import time

import numpy as np
from mpi4py import MPI

from ..errors import ConvergenceError
from .active_set import ActiveSetOutcome, StepRecord


# nested iteration: the coarsest grid solved from a uniform pressure, and
# the tolerance of the coarse solves
COARSEST = 64
COARSE_RTOL = 1e-6


def _replace(settings, **changes):
    import dataclasses

    return dataclasses.replace(settings, **changes)


def _allgather_rows(comm, layout, local):
    """The global ``(nx, ny)`` field from each rank's rows, on every rank. Collective."""
    counts = layout.counts()
    whole = np.empty(sum(counts))
    comm.Allgatherv(np.ascontiguousarray(local, dtype=float).ravel(), (whole, counts))
    return whole.reshape(layout.grid.shape)


class ConstrainedCG:
    """Solve frictionless normal contact by preconditioned constrained CG (collective).

    Parameters
    ----------
    operator : InfluenceOperator
        Symmetric (frictionless kernel, uniform blanket).
    gap : numpy.ndarray
        Initial gap ``f`` on the local rows, mm.
    normal_force : float
        ``P_N``, N.
    settings : SolverSettings
        ``rtol`` (relative gap residual on the contact set, against the
        larger of the approach and the largest displacement),
        ``gap_tolerance``, ``max_cg_iterations``, ``preconditioner``.
    monitor : callable, optional
        Called with a :class:`StepRecord` every iteration.
    """

    def __init__(self, operator, gap, normal_force, settings, monitor=None, nested=True):
        self.nested = nested
        self.coarse_iterations = []
        self.operator = operator
        self.comm = operator.comm
        self.gap = np.asarray(gap, dtype=float).ravel()
        self.normal_force = float(normal_force)
        self.settings = settings
        self.monitor = monitor
        self.area = operator.grid.patch_area
        self.inverse = None
        if settings.resolved_preconditioner(operator.grid) == "fourier":
            self.inverse, _ = operator.fourier_inverse()

    @property
    def preconditioner_applications(self):
        return getattr(self.inverse, "inverse_count", 0)

    # -- reductions -----------------------------------------------------
    def _sums(self, *values):
        return self.comm.allreduce(np.array(values, dtype=float), op=MPI.SUM)

    def _apply(self, field):
        return self.operator.apply(field).ravel()

    def _precondition(self, residual, contact, count):
        if self.inverse is None:
            z = residual.copy()
        else:
            z = self.inverse.apply_inverse(np.where(contact, residual, 0.0)).ravel()
        z = np.where(contact, z, 0.0)
        z_sum = self._sums(z.sum())[0]
        return np.where(contact, z - z_sum / count, 0.0)

    # -- the iteration --------------------------------------------------
    def _initial_pressure(self):
        """Uniform, or (nested iteration) the solution on the grid with half the patches, prolonged.

        The coarse problem has the 2 x 2 averages of the gap; it is solved to
        a loose tolerance, itself starting from a coarser one, down to
        ``COARSEST`` patches a side.  The fine iteration then mostly adjusts
        the contact boundary, so its count hardly grows with the grid.
        """
        grid, comm = self.operator.grid, self.comm
        uniform = np.full(self.gap.shape, self.normal_force / (self.area * grid.size))
        if not (self.nested and grid.nx % 2 == 0 and grid.ny % 2 == 0 and min(grid.nx, grid.ny) >= 2 * COARSEST):
            return uniform
        from ..grid import Grid, RowLayout
        from ..influence.fft import FFTInfluence

        coarse_grid = Grid(grid.nx // 2, grid.ny // 2, grid.size_x, grid.size_y, grid.centre_x, grid.centre_y)
        fine_gap = _allgather_rows(comm, self.operator.layout, self.gap.reshape(self.operator.layout.local_shape))
        coarse_gap = fine_gap.reshape(coarse_grid.nx, 2, coarse_grid.ny, 2).mean(axis=(1, 3))
        coarse_layout = RowLayout.for_comm(coarse_grid, comm)
        coarse_operator = FFTInfluence(coarse_grid, comm, self.operator.kernel)
        loose = _replace(self.settings, rtol=max(self.settings.rtol, COARSE_RTOL))
        coarse = ConstrainedCG(coarse_operator, coarse_gap[coarse_layout.rows], self.normal_force, loose)
        outcome = coarse.solve()
        self.coarse_iterations = coarse.coarse_iterations + [len(outcome.steps)]
        coarse_pressure = _allgather_rows(comm, coarse_layout, outcome.pressure.reshape(coarse_layout.local_shape))
        # each coarse patch's pressure on its four children: the same load
        fine = np.repeat(np.repeat(coarse_pressure, 2, axis=0), 2, axis=1)
        return np.ascontiguousarray(fine[self.operator.layout.rows]).ravel()

    def solve(self):
        settings = self.settings
        pressure = self._initial_pressure()
        displacement = self._apply(pressure)
        direction = np.zeros_like(pressure)
        outcome = ActiveSetOutcome(None, None, None, 0.0)
        previous_g = 1.0
        conjugate = False
        previous_contact = None
        for step in range(1, settings.max_cg_iterations + 1):
            started = time.perf_counter()
            contact = pressure > 0.0
            deformed = self.gap + displacement
            count, deformed_sum = self._sums(np.count_nonzero(contact), np.sum(deformed[contact]))
            approach = deformed_sum / count
            residual = deformed - approach
            scale = max(abs(approach), self.comm.allreduce(float(np.max(np.abs(displacement), initial=0.0)),
                                                           op=MPI.MAX))
            worst_contact = self.comm.allreduce(float(np.max(np.abs(residual[contact]), initial=0.0)), op=MPI.MAX)
            worst_penetration = self.comm.allreduce(float(np.max(-residual[~contact], initial=0.0)), op=MPI.MAX)
            left, entered = self._changed(previous_contact, contact)
            record = StepRecord(step, int(count), 0, worst_contact / scale if scale > 0 else 0.0, "cg",
                                max(left, 0), entered, approach, 0.0)
            if (worst_contact <= settings.rtol * scale and worst_penetration <= settings.gap_tolerance * scale
                    and (left, entered) == (0, 0)):
                record.wall_time = time.perf_counter() - started
                outcome.steps.append(record)
                if self.monitor is not None:
                    self.monitor(record)
                outcome.converged = True
                break
            previous_contact = contact
            z = self._precondition(residual, contact, count)
            g_dot_z = self._sums(np.dot(residual[contact], z[contact]))[0]
            beta = g_dot_z / previous_g if conjugate else 0.0
            direction = np.where(contact, z + beta * direction, 0.0)
            previous_g = g_dot_z
            product = self._apply(direction)
            product_sum = self._sums(product[contact].sum())[0]
            projected = np.where(contact, product - product_sum / count, 0.0)
            numerator, denominator = self._sums(np.dot(residual[contact], direction[contact]),
                                                np.dot(projected[contact], direction[contact]))
            if numerator == 0.0 and denominator == 0.0:
                # the contact set is solved exactly (one patch, or a zero residual) but points outside
                # it penetrate: no CG step; they re-enter with the pressure that would close their gap
                # alone (p = -g / K_ii)
                tau = 1.0 / self.operator.self_influence
            elif not denominator > 0.0:
                raise ConvergenceError("constrained CG broke down (the operator is not positive definite on the "
                                       "contact set); use solver.method = 'active-set'", outcome.steps)
            else:
                tau = numerator / denominator
            trial = pressure - tau * direction
            clipped = trial < 0.0
            trial[clipped] = 0.0
            overlap = (trial == 0.0) & ~contact & (residual < 0.0)
            n_clipped, n_overlap = self._sums(np.count_nonzero(clipped), np.count_nonzero(overlap))
            if n_overlap > 0:
                trial[overlap] -= tau * residual[overlap]
                conjugate = False
            else:
                conjugate = True
            load = self._sums(trial.sum())[0] * self.area
            factor = self.normal_force / load
            if n_clipped == 0 and n_overlap == 0:
                # p_new = factor (p - tau t): K p_new follows from K t exactly
                displacement = factor * (displacement - tau * product)
            else:
                displacement = self._apply(factor * trial)
            pressure = factor * trial
            record.wall_time = time.perf_counter() - started
            outcome.steps.append(record)
            if self.monitor is not None:
                self.monitor(record)
        if not outcome.converged:
            raise ConvergenceError(
                f"constrained CG did not converge in {settings.max_cg_iterations} iterations (gap residual on "
                f"the contact {outcome.steps[-1].ksp_residual:.2e} relative; raise solver.max_cg_iterations "
                f"or loosen solver.rtol)", outcome.steps)
        outcome.pressure = pressure
        outcome.displacement = self._apply(pressure)
        outcome.active = pressure > 0.0
        outcome.approach = approach
        return outcome

    def _changed(self, previous, contact):
        """Patches that left and entered the contact set since the last iteration (-1: first)."""
        if previous is None:
            return -1, 0
        left = int(self.comm.allreduce(int(np.count_nonzero(previous & ~contact))))
        entered = int(self.comm.allreduce(int(np.count_nonzero(~previous & contact))))
        return left, entered
