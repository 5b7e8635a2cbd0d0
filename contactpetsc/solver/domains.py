"""Where a normal-contact problem is solved, and how its answer returns to the whole blanket.

Three domains, one contract: ``solve(monitor)`` returns a :class:`Surface`,
the solved state on the local rows of the *whole* blanket, or None when the
domain's answer turned out not to be valid for the whole blanket (then the
whole blanket is solved).

* :class:`WholeBlanket`: the blanket itself (any operator, any method).
* :class:`MirrorReduced`: a symmetric scene on its half or quarter, with the
  mirror images folded into the dense matrix (:mod:`contactpetsc.symmetry`);
  the fields are unfolded.
* :class:`TrimmedPart`: a quadratic gap on an oversized blanket, solved on
  the part where contact is possible and embedded (exact: see its doc).
"""

import abc
import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from mpi4py import MPI

from ..errors import ConvergenceError
from ..geometry import gap_on_block, gap_on_layout
from ..grid import Grid, RowLayout
from ..influence import make_operator
from ..memory import fallback_fits
from ..plan import TRIM_SAFETY, trim_box
from ..summary import FallbackDetails, SymmetryDetails, TrimDetails
from ..symmetry import Reduction
from .checks import edge_contact
from .gap_scale import gap_scale, largest_magnitude, tolerance
from .methods import make_method


@dataclass
class Surface:
    """A solved normal-contact state on the local rows of the whole blanket.

    ``unknown`` is the solved-for field (the pressure, or ``p'`` of the
    singular edge elements, whose ``pressure_factors`` give the pressure at
    the centres); ``load_factors`` the force per unit unknown where it is not
    the patch area.  ``timings`` and ``details`` go into the summary.
    """

    unknown: np.ndarray
    displacement: np.ndarray
    contact: np.ndarray
    initial_gap: np.ndarray
    approach: float
    steps: list
    method: str
    operator_name: str
    fallback_used: bool = False
    gap_offset: float = 0.0
    approach_less_offset: float = None
    pressure_factors: np.ndarray = None
    load_factors: np.ndarray = None
    timings: dict = field(default_factory=dict)
    details: dict = field(default_factory=dict)


class OperatorCache:
    """Influence operators built once and reused by later solves of the same blanket and kernel.

    The critical-slope search solves one roller at many slopes: the gap
    changes, the operator (for singular edge elements an ``nx ny^2`` table)
    does not.  Keys name everything an operator depends on.  ``built``
    counts the solves' operators; the post-solve checks' (``verify``) are
    held too, with ``counted=False``.
    """

    def __init__(self):
        self._operators = {}
        self.built = 0

    def get(self, key, build, counted=True):
        if key not in self._operators:
            self._operators[key] = build()
            self.built += counted
        return self._operators[key]


def _operator_key(kind, scene, plan, extra=()):
    kernel = plan.kernel
    return (
        kind,
        plan.operator,
        plan.split_operator,
        plan.singular_edges,
        scene.grid,
        getattr(scene.geometry, "half_length", None),
        kernel.k1,
        kernel.k2,
        kernel.direction,
    ) + tuple(extra)


def _without_constant(gap, comm, monitor):
    """The gap less its smallest value ``c``, ``c``, and the monitor that shows the approach with
    ``c``. Collective.

    ``f`` and ``f - c`` are the same contact with the approach moved by
    ``c``: a method solves ``f - c``, whose right-hand sides are on the
    scale of the deformation, so that its residuals do not carry the
    rounding of a large constant (absolute heights; issue 25).
    """
    lowest = comm.allreduce(float(np.min(gap, initial=np.inf)), op=MPI.MIN)
    if lowest == 0.0 or not np.isfinite(lowest):
        return gap, 0.0, monitor
    shown = (
        None
        if monitor is None
        else (
            lambda record: monitor(dataclasses.replace(record, approach=record.approach + lowest))
        )
    )
    return gap - lowest, lowest, shown


def _solve_or_fall_back(domain, first, arguments, details):
    """Run the method ``first``; when it fails to converge and the plan has a fallback that fits
    in memory, the fallback made with ``arguments`` (``make_method``'s after the name); why in
    ``details``. Collective."""
    plan = domain.plan
    try:
        return first.solve(), plan.method
    except ConvergenceError as error:
        if plan.fallback is None:
            raise
        too_large = fallback_fits(domain.scene, plan, domain.comm)
        if too_large:
            raise ConvergenceError(f"{error}; {too_large}", error.history) from None
        details["fallback"] = FallbackDetails(
            source=plan.method, to=plan.fallback, reason=str(error)
        )
        return make_method(plan.fallback, *arguments).solve(), plan.fallback


def solve_on(domain, monitor, start=None):
    """Build the domain's operator, run the plan's method, embed the answer; from ``start`` (a
    pressure on the domain's local rows: a warm start, the constrained CG's only) when given.
    Collective."""
    started = time.perf_counter()
    plan, scene = domain.plan, domain.scene
    operator = domain.operator()
    # a cached operator has counted earlier solves' products
    products_before = operator.matvec_count
    gap, lowest, shown = _without_constant(domain.gap, domain.comm, monitor)
    arguments = (operator, gap, scene.normal_force, scene.solver, plan.preconditioner, shown)
    del gap
    options = {}
    if start is not None:
        if plan.method != "cg":
            raise ValueError(f"a warm start applies to the constrained CG, not {plan.method!r}")
        # the displacement of the start made here: the CG updates it, it must be K p
        options["start"] = (start, operator.apply(start).ravel())
    first = make_method(plan.method, *arguments, **options)
    set_up = time.perf_counter()
    details = domain.details()
    outcome, name = _solve_or_fall_back(domain, first, arguments, details)
    del arguments
    approach_less_offset = outcome.approach
    outcome.approach += lowest
    for step in outcome.steps:
        step.approach += lowest
    solved = time.perf_counter()
    pressure_factors = operator.pressure_factors()
    surface = Surface(
        *domain.embed(outcome),
        approach=outcome.approach,
        steps=outcome.steps,
        method=name,
        operator_name=operator.name,
        fallback_used=outcome.fallback_used,
        gap_offset=lowest,
        approach_less_offset=approach_less_offset,
        pressure_factors=pressure_factors,
        # the areas are the load factors unless the unknowns are singular-element coefficients
        load_factors=operator.load_factors() if pressure_factors is not None else None,
        timings={
            "setup": set_up - started,
            "solve": solved - set_up,
            "total": solved - started,
            "matvecs": operator.matvec_count - products_before,
            "preconditioner_applications": outcome.counters.get("preconditioner_applications", 0),
            "coarse_iterations": outcome.counters.get("coarse_iterations", []),
            "start": outcome.counters.get("start"),
            "inner_iterations": outcome.counters.get("inner_iterations"),
        },
        details=details,
    )
    return surface


class Domain(abc.ABC):
    """Where a normal problem is solved and how its answer returns to the whole blanket: ``scene``,
    ``plan``, ``comm``, ``layout`` (the whole blanket's) and ``gap`` (the local gap the method
    solves with)."""

    @abc.abstractmethod
    def operator(self):
        """The influence operator of the domain's unknowns (built, or lent by the operator cache).
        Collective."""

    @abc.abstractmethod
    def embed(self, outcome):
        """``(unknown, displacement, contact, initial gap)`` on the whole blanket's local rows.
        Collective."""

    @abc.abstractmethod
    def details(self):
        """What the summary's ``solve`` block says of the domain (``{"symmetry": ...}``)."""

    def solve(self, monitor=None, start=None):
        """The plan's method run on this domain (from ``start``, :func:`solve_on`), its answer
        embedded (a ``Surface``). Collective."""
        return solve_on(self, monitor, start)


class WholeBlanket(Domain):
    """The scene's own blanket; ``extra_gap`` (local rows, flat) is added to the scene's gap (the
    coupled traction's gap change, ``solver/coupled.py``)."""

    def __init__(self, scene, plan, comm, cache=None, extra_gap=None):
        self.scene, self.plan, self.comm, self.cache = scene, plan, comm, cache
        self.layout = RowLayout.for_comm(scene.grid, comm)
        self.gap = gap_on_layout(scene.geometry, self.layout, comm)
        if extra_gap is not None:
            self.gap = self.gap + np.asarray(extra_gap).reshape(self.layout.local_shape)

    def operator(self):
        if self.cache is None:
            return self._build()
        return self.cache.get(_operator_key("whole", self.scene, self.plan), self._build)

    def _build(self):
        edge_weight = None
        if self.plan.singular_edges:
            from ..influence.singular import EdgeWeight

            edge_weight = EdgeWeight(self.scene.geometry.half_length, self.scene.grid.y_edges)
        return make_operator(
            self.plan.operator,
            self.scene.grid,
            self.comm,
            self.plan.kernel,
            edge_weight,
            split=self.plan.split_operator,
        )

    def embed(self, outcome):
        shape = self.layout.local_shape
        return (
            outcome.pressure.reshape(shape),
            outcome.displacement.reshape(shape),
            outcome.active.reshape(shape),
            self.gap,
        )

    def details(self):
        return {"symmetry": None}


class MirrorReduced(Domain):
    """The half or quarter of a symmetric scene (dense, folded matrix; small grids)."""

    def __init__(self, scene, plan, comm, cache=None):
        self.scene, self.plan, self.comm, self.cache = scene, plan, comm, cache
        self.reduction = Reduction(scene.grid, plan.symmetry)
        self.reduced_layout = RowLayout.for_comm(self.reduction.grid, comm)
        self.layout = RowLayout.for_comm(scene.grid, comm)
        self.gap = gap_on_block(
            scene.geometry, scene.grid, self.reduced_layout.rows, slice(0, self.reduction.grid.ny)
        )

    def operator(self):
        from ..influence.dense import FoldedDenseInfluence

        def build():
            return FoldedDenseInfluence(self.reduction, self.comm, self.plan.kernel)

        if self.cache is None:
            return build()
        return self.cache.get(
            _operator_key("mirror", self.scene, self.plan, self.reduction.axes), build
        )

    def embed(self, outcome):
        """Unfold the reduced fields onto the whole blanket (these scenes are small: dense
        operator)."""
        reduced_layout, rows = self.reduced_layout, self.layout.rows

        def unfold(values):
            reduced = reduced_layout.allgather(
                self.comm, values.reshape(reduced_layout.local_shape)
            )
            return np.ascontiguousarray(self.reduction.unfold(reduced)[rows])

        return (
            unfold(outcome.pressure),
            unfold(outcome.displacement),
            unfold(outcome.active),
            gap_on_layout(self.scene.geometry, self.layout, self.comm),
        )

    def details(self):
        return {
            "symmetry": SymmetryDetails(
                axes=list(self.reduction.axes),
                unknowns=self.reduction.grid.size,
                patches=self.scene.grid.size,
            )
        }


def domain_for(scene, plan, comm, cache=None, extra_gap=None):
    """The untrimmed domain of the plan: mirror-reduced or the whole blanket (with an
    ``extra_gap`` always the whole blanket: the plan does not mirror a fully coupled shift)."""
    if extra_gap is not None:
        return WholeBlanket(scene, plan, comm, cache, extra_gap)
    return (MirrorReduced if plan.symmetry else WholeBlanket)(scene, plan, comm, cache)


class TrimmedPart:
    """The part of an oversized blanket where contact is possible, solved and embedded.

    Exact, not an approximation.  Frictionless: contact lies where
    ``f < delta`` (the displacements are positive); ``delta`` is bounded by
    ``TRIM_SAFETY`` times the approach of a coarse solve.  If the part's
    approach is below the bound, every patch outside the part has
    ``f >= bound > delta`` and a positive gap, so the embedded pressures
    solve the whole blanket's problem (whose solution is unique).  With
    coupled friction the Cerruti displacement ``N p`` can be negative:
    contact needs ``f <= delta - S p - N p <= delta + max(-N p)``, bounded the
    same way from the coarse solve, and the embedded state is checked
    directly: no penetration anywhere on the whole blanket makes it the
    solution (unique, since ``p . (S + N) p = p . S p > 0``).  Otherwise, or
    if the contact reaches the part's edge, :meth:`solve` returns None and
    the whole blanket is solved.
    """

    def __init__(self, scene, plan, comm, box, bound):
        self.scene, self.plan, self.comm = scene, plan, comm
        self.box, self.bound = box, bound
        grid = scene.grid
        i0, i1, j0, j1 = box
        self.part_grid = Grid(
            i1 - i0,
            j1 - j0,
            (i1 - i0) * grid.patch_size_x,
            (j1 - j0) * grid.patch_size_y,
            grid.x_edges[i0] + 0.5 * (i1 - i0) * grid.patch_size_x,
            grid.y_edges[j0] + 0.5 * (j1 - j0) * grid.patch_size_y,
        )
        solver = dataclasses.replace(scene.solver, trim="none", on_edge_contact="error")
        self.part_scene = dataclasses.replace(scene, grid=self.part_grid, solver=solver)

    @classmethod
    def open(cls, scene, plan, comm, coarse):
        """The part, or None when it is not worth it. Collective.

        ``coarse``: the solved result of ``plan.trim_coarse_scene(scene)``
        (the pipeline solves it), whose approach bounds the part's.
        """
        grid = scene.grid
        lift = 0.0
        if not plan.kernel.is_even:
            cerruti = make_operator("fft", coarse.grid, comm, plan.kernel.cerruti_part()).apply(
                coarse.unknown
            )
            lift = max(0.0, comm.allreduce(-float(np.min(cerruti, initial=0.0)), op=MPI.MAX))
        bound = TRIM_SAFETY * (coarse.approach + lift)
        # each rank its own rows; the rows and columns where contact is possible, reduced
        layout = RowLayout.for_comm(grid, comm)
        possible = gap_on_layout(scene.geometry, layout) < bound
        rows = layout.allgather(comm, possible.any(axis=1).astype(np.uint8))
        columns = np.empty(grid.ny, dtype=np.uint8)
        comm.Allreduce(possible.any(axis=0).astype(np.uint8), columns, op=MPI.MAX)
        box = trim_box(rows.astype(bool), columns.astype(bool))
        return None if box is None else cls(scene, plan, comm, box, float(bound))

    def solve(self, part_plan, monitor=None):
        """The part solved as ``part_plan`` (the pipeline's plan of ``part_scene``) says, embedded
        in the whole blanket; None when the answer is not the whole blanket's (see the class doc).
        Collective."""
        part_domain = domain_for(self.part_scene, part_plan, self.comm)
        part = part_domain.solve(monitor)
        touching = edge_contact(
            part_domain.layout, part.contact, self.part_scene.geometry, self.comm
        )
        if touching or (self.plan.kernel.is_even and not part.approach < self.bound):
            return None
        part.unknown, part.displacement, part.contact, part.initial_gap = self._embed(
            part_domain.layout, part
        )
        if not self.plan.kernel.is_even and self._penetrates(part):
            return None
        i0, i1, j0, j1 = self.box
        part.details["trim"] = TrimDetails(
            rows=[i0, i1],
            columns=[j0, j1],
            patches=self.part_grid.size,
            of=self.scene.grid.size,
            approach_bound=self.bound,
            method=part_plan.method,
            operator=part_plan.operator,
        )
        return part

    def _embed(self, part_layout, part):
        """The part's pressures and contact on the whole blanket; displacements by one full product.

        Each rank fetches the part's rows that fall in its own rows.
        """
        grid, comm = self.scene.grid, self.comm
        i0, i1, j0, j1 = self.box
        layout = RowLayout.for_comm(grid, comm)
        first, last = layout.row_start, layout.row_start + layout.row_count
        low, high = max(first, i0), min(last, i1)
        # the part's rows among this rank's rows (none: an empty request)
        wanted = (low - i0, high - i0) if high > low else (0, 0)

        def embedded(values, dtype):
            rows = part_layout.fetch_rows(
                comm, np.asarray(values).reshape(part_layout.local_shape), *wanted
            )
            whole = np.zeros(layout.local_shape, dtype=dtype)
            if rows.shape[0]:
                whole[low - first : high - first, j0:j1] = rows
            return whole

        pressure = embedded(part.unknown, float)
        contact = embedded(part.contact, bool)
        operator = make_operator(
            "fft", grid, comm, self.plan.kernel, split=self.plan.split_operator
        )
        displacement = operator.apply(pressure)
        del operator
        return pressure, displacement, contact, gap_on_layout(self.scene.geometry, layout, comm)

    def _penetrates(self, part):
        """Whether the embedded coupled state penetrates anywhere (beyond the solver's gap
        tolerance). Collective."""
        gap = part.initial_gap + part.displacement - part.approach
        worst = self.comm.allreduce(-float(np.min(gap, initial=0.0)), op=MPI.MAX)
        limit = tolerance(
            self.scene.solver.gap_tolerance,
            gap_scale(self.comm, part.displacement),
            largest_magnitude(self.comm, part.initial_gap),
        )
        return worst > limit
