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

    def _precondition(self, residual, contact, count, z, scratch):
        """``z`` = the preconditioned residual on the contact, zero mean there, 0 elsewhere."""
        np.multiply(residual, contact, out=scratch)
        if self.inverse is None:
            z[...] = scratch
        else:
            self.inverse.apply_inverse(scratch, out=z.reshape(self.operator.layout.local_shape))
        z *= contact
        z_sum = self._sums(z.sum())[0]
        z -= z_sum / count
        z *= contact
        return z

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
        """Iterate to convergence; the work arrays are allocated once (8 fields). Collective."""
        settings, shape = self.settings, self.operator.layout.local_shape
        pressure = self._initial_pressure()
        displacement = np.empty_like(pressure)
        self.operator.apply(pressure, out=displacement.reshape(shape))
        direction, product, residual, z, trial = (np.zeros_like(pressure) for _ in range(5))
        outcome = ActiveSetOutcome(None, None, None, 0.0)
        previous_g = 1.0
        conjugate = False
        previous_contact = None
        for step in range(1, settings.max_cg_iterations + 1):
            started = time.perf_counter()
            contact = pressure > 0.0
            np.add(self.gap, displacement, out=residual)
            count, deformed_sum = self._sums(np.count_nonzero(contact), np.sum(residual, where=contact))
            approach = deformed_sum / count
            residual -= approach
            scale = max(abs(approach), self.comm.allreduce(float(np.max(np.abs(displacement), initial=0.0)),
                                                           op=MPI.MAX))
            worst_contact = self.comm.allreduce(
                max(float(np.max(residual, where=contact, initial=0.0)),
                    -float(np.min(residual, where=contact, initial=0.0))), op=MPI.MAX)
            worst_penetration = self.comm.allreduce(-float(np.min(residual, where=~contact, initial=0.0)),
                                                    op=MPI.MAX)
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
            self._precondition(residual, contact, count, z, trial)
            g_dot_z = self._sums(np.dot(residual, z))[0]  # z is 0 off the contact
            beta = g_dot_z / previous_g if conjugate else 0.0
            direction *= beta
            direction += z
            direction *= contact
            previous_g = g_dot_z
            self.operator.apply(direction, out=product.reshape(shape))
            # the projected product (K t minus its mean on the contact) enters only through its
            # dot with t, which is 0 off the contact
            product_sum, direction_sum, numerator, raw = self._sums(
                np.sum(product, where=contact), direction.sum(), np.dot(residual, direction),
                np.dot(product, direction))
            denominator = raw - product_sum / count * direction_sum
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
            np.multiply(direction, -tau, out=trial)
            trial += pressure
            n_clipped_local = np.count_nonzero(trial < 0.0)
            np.maximum(trial, 0.0, out=trial)
            overlap = (trial == 0.0) & ~contact & (residual < 0.0)
            n_clipped, n_overlap = self._sums(n_clipped_local, np.count_nonzero(overlap))
            if n_overlap > 0:
                trial[overlap] -= tau * residual[overlap]
                conjugate = False
            else:
                conjugate = True
            factor = self.normal_force / (self._sums(trial.sum())[0] * self.area)
            trial *= factor
            if n_clipped == 0 and n_overlap == 0:
                # p_new = factor (p - tau t): K p_new follows from K t exactly
                product *= tau
                displacement -= product
                displacement *= factor
            else:
                self.operator.apply(trial, out=displacement.reshape(shape))
            pressure, trial = trial, pressure
            record.wall_time = time.perf_counter() - started
            outcome.steps.append(record)
            if self.monitor is not None:
                self.monitor(record)
        if not outcome.converged:
            raise ConvergenceError(
                f"constrained CG did not converge in {settings.max_cg_iterations} iterations (gap residual on "
                f"the contact {outcome.steps[-1].ksp_residual:.2e} relative; raise solver.max_cg_iterations "
                f"or loosen solver.rtol)", outcome.steps)
        del direction, product, residual, z, trial
        self.operator.apply(pressure, out=displacement.reshape(shape))
        outcome.pressure = pressure
        outcome.displacement = displacement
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
