"""Steady rolling at a given pressure: the tangential traction, the stick and slip zones and the
creep force of a contact that rolls along x with creepage and spin (issue 27, its numerics).

Kalker's steady state on the grid (Kalker, Three-Dimensional Elastic Bodies in Rolling Contact,
1990): the contact moves one patch ``h`` along +x in a step, so that a material point of a
patch was one patch upstream (at +x) a step before, and the slip of body 1 against body 2 per
rolled distance at patch ``i`` is

    s_i = W_i - (u_i - u_{i+1}) / h,    W = (xi - phi y, eta + phi x),    u = A q,

with ``xi, eta`` the creepages (dimensionless), ``phi`` the spin (1/mm), ``u`` the relative
tangential displacement of the traction ``q`` (on body 2, the force that body 1 exerts: the
convention of :mod:`~contactpetsc.solver.stick_slip`) and ``i + 1`` the next row.  Coulomb: a
patch sticks (``s = 0``, ``|q| <= g``, ``g = mu p``) or slips (``q = g s / |s|``).  ``D`` below is
the upwind difference ``(D u)_i = (u_i - u_{i+1}) / h`` (zero beyond the last row, which a contact
does not reach); the operator ``D A`` is not symmetric, so the shift's CG does not apply.

The conditions are ``F(q) = q - P(q + rho s(q)) = 0`` with ``P`` the projection onto the discs
``|q| <= g`` and ``rho = 1 / (D A)_ii``; semi-smooth Newton solves them.  Its generalised
Jacobian is ``rho D A`` on the stick rows (``|z| <= g``, ``z = q + rho s``) and
``I - Q (I - rho D A)`` on the slip rows, ``Q = g / |z| (I - n n^T)``, ``n = z / |z|``; each step
is a GMRES solve (restarted, right-preconditioned) to Eisenstat and Walker's forcing tolerance
(inexact Newton; :func:`_forcing`), with backtracking on ``|F|``.  The preconditioner is
``M_0 D^-1 / rho`` on the stick rows, ``D^-1`` exact (``h`` times the sum over the rows
upstream), ``M_0`` the inverse of the symbol's diagonal blocks (the shift's Fourier
preconditioner without the ``xy`` coupling: no 2 x 2 inversion), and the identity on the slip
rows (whose diagonal is the identity at this ``rho``); on the slip rows' turning share ``g/|z|``
as on the stick rows.
In full stick (small creepages) the problem is linear, Kalker's linear theory: one Newton step
per forcing tolerance.

Pure numpy and mpi4py: no PETSc.  Fields are the operator's local rows, ``(2, local_size)``;
the unknowns are the contact's patches (``g > 0``) only.
"""

import time
from dataclasses import dataclass, field

import numpy as np
from mpi4py import MPI

from ..errors import ConvergenceError
from ..grid import block_distribution
from ..influence.kernels import TangentialKernel
from .nested import coarse_level, interpolate, restrict
from .records import IterationRecord

# GMRES: the Krylov vectors kept before a restart, and the largest number of its iterations in a
# Newton step
RESTART = 40
LINEAR_ITERATIONS = 200
# the Krylov basis is held in single precision (half the memory of the largest item: the basis of
# a Newton step's GMRES, 2 x 4 B a contact patch a vector): Gram-Schmidt's first projection in
# single precision, its second in double a block of this many columns at a time; the rounding
# (6e-8 of a vector) bounds what one cycle can reach, and the residual is measured afresh in
# double at each restart, so a tolerance beyond it is reached over cycles (the forcing
# tolerances here are 1e-4 and looser)
BASIS = np.float32
BASIS_COLUMNS = 16384
# inexact Newton: a step's linear tolerance by Eisenstat and Walker's second choice (SIAM J. Sci.
# Comput. 17 (1996) 16), gamma (|F_k| / |F_k-1|)^2 with their safeguard, at most the largest; no
# tighter than the final tolerance needs
FORCING_LARGEST, FORCING_GAMMA = 0.1, 0.9
# backtracking: Armijo's fraction, and the shortest step tried
ARMIJO, SHORTEST_STEP = 1e-4, 1.0 / 1024.0
# the nested start's coarse solves stop at this relative residual (the fine one adjusts the zones)
COARSE_RTOL = 1e-3
# Newton steps before the solve is declared not converging
NEWTON_STEPS = 60
# force control: the creepages' Newton steps before it is declared not converging, the force's
# tolerance in units of solver.rtol mu Fn (the traction's own solve reaches solver.rtol), and
# the GMRES tolerance of the force's derivative (a Newton step's direction, not its size)
CREEPAGE_STEPS = 30
FORCE_TOLERANCE = 10.0
SENSITIVITY_RTOL = 1e-3


@dataclass
class RollingOutcome:
    """The converged state of steady rolling (local rows of the operator's blanket)."""

    traction: np.ndarray
    slip: np.ndarray
    stick: np.ndarray
    force: tuple
    # |F(q)| / |q| at convergence (the steps' records hold it before each step)
    residual: float = 0.0
    steps: list = field(default_factory=list)
    products: int = 0
    linear_iterations: int = 0
    # the Newton steps of each coarse level of the nested start, coarsest first
    coarse_steps: list = field(default_factory=list)
    # the post-solve check of the displacement on another route (solver/tangential.py)
    check: object = None
    # the creepages (xi, eta) solved at: given, or found under force control
    creepage: tuple = (0.0, 0.0)
    # force control: the creepages' Newton steps (0 under creepage control)
    creepage_steps: int = 0
    # the Panagiotopoulos process's passes of dissimilar bodies fully coupled (solver/coupled.py)
    coupling: object = None


class Upwind:
    """``D`` of the module doc along the rows (x) of ``layout`` and its exact inverse.
    Collective."""

    def __init__(self, layout, comm):
        self.layout, self.comm = layout, comm
        self.h = layout.grid.patch_size_x
        nx, size = layout.grid.nx, comm.Get_size()
        blocks = [block_distribution(nx, size, r) for r in range(size)]
        start, count = layout.row_start, layout.row_count
        # the rank that owns the row after this rank's last (None: the blanket's last row), and the
        # one that owns the row before this rank's first, which needs that first row
        self.after = _owner(blocks, start + count) if count and start + count < nx else None
        self.before = _owner(blocks, start - 1) if count and start > 0 else None
        self.later = [r for r in range(size) if blocks[r][0] > start and blocks[r][1]]

    def difference(self, u):
        """``(u_i - u_{i+1}) / h`` of a field ``(2, local_size)``. Collective."""
        rows, ny = self.layout.local_shape
        values = u.reshape(2, rows, ny)
        first = np.ascontiguousarray(values[:, 0]) if rows else None
        after = np.zeros((2, ny))
        requests = []
        if self.before is not None:
            requests.append(self.comm.Isend(first, dest=self.before))
        if self.after is not None:
            requests.append(self.comm.Irecv(after, source=self.after))
        MPI.Request.Waitall(requests)
        out = values.copy()
        if rows:
            out[:, :-1] -= values[:, 1:]
            out[:, -1] -= after
        out /= self.h
        return out.reshape(2, -1)

    def inverse(self, v):
        """The field ``u`` with ``D u = v``: ``h`` times the sum of ``v`` over the rows at and
        after each row. Collective."""
        rows, ny = self.layout.local_shape
        values = v.reshape(2, rows, ny)
        totals = np.empty((self.comm.Get_size(), 2, ny))
        self.comm.Allgather(np.ascontiguousarray(values.sum(axis=1)), totals)
        out = np.flip(np.cumsum(np.flip(values, axis=1), axis=1), axis=1)
        out += totals[self.later].sum(axis=0)[:, None, :]
        out *= self.h
        return out.reshape(2, -1)


def _owner(blocks, row):
    return next(r for r, (first, count) in enumerate(blocks) if first <= row < first + count)


class SteadyRolling:
    """Steady rolling along +x at a fixed pressure (see the module doc). Collective.

    Parameters
    ----------
    operator : TangentialInfluence
        On a uniform blanket; its rows are x.
    bound : numpy.ndarray
        ``mu p`` on the local patches (flat), MPa; zero outside the contact.
    creepage : sequence of two floats
        ``(xi, eta)``, dimensionless.
    spin : float
        ``phi``, 1/mm, about the blanket's origin.
    rtol : float
        ``|F(q)| / |q|`` at convergence (2-norms over the contact).
    max_iterations : int
        Newton steps.
    monitor : callable, optional
        Called with an :class:`~contactpetsc.solver.records.IterationRecord` per Newton step (its
        ``approach`` is ``F_x`` in N).
    nested : bool
        Start from the traction solved on the blanket with half the patches (itself nested, down
        to ``NESTED_COARSEST`` patches a side), interpolated bilinearly (the upwind difference of
        the coarse traction's steps of two patches, injected, doubled the start's residual:
        2.4e-2 against 1.1e-2 on the sphere at 256^2, 7 Newton steps against 5) and projected
        onto the discs.
    displacement : numpy.ndarray, optional
        ``(2, local_size)``, mm: a relative tangential displacement that the traction does not
        make and that rolls with the contact (the pressure's, ``N^T p``, of dissimilar bodies
        coupled): its rolling derivative is in the slip as the traction's is,
        ``s = W - D (A q + u_0)``.
    """

    name = "semi-smooth newton"

    def __init__(
        self,
        operator,
        bound,
        creepage,
        spin=0.0,
        rtol=1e-8,
        max_iterations=NEWTON_STEPS,
        monitor=None,
        nested=True,
        displacement=None,
    ):
        self.operator, self.comm = operator, operator.comm
        layout, grid = operator.layout, operator.grid
        self.upwind = Upwind(layout, self.comm)
        bound = np.asarray(bound, dtype=float).ravel()
        self.index = np.flatnonzero(bound > 0.0)
        self.bound = bound[self.index]
        self.size = layout.local_size
        self.x = np.repeat(grid.x[layout.rows], grid.ny)[self.index]
        self.y = np.tile(grid.y, layout.row_count)[self.index]
        self.spin, self.nested = float(spin), nested
        self.displacement = None if displacement is None else np.asarray(displacement, float)
        # the slip of that displacement, - D u_0 on the contact (zero without one)
        self.rolled = 0.0
        if self.displacement is not None:
            shaped = self.displacement.reshape(2, self.size)
            self.rolled = -self.upwind.difference(shaped)[:, self.index]
        self.set_creepage(creepage)
        self.rho = _rho(operator)
        self.rtol, self.max_iterations, self.monitor = rtol, max_iterations, monitor
        self.products = 0
        self.linear_iterations = 0
        self.coarse_steps = []

    def set_creepage(self, creepage):
        """Roll at the creepages ``(xi, eta)`` from now on."""
        xi, eta = (float(c) for c in creepage)
        self.creepages = (xi, eta)
        self.creepage = np.array([xi - self.spin * self.y, eta + self.spin * self.x]) + self.rolled

    def saturation(self):
        """``mu Fn``, the sum of ``g dA``: the creep force's size in full sliding (N).
        Collective."""
        return float(self._sums(np.array([self.bound.sum()]))[0]) * self.operator.grid.patch_area

    def _dot(self, a, b):
        return self.comm.allreduce(float(np.vdot(a, b)), op=MPI.SUM)

    def _sums(self, values):
        total = np.empty_like(values)
        self.comm.Allreduce(np.ascontiguousarray(values), total, op=MPI.SUM)
        return total

    def _embed(self, values):
        whole = np.zeros((2, self.size))
        whole[:, self.index] = values.reshape(2, -1)
        return whole

    def _difference_of(self, q):
        """``D A q`` on the contact, for ``q`` on the contact ``(2, m)``. Collective."""
        self.products += 1
        u = self.operator.apply(self._embed(q))
        return self.upwind.difference(u)[:, self.index]

    def slip(self, q):
        """``s = W - D A q`` on the contact. Collective."""
        return self.creepage - self._difference_of(q)

    def _residual(self, q):
        """``F(q)``, ``z = q + rho s`` and ``|z|`` on the contact. Collective."""
        z = q + self.rho * self.slip(q)
        length = np.hypot(z[0], z[1])
        scale = np.where(length > self.bound, self.bound / np.where(length > 0, length, 1), 1.0)
        return q - scale * z, z, length

    def solve(self, start=None):
        """The converged :class:`RollingOutcome`, from ``start`` (the traction on the contact,
        ``(2, m)``: projected onto the discs) or the nested start. Collective."""
        started = time.perf_counter()
        q = self._start() if start is None else self._projected(start)
        residual, z, length = self._residual(q)
        steps, last, forcing = [], None, FORCING_LARGEST
        for iteration in range(1, self.max_iterations + 1):
            relative = self._relative(residual, q)
            if relative <= self.rtol:
                return self._outcome(q, z, length, steps, relative)
            forcing = _forcing(relative, last, forcing, self.rtol)
            last = relative
            direction, count = self._newton_direction(residual, z, length, forcing)
            q, residual, z, length = self._backtrack(q, direction, residual)
            steps.append(self._record(iteration, relative, count, length, q, started))
        raise ConvergenceError(
            f"steady rolling: the Newton iteration did not converge in {self.max_iterations} "
            f"steps (relative residual {relative:.3e}, solver.rtol {self.rtol:g})"
        )

    def _start(self):
        """The nested start on the contact (zero without one), inside the discs. Collective."""
        q = np.zeros((2, self.index.size))
        layout, comm = self.operator.layout, self.comm
        level = coarse_level(layout, comm) if self.nested else None
        if level is None:
            return q
        coarse_grid, coarse_layout = level
        bound = np.zeros(self.size)
        bound[self.index] = self.bound
        displacement = None
        if self.displacement is not None:
            displacement = np.array(
                [restrict(layout, coarse_layout, comm, part).ravel() for part in self.displacement]
            )
        coarse = SteadyRolling(
            self.operator.coarse(coarse_grid),
            restrict(layout, coarse_layout, comm, bound).ravel(),
            self.creepages,
            self.spin,
            rtol=max(self.rtol, COARSE_RTOL),
            max_iterations=self.max_iterations,
            displacement=displacement,
        )
        outcome = coarse.solve()
        self.products += coarse.products
        self.linear_iterations += coarse.linear_iterations
        self.coarse_steps = coarse.coarse_steps + [len(outcome.steps)]
        for k in (0, 1):
            q[k] = interpolate(layout, coarse_layout, comm, outcome.traction[k])[self.index]
        return self._projected(q)

    def _projected(self, q):
        """``q`` on the contact projected onto the discs ``|q| <= g``."""
        length = np.hypot(q[0], q[1])
        return q * np.where(length > self.bound, self.bound / np.where(length > 0, length, 1), 1.0)

    def _relative(self, residual, q):
        """``|F(q)| / |q|`` (2-norms over the contact): the traction's relative error, to first
        order; zero for ``F = 0`` (no creepage: no traction). Collective."""
        error, size = np.sqrt(self._dot(residual, residual)), np.sqrt(self._dot(q, q))
        return 0.0 if error == 0.0 else error / size if size > 0.0 else np.inf

    def _newton_direction(self, residual, z, length, forcing):
        """The step ``J d = -F`` to ``forcing`` by GMRES. Collective."""
        jacobian, precondition, _ = self._linearisation(z, length)
        direction, count = gmres(jacobian, -residual, precondition, forcing, self._sums)
        self.linear_iterations += count
        return direction, count

    def _linearisation(self, z, length):
        """The generalised Jacobian ``J`` at ``z`` (module doc), its preconditioner, and ``P'``,
        the projection's derivative (``J = I - P' (I - rho D A)``), as functions of a field on the
        contact."""
        slipping = length > self.bound
        unit = z / np.where(length > 0, length, 1)
        weight = np.where(slipping, self.bound / np.where(length > 0, length, 1), 0.0)
        rho = self.rho

        def jacobian(d):
            rows = rho * self._difference_of(d)
            moved = d - rows
            across = moved - unit * np.sum(unit * moved, axis=0)
            return np.where(slipping, d - weight * across, rows)

        # the share of each row that acts like a stick row: all of a stick row, the traction's
        # turning on a slip row (weight g/|z|, 1 at the stick zone's rim, 0 far into the slip);
        # the projection's derivative P' itself
        def share(r):
            across = r - unit * np.sum(unit * r, axis=0)
            return np.where(slipping, weight * across, r)

        def precondition(r):
            part = share(r)
            inverse = self.operator.precondition(
                self.upwind.inverse(self._embed(part / rho)), diagonal=True
            )
            return r - part + share(inverse[:, self.index])

        return jacobian, precondition, share

    def sensitivity(self, q):
        """The creep force's derivative by the creepages at the converged traction ``q`` (on the
        contact): ``(dF/dc, dq/dc)``, the 2 x 2 matrix ``dF_i / dc_j`` (N) and the traction's
        derivative by each creepage, ``(2, 2, m)``.  ``z`` depends on ``c_j`` through
        ``rho e_j``, so ``J dq/dc_j = P' rho e_j``. Collective."""
        _, z, length = self._residual(q)
        jacobian, precondition, share = self._linearisation(z, length)
        area = self.operator.grid.patch_area
        derivative = np.zeros((2, 2) + q.shape[1:])
        for j in (0, 1):
            unit = np.zeros_like(q)
            unit[j] = self.rho
            derivative[j], count = gmres(
                jacobian, share(unit), precondition, SENSITIVITY_RTOL, self._sums
            )
            self.linear_iterations += count
        local = np.sum(derivative, axis=2) * area
        matrix = self._sums(np.ascontiguousarray(local)).T
        return matrix, derivative

    def _backtrack(self, q, direction, residual):
        """The step along ``direction`` that lowers ``|F|`` by Armijo's rule (halved from 1).
        Collective."""
        merit = self._dot(residual, residual)
        step = 1.0
        while True:
            trial = q + step * direction
            new, z, length = self._residual(trial)
            if self._dot(new, new) <= (1.0 - ARMIJO * step) ** 2 * merit or step <= SHORTEST_STEP:
                return trial, new, z, length
            step *= 0.5

    def _record(self, iteration, relative, count, length, q, started):
        """The step's record: the residual before it, the slip patches after it, its GMRES
        iterations."""
        local = np.array([self.index.size, np.count_nonzero(length > self.bound)])
        contact, slipping = (int(v) for v in self.comm.allreduce(local, op=MPI.SUM))
        record = IterationRecord(
            iteration,
            contact,
            relative,
            0,
            0,
            self._force(q)[0],
            wall_time=time.perf_counter() - started,
            method=self.name,
            counters={
                "stick_patches": contact - slipping,
                "slip_patches": slipping,
                "linear_iterations": count,
            },
        )
        if self.monitor is not None:
            self.monitor(record)
        return record

    def _force(self, q):
        area = self.operator.grid.patch_area
        local = np.sum(q, axis=1) * area
        return tuple(float(self.comm.allreduce(float(v), op=MPI.SUM)) for v in local)

    def _outcome(self, q, z, length, steps, relative):
        stick = np.zeros(self.size, dtype=bool)
        stick[self.index] = length <= self.bound
        return RollingOutcome(
            traction=self._embed(q),
            slip=self._embed(np.where(length > self.bound, self.slip(q), 0.0)),
            stick=stick,
            force=self._force(q),
            residual=relative,
            steps=steps,
            products=self.products,
            linear_iterations=self.linear_iterations,
            coarse_steps=list(self.coarse_steps),
            creepage=self.creepages,
        )


def roll_to_force(rolling, force, rtol, creepage=None):
    """Force control: the creepages at which ``rolling`` (a :class:`SteadyRolling`, its spin
    given) transmits the creep force ``force`` ``(F_x, F_y)`` (N), and its outcome. Collective.

    Newton's method on the creepages with the force's exact derivative
    (:meth:`SteadyRolling.sensitivity`), from ``creepage`` (a nearby problem's: a coupling
    pass's predecessor) or zero creepage: from zero the first step is linear theory's, and the
    force rising ever more slowly towards ``mu Fn`` keeps the steps short of the root
    (backtracking on ``|F - F*|`` guards the rest).  Each state starts from the previous
    traction plus its predicted change.  The force is met to ``FORCE_TOLERANCE rtol mu Fn``.
    """
    target = np.asarray(force, dtype=float)
    full = rolling.saturation()
    if np.hypot(*target) >= full:
        raise ConvergenceError(
            f"steady rolling under force control: |F| = {np.hypot(*target):.6g} N is at or beyond "
            f"mu Fn = {full:.6g} N, where the whole contact slides (saturated) at any creepage "
            "past saturation's, so no creepage is determined: give a smaller force, or the "
            "creepage"
        )
    tolerance = FORCE_TOLERANCE * rtol * full
    rolling.set_creepage((0.0, 0.0) if creepage is None else creepage)
    outcome = rolling.solve()
    q, steps = outcome.traction[:, rolling.index], list(outcome.steps)
    for step in range(1, CREEPAGE_STEPS + 1):
        error = np.asarray(outcome.force) - target
        if np.hypot(*error) <= tolerance:
            outcome.steps, outcome.creepage_steps = steps, step - 1
            return outcome
        matrix, derivative = rolling.sensitivity(q)
        change = np.linalg.solve(matrix, -error)
        creepage = np.asarray(outcome.creepage)
        length = 1.0
        while True:
            rolling.set_creepage(creepage + length * change)
            start = q + length * np.tensordot(change, derivative, axes=(0, 0))
            trial = rolling.solve(start)
            steps += trial.steps
            better = np.hypot(*(np.asarray(trial.force) - target))
            if better <= (1.0 - ARMIJO * length) * np.hypot(*error) or length <= SHORTEST_STEP:
                break
            length *= 0.5
        outcome, q = trial, trial.traction[:, rolling.index]
    raise ConvergenceError(
        f"steady rolling under force control: the creepages did not converge in "
        f"{CREEPAGE_STEPS} steps (|F - F*| = {np.hypot(*error):.3e} N, tolerance "
        f"{tolerance:.3e} N)"
    )


def _forcing(relative, last, forcing, rtol):
    """The next Newton step's GMRES tolerance: Eisenstat and Walker's second choice from the
    residual's last reduction (``last``: the previous step's relative residual, None at the
    first), kept from falling fast while the previous one was large, and no tighter than
    reaching ``rtol`` needs.  The residual falls by a factor of about 0.3 a step while the zones
    settle, whatever the linear tolerance (at the shift of a few patches between stick and
    slip): a tolerance set by the residual itself (it was, 1e-4 to 0.1) oversolves those steps,
    and this one spends 115 GMRES iterations where that spent 195 (the sphere at 512^2 at half
    saturation, the same 7 Newton steps)."""
    if last is None or not np.isfinite(last):
        # the first step, or the one after a start from zero traction (|F| / |q| infinite: no
        # reduction to judge by; taken as one, it forced the second step to the final tolerance,
        # 30 GMRES iterations to 8e-13 on a sphere at 64^2 where the zones had not settled)
        return FORCING_LARGEST
    chosen = FORCING_GAMMA * (relative / last) ** 2
    previous = FORCING_GAMMA * forcing**2
    if previous > 0.1:
        chosen = max(chosen, previous)
    return max(min(FORCING_LARGEST, chosen), 0.5 * rtol / relative)


def _rho(operator):
    """``1 / (D A)_ii`` of the ``xx`` and ``yy`` blocks' mean: ``h`` over a patch's own
    coefficient less that of the patch one row on."""
    grid = operator.grid
    h, half_x, half_y = grid.patch_size_x, grid.half_x, grid.half_y
    shear, nu = operator.shear_modulus, operator.poisson_ratio
    drop = 0.0
    for component in ("xx", "yy"):
        kernel = TangentialKernel(shear, nu, component)
        drop += 0.5 * float(kernel(0.0, 0.0, half_x, half_y) - kernel(h, 0.0, half_x, half_y))
    return h / drop


def gmres(apply, rhs, precondition, rtol, sums, restart=RESTART, max_iterations=LINEAR_ITERATIONS):
    """``x`` with ``|apply(x) - rhs| <= rtol |rhs|`` by right-preconditioned restarted GMRES
    (classical Gram-Schmidt twice, Givens rotations), from zero; ``(x, iterations)``.  Holds the
    Krylov basis alone (``restart + 1`` vectors, the rows of one array, in single precision:
    :data:`BASIS`), the correction of a cycle is ``precondition(V y)``.  ``sums(values)`` sums
    a vector of local numbers over the ranks: an iteration's inner products travel in three
    reductions, whatever the basis's size. Collective."""
    shape = rhs.shape
    x = np.zeros(rhs.size)
    target = rtol * np.sqrt(sums(np.array([np.vdot(rhs, rhs)]))[0])
    residual = rhs.ravel().copy()
    basis = np.empty((min(restart, max_iterations) + 1, rhs.size), dtype=BASIS)
    done = 0
    while done < max_iterations:
        beta = np.sqrt(sums(np.array([np.vdot(residual, residual)]))[0])
        if beta <= target:
            break
        basis[0] = residual / beta
        hessenberg, rotations, g, k = [], [], [beta], 0
        for k in range(1, min(restart, max_iterations - done) + 1):
            w = apply(precondition(basis[k - 1].reshape(shape).astype(float))).ravel()
            known = basis[:k]
            # the first projection in single precision (its rounding is the basis's own), the
            # second in double: what the first left along the basis
            coefficients = sums((known @ w.astype(BASIS)).astype(float))
            w -= coefficients.astype(BASIS) @ known
            again = sums(_products(known, w))
            _subtract(w, again, known)
            coefficients += again
            norm = np.sqrt(sums(np.array([np.vdot(w, w)]))[0])
            column = [*coefficients, norm]
            _rotate(column, rotations, g)
            hessenberg.append(column)
            done += 1
            if abs(g[-1]) <= target or norm == 0.0:
                break
            basis[k] = w / norm
        x += precondition(_combination(hessenberg, g, basis).reshape(shape)).ravel()
        residual = rhs.ravel() - apply(x.reshape(shape)).ravel()
    return x.reshape(shape), done


def _rotate(column, rotations, g):
    """Apply the earlier Givens rotations to a new Hessenberg column, make and apply its own,
    and carry it to the residual's vector ``g``."""
    for k, (c, s) in enumerate(rotations):
        column[k], column[k + 1] = (
            c * column[k] + s * column[k + 1],
            -s * column[k] + c * column[k + 1],
        )
    k = len(column) - 2
    radius = np.hypot(column[k], column[k + 1])
    c, s = (1.0, 0.0) if radius == 0.0 else (column[k] / radius, column[k + 1] / radius)
    rotations.append((c, s))
    column[k], column[k + 1] = radius, 0.0
    g.append(-s * g[k])
    g[k] = c * g[k]


def _combination(hessenberg, g, basis):
    """``sum_k y_k v_k`` with ``y`` the least-squares coefficients of the rotated Hessenberg
    matrix (upper triangular) and ``v_k`` the rows of ``basis``."""
    m = len(hessenberg)
    upper = np.zeros((m, m))
    for k, column in enumerate(hessenberg):
        upper[: k + 1, k] = column[: k + 1]
    y = np.linalg.solve(upper, np.asarray(g[:m]))
    out = np.zeros(basis.shape[1])
    _subtract(out, -y, basis[:m])
    return out


def _products(rows, w):
    """``rows @ w`` in double precision (the rows single), a block of columns at a time: no
    double copy of the rows."""
    out = np.zeros(rows.shape[0])
    for lo in range(0, w.size, BASIS_COLUMNS):
        hi = lo + BASIS_COLUMNS
        out += rows[:, lo:hi].astype(float) @ w[lo:hi]
    return out


def _subtract(w, coefficients, rows):
    """``w -= coefficients @ rows`` in double precision, in place, a block of columns at a
    time."""
    for lo in range(0, w.size, BASIS_COLUMNS):
        hi = lo + BASIS_COLUMNS
        w[lo:hi] -= coefficients @ rows[:, lo:hi].astype(float)
