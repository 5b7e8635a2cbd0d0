"""Full sliding with friction coupled into the normal problem: the lagged-Cerruti fixed point (issue
10).

The coupled problem of eqs. (23)-(24) is ``p >= 0``, ``g = f + S p + N p - delta >= 0``,
``p g = 0``, ``sum p S_patch = P`` with ``S = K1 F`` (symmetric positive
definite on a uniform blanket) and ``N = K2 F'`` (antisymmetric: ``F'`` is odd).
Lagging the Cerruti displacement ``w = N p`` leaves a frictionless-type
problem with the gap ``f + w``, which the preconditioned constrained CG
(:mod:`contactpetsc.solver.cg`) solves fast:

    w_{k+1} = N CG(f + w_k)

The map contracts like the symbol of ``S^-1 N``, ``i (K2/K1) cos(phi)``: about
``|K2/K1| = mu |beta|`` (Dundurs' ``beta``, at most 0.5 in magnitude). For strong coupling
(``|K2/K1| > ANDERSON_FROM``) Anderson mixing of ``w`` (depth ``ANDERSON_DEPTH``; Walker & Ni, SIAM
J. Numer. Anal. 49 (2011) 1715) accelerates it, restarted whenever a step does not reduce the
residual. Each inner solve is warm-started from the last pressure (no extra product) and solved to a
tolerance that tightens with the outer residual; the outer iteration stops when the lag's effect on
the gap, ``max |N p_{k+1} - w_k|``, and the inner residual are both below ``rtol * max u`` (the
offset-free scale, :mod:`contactpetsc.solver.gap_scale`; never below the rounding of ``f + w``):
then the coupled gap residual on the contact is below ``2 rtol`` of that scale and the answer is the
coupled one. On grids from 128 patches a side it starts from the coupled solution on the half grid
(nested, as the frictionless CG), so the fine grid needs few outer iterations. Memory: the two
kernel spectra (one real array each, one set of FFT buffers), the CG's six work fields and two more
(``f + w`` and ``f``), plus ``2 depth + 2`` with Anderson mixing.

When the map does not contract (``mu |beta|`` near 1 or beyond, or a
pathological height map) the solve stops with a ConvergenceError carrying the
outer residual history; the pipeline then falls back to the active set and
says so in the summary.
"""

import dataclasses
import time

import numpy as np
from mpi4py import MPI

from ..errors import ConvergenceError
from ..influence import make_operator
from ..influence.fourier import FourierInverse
from ..plan import NESTED_COARSE_RTOL
from .base import Method
from .cg import ConstrainedCG, nested_start
from .gap_scale import gap_scale, largest_magnitude, rounding_floor
from .records import IterationRecord, MethodOutcome

# Anderson mixing where the plain iteration is slow: it contracts like |K2/K1|, and below
# ANDERSON_FROM each outer step already gains about as much as the inner solve resolves (measured: 7
# outer iterations at 512^2 and mu |beta| = 0.14 with depth 0 and 1 alike) while each depth costs
# two fields; above it (to |K2/K1| = 1, a rigid body on a nu = 0 half-space with mu = 2) it is what
# converges
ANDERSON_DEPTH = 2
ANDERSON_FROM = 0.3
MAX_OUTER = 60
# the first inner tolerance, and the inner tolerance relative to the last outer residual
INNER_START = 1e-4
INNER_FACTOR = 0.1
# no contraction: the best outer residual has not fallen by this factor over this many iterations
STALL_FACTOR = 0.5
STALL_WINDOW = 8


class _Anderson:
    """Anderson mixing (type II) of a distributed field ``h``: ``h+ = h + r - (dH + dR) gamma``.

    Keeps ``depth`` difference pairs and the last ``(h, r)``: ``2 depth + 2``
    fields; the differences are formed in place in the arrays of the last pair.
    """

    def __init__(self, comm, depth):
        self.comm, self.depth = comm, depth
        self.pairs, self.last = [], None

    def restart(self):
        self.pairs = []

    def next(self, field, residual):
        """The next field from ``field`` and its residual ``G(field) - field`` (both kept).
        Collective."""
        if self.last is not None and self.depth > 0:
            last_field, last_residual = self.last
            np.subtract(field, last_field, out=last_field)
            np.subtract(residual, last_residual, out=last_residual)
            self.pairs = (self.pairs + [(last_field, last_residual)])[-self.depth :]
        self.last = (field, residual) if self.depth > 0 else None
        mixed = field + residual
        if self.pairs:
            gram = np.array([[np.dot(a, b) for _, b in self.pairs] for _, a in self.pairs])
            right = np.array([np.dot(d_residual, residual) for _, d_residual in self.pairs])
            gram, right = (
                self.comm.allreduce(gram, op=MPI.SUM),
                self.comm.allreduce(right, op=MPI.SUM),
            )
            gamma = np.linalg.lstsq(gram, right, rcond=1e-12)[0]
            for weight, (d_field, d_residual) in zip(gamma, self.pairs, strict=True):
                mixed -= weight * d_field
                mixed -= weight * d_residual
        return mixed


class CerrutiFixedPoint(Method):
    """Solve the coupled sliding problem by the lagged-Cerruti fixed point (collective; see module
    doc).

    Parameters
    ----------
    operator : SplitInfluence
        ``K1 F`` and ``K2 F'`` on a uniform blanket.
    gap, normal_force, settings, preconditioner, monitor
        As for :class:`~contactpetsc.solver.cg.ConstrainedCG`; ``settings.rtol``
        is the coupled gap residual the answer meets, ``max_cg_iterations``
        the limit of each inner solve.
    nested : bool
        Start from the coupled solution on the half grid.
    """

    name = "fixed-point"

    def __init__(
        self,
        operator,
        gap,
        normal_force,
        settings,
        preconditioner="none",
        monitor=None,
        nested=True,
    ):
        self.operator, self.normal, self.cerruti = operator, operator.normal, operator.cerruti
        self.comm = operator.comm
        self.gap = np.asarray(gap, dtype=float).ravel()
        self.gap_magnitude = largest_magnitude(self.comm, self.gap)
        self.normal_force = float(normal_force)
        self.settings, self.preconditioner = settings, preconditioner
        self.monitor, self.nested = monitor, nested
        self.inverse = FourierInverse(operator) if preconditioner == "fourier" else None
        self.coarse_iterations = []
        self.inner_iterations = 0

    # -- the start --------------------------------------------------------
    def _start(self):
        """``(p, S p)``: nested from the half grid, else uniform."""
        layout = self.operator.layout
        pressure = None
        if self.nested:
            pressure = nested_start(layout, self.comm, self.gap, self._solve_coarse)
        if pressure is None:
            pressure = np.full(
                self.gap.shape,
                self.normal_force / (self.operator.grid.patch_area * layout.grid.size),
            )
        return pressure, self.normal.apply(pressure).ravel()

    def _solve_coarse(self, coarse_grid, coarse_gap):
        coarse_operator = make_operator(
            "fft", coarse_grid, self.comm, self.operator.kernel, split=True
        )
        loose = dataclasses.replace(self.settings, rtol=max(self.settings.rtol, NESTED_COARSE_RTOL))
        coarse = CerrutiFixedPoint(
            coarse_operator, coarse_gap, self.normal_force, loose, self.preconditioner
        )
        outcome = coarse.solve()
        self.coarse_iterations = coarse.coarse_iterations + [outcome.counters["inner_iterations"]]
        return outcome.pressure

    # -- the iteration --------------------------------------------------
    def _inner(self, modified_gap, rtol, pressure, displacement):
        """The frictionless-type problem with the gap ``f + w``, warm-started (it takes both
        arrays)."""
        settings = dataclasses.replace(self.settings, rtol=rtol)
        cg = ConstrainedCG(
            self.normal,
            modified_gap,
            self.normal_force,
            settings,
            nested=False,
            start=(pressure, displacement),
            inverse=self.inverse,
        )
        outcome = cg.solve()
        self.inner_iterations += len(outcome.steps)
        return outcome

    def _residual(self, pressure, modified_gap):
        """The fixed-point residual ``G(h) - h = f + N p - h`` (one new array). Collective."""
        residual = self.cerruti.apply(pressure).ravel()
        residual += self.gap
        residual -= modified_gap
        return residual

    def solve(self):
        """Iterate the fixed point on the modified gap ``h = f + w`` to the coupled solution.
        Collective."""
        rtol = self.settings.rtol
        pressure, displacement = self._start()
        modified_gap = self.cerruti.apply(pressure).ravel()
        modified_gap += self.gap
        kernel = self.operator.kernel
        depth = ANDERSON_DEPTH if abs(kernel.k2 / kernel.k1) > ANDERSON_FROM else 0
        mixer, outcome = _Anderson(self.comm, depth), MethodOutcome()
        inner_rtol, best, history, previous_contact = (
            max(rtol, INNER_START),
            np.inf,
            [],
            pressure > 0.0,
        )
        for outer in range(1, MAX_OUTER + 1):
            started = time.perf_counter()
            inner = self._inner(modified_gap, inner_rtol, pressure, displacement)
            pressure, displacement = inner.pressure, inner.displacement
            residual = self._residual(pressure, modified_gap)
            # the coupled displacement S p + N p = S p + (h + r - f)
            coupled = displacement + modified_gap
            coupled += residual
            coupled -= self.gap
            # relative to the largest coupled displacement (offset-free: solver/gap_scale.py); the
            # lag's effect f + N p - h is measured no better than the rounding of f + w
            scale = gap_scale(self.comm, coupled)
            change = largest_magnitude(self.comm, residual) / scale if scale > 0 else 0.0
            history.append(change)
            contact = pressure > 0.0
            record = self._record(
                outer, inner, change, inner_rtol, previous_contact, contact, started
            )
            previous_contact = contact
            floor = rounding_floor(self.gap_magnitude, scale) / scale if scale > 0 else 0.0
            converged = change <= max(rtol, floor) and inner_rtol <= rtol
            self._report(record, outcome, converged)
            if converged:
                return self._finish(outcome, pressure, coupled)
            del coupled
            if change >= best:
                mixer.restart()  # a step that did not help: plain fixed-point steps from here
            best = min(best, change)
            if len(history) > STALL_WINDOW and best > STALL_FACTOR * min(history[:-STALL_WINDOW]):
                break
            inner_rtol = max(rtol, min(inner_rtol, INNER_FACTOR * change))
            modified_gap = mixer.next(modified_gap, residual)
            del residual
        raise ConvergenceError(
            "the Cerruti fixed point does not converge (|K2/K1| = "
            f"{abs(kernel.k2 / kernel.k1):.3g}; outer residuals "
            f"{', '.join(f'{value:.1e}' for value in history[-6:])}): use solver.method = "
            "'active-set'",
            outcome.steps,
        )

    def _record(self, outer, inner, change, inner_rtol, previous, contact, started):
        left = self.comm.allreduce(int(np.count_nonzero(previous & ~contact)))
        entered = self.comm.allreduce(int(np.count_nonzero(~previous & contact)))
        count = self.comm.allreduce(int(np.count_nonzero(contact)))
        return IterationRecord(
            outer,
            count,
            change,
            left,
            entered,
            inner.approach,
            time.perf_counter() - started,
            self.name,
            counters={"cg_iterations": len(inner.steps), "inner_rtol": inner_rtol},
        )

    def _report(self, record, outcome, converged):
        record.converged = outcome.converged = converged
        outcome.steps.append(record)
        if self.monitor is not None:
            self.monitor(record)

    def _finish(self, outcome, pressure, displacement):
        """The coupled state: ``u = S p + N p`` exactly, ``delta`` its mean gap on the contact."""
        contact = pressure > 0.0
        sums = self.comm.allreduce(
            np.array(
                [np.sum(self.gap + displacement, where=contact), float(np.count_nonzero(contact))]
            ),
            op=MPI.SUM,
        )
        outcome.pressure, outcome.displacement, outcome.active = pressure, displacement, contact
        outcome.approach = sums[0] / sums[1]
        outcome.counters = {
            "inner_iterations": self.inner_iterations,
            "coarse_iterations": self.coarse_iterations,
            "preconditioner_applications": 0 if self.inverse is None else self.inverse.count,
        }
        return outcome
