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

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from ..errors import ConvergenceError
from ..influence import make_operator
from ..influence.fourier import FourierInverse
from ..plan import NESTED_COARSE_RTOL
from .base import Method
from .gap_scale import gap_scale, largest_magnitude, tolerance
from .nested import coarse_level, prolong, restrict
from .records import IterationRecord, MethodOutcome


@dataclass
class _State:
    """The measured state of one iteration (reduced over all ranks)."""

    contact: np.ndarray
    count: float
    approach: float
    scale: float
    worst_contact: float
    worst_penetration: float
    contact_magnitude: float
    # with a hardness: the patches at the cap, and how far the most open of them is from closing
    plastic: np.ndarray = None
    worst_opening: float = 0.0


def nested_start(layout, comm, gap, solve_coarse):
    """The solution on the grid with half the patches along each axis, prolonged; None where it does
    not apply.

    The coarse problem has the 2 x 2 averages of the gap ``gap`` (local flat
    rows of ``layout``); ``solve_coarse(coarse_grid, coarse_gap)`` returns
    its local pressure.  Each coarse patch's pressure goes on its four
    children (the same load).  Applies from ``2 * NESTED_COARSEST`` patches a side
    with even counts (:mod:`contactpetsc.solver.nested`).  Collective.
    """
    level = coarse_level(layout, comm)
    if level is None:
        return None
    coarse_grid, coarse_layout = level
    coarse_gap = restrict(layout, coarse_layout, comm, gap)
    coarse_pressure = solve_coarse(coarse_grid, coarse_gap)
    return prolong(layout, coarse_layout, comm, coarse_pressure)


# the water filling of the load under a hardness cap (ConstrainedCG._scale_to_the_load): passes
# at most, each capping at least one patch more
MAX_CAP_PASSES = 64
# the gap's bisections that split the patches at the cap when they carry more than the load, and
# how far below the cap the released ones go (relative) before the water filling rescales them
RELEASE_BISECTIONS = 50
RELEASED_BELOW = 1e-3


class _Work:
    """The solve's work arrays, allocated once: six fields of the local rows (with the gap, seven).

    ``z`` (the preconditioned residual, dead once it is in the direction)
    and ``trial`` (the next pressure) share one array.
    """

    def __init__(self, pressure, displacement=None):
        self.pressure = pressure
        self.displacement = np.empty_like(pressure) if displacement is None else displacement
        self.direction, self.product, self.residual, self.trial = (
            np.zeros_like(pressure) for _ in range(4)
        )

    @property
    def z(self):
        return self.trial


class ConstrainedCG(Method):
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
        ``gap_tolerance``, ``max_cg_iterations``.
    preconditioner : str
        ``"fourier"`` (:class:`~contactpetsc.influence.fourier.FourierInverse`)
        or ``"none"``.
    monitor : callable, optional
        Called with an :class:`~contactpetsc.solver.records.IterationRecord`
        every iteration.
    nested : bool
        Start from the solution on the grid with half the patches.
    start : tuple, optional
        ``(pressure, displacement)``: a warm start (local flat arrays, the
        displacement ``K p`` of that pressure), used instead of the nested
        or uniform one; both arrays become the solver's own (they are
        overwritten), and the solve may end at once if the start already
        meets the tolerances.
    inverse : FourierInverse, optional
        A preconditioner built once for several solves (then
        ``preconditioner`` is not read).
    """

    name = "cg"

    def __init__(
        self,
        operator,
        gap,
        normal_force,
        settings,
        preconditioner="none",
        monitor=None,
        nested=True,
        start=None,
        inverse=None,
    ):
        self.nested = nested
        self.start = start
        self.start_used = "warm" if start is not None else "uniform"
        self.coarse_iterations = []
        self.operator = operator
        self.comm = operator.comm
        self.gap = np.asarray(gap, dtype=float).ravel()
        self.gap_magnitude = largest_magnitude(self.comm, self.gap)
        self.normal_force = float(normal_force)
        self.settings = settings
        self.preconditioner = preconditioner
        self.monitor = monitor
        self.area = operator.grid.patch_area
        # materials.hardness (MPa): p <= H, the patches at the cap out of the CG's set (plastic)
        self.hardness = getattr(settings, "hardness", None)
        if inverse is None and preconditioner == "fourier":
            inverse = FourierInverse(operator)
        self.inverse = inverse

    @property
    def preconditioner_applications(self):
        return 0 if self.inverse is None else self.inverse.count

    # -- reductions -----------------------------------------------------
    def _sums(self, *values):
        return self.comm.allreduce(np.array(values, dtype=float), op=MPI.SUM)

    def _max(self, value):
        return self.comm.allreduce(value, op=MPI.MAX)

    def _maxima(self, values):
        reduced = np.empty_like(values)
        self.comm.Allreduce(values, reduced, op=MPI.MAX)
        return reduced

    # -- the start --------------------------------------------------------
    def _initial_pressure(self):
        """Uniform, or (nested iteration) the solution on the grid with half the patches, prolonged.

        The coarse problem is solved to a loose tolerance, itself starting
        from a coarser one, down to ``NESTED_COARSEST`` (the plan's) patches a side.  The fine
        iteration then mostly adjusts the contact boundary, so its count
        hardly grows with the grid.
        """
        fine = None
        if self.nested:
            try:
                fine = nested_start(self.operator.layout, self.comm, self.gap, self._solve_coarse)
            except ConvergenceError as error:
                # a coarse grid that fails need not stop a fine solve that converges: start uniform
                self.start_used = f"uniform (the nested start failed: {error})"
                self.coarse_iterations = []
            else:
                self.start_used = "uniform" if fine is None else "nested"
        return self._uniform() if fine is None else fine

    def _uniform(self):
        return np.full(self.gap.shape, self.normal_force / (self.area * self.operator.grid.size))

    def _solve_coarse(self, coarse_grid, coarse_gap):
        coarse_operator = make_operator("fft", coarse_grid, self.comm, self.operator.kernel)
        loose = dataclasses.replace(self.settings, rtol=max(self.settings.rtol, NESTED_COARSE_RTOL))
        coarse = ConstrainedCG(
            coarse_operator, coarse_gap, self.normal_force, loose, self.preconditioner
        )
        outcome = coarse.solve()
        self.coarse_iterations = coarse.coarse_iterations + [len(outcome.steps)]
        return outcome.pressure

    # -- one iteration, in steps ----------------------------------------
    def _measure(self, work):
        """The gap residual on the contact set (into ``work.residual``) and its norms."""
        pressure, displacement, residual = work.pressure, work.displacement, work.residual
        contact = pressure > 0.0
        plastic = None
        if self.hardness is not None:
            plastic = pressure >= self.hardness
            contact &= ~plastic  # the CG's set: 0 < p < H
        np.add(self.gap, displacement, out=residual)
        count, deformed_sum = self._sums(np.count_nonzero(contact), np.sum(residual, where=contact))
        approach = deformed_sum / count
        residual -= approach
        scale = gap_scale(self.comm, displacement)
        # the largest |gap| on the contact, penetration off it, |f| on the contact (the gap's
        # rounding there)
        local = np.array(
            [
                max(
                    float(np.max(residual, where=contact, initial=0.0)),
                    -float(np.min(residual, where=contact, initial=0.0)),
                ),
                -float(np.min(residual, where=~contact, initial=0.0)),
                max(
                    float(np.max(self.gap, where=contact, initial=0.0)),
                    -float(np.min(self.gap, where=contact, initial=0.0)),
                ),
            ]
        )
        if plastic is not None:
            # off the contact is where p = 0, not at the cap: a plastic patch may penetrate
            local[1] = -float(np.min(residual, where=~(contact | plastic), initial=0.0))
            local = np.append(local, float(np.max(residual, where=plastic, initial=0.0)))
        worst = self._maxima(local)
        return _State(
            contact,
            count,
            approach,
            scale,
            *worst[:3],
            plastic,
            float(worst[3]) if plastic is not None else 0.0,
        )

    def _converged(self, state, left, entered):
        settings = self.settings
        # the contact gap's rounding is that of f on the contact; a penetration's, of f anywhere
        return (
            state.worst_contact <= tolerance(settings.rtol, state.scale, state.contact_magnitude)
            and state.worst_penetration
            <= tolerance(settings.gap_tolerance, state.scale, self.gap_magnitude)
            and state.worst_opening
            <= tolerance(settings.gap_tolerance, state.scale, self.gap_magnitude)
            and (left, entered) == (0, 0)
        )

    def _precondition(self, state, work):
        """``work.z`` = the preconditioned residual on the contact, zero mean there, 0 elsewhere."""
        contact, z = state.contact, work.z
        np.multiply(work.residual, contact, out=z)
        if self.inverse is not None:
            # in place: the transform reads its input whole before it writes the output
            self.inverse.apply(z, out=z.reshape(self.operator.layout.local_shape))
        z *= contact
        z_sum = self._sums(z.sum())[0]
        z -= z_sum / state.count
        z *= contact
        return z

    def _search_direction(self, state, work, search):
        """Conjugate the preconditioned residual to the last direction (unless restarted)."""
        z = self._precondition(state, work)
        g_dot_z = self._sums(np.dot(work.residual, z))[0]  # z is 0 off the contact
        beta = g_dot_z / search["previous_g"] if search["conjugate"] else 0.0
        direction = work.direction
        direction *= beta
        direction += z
        direction *= state.contact
        if search["conjugate"]:
            # the last direction, masked to this contact set, need not have zero mean there:
            # projected again, so that t K t - (sum K t)(sum t) / count is t K t > 0 for an SPD
            # operator
            direction -= self._sums(direction.sum())[0] / state.count
            direction *= state.contact
        search["previous_g"] = g_dot_z

    def _step_length(self, state, work, steps):
        """``tau`` along the direction and the re-entry factor, from one operator product (into
        ``work.product``)."""
        contact, direction, product = state.contact, work.direction, work.product
        self.operator.apply(direction, out=product.reshape(self.operator.layout.local_shape))
        # the projected product (K t minus its mean on the contact) enters only through its
        # dot with t, which is 0 off the contact
        product_sum, direction_sum, numerator, raw, length = self._sums(
            np.sum(product, where=contact),
            direction.sum(),
            np.dot(work.residual, direction),
            np.dot(product, direction),
            np.dot(direction, direction),
        )
        denominator = raw - product_sum / state.count * direction_sum
        if numerator == 0.0 and denominator == 0.0:
            # the contact set is solved exactly (one patch, or a zero residual) but points outside
            # it penetrate: no CG step; they re-enter with the pressure that would close their gap
            # alone (p = -g / K_ii)
            return 0.0, 1.0 / self.operator.self_influence
        if not denominator > 0.0:
            raise ConvergenceError(
                "constrained CG broke down (the operator is not positive definite on the contact "
                "set); use solver.method = 'active-set'",
                steps,
            )
        # a penetrating point re-enters with -g / lambda, lambda = t K t / t t the operator's
        # Rayleigh quotient along the direction (MPa per mm): Polonsky & Keer's -tau g when t is the
        # residual, and a pressure whatever the preconditioner makes of tau's units
        return numerator / denominator, length / denominator

    def _advance(self, state, work, tau, search, entry):
        """The next pressure: step, clip, re-enter (``-entry * g``), rescale to the load; its
        displacement."""
        trial, residual, product, displacement = (
            work.trial,
            work.residual,
            work.product,
            work.displacement,
        )
        np.multiply(work.direction, -tau, out=trial)
        trial += work.pressure
        n_clipped_local = np.count_nonzero(trial < 0.0)
        np.maximum(trial, 0.0, out=trial)
        overlap = (trial == 0.0) & ~state.contact & (residual < 0.0)
        released_local = 0
        if state.plastic is not None:
            overlap &= ~state.plastic
            capped, released_local = self._cap(trial, state, residual, entry)
            n_clipped_local += capped
        n_clipped, n_overlap, released = self._sums(
            n_clipped_local, np.count_nonzero(overlap), released_local
        )
        if n_overlap > 0:
            # positive whatever tau's sign (entry > 0)
            trial[overlap] = -entry * residual[overlap]
        search["conjugate"] = n_overlap == 0 and released == 0
        if state.plastic is not None:
            if not self._scale_to_the_load(trial, residual):
                search["conjugate"] = False
            self.operator.apply(trial, out=displacement.reshape(self.operator.layout.local_shape))
            work.pressure, work.trial = trial, work.pressure
            return
        total = self._sums(trial.sum())[0] * self.area
        if not total > 0.0:
            # everything clipped: start again from the uniform pressure
            trial[...] = self._uniform()
            search["conjugate"], n_clipped, total = False, 1, self.normal_force
        factor = self.normal_force / total
        trial *= factor
        if n_clipped == 0 and n_overlap == 0:
            # p_new = factor (p - tau t): K p_new follows from K t exactly
            product *= tau
            displacement -= product
            displacement *= factor
        else:
            self.operator.apply(trial, out=displacement.reshape(self.operator.layout.local_shape))
        work.pressure, work.trial = trial, work.pressure

    def _cap(self, trial, state, residual, entry):
        """The box constraint ``p <= H`` (in place): a pressure beyond the cap goes to it, a patch
        at the cap whose gap would open (``g > 0``) leaves it, by ``H - entry * g`` (as a
        penetrating patch enters by ``-entry * g``). Returns how many were capped and released."""
        hardness = self.hardness
        over = trial > hardness
        trial[over] = hardness
        opening = state.plastic & (residual > 0.0)
        trial[opening] = np.maximum(hardness - entry * residual[opening], 0.0)
        return int(np.count_nonzero(over)), int(np.count_nonzero(opening))

    def _scale_to_the_load(self, trial, residual):
        """Rescale the pressures below the cap so that the load is carried (those at it stay),
        capping any that the scaling lifts beyond it and rescaling the rest again (a water
        filling: each pass caps at least one more patch).  When the cap alone carries the load
        or more, only the patches that overlap deepest stay at it (:meth:`_release_the_shallowest`;
        scaling every pressure below the cap instead emptied the set at the cap and made it
        cycle).  When every loaded patch ends at the cap short of the load, the rest of the load
        goes on the patches below the cap that penetrate (the contact grows; the scene checks
        that the cap on the blanket carries more than the load).  False when the set changed
        beyond the step's (the conjugacy restarts). Collective."""
        hardness, grown = self.hardness, False
        for _ in range(MAX_CAP_PASSES):
            capped = trial >= hardness
            count, free_load = self._sums(
                np.count_nonzero(capped), np.sum(trial, where=~capped) * self.area
            )
            capped_load = count * hardness * self.area
            missing = self.normal_force - capped_load
            if missing <= 0.0:
                if not self._release_the_shallowest(trial, capped, count, residual):
                    trial *= self.normal_force / (capped_load + free_load)
                    return not grown
                grown = True
                continue
            if free_load <= 0.0:
                # on the patches below the cap that penetrate, as deep as they do (else all)
                weights = np.where(capped, 0.0, np.maximum(-residual, 0.0))
                total = self._sums(weights.sum())[0]
                if not total > 0.0:
                    weights, total = (~capped).astype(float), self.operator.grid.size - count
                np.multiply(weights, missing / (self.area * total), out=trial, where=~capped)
                grown = True
                continue
            factor = missing / free_load
            np.multiply(trial, factor, out=trial, where=~capped)
            if factor <= 1.0 or not self._sums(np.count_nonzero(trial > hardness))[0]:
                return not grown
            np.minimum(trial, hardness, out=trial)
        return not grown  # the load's last rounding of a pass left to the next iteration

    def _release_the_shallowest(self, trial, capped, count, residual):
        """The ``count`` patches at the cap carry the whole load or more: keep at it those whose gap
        ``residual`` is the smallest (the deepest overlaps) carrying less than the load, found by
        bisection on the gap; put the others just below it, to be rescaled with the free ones.
        False when no such split exists. Collective."""
        hardness = self.hardness
        most = self.normal_force / (hardness * self.area)  # patches at the cap carrying the load
        values = residual[capped]
        smallest, largest = self._maxima(
            np.array(
                [-float(np.min(values, initial=np.inf)), float(np.max(values, initial=-np.inf))]
            )
        )
        low, high = -smallest, largest
        if not low < high:
            return False
        for _ in range(RELEASE_BISECTIONS):
            middle = 0.5 * (low + high)
            if self._sums(np.count_nonzero(values < middle))[0] < most:
                low = middle
            else:
                high = middle
        keep = capped & (residual < low)
        if not self._sums(np.count_nonzero(keep))[0] < count:
            return False
        trial[capped & ~keep] = hardness * (1.0 - RELEASED_BELOW)
        return True

    def _record(self, step, state, changes, started):
        residual = state.worst_contact / state.scale if state.scale > 0 else 0.0
        left, entered = changes
        return IterationRecord(
            step,
            int(state.count),
            residual,
            max(left, 0),
            entered,
            state.approach,
            time.perf_counter() - started,
            self.name,
        )

    # -- the iteration --------------------------------------------------
    def solve(self):
        """Iterate to convergence; the work arrays are allocated once (six fields). Collective."""
        warm = self.start is not None
        if not warm:
            work = _Work(self._initial_pressure())
            self.operator.apply(
                work.pressure, out=work.displacement.reshape(self.operator.layout.local_shape)
            )
        else:
            work = _Work(*self.start)
            self.start = None
        outcome = MethodOutcome()
        search = {"previous_g": 1.0, "conjugate": False}
        # a warm start is the previous state itself: the first iteration may already be the last
        previous = (work.pressure > 0.0 if warm else None, None)
        for step in range(1, self.settings.max_cg_iterations + 1):
            started = time.perf_counter()
            state = self._measure(work)
            changes, previous = self._set_changes(previous, state)
            record = self._record(step, state, changes, started)
            if self._converged(state, *changes):
                record.converged = outcome.converged = True
                self._report(record, started, outcome)
                break
            self._search_direction(state, work, search)
            tau, entry = self._step_length(state, work, outcome.steps)
            self._advance(state, work, tau, search, entry)
            self._report(record, started, outcome)
        if not outcome.converged:
            hint = "raise solver.max_cg_iterations or loosen solver.rtol"
            if self.hardness is not None:
                hint = (
                    "with materials.hardness a contact mostly at the cap takes more iterations: "
                    f"refine the blanket (its nested start helps) or {hint}"
                )
            raise ConvergenceError(
                f"constrained CG did not converge in {self.settings.max_cg_iterations} iterations "
                f"(gap residual on the contact {outcome.steps[-1].residual:.2e} relative; {hint})",
                outcome.steps,
            )
        pressure, displacement = work.pressure, work.displacement
        del work  # the other work arrays go before the final product
        self.operator.apply(pressure, out=displacement.reshape(self.operator.layout.local_shape))
        outcome.pressure, outcome.displacement, outcome.active = (
            pressure,
            displacement,
            pressure > 0.0,
        )
        outcome.approach = state.approach
        outcome.counters = {
            "coarse_iterations": self.coarse_iterations,
            "start": self.start_used,
            "preconditioner_applications": self.preconditioner_applications,
        }
        return outcome

    def _report(self, record, started, outcome):
        record.wall_time = time.perf_counter() - started
        outcome.steps.append(record)
        if self.monitor is not None:
            self.monitor(record)

    def _set_changes(self, previous, state):
        """``((left, entered), previous)``: the patches that left and entered the contact (with a
        hardness, also those that reached or left the cap, counted as entered) since ``previous``
        (``(contact, plastic)`` of the last iteration), and this iteration's."""
        last_contact, last_plastic = previous
        current = state.contact if state.plastic is None else state.contact | state.plastic
        changes = self._changed(last_contact, current)
        if state.plastic is not None and last_plastic is not None and changes[0] >= 0:
            moved = int(self.comm.allreduce(int(np.count_nonzero(last_plastic != state.plastic))))
            changes = (changes[0], changes[1] + moved)
        return changes, (current, state.plastic)

    def _changed(self, previous, contact):
        """Patches that left and entered the contact set since the last iteration (-1: first)."""
        if previous is None:
            return -1, 0
        left = int(self.comm.allreduce(int(np.count_nonzero(previous & ~contact))))
        entered = int(self.comm.allreduce(int(np.count_nonzero(~previous & contact))))
        return left, entered
