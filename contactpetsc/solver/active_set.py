"""The paper's iterative scheme with a PETSc KSP per step (eqs. (15)-(16)).

Start from the whole blanket, solve the bordered system for the pressures
and the approach, drop the patches whose pressure is negative, and repeat
until the set no longer changes.  Unlike the paper's scheme a dropped patch
comes back when its gap turns negative (penetration), so the final state
satisfies ``p >= 0``, ``gap >= 0`` and ``p * gap = 0`` on the whole blanket:
this is the primal-dual active-set rule (Hintermueller, Ito & Kunisch, SIAM
J. Optim. 13 (2003) 865), which reduces to the paper's on the first steps.
If an active set repeats (a cycle) the solver falls back to the paper's
rule, which only removes patches and so terminates.
"""

import hashlib
import re
import time

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from ..errors import ConvergenceError, SceneError, UsageError
from ..influence.fourier import FourierInverse
from ..influence.petsc import ContactSystem, FourierPreconditioner, assemble_system, system_sizes
from ..option_rules import unread_problem
from .base import Method
from .gap_scale import gap_scale, tolerance
from .petsc_options import PREFIX, ScopedOptions, unused_options
from .records import IterationRecord, MethodOutcome

# tighter KSP solves of the settled set, at most, until its largest gap is within rtol (see _refine)
REFINEMENTS = 3


def _reason_name(reason):
    for name, value in vars(PETSc.KSP.ConvergedReason).items():
        if not name.startswith("_") and value == reason:
            return name
    return str(reason)


class ActiveSetSolver(Method):
    """Solve frictionless normal contact on a blanket (collective throughout).

    Parameters
    ----------
    operator : InfluenceOperator
    gap : numpy.ndarray
        Initial gap ``f`` on the local rows, mm.
    normal_force : float
        Total load ``P_N``, N.
    settings : SolverSettings
    preconditioner : str
        Of the GMRES: ``"fourier"`` or ``"none"``.
    monitor : callable, optional
        Called on every rank with each
        :class:`~contactpetsc.solver.records.IterationRecord`.
    """

    name = "active-set"

    def __init__(self, operator, gap, normal_force, settings, preconditioner="none", monitor=None):
        self.operator = operator
        self.preconditioner = preconditioner
        self.comm = operator.comm
        self.gap = np.asarray(gap, dtype=float).ravel()
        self.normal_force = float(normal_force)
        self.settings = settings
        self.monitor = monitor
        self.scale = operator.self_influence
        self.system = ContactSystem(operator, self.scale)
        self.direct = settings.linear_solver == "direct"
        self.ksp = None
        self.inverse = None
        self.x, self.b = self._create_vectors()

    # -- set-up ---------------------------------------------------------
    def _create_ksp(self):
        ksp = PETSc.KSP().create(comm=self.comm)
        ksp.setOptionsPrefix(PREFIX)
        settings = self.settings
        if self.direct:
            ksp.setType(PETSc.KSP.Type.PREONLY)
            pc = ksp.getPC()
            if self.comm.Get_size() == 1:
                pc.setType(PETSc.PC.Type.LU)
            else:
                pc.setType(PETSc.PC.Type.REDUNDANT)
        else:
            self.shell = self.system.mat()
            ksp.setOperators(self.shell)
            ksp.setType(PETSc.KSP.Type.GMRES)
            ksp.setGMRESRestart(settings.gmres_restart)
            self._set_preconditioner(ksp)
            ksp.setInitialGuessNonzero(True)
        ksp.setTolerances(rtol=settings.rtol, atol=0.0, max_it=settings.max_linear_iterations)
        ksp.setConvergenceHistory()
        self._set_from_options(ksp)
        return ksp

    def _set_from_options(self, ksp):
        """The options, with GMRES's restart vectors allocated at set-up (unless an option says
        otherwise): the memory is then what :mod:`contactpetsc.memory` estimated, not a count of
        iterations to come (a whole blanket's first step takes the whole restart on large grids)."""
        options = PETSc.Options(PREFIX)
        ours = not self.direct and not options.hasName("ksp_gmres_preallocate")
        if ours:
            options.setValue("ksp_gmres_preallocate", True)
        try:
            ksp.setFromOptions()
        except PETSc.Error as error:  # a PETSc option of the command line that PETSc refuses
            lines = [re.sub(r"^\[\d+\]\s*", "", line) for line in str(error).splitlines()]
            raise UsageError(
                f"the PETSc options -{PREFIX}*: {[line for line in lines if line][-1]} "
                f"(PETSc error {error.ierr}; from the command line or solver.petsc_options)"
            ) from None
        finally:
            if ours:
                options.delValue("ksp_gmres_preallocate")

    def _set_preconditioner(self, ksp):
        pc = ksp.getPC()
        if self.preconditioner == "none":
            pc.setType(PETSc.PC.Type.NONE)
            return
        self.inverse = FourierInverse(self.operator)
        pc.setType(PETSc.PC.Type.PYTHON)
        pc.setPythonContext(FourierPreconditioner(self.system, self.inverse))
        # right preconditioning: GMRES monitors the true residual
        ksp.setPCSide(PETSc.PC.Side.RIGHT)

    @property
    def preconditioner_applications(self):
        return 0 if self.inverse is None else self.inverse.count

    def _check_options_used(self):
        """Raise if PETSc ignored a contact-KSP option of the scene or of the command line (after
        the first solve, when the KSP has read all of them, ``-ksp_view`` included; the rule:
        ``option_rules.unread_problem``)."""
        left = unused_options() or []
        names = sorted(name[len(PREFIX) :] for name in left if name.startswith(PREFIX))
        # every rank read the same options, but agree anyway before raising
        problem = unread_problem(self.comm.bcast(names, root=0), self.settings.petsc_options)
        if problem is None:
            return
        field, message = problem
        raise SceneError(field, message) if field else UsageError(message)

    def _create_vectors(self):
        sizes = system_sizes(self.operator)
        x = PETSc.Vec().createMPI(sizes, comm=self.comm)
        return x, x.duplicate()

    # -- one step -------------------------------------------------------
    def _assemble_rhs(self, active):
        b = self.b.array
        n = self.system.n_local
        b[:n] = np.where(active, -self.gap, 0.0)
        if self.system.owns_approach:
            b[n] = self.scale * self.normal_force / self.operator.grid.patch_area

    def _solve_linear(self, active):
        self.system.set_active(active)
        x = self.x.array
        x[: self.system.n_local][~active] = 0.0
        if self.direct:
            mat = assemble_system(self.operator, active, self.scale)
            self.ksp.setOperators(mat)
        self.ksp.solve(self.b, self.x)
        reason = self.ksp.getConvergedReason()
        if reason < 0:
            history = list(self.ksp.getConvergenceHistory())
            raise ConvergenceError(
                f"the linear solve of the contact system diverged: {_reason_name(reason)} after "
                f"{self.ksp.getIterationNumber()} iterations, residual "
                f"{self.ksp.getResidualNorm():.3e} (raise solver.max_linear_iterations or loosen "
                f"solver.rtol; -{PREFIX}ksp_monitor shows the history)",
                history,
            )
        pressure, t = self.system.split(self.x.array_r)
        return pressure, self.scale * t, reason

    def _global_max(self, values):
        return self.comm.allreduce(float(np.max(values, initial=0.0)), op=MPI.MAX)

    def _global_sum(self, values):
        return self.comm.allreduce(values, op=MPI.SUM)

    def _fingerprint(self, active):
        digest = hashlib.sha1(np.packbits(active).tobytes()).hexdigest()
        return tuple(self.comm.allgather(digest))

    # -- the iteration --------------------------------------------------
    def solve(self, active=None):
        """Run the active-set iteration. Collective.

        Parameters
        ----------
        active : numpy.ndarray, optional
            Initial local active mask; the whole blanket by default.
        """
        active = (
            np.ones(self.system.n_local, dtype=bool) if active is None else active.ravel().copy()
        )
        try:
            with ScopedOptions(self.settings.petsc_options):
                if self.x is None:
                    self.x, self.b = self._create_vectors()
                if self.ksp is None:
                    self.ksp = self._create_ksp()
                return self._iterate(active)
        finally:
            self._release()

    def _release(self):
        """Destroy the KSP, its Krylov vectors and the system's vectors now (the outcome holds
        copies): the Python contexts of the shell matrix and preconditioner form reference cycles,
        which would keep them until a garbage collection, under the next solve of an analysis.
        Collective."""
        for handle in (self.ksp, getattr(self, "shell", None), self.x, self.b):
            if handle is not None:
                handle.destroy()
        self.ksp = self.shell = self.x = self.b = None

    def _iterate(self, active):
        self.x.set(0.0)
        seen = {self._fingerprint(active)}
        outcome = MethodOutcome(active=active)
        drop_only = False
        for step in range(1, self.settings.max_active_set_iterations + 1):
            started = time.perf_counter()
            record, keep, enter = self._step(step, active, drop_only, outcome)
            if outcome.converged and not self.direct:
                self._refine(outcome, record)
            record.wall_time = time.perf_counter() - started
            outcome.steps.append(record)
            if self.monitor is not None:
                self.monitor(record)
            if outcome.converged:
                break
            new_active = keep | enter
            fingerprint = self._fingerprint(new_active)
            if fingerprint in seen and not drop_only:
                drop_only = True
                outcome.fallback_used = True
                new_active = keep
            seen.add(fingerprint)
            active = new_active
        if not outcome.converged:
            raise ConvergenceError(
                f"the active set did not settle in {self.settings.max_active_set_iterations} steps "
                f"(last step removed {record.left} and added {record.entered} patches; raise "
                "solver.max_active_set_iterations)",
                outcome.steps,
            )
        outcome.counters = {"preconditioner_applications": self.preconditioner_applications}
        return outcome

    def _measure(self, pressure, approach, active):
        """The displacement, the gap, the gap scale and the largest ``|gap|`` on ``active``
        (relative)."""
        displacement = self.operator.apply(pressure).ravel()
        gap = self.gap + displacement - approach
        scale = gap_scale(self.comm, displacement)
        worst = self._global_max(np.abs(gap[active]))
        return displacement, gap, scale, worst / scale if scale > 0 else 0.0

    def _step(self, step, active, drop_only, outcome):
        """One linear solve on ``active`` and the set rule; the state goes into ``outcome``."""
        self._assemble_rhs(active)
        pressure, approach, reason = self._solve_linear(active)
        if step == 1:
            self._check_options_used()
        displacement, gap, scale, worst = self._measure(pressure, approach, active)
        keep = active & (pressure > 0.0)
        enter = (
            np.zeros_like(active)
            if drop_only
            else (~active) & (gap < -self.settings.gap_tolerance * scale)
        )
        removed, added, count = self._global_sum(
            np.array(
                [
                    np.count_nonzero(active & ~keep),
                    np.count_nonzero(enter),
                    np.count_nonzero(active),
                ]
            )
        )
        record = IterationRecord(
            step,
            int(count),
            worst,
            int(removed),
            int(added),
            approach,
            method=self.name,
            counters={
                "ksp_iterations": self.ksp.getIterationNumber(),
                "ksp_residual": self.ksp.getResidualNorm(),
                "ksp_reason": _reason_name(reason),
            },
        )
        outcome.pressure, outcome.displacement, outcome.approach = pressure, displacement, approach
        outcome.active = active
        if removed == 0 and added == 0:
            record.converged = outcome.converged = True
        return record, keep, enter

    def _refine(self, outcome, record):
        """Solve the settled set again, tighter, until its largest gap is within ``rtol`` of the
        largest displacement (or the rounding floor), at most ``REFINEMENTS`` times; ``record`` (the
        last) says so.

        GMRES stops on the 2-norm of the whole residual relative to the
        right-hand side's, which lets single gaps exceed ``rtol`` by up to
        the square root of the set's size.  Each solve starts from the last;
        one that fails, or that drops a pressure below zero, is not taken.
        """
        active, rtol = outcome.active, self.settings.rtol
        magnitude = self._global_max(np.abs(self.gap[active]))
        ksp_rtol, refined = rtol, 0
        for _ in range(REFINEMENTS):
            scale = gap_scale(self.comm, outcome.displacement)
            target = tolerance(rtol, scale, magnitude) / scale if scale > 0 else 0.0
            if not record.residual > target:
                break
            ksp_rtol *= max(0.5 * target / record.residual, 1e-3)
            kept = self.x.copy()
            self.ksp.setTolerances(rtol=ksp_rtol)
            self._assemble_rhs(active)
            try:
                pressure, approach, _ = self._solve_linear(active)
            except ConvergenceError:
                pressure = None
            negative = (
                pressure is None
                or self._global_sum(int(np.count_nonzero(pressure[active] <= 0.0))) > 0
            )
            if negative:
                kept.copy(self.x)
            kept.destroy()
            if negative:
                break
            displacement, _, _, worst = self._measure(pressure, approach, active)
            outcome.pressure, outcome.displacement, outcome.approach = (
                pressure,
                displacement,
                approach,
            )
            record.residual, refined = worst, refined + 1
            record.counters["ksp_iterations"] += self.ksp.getIterationNumber()
        self.ksp.setTolerances(rtol=rtol)
        record.counters["refinements"] = refined
