"""Tangential contact with stick and slip at a given pressure: a constrained conjugate gradient
over the friction discs (issue 26).

The tangential traction ``q`` (on body 2, in the sense of the force that body 1 exerts) minimises
Kalker's complementary energy ``q.A q / 2 + q.c - W.sum(q) dA`` over the discs
``|q_i| <= mu p_i`` (his principle of maximum dissipation; Kalker, Three-Dimensional Elastic
Bodies in Rolling Contact, 1990, ch. 2), with the rigid shift ``W`` given (shift control) or the
multiplier of the force ``sum(q) dA = F`` (force control).  Its conditions are Coulomb's law:
with the slip ``s_i = W - (A q)_i - c_i`` (the relative tangential displacement of body 1
against body 2 since the previous state, whose ``c`` it holds), a patch sticks (``s_i = 0``,
``|q_i| <= mu p_i``) or slips (``q_i = mu p_i s_i / |s_i|``).

The iteration is Polonsky and Keer's constrained CG (Wear 231 (1999) 206) carried over to discs:

- the *stick* patches (``|q| < mu p``) move freely in both components, the force control's
  ``W`` the mean of ``A q + c`` over them (the direction carries no force: its sum over the
  contact is taken off the stick patches, so the step's second derivative is ``t.A t`` and the
  rim's curvature alone);
- the *slip* patches (on their disc's rim) move along the rim only: their direction of search is
  the residual's component along the rim's tangent, and the quadratic model adds the rim's
  curvature ``lambda / (mu p)`` with ``lambda = s.q / |q|`` the length of the slip (the multiplier
  of the disc); after the step they are brought back to the rim;
- a stick patch that leaves its disc is projected onto the rim and slips; a slip patch whose
  slip turns against its traction (``lambda < 0``) sticks; either restarts the conjugacy.

Preconditioner: ``sum_j W_j^1/2 P M_j P W_j^1/2`` with ``P`` the feasible directions, ``M_0``
the inverse of the 2 x 2 symbol of the padded circulant (the normal problem's Fourier
preconditioner carried to two components) and ``M_j`` the inverse of the mean diagonal symbol plus
the curvature ``c_j`` of a level (``CURVATURE_LEVELS``, on the rim's direction), ``W_j`` the
weights that interpolate a patch's own curvature between the levels.  The rim's curvature is
grid-independent while a patch's stiffness is proportional to its size, so that one Fourier
inverse scaled by ``d / (d + c)`` (as CONTACT's TangCG does) conditions the rim worse on every
finer grid; the levels keep the iteration count nearly flat.  Started from the traction solved on
the blanket with half the patches (nested iteration).  Per iteration one product ``A t`` and the
preconditioner (a transform pair of two components and one of one component a level); the rim's
retraction and the force's correction move the traction off the line of the step by
second-order amounts, whose displacement is carried as an error bound (``LAG``) and measured
afresh by a second product when the bound grows past a fraction of the residual, and before
convergence is declared.

Pure numpy and mpi4py: no PETSc.  All arrays are the local rows, shape ``(2, local_size)`` for
the two components.
"""

import time
from dataclasses import dataclass, field

import numpy as np
from mpi4py import MPI

from ..errors import ConvergenceError
from ..plan import STICK_SLIP_COARSE_RTOL
from .nested import coarse_level, prolong, restrict
from .records import IterationRecord

# a traction within this fraction of its bound is on the rim
RIM = 1e-12
# passes of the force correction after a projection
FORCE_PASSES = 30
# the relative rounding of a merit summed over the patches, below which Newton's steps are judged
# by their residual (_damped_newton)
MERIT_ROUNDING = 1e-12
FORCE_SLACK = 1e-12
FINAL_FORCE_SLACK = 1e-15
# a change of a traction below this fraction of its bound is rounding: not made
EXACT = 1e-13
# the lagged displacement's error bound, at most this fraction of the slip residual (solve()); on
# the Hertz shift at 2048^2, 0.25 took 23 iterations and 29 products, 0.5 24 and 30
LAG = 0.25
# the rounding floor: a lagged displacement can say "converged" where the same traction's
# displacement measured afresh does not (the lagged one's rounding differs); solve() then goes on
# from the fresh one.  When a fresh residual so refuted is not this fraction below the last one so
# refuted, the CG stands at its rounding floor and stops there (the result warns that solver.rtol
# was not reached).  On the Hertz shift at 48^2 with solver.rtol 1e-16 the refuted residuals were
# 5.58e-16, 5.58e-16, 5.58e-16, 5.80e-16, ... for 2000 iterations without this
FLOOR_PROGRESS = 0.99
# Powell's restart of the conjugacy: |g_k . z_{k+1}| >= POWELL g_{k+1} . z_{k+1}
POWELL = 0.2
# the preconditioner's levels of the rim's curvature, in multiples of a patch's own stiffness: the
# curvature grows against the stiffness as the patches shrink (the slip length and the bound stay,
# the stiffness is proportional to the patch size), so that a Fourier inverse of the operator
# alone, scaled, conditions the rim's direction worse on each finer grid (linear PCG on the Hertz
# shift's fixed sets: 58 iterations to 1e-10 at 512^2 and 74 at 1024^2 so, 22 and 24 with levels).
# The stick-slip CG's iterations on that shift at 256/512/1024/2048^2: 18/19/20/23 with these
# levels, 19/26/26/32 with (1, 30), 38/50/61 (and no convergence at 2048^2) without levels
CURVATURE_LEVELS = (2.0, 20.0, 200.0)
# a level's inverse (s + c)^-1 is 1/c less a correction that lives where the symbol s exceeds about
# c: made on the blanket halved k times, 2^k <= c / (COARSENING_MARGIN d) (the symbol grows about
# twice with each halving; the high frequencies it leaves out are within 1/COARSENING_MARGIN of the
# 1/c kept), down to LEVEL_COARSEST patches a side
COARSENING_MARGIN = 4.0
LEVEL_COARSEST = 8


@dataclass
class StickSlipOutcome:
    """The converged tangential state (local rows)."""

    traction: np.ndarray
    shift: np.ndarray
    stick: np.ndarray
    slip: np.ndarray
    steps: list = field(default_factory=list)
    products: int = 0
    preconditioner_applications: int = 0
    coarse_iterations: list = field(default_factory=list)
    # the post-solve check of the displacement on another route (solver/tangential.py)
    check: object = None
    # the Panagiotopoulos process's passes of a fully coupled state (solver/coupled.py)
    coupling: object = None
    # c = W - A q, the relative displacement that the next state's slip starts from (its offset)
    offset: np.ndarray = None
    # the relative residual the CG stopped at, above its tolerance, at its rounding floor
    # (FLOOR_PROGRESS); None when it reached the tolerance
    floor: float = None


class StickSlipCG:
    """The tangential problem at a fixed pressure (see the module doc). Collective.

    Parameters
    ----------
    operator : TangentialInfluence
    bound : numpy.ndarray
        ``mu p`` on the local patches (flat), MPa; zero outside the contact.
    force, shift : sequence of two floats
        One of the two: ``(F_x, F_y)`` (N) or ``(W_x, W_y)`` (mm).
    rtol : float
        The largest slip on the stick patches and the largest slip across the traction on the slip
        patches, relative to the largest displacement.
    max_iterations : int
    offset : numpy.ndarray, optional
        ``c`` of the module doc, ``(2, local_size)``: the previous state's ``W - A q`` (zero for a
        first loading from rest).
    start : numpy.ndarray, optional
        A starting traction (the previous state's), projected onto the discs.
    preconditioned : bool
    monitor : callable, optional
        Called with an :class:`~contactpetsc.solver.records.IterationRecord` per iteration (its
        ``approach`` is ``W_x``).
    nested : bool
        Start from the solution on the blanket with half the patches (from ``2 NESTED_COARSEST``
        patches a side, even counts), itself nested.
    """

    name = "stick-slip cg"

    def __init__(
        self,
        operator,
        bound,
        force=None,
        shift=None,
        rtol=1e-10,
        max_iterations=1000,
        offset=None,
        start=None,
        preconditioned=True,
        monitor=None,
        nested=True,
    ):
        if (force is None) == (shift is None):
            raise ValueError("give the tangential force or the shift, one of the two")
        self.operator = operator
        self.comm = operator.comm
        self.bound = np.asarray(bound, dtype=float).ravel()
        self.contact = self.bound > 0.0
        # 1 / (mu p) on the contact, 0 off it: the rim's tangent is the traction turned a quarter
        # times it, made when used (:class:`_State`)
        self.inverse_bound = np.divide(
            1.0, self.bound, out=np.zeros_like(self.bound), where=self.contact
        )
        self.area = operator.grid.patch_area
        self.force = None if force is None else np.asarray(force, dtype=float)
        self.shift = None if shift is None else np.asarray(shift, dtype=float)
        self.rtol = float(rtol)
        self.max_iterations = int(max_iterations)
        shape = (2, self.bound.size)
        # None for a first loading from rest (no array of zeros)
        self.offset = None if offset is None else np.asarray(offset, float).reshape(shape)
        self.start = None if start is None else np.array(start, float).reshape(shape)
        self.preconditioned = preconditioned
        self.monitor = monitor
        self.nested = nested
        self.coarse_iterations = []
        self.stiffness = np.array(operator.diagonal)
        self.preconditioner_applications = 0
        # the coarse operators of each level of the preconditioner (made when first used)
        self._chains = {}
        self.capacity = self._sums(np.sum(self.bound) * self.area)[0]

    # -- reductions -------------------------------------------------------
    def _sums(self, *values):
        return self.comm.allreduce(np.array(values, dtype=float), op=MPI.SUM)

    def _max(self, *values):
        reduced = np.empty(len(values))
        self.comm.Allreduce(np.array(values, dtype=float), reduced, op=MPI.MAX)
        return reduced

    def _component_sums(self, values, mask):
        """``sum`` of each component over ``mask`` on all ranks, and the patches in it."""
        sums = self._sums(*(np.sum(values, axis=1, where=mask)), np.count_nonzero(mask))
        return sums[:2], sums[2]

    # -- the state --------------------------------------------------------
    def _safe_bound(self):
        """The bound, 1 outside the contact (a divisor)."""
        return np.where(self.contact, self.bound, 1.0)

    def _project(self, traction):
        """Each patch's traction onto its disc ``|q| <= mu p`` (radially)."""
        magnitude = np.hypot(traction[0], traction[1])
        over = magnitude > self.bound
        traction[:, over] *= self.bound[over] / magnitude[over]
        return traction

    def _initial(self):
        if self.start is None and self.nested:
            self.start = self._nested_start()
        if self.start is not None:
            # the start becomes the iterate (its array no longer held twice)
            traction, self.start = self.start, None
            traction[:, ~self.contact] = 0.0
            self._project(traction)
            self._correct_force(traction)
            return traction
        traction = np.zeros((2, self.bound.size))
        if self.force is not None:
            count = self._sums(np.count_nonzero(self.contact))[0]
            traction[:, self.contact] = (self.force / (self.area * count))[:, None]
            self._project(traction)
            self._correct_force(traction)
        return traction

    def _nested_start(self):
        """The traction solved on the blanket with half the patches along each axis (its bound
        and offset the 2 x 2 means), prolonged; None below ``2 * NESTED_COARSEST`` a side.

        The coarse solve is loose (``STICK_SLIP_COARSE_RTOL``) and itself starts from a coarser
        one: the fine iteration then mostly adjusts the stick zone's boundary. Collective.
        """
        layout, comm = self.operator.layout, self.comm
        level = coarse_level(layout, comm)
        if level is None:
            return None
        coarse_grid, coarse_layout = level
        operator = self.operator.coarse(coarse_grid)
        offset = None
        if self.offset is not None:
            offset = np.array([restrict(layout, coarse_layout, comm, part) for part in self.offset])
        coarse = StickSlipCG(
            operator,
            restrict(layout, coarse_layout, comm, self.bound).ravel(),
            force=self.force,
            shift=self.shift,
            rtol=max(self.rtol, STICK_SLIP_COARSE_RTOL),
            max_iterations=self.max_iterations,
            offset=offset,
            preconditioned=self.preconditioned,
        )
        outcome = coarse.solve()
        # the coarse operator stays for a history's next state, its work buffers not
        operator.release_work()
        self.coarse_iterations = coarse.coarse_iterations + [len(outcome.steps)]
        self.preconditioner_applications += coarse.preconditioner_applications
        traction = np.array(
            [prolong(layout, coarse_layout, comm, part) for part in outcome.traction]
        )
        # the children of a slipping patch slip: on their own rim, in their parent's direction
        slipping = prolong(layout, coarse_layout, comm, (~outcome.stick).astype(float)) > 0.5
        rim = slipping & self.contact
        magnitude = np.hypot(traction[0, rim], traction[1, rim])
        traction[:, rim] *= self.bound[rim] / np.where(magnitude > 0, magnitude, 1.0)
        return traction

    def _correct_force(self, traction, slack=None):
        """Spread the force's shortfall over the patches inside their discs, projecting again,
        until the traction carries the force; a bound on the 2-norm of the traction's change over
        the patches (MPa, the same on every rank; 0 when unchanged)."""
        if self.force is None:
            return 0.0
        # the force's scale: the contact's capacity mu P (a zero force is carried exactly too)
        scale = max(float(np.max(np.abs(self.force))), self.capacity, 1e-300)
        # the projection onto a disc moves a traction no further than what was added to it
        change = 0.0
        for _ in range(FORCE_PASSES):
            inside = self.contact & (np.hypot(traction[0], traction[1]) < self.bound * (1 - RIM))
            totals, count = self._component_sums(traction, self.contact)
            missing = self.force - totals * self.area
            if np.max(np.abs(missing)) <= (FORCE_SLACK if slack is None else slack) * scale:
                return change
            inside_count = self._sums(np.count_nonzero(inside))[0]
            if count == 0 or inside_count == 0:
                break
            added = missing / (self.area * inside_count)
            traction[:, inside] += added[:, None]
            self._project(traction)
            change += float(np.hypot(*added)) * np.sqrt(inside_count)
        # the patches inside their discs could not carry it: turn every patch towards it
        change += self._pull(traction, scale * (FORCE_SLACK if slack is None else slack))
        totals, _ = self._component_sums(traction, self.contact)
        missing = self.force - totals * self.area
        if np.max(np.abs(missing)) > 1e-10 * scale:
            raise ConvergenceError(
                f"the tangential force ({self.force[0]:.6g}, {self.force[1]:.6g}) N cannot be "
                f"carried within the friction discs (short by {np.hypot(*missing):.3g} N): the "
                "contact slides; use friction.regime = 'sliding'",
                [],
            )
        return change

    def _pull(self, traction, slack):
        """The force carried by every contact patch when those inside their discs cannot: one
        vector ``v`` added to each traction and projected onto its disc (a patch on its rim turns
        towards ``v``), ``v`` found by Newton's method on the force ``sum P(q + v) dA = F`` (the
        sum grows monotonically towards ``mu P > |F|`` along any ``v``), its steps halved until
        the shortfall shrinks; a bound on the 2-norm of the change over the patches (a patch moves
        by ``|v|`` inside its disc, by twice that at most turned on its rim). Collective."""
        # a patch on its rim stays there (it turns): a slipping patch does not stick by this
        rim = self.contact & (np.hypot(traction[0], traction[1]) >= self.bound * (1 - RIM))

        def terms(v):
            moved, missing, jacobian = self._pulled(traction, v, rim)
            return np.hypot(*missing), -missing, jacobian, (moved, v)

        _, _, _, (moved, shift) = _damped_newton(terms, np.zeros(2), slack, FORCE_PASSES)
        traction[...] = moved
        count = self._sums(np.count_nonzero(self.contact))[0]
        return 2.0 * float(np.hypot(*shift)) * np.sqrt(count)

    def _pulled(self, traction, shift, rim):
        """``P(q + v)`` (onto the disc, onto the circle on the ``rim``), the force it lacks and
        the Jacobian of its force in ``v``."""
        moved = traction + shift[:, None]
        magnitude = np.hypot(moved[0], moved[1])
        over = self.contact & ((magnitude > self.bound) | rim)
        inside = self.contact & ~over
        ratio = np.where(over, self.bound / np.where(over, magnitude, 1.0), 1.0)
        moved *= np.where(self.contact, ratio, 0.0)
        # on the rim: d P(z) / dz = (b / |z|) (I - z z^T / |z|^2)
        unit = moved / self._safe_bound()
        weight = np.where(over, ratio, 0.0)
        sums = self._sums(
            *np.sum(moved, axis=1, where=self.contact),
            np.count_nonzero(inside),
            np.sum(weight * (1.0 - unit[0] ** 2)),
            np.sum(weight * -unit[0] * unit[1]),
            np.sum(weight * (1.0 - unit[1] ** 2)),
        )
        missing = self.force - sums[:2] * self.area
        jacobian = self.area * np.array(
            [[sums[2] + sums[3], sums[4]], [sums[4], sums[2] + sums[5]]]
        )
        return moved, missing, jacobian

    def _sliding_shift(self, residual):
        """The shift under force control when no patch sticks (the stick zone smaller than a
        patch, near sliding): the ``W`` at which every patch slipping along ``W - r`` (``r`` its
        ``A q + c``) carries the force, ``sum mu p (W - r)/|W - r| dA = F``: the minimum of the
        convex ``sum mu p |W - r| dA - F.W``, by Newton's method with halved steps. Collective."""
        weight = np.where(self.contact, self.bound, 0.0) * self.area
        total = self._sums(np.sum(weight))[0]
        if total == 0.0:
            return np.zeros(2)
        shift = self._sums(*np.sum(weight * residual, axis=1))[:2] / total

        def terms(w):
            d = w[:, None] - residual
            length = np.maximum(np.hypot(d[0], d[1]), 1e-300)
            unit = d / length
            curve = weight / length
            sums = self._sums(
                np.sum(weight * length),
                *np.sum(weight * unit, axis=1),
                np.sum(curve * (1 - unit[0] ** 2)),
                np.sum(curve * -unit[0] * unit[1]),
                np.sum(curve * (1 - unit[1] ** 2)),
            )
            energy = sums[0] - float(np.dot(self.force, w))
            gradient = sums[1:3] - self.force
            hessian = np.array([[sums[3], sums[4]], [sums[4], sums[5]]])
            return energy, gradient, hessian, w

        return _damped_newton(terms, shift, FINAL_FORCE_SLACK * total, 100)[3]

    def _measure(self, traction, residual, reference):
        """The sets, the shift, the residual ``A q + c - W``, the rim's geometry and the errors,
        from ``residual`` = ``A q + c - reference`` (the last shift taken off; the array becomes
        the state's residual)."""
        magnitude = np.hypot(traction[0], traction[1])
        slip = self.contact & (magnitude >= self.bound * (1 - RIM))
        stick = self.contact & ~slip
        deformed = max(
            float(np.max(np.abs(part + moved), initial=0.0))
            for part, moved in zip(residual, reference, strict=True)
        )
        if self.force is not None:
            # the shift's change: the sliding shift is one of the residual's, moved with it
            sums, count = self._component_sums(residual, stick)
            change = sums / count if count > 0 else self._sliding_shift(residual)
            shift = reference + change
            for part, moved in zip(residual, change, strict=True):
                part -= moved
        else:
            shift = self.shift
        # the slip's length along the traction, q.s / mu p with s = -residual: negative where
        # the patch wants to stick
        along = traction[0] * residual[0]
        along += traction[1] * residual[1]
        along *= self.inverse_bound
        np.negative(along, out=along)
        release = slip & (along < 0.0)
        slip &= ~release
        stick |= release
        # the rim's curvature on the slip patches alone (the levels' weights and the steps' second
        # derivative are made there: a fraction of the contact)
        slip_index = np.flatnonzero(slip)
        curvature = along[slip_index]
        curvature *= self.inverse_bound[slip_index]
        del along
        across = _along(residual, traction, self.inverse_bound, slip_index)
        scale, stick_error, slip_error = self._max(
            max(deformed, *np.abs(shift)),
            float(np.max(np.hypot(residual[0], residual[1]), where=stick, initial=0.0)),
            float(np.max(np.abs(across), initial=0.0)),
        )
        released, stick_count, slip_count = self._sums(
            np.count_nonzero(release), np.count_nonzero(stick), np.count_nonzero(slip)
        )
        return _State(
            stick=stick,
            slip=slip,
            traction=traction,
            inverse_bound=self.inverse_bound,
            shift=shift,
            residual=residual,
            slip_index=slip_index,
            curvature=curvature,
            scale=max(scale, 1e-300),
            stick_error=stick_error,
            slip_error=slip_error,
            released=int(released),
            stick_count=int(stick_count),
            slip_count=int(slip_count),
        )

    # -- one iteration ----------------------------------------------------
    def _on_sets(self, values, state, out=None):
        """Both components on the stick patches, the rim's tangent on the slip patches; under
        force control no change of the force (the sum over all patches taken off the stick
        ones). Into ``out``, which may be ``values``."""
        out = self._feasible(values, state, out=out)
        if self.force is not None and state.stick_count > 0:
            sums, _ = self._component_sums(out, self.contact)
            for part, total in zip(out, sums / state.stick_count, strict=True):
                part -= total * state.stick
        return out

    def _preconditioned(self, state):
        """``sum_j W_j^1/2 P M_j P W_j^1/2 r`` of the residual ``r`` (left as it is): the
        gradient on the feasible directions (``P r``; ``P`` and the diagonal ``W_j`` commute, so
        the gradient itself is not held) and the inverse ``M_j`` of the operator plus the
        curvature ``c_j`` of a level (module doc), interpolated between the levels by the weights
        ``W_j`` of each patch's own curvature; symmetric positive definite, as the CG needs.
        Collective."""
        residual = state.residual
        stiffness = self.stiffness.mean()
        if not self.preconditioned:
            denominator = np.full(residual.shape[1], stiffness)
            denominator[state.slip_index] += state.curvature
            return self._on_sets(residual / denominator, state)
        self.preconditioner_applications += 1
        # single precision: a weight of the preconditioner, the same on both sides of M_0
        root = self._level_root(state, 0, np.float32)
        # one array through the level without curvature (each step reads before it writes)
        out = residual * root
        self._feasible(out, state, out=out)
        self.operator.precondition(out, out=out)
        self._feasible(out, state, out=out)
        out *= root
        del root
        for level in range(1, len(CURVATURE_LEVELS) + 1):
            self._add_level(out, state, level)
        return self._on_sets(out, state)

    def _add_level(self, out, state, level):
        """``out += W_j^1/2 P M_j P W_j^1/2 r`` of a level with curvature, on the rim's
        direction (none where no slip patch has weight in it). Collective."""
        # the level's weight lives on the slip patches alone: the field is zero elsewhere
        root = level_root(level_coordinate(state.curvature / self.stiffness.mean()), level)
        along = state.along(state.residual)
        along *= root
        if self._max(float(np.max(np.abs(along), initial=0.0)))[0] == 0.0:
            return
        self.preconditioner_applications += 1
        weighted = np.zeros(self.bound.size)
        weighted[state.slip_index] = along
        self._level_inverse(weighted, level)
        along = weighted[state.slip_index]
        del weighted
        along *= root
        state.add_along(out, along)

    def _level_root(self, state, level, dtype=float):
        """The square root of ``level``'s weight on each patch (:func:`level_root`; off the slip
        patches 1 for the level without curvature, 0 for the others)."""
        root = np.full(self.bound.size, 1.0 if level == 0 else 0.0, dtype=dtype)
        ratio = state.curvature / self.stiffness.mean()
        root[state.slip_index] = level_root(level_coordinate(ratio), level)
        return root

    def _level_inverse(self, values, level):
        """``values`` (one component, the rim's direction) times the inverse of the mean diagonal
        symbol plus the ``level``'s curvature ``c``, in place: on the patches' own blanket, or as
        ``1/c - P H R`` with ``H = 1/c - (s_k + c)^-1`` made on the blanket halved ``k`` times
        (``R`` its block means, ``P`` their copies back: symmetric, and positive definite since
        ``0 <= H < 1/c``). Collective."""
        shift = CURVATURE_LEVELS[level - 1] * self.stiffness.mean()
        chain = self._level_chain(level)
        if not chain:
            self.operator.precondition_shifted(values, shift, out=values)
            return
        coarse = values
        layouts = [self.operator.layout] + [operator.layout for operator in chain]
        for fine, below in zip(layouts[:-1], layouts[1:], strict=True):
            coarse = restrict(fine, below, self.comm, coarse).ravel()
        correction = coarse / shift
        correction -= chain[-1].precondition_shifted(coarse, shift)
        for fine, below in zip(layouts[-2::-1], layouts[:0:-1], strict=True):
            correction = prolong(fine, below, self.comm, correction)
        values /= shift
        values -= correction

    def _level_chain(self, level):
        """The coarse operators of ``level`` (:meth:`_level_inverse`), finest first: the
        blanket halved while ``2^k <= c / (COARSENING_MARGIN d)``, down to ``LEVEL_COARSEST``
        patches a side with even counts (the coarse operators shared with nested iteration)."""
        if level not in self._chains:
            ratio = CURVATURE_LEVELS[level - 1] / COARSENING_MARGIN
            chain, operator = [], self.operator
            while 2.0 ** (len(chain) + 1) <= ratio:
                below = coarse_level(operator.layout, self.comm, LEVEL_COARSEST)
                if below is None:
                    break
                operator = operator.coarse(below[0])
                chain.append(operator)
            self._chains[level] = chain
        return self._chains[level]

    @staticmethod
    def _feasible(values, state, out=None):
        """Both components on the stick patches, the component along the rim on the slip ones,
        zero elsewhere (into ``out``, which may be ``values``)."""
        along = state.along(values)
        out = np.multiply(values, state.stick, out=out)
        state.add_along(out, along)
        return out

    def _step(self, state, traction, direction, search):
        """Conjugate, take the step along the direction, bring the rim back and the force.

        The gradient is the residual on the feasible directions, ``g = P r``; its products with
        the directions (which are feasible) are the residual's, ``g.d = r.P d = r.d``, so that it
        is made only to be kept, in single precision, for the next beta."""
        residual = state.residual
        z = self._preconditioned(state)
        direction *= self._beta(search, state, z)
        direction += z
        del z
        self._on_sets(direction, state, out=direction)
        product = self.operator.apply(direction)
        numerator, raw, curved = self._sums(
            np.vdot(residual, direction),
            np.vdot(product, direction),
            np.sum(
                state.curvature
                * (direction[0, state.slip_index] ** 2 + direction[1, state.slip_index] ** 2)
            ),
        )
        # the exact second derivative along the direction: its force is zero over the contact,
        # so the shift's multiplier adds nothing (Polonsky and Keer's stick-set mean term, kept
        # before, was of their other elimination and changed no iteration count: 38 and 50)
        denominator = raw + curved
        if not denominator > 0.0:
            raise ConvergenceError(
                "the stick-slip CG broke down (the tangential operator is not positive definite "
                "on the stick set)",
                [],
            )
        tau = numerator / denominator
        for part, along in zip(traction, direction, strict=True):
            part -= tau * along
        left, squares = self._sums(*self._onto_discs(traction, state))
        change = np.sqrt(squares) + self._correct_force(traction)
        # as Polonsky and Keer's clipping, a patch that reaches its rim (a degree of freedom less)
        # keeps the conjugacy; one that sticks again (a degree more) restarts it
        search["conjugate"] = state.released == 0
        return int(left + state.released), product, tau, change

    def _beta(self, search, state, z):
        """Polak-Ribiere's beta (clipped at 0: the rim's curvature and retraction make the
        problem non-quadratic, where Fletcher-Reeves' keeps too much of the old direction), 0 at a
        restart; the gradient kept for the next one. Collective."""
        previous_gradient = search.get("gradient")
        g_dot_z, previous_dot_z = self._sums(
            np.vdot(state.residual, z),
            0.0
            if previous_gradient is None
            else sum(np.dot(old, new) for old, new in zip(previous_gradient, z, strict=True)),
        )
        beta = 0.0
        if search["conjugate"] and previous_gradient is not None:
            beta = max(0.0, (g_dot_z - previous_dot_z) / search["previous"])
        # Powell's restart: when the last two gradients are far from conjugate the quadratic model
        # no longer holds (a gradient that flips between steps), and its betas compound into an
        # overflow
        if abs(previous_dot_z) >= POWELL * g_dot_z:
            beta = 0.0
        search["previous"] = g_dot_z
        # kept for the next beta alone, in single precision (half the memory; beta is a choice of
        # direction, not part of the state the CG converges to)
        search["gradient"] = self._feasible(state.residual, state).astype(np.float32)
        return beta

    def _onto_discs(self, traction, state):
        """After a step: stick patches beyond their rim onto it, the slip patches back to their
        rim; a change below ``EXACT`` of the bound is left (it is rounding).  ``(patches that
        reached the rim, the sum of the squares of the changes)`` on this rank."""
        magnitude = np.hypot(traction[0], traction[1])
        left = self.contact & ~state.slip & (magnitude > self.bound)
        off_rim = state.slip & (np.abs(magnitude - self.bound) > EXACT * self.bound)
        fixed = left | off_rim
        traction[:, fixed] *= self.bound[fixed] / np.where(
            magnitude[fixed] > 0, magnitude[fixed], 1
        )
        # a radial move: by the difference of the magnitudes
        squares = float(np.sum((magnitude[fixed] - self.bound[fixed]) ** 2))
        return np.count_nonzero(left), squares

    # -- the iteration ----------------------------------------------------
    def solve(self):
        """Iterate to convergence. Collective."""
        traction = self._initial()
        direction = np.zeros_like(traction)
        search = {"previous": 1.0, "conjugate": False}
        steps = []
        tolerance = self.rtol
        # A q + c - reference, the residual at the last shift (one array: measured afresh or
        # moved with the steps)
        displacement, updated, lagged = None, False, 0.0
        rechecking, refuted = False, None
        row_norm = self.operator.row_norm_bound
        for iteration in range(1, self.max_iterations + 1):
            started = time.perf_counter()
            if displacement is None:
                displacement, updated, lagged = self._displacement(traction), False, 0.0
                reference = np.zeros(2) if self.force is not None else self.shift
            state = self._measure(traction, displacement, reference)
            reference = state.shift
            record = self._record(iteration, state)
            done, refuted = _judged(record.residual, tolerance, rechecking, refuted)
            rechecking = False
            if done and state.released == 0 and updated:
                # an updated displacement carries the updates' rounding: measure it afresh
                displacement, rechecking = None, True
                self._report(record, started, steps)
                continue
            if done and state.released == 0:
                # the force to the last bits (a change far below the tolerances just met)
                self._correct_force(traction, FINAL_FORCE_SLACK)
                record.converged = True
                self._report(record, started, steps)
                outcome = self._outcome(traction, state, steps)
                outcome.floor = record.residual if record.residual > tolerance else None
                return outcome
            record.entered, product, tau, change = self._step(state, traction, direction, search)
            # the traction moved by -tau t and, off that line, by `change` in 2-norm at most (the
            # rim's and the force's corrections): its displacement by -tau A t and by at most
            # `row_norm * change` a patch. That error is carried while it stays below LAG of the
            # residual (the corrections shrink quadratically, the residual linearly), and the
            # displacement is measured afresh when it grows past it and before convergence is
            # declared
            lagged += row_norm * change
            if lagged <= LAG * max(state.stick_error, state.slip_error):
                # in place: no view of the product outlives it
                product *= tau
                displacement -= product
                updated = True
            else:
                displacement = None
            del product
            self._report(record, started, steps)
        raise ConvergenceError(
            f"the stick-slip CG did not converge in {self.max_iterations} iterations (slip "
            f"residual {steps[-1].residual:.2e} relative; raise solver.max_cg_iterations or "
            "loosen solver.rtol)",
            steps,
        )

    def _record(self, iteration, state):
        """The iteration's record: its residual the larger of the stick and slip residuals."""
        stick_relative = state.stick_error / state.scale
        slip_relative = state.slip_error / state.scale
        return IterationRecord(
            iteration,
            state.stick_count + state.slip_count,
            max(stick_relative, slip_relative),
            state.released,
            0,
            float(state.shift[0]),
            method=self.name,
            counters={
                "stick_patches": state.stick_count,
                "slip_patches": state.slip_count,
                "stick_residual": stick_relative,
                "slip_residual": slip_relative,
            },
        )

    def _displacement(self, traction):
        """``A q + c``, less the shift under shift control. Collective."""
        displacement = self.operator.apply(traction)
        if self.offset is not None:
            displacement += self.offset
        if self.force is None:
            displacement -= self.shift[:, None]
        return displacement

    def _report(self, record, started, steps):
        record.wall_time = time.perf_counter() - started
        steps.append(record)
        if self.monitor is not None:
            self.monitor(record)

    def _outcome(self, traction, state, steps):
        slip = -state.residual * self.contact
        slip[:, state.stick] = 0.0
        # the next state's offset W - A q = c - (A q + c - W), from the residual measured afresh
        # at convergence (no product; its array becomes the offset)
        offset = np.negative(state.residual, out=state.residual)
        if self.offset is not None:
            offset += self.offset
        return StickSlipOutcome(
            traction=traction,
            shift=np.array(state.shift, dtype=float),
            stick=state.stick,
            slip=slip,
            steps=steps,
            products=self.operator.matvec_count,
            preconditioner_applications=self.preconditioner_applications,
            coarse_iterations=self.coarse_iterations,
            offset=offset,
        )


@dataclass
class _State:
    """One iteration's measured state (the sets local, the numbers reduced).

    The rim's tangent ``t = (-q_y, q_x) / mu p`` (the unit traction turned a quarter) is made
    from the measured traction when used, not held: the traction changes only after the state's
    last use (in :meth:`StickSlipCG._step`, after the product).
    """

    stick: np.ndarray
    slip: np.ndarray
    traction: np.ndarray
    inverse_bound: np.ndarray
    shift: np.ndarray
    residual: np.ndarray
    # the slip patches' indices and the rim's curvature on them
    slip_index: np.ndarray
    curvature: np.ndarray
    scale: float
    stick_error: float
    slip_error: float
    released: int
    stick_count: int
    slip_count: int

    def along(self, values):
        """``values . t`` on the slip patches (``slip_index``)."""
        return _along(values, self.traction, self.inverse_bound, self.slip_index)

    def add_along(self, out, weights):
        """``out += t * weights`` on the slip patches (``weights`` on them, overwritten)."""
        _add_along(out, self.traction, self.inverse_bound, weights, self.slip_index)


def _judged(residual, tolerance, rechecking, refuted):
    """Whether ``residual`` ends the iteration, and the refuted residual to remember: at the
    tolerance; or, ``rechecking`` (measured afresh after a lagged displacement called the state
    converged) and above it, at the rounding floor when not ``FLOOR_PROGRESS`` below ``refuted``,
    the last fresh residual that refuted a lagged convergence (None: none yet)."""
    if residual <= tolerance or not rechecking:
        return residual <= tolerance, refuted
    return refuted is not None and residual >= FLOOR_PROGRESS * refuted, residual


def _along(values, traction, inverse_bound, index):
    """``values . t`` on the patches ``index``, ``t = (-q_y, q_x) / mu p`` the rim's tangent of
    the ``traction`` (``values`` and ``traction`` of shape ``(2, local_size)``)."""
    out = traction[0, index] * values[1, index]
    out -= traction[1, index] * values[0, index]
    out *= inverse_bound[index]
    return out


def _add_along(out, traction, inverse_bound, weights, index):
    """``out += t * weights`` on the patches ``index`` with the rim's tangent ``t`` of the
    ``traction``, in place (``weights``, on those patches, overwritten)."""
    weights *= inverse_bound[index]
    out[0, index] -= traction[1, index] * weights
    out[1, index] += traction[0, index] * weights


def _level_nodes():
    levels = np.asarray(CURVATURE_LEVELS, dtype=float)
    return np.concatenate(([0.0], 1.0 + np.log(levels / levels[0])))


def level_coordinate(ratio):
    """The coordinate of the preconditioner's levels for patches whose curvature is ``ratio``
    times a patch's own stiffness: the ratio over the first level up to it, one plus the
    logarithm of that above it (:func:`level_root`)."""
    scaled = np.asarray(ratio, dtype=float) / CURVATURE_LEVELS[0]
    return np.where(scaled <= 1.0, scaled, 1.0 + np.log(np.maximum(scaled, 1.0)))


def level_root(coordinate, level):
    """The square root of the weight of ``level`` (0: no curvature, then ``CURVATURE_LEVELS``)
    at a patch's ``coordinate`` (:func:`level_coordinate`): hat functions, linear in the ratio up
    to the first level and in its logarithm above it, the weights of a patch summing to 1 up to
    the last level, the last one's falling as ``c_last / c`` beyond it."""
    nodes = _level_nodes()
    weight = np.interp(coordinate, nodes, np.eye(len(nodes))[level])
    if level == len(nodes) - 1:
        # beyond the last level the curvature c dominates a patch's high frequencies: its weight
        # c_last / c, Jacobi's scaling (weight 1 there let the CG diverge at 512^2)
        weight = weight * np.exp(-np.maximum(coordinate - nodes[-1], 0.0))
    return np.sqrt(weight)


def _damped_newton(terms, x, tolerance, passes):
    """Newton's method on a 2-vector ``x``: ``terms(x) = (merit, g, J, payload)`` with ``g`` the
    function whose zero is sought (the merit's gradient or the residual) and ``J`` its Jacobian;
    each step ``-J^+ g`` halved until the merit falls, until ``max |g| <= tolerance``, ``passes``
    steps, or no halving helps.  Near the zero the merit's changes (quadratic in the step) fall
    below its rounding (a sum over every patch): a step that does not raise it by more than that
    (``MERIT_ROUNDING`` of it) and shrinks ``g`` is taken too (otherwise Newton stops where the
    merit's last bits stop, ``g`` about the square root of the rounding; near sliding the CG then
    stalled at 1e-9 of the shift).  The last accepted ``terms``."""
    current = terms(x)
    for _ in range(passes):
        if np.max(np.abs(current[1])) <= tolerance:
            break
        step = -np.linalg.lstsq(current[2], current[1], rcond=None)[0]
        for _ in range(60):
            trial = terms(x + step)
            if trial[0] < current[0] or (
                trial[0] <= current[0] + MERIT_ROUNDING * abs(current[0])
                and np.max(np.abs(trial[1])) < np.max(np.abs(current[1]))
            ):
                break
            step *= 0.5
        else:
            break
        x, current = x + step, trial
    return current
