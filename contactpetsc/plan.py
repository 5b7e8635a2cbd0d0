"""The solve plan: every "auto" rule of contactpetsc, decided once from the scene.

A :class:`SolvePlan` says which influence operator, preconditioner and
iteration method solve a scene, whether it is reduced by symmetry or trimmed
to where contact is possible, and which costly extras (the frictionless
comparison, the singular-edge table, the Cerruti term) it needs; each choice
carries its reason, which the summary reports (the summary's ``plan``).  The
driver (:mod:`contactpetsc.solver.pipeline`) follows the plan and decides
nothing itself; scene validation (:mod:`contactpetsc.scene`) asks the same
rules whether an explicit choice is possible.

Plain Python and numpy: no PETSc.
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from scipy.fft import next_fast_len

from .errors import SceneError
from .geometry import QuadraticGap
from .grid import Grid
from .influence.kernels import ContactKernel
from .materials import (
    contact_modulus,
    coupling_compliance,
    elastic_constant_k1,
    elastic_constant_k2,
)
from .option_rules import method_problem
from .reference import hertz_elliptic
from .summary import PlanChoice, PlanReport
from .symmetry import global_gap, mirror_axes

# the iteration methods, by the names the scene, the plan and the summary use (solver/methods.py
# builds them)
METHOD_NAMES = ("active-set", "cg", "fixed-point")
# the tangential problem's method under a shift (solver/stick_slip.py) and in steady rolling
# (solver/rolling.py)
TANGENTIAL_METHOD = "stick-slip cg"
ROLLING_METHOD = "semi-smooth newton"
# the Panagiotopoulos process (friction.coupling = "full"): passes of a normal and a tangential
# solve until neither the pressure nor the traction changes by more than this fraction of its
# largest value, at most this many passes
COUPLING_RTOL = 1e-10
COUPLING_PASSES = 60
# a fully coupled history's tangential box (solver/coupled.py): the frictionless contact's at the
# largest normal force, this fraction of its extent wider on each side
BOX_GROWTH = 0.1
# the contact's box is predicted for a quadratic gap from Hertz's semi-axes at the largest normal
# force, this much wider on each axis (the discrete contact reaches a patch beyond them)
TANGENTIAL_BOX_SAFETY = 1.1
# a pass's tangential solve is loose while the passes change much: its rtol this fraction of the
# last change (at most this; at least solver.rtol)
PASS_RTOL = 1e-3


def coupling_rtol(settings):
    """The passes' tolerance of a fully coupled shift: ``solver.rtol``, at least
    ``COUPLING_RTOL``."""
    return max(settings.rtol, COUPLING_RTOL)


# "auto" picks the dense operator up to this many patches
AUTO_DENSE_LIMIT = 4096
# trimming: tried from this many patches a side; the coarse grid that bounds the approach; the
# safety factor on that bound; the margin (patches) around the region that can touch; and the
# largest fraction of the blanket worth solving on instead of the whole
TRIM_MIN = 128
TRIM_COARSE = 64
TRIM_SAFETY = 1.1
TRIM_MARGIN = 2
TRIM_WORTH = 0.7
TRIM_COARSE_RTOL = 1e-8
# the constrained CG's nested start: the coarsest grid solved from a uniform pressure, and the
# tolerance of the coarse solves (solver/cg.py)
NESTED_COARSEST = 64
NESTED_COARSE_RTOL = 1e-6
# the stick-slip CG's coarse solves (solver/stick_slip.py): looser, since its fine iteration starts
# at 1e-3 to 1e-2 of the prolonged coarse traction whatever the coarse tolerance (the blankets'
# discretizations differ by that much). Measured, Hertz at 512^2, a history of ten states to
# 0.5 mu P: coarse iterations 12 and 8 -> 9 and 5 a state, the fine ones the same, 6 % less time
STICK_SLIP_COARSE_RTOL = 1e-4


def contact_kernel(scene):
    """The influence kernel of ``scene``'s normal problem: ``K1 F``, plus ``K2 F'`` with sliding
    friction.

    The Cerruti term is built only when it changes the gap (full sliding,
    ``mu > 0`` and ``K2 != 0``); identical materials give ``K2 = 0`` exactly.
    Under a shift (``friction.regime = "shift"``, decoupled) the normal
    problem is the frictionless one.
    """
    k1 = elastic_constant_k1(scene.body1, scene.body2)
    friction = scene.friction
    if not friction.sliding:
        return ContactKernel(k1)
    k2 = elastic_constant_k2(scene.body1, scene.body2, friction.coefficient)
    return ContactKernel(k1, k2, friction.direction_vector)


def resolve_operator(settings, grid):
    """``(operator, reason)``: ``solver.operator`` with ``auto`` resolved."""
    if grid.periodic is not None:
        return "fft", f"a periodic blanket: the circular convolution ({grid.periodic} kernel)"
    if settings.operator != "auto":
        return settings.operator, "solver.operator"
    if not grid.is_uniform:
        return "dense", "a graded blanket needs the dense operator"
    if grid.size <= AUTO_DENSE_LIMIT:
        return "dense", f"{grid.size} patches <= {AUTO_DENSE_LIMIT}"
    return "fft", f"{grid.size} patches > {AUTO_DENSE_LIMIT}"


def resolve_preconditioner(settings, grid):
    """``(preconditioner, reason)``: ``auto`` is the Fourier one on a uniform blanket, none on a
    graded one."""
    if settings.preconditioner != "auto":
        return settings.preconditioner, "solver.preconditioner"
    if grid.is_uniform:
        return "fourier", "uniform blanket"
    return "none", "the Fourier preconditioner needs a uniform blanket"


def cg_unavailable(settings, grid, edge_elements, coupled):
    """Why constrained CG cannot solve the problem, or None when it can."""
    if settings.linear_solver == "direct":
        return "solver.linear_solver = 'direct' is a step of the active-set method"
    if not grid.is_uniform:
        return "a graded blanket's collocated operator is not symmetric"
    if edge_elements != "constant":
        return "singular edge elements give a non-symmetric operator"
    if coupled:
        return "friction coupled into the normal problem (K2 != 0) makes the operator non-symmetric"
    return None


@dataclass(frozen=True)
class SolvePlan:
    """How one scene is solved; every field was decided by :func:`make_plan`.

    Attributes
    ----------
    kernel : ContactKernel
    operator : str
        ``"dense"`` or ``"fft"``.
    preconditioner : str
        ``"fourier"`` or ``"none"``.
    method : str
        ``"cg"`` or ``"active-set"``.
    symmetry : tuple
        Mirror axes of a symmetry reduction (``("x",)``, ``("x", "y")``), or ``()``.
    split_operator : bool
        Keep the coupled kernel's symmetric and skew parts apart (the fixed point).
    fallback : str or None
        The method that takes over when ``method`` reports that it cannot converge.
    trim : bool
        Try solving on the part of the blanket where contact is possible.
    frictionless_comparison : bool
        Also solve without friction, for the shifts of the pressure.
    tangential : str or None
        The method of the tangential problem after the normal one (``"stick-slip cg"`` under a
        shift, ``"semi-smooth newton"`` in steady rolling), or None.
    coupling : str or None
        Under a shift with dissimilar bodies, how the normal and tangential problems act on each
        other: ``"full"`` (the Panagiotopoulos process) or ``"goodman"`` (the pressure's
        tangential displacement alone); None when they do not (identical materials, or
        ``friction.coupling = "decoupled"``).
    reasons : dict
        Choice name -> why.
    skipped : tuple of str
        Costly work the scene does not need, each with the reason.
    """

    kernel: ContactKernel
    operator: str
    preconditioner: str
    method: str
    symmetry: tuple = ()
    split_operator: bool = False
    fallback: str = None
    trim: bool = False
    singular_edges: bool = False
    frictionless_comparison: bool = False
    critical_slope: bool = False
    edge_extrapolation: bool = False
    reasons: dict = field(default_factory=dict)
    skipped: tuple = ()
    tangential: str = None
    coupling: str = None
    # the fraction of the blanket the tangential problem's box is expected to take (memory.py)
    tangential_box: float = 1.0

    def summary(self):
        """The plan for the summary (a :class:`~contactpetsc.summary.PlanReport`): each choice with
        its reason, and what is skipped."""
        choices = {
            "operator": self.operator,
            "preconditioner": self.preconditioner,
            "method": self.method,
            "fallback": self.fallback,
            "symmetry": list(self.symmetry),
            "trim": self.trim,
            "frictionless_comparison": self.frictionless_comparison,
        }
        if self.tangential is not None:
            choices["tangential"] = self.tangential
            choices["coupling"] = self.coupling
        return PlanReport(
            **{
                name: PlanChoice(choice=value, reason=self.reasons.get(name, ""))
                for name, value in choices.items()
            },
            skipped=list(self.skipped),
        )


def make_plan(scene, comm, kernel=None, trim=True):
    """Decide how to solve ``scene``. Collective (the symmetry test agrees over ``comm``).

    Parameters
    ----------
    kernel : ContactKernel, optional
        Default :func:`contact_kernel` of the scene; the frictionless
        comparison passes ``K1 F`` alone.
    trim : bool
        False for the solves that trimming itself makes.

    Raises
    ------
    SceneError
        For an explicit choice that the resolved plan contradicts (PETSc
        options with the constrained CG).
    """
    kernel = contact_kernel(scene) if kernel is None else kernel
    grid, settings = scene.grid, scene.solver
    reasons = {}
    operator, reasons["operator"] = resolve_operator(settings, grid)
    preconditioner, reasons["preconditioner"] = resolve_preconditioner(settings, grid)
    symmetry, reasons["symmetry"] = _symmetry(scene, kernel, operator, comm)
    method, reasons["method"] = _method(scene, kernel, reduced=bool(symmetry))
    problem = method_problem(method, settings.petsc_options)
    if problem:
        raise SceneError(*problem)
    trimmed, reasons["trim"] = (
        _trim(scene, kernel, operator) if trim else (False, "a solve made by trimming")
    )
    comparison, reasons["frictionless_comparison"] = _comparison(scene, kernel)
    # a method chosen by "auto" may hand over to the reference; one the scene names reports its
    # failure
    fallback = "active-set" if method == "fixed-point" and settings.method == "auto" else None
    tangential = _tangential(scene, reasons)
    coupling, reasons["coupling"] = _coupling(scene)
    reasons["fallback"] = (
        "the active set, if the fixed point does not contract (|K2/K1| = mu |beta| well above 1)"
        if fallback
        else "none"
    )
    return SolvePlan(
        kernel,
        operator,
        preconditioner,
        method,
        symmetry,
        method == "fixed-point",
        fallback,
        trimmed,
        scene.singular_edges,
        comparison,
        scene.analysis.critical_slope,
        scene.analysis.edge_extrapolation,
        reasons,
        _skipped(scene, kernel),
        tangential,
        coupling,
        tangential_box=1.0 if tangential is None else _tangential_box(scene, coupling),
    )


def _tangential_box(scene, coupling):
    """The fraction of the blanket that the tangential problem's box is expected to take
    (:func:`~contactpetsc.solver.tangential.contact_part`), for the memory estimate made before
    the solve: for a quadratic gap Hertz's contact at the largest normal force
    (``TANGENTIAL_BOX_SAFETY`` wider, grown by ``BOX_GROWTH`` when fully coupled, with the box's
    margins), at most 1; the whole blanket for any other gap."""
    geometry, grid = scene.geometry, scene.grid
    if not (
        isinstance(geometry, QuadraticGap) and geometry.curvature_x > 0 and geometry.curvature_y > 0
    ):
        return 1.0
    forces = [state.normal_force for state in scene.history or []] or [scene.normal_force]
    exact = hertz_elliptic(
        geometry.curvature_x,
        geometry.curvature_y,
        max(forces),
        contact_modulus(scene.body1, scene.body2),
    )
    axes = (exact.semi_axis_x / grid.patch_size_x, exact.semi_axis_y / grid.patch_size_y)
    growth = BOX_GROWTH * 2.0 * TANGENTIAL_BOX_SAFETY * max(axes) if coupling == "full" else 0.0
    counts = [
        min(count, 2.0 * TANGENTIAL_BOX_SAFETY * axis + 2.0 * (TRIM_MARGIN + growth))
        for axis, count in zip(axes, grid.shape, strict=True)
    ]
    return counts[0] * counts[1] / (grid.nx * grid.ny)


def _tangential(scene, reasons):
    """The tangential problem's method under a shift or in rolling (None otherwise), its reason
    in ``reasons``."""
    if scene.friction.rolling:
        operator, why = tangential_operator(scene)
        reasons["tangential"] = (
            "friction.regime = 'rolling': Kalker's steady state at the normal problem's pressure "
            f"(the upwind difference of the displacement along x); operator {operator}: {why}"
        )
        return ROLLING_METHOD
    if not scene.friction.shift:
        return None
    operator, why = tangential_operator(scene)
    reasons["tangential"] = (
        "friction.regime = 'shift': the traction within the discs |q| <= mu p at the normal "
        f"problem's pressure; operator {operator}: {why}"
    )
    return TANGENTIAL_METHOD


def _coupling(scene):
    """How the normal and tangential problems of a shift act on each other, and why."""
    friction = scene.friction
    if not (friction.shift or friction.rolling):
        return None, "no tangential problem"
    kappa = coupling_compliance(scene.body1, scene.body2)
    if kappa == 0.0:
        return None, "identical materials (K2 = 0): the two problems are independent"
    if friction.coupling == "decoupled":
        return None, (
            f"friction.coupling = 'decoupled': dissimilar bodies (K2/mu = {kappa:.3g} 1/MPa), "
            "but neither the pressure's tangential displacement nor the traction's normal one "
            "is taken into account"
        )
    if friction.coupling == "goodman":
        return "goodman", (
            "friction.coupling = 'goodman' (Goodman's approximation, CONTACT's Johnson process): "
            "the pressure's tangential displacement in the tangential problem; the traction's "
            "normal displacement left out (the frictionless pressure)"
        )
    settled = coupling_rtol(scene.solver)
    return "full", (
        f"dissimilar bodies (K2/mu = {kappa:.3g} 1/MPa), friction.coupling = 'full': the "
        "Panagiotopoulos process, a normal and a tangential solve in turn (the traction's gap "
        "change in the one, the pressure's tangential displacement in the other) until neither "
        f"changes by {settled:.0e} of its largest value (solver.rtol, at least "
        f"{COUPLING_RTOL:.0e}); the tangential problem on the box around the frictionless "
        "contact at the largest normal force, grown"
    )


def couples_fully(scene):
    """Whether the traction changes the normal problem's gap (the Panagiotopoulos process): then
    the normal problem is solved on the whole blanket, neither trimmed nor mirror-reduced."""
    return _coupling(scene)[0] == "full"


def tangential_operator(scene):
    """The tangential operator's kind and why: ``"dense"`` when the scene names the dense
    operator, else ``"fft"`` (the dense blocks are three matrices of the blanket's size
    squared)."""
    if scene.grid.periodic is not None:
        return "fft", "a periodic blanket: three circulant blocks on the whole period"
    if scene.solver.operator == "dense":
        return "dense", "solver.operator = 'dense'"
    return "fft", "three FFT blocks (x, y and their coupling), whatever the normal operator"


def _method(scene, kernel, reduced):
    settings = scene.solver
    if settings.method != "auto":
        return settings.method, "solver.method"
    if reduced:
        return "active-set", "the symmetry-reduced (folded) matrix is not symmetric"
    reason = cg_unavailable(settings, scene.grid, scene.edge_elements, coupled=False)
    if reason:
        return "active-set", reason
    if not kernel.is_even:
        return "fixed-point", (
            "friction coupled into the normal problem (K2 != 0): the Cerruti term lagged, each "
            "step a constrained CG"
        )
    return "cg", "a symmetric positive definite operator"


_FULL_COUPLING = "friction.coupling = 'full': the traction's gap change moves with every pass"


def _symmetry(scene, kernel, operator, comm):
    grid, settings = scene.grid, scene.solver
    why_not = _first_reason(
        (
            (settings.symmetry != "auto", "solver.symmetry = 'none'"),
            (grid.periodic is not None, "a periodic blanket (its FFT takes the whole period)"),
            (settings.hardness is not None, "materials.hardness (the CG's box constraint)"),
            (couples_fully(scene), _FULL_COUPLING),
            (
                not kernel.is_even,
                "friction coupled into the normal problem (the kernel is not even)",
            ),
            (scene.singular_edges, "singular edge elements"),
            (not grid.is_uniform, "a graded blanket"),
            (
                operator != "dense",
                "the FFT operator costs the same transforms on the whole blanket",
            ),
            (settings.method == "cg", "solver.method = 'cg' (the folded matrix is not symmetric)"),
        )
    )
    if why_not:
        return (), why_not
    # the symmetry test needs the whole blanket's gap on every rank: first make sure that even the
    # smallest dense matrix (a quarter's) fits, so that an impossible dense scene is refused before
    # anything is allocated
    from .memory import check_fits, dense_lower_bound

    check_fits(
        grid, _Named(operator, settings.method), comm, need=dense_lower_bound(grid, comm.Get_size())
    )
    # every rank computed the same gap; agree anyway
    axes = comm.bcast(mirror_axes(global_gap(scene.geometry, grid)), root=0)
    if not axes:
        return (), "the gap is not even about a centre line of the blanket"
    return axes, f"the gap is even about the blanket's centre line in {' and '.join(axes)}"


@dataclass(frozen=True)
class _Named:
    """The operator and method a memory refusal names, before the plan is made."""

    operator: str
    method: str


def _trim(scene, kernel, operator):
    grid = scene.grid
    why_not = _first_reason(
        (
            (scene.solver.trim != "auto", "solver.trim = 'none'"),
            (grid.periodic is not None, "a periodic blanket"),
            (couples_fully(scene), _FULL_COUPLING),
            (not grid.is_uniform, "a graded blanket"),
            (min(grid.nx, grid.ny) < TRIM_MIN, f"fewer than {TRIM_MIN} patches a side"),
            (scene.singular_edges, "singular edge elements"),
            (
                not isinstance(scene.geometry, QuadraticGap),
                "the approach bound needs a quadratic gap",
            ),
            (operator != "fft", "the dense operator"),
        )
    )
    if why_not:
        return False, why_not
    return True, (
        f"tried (summary 'trim' says whether it was worth it): a quadratic gap on {grid.nx} x "
        f"{grid.ny} patches is solved where f is below {TRIM_SAFETY} times the approach (plus, "
        f"with coupled friction, the largest Cerruti lift) of a {TRIM_COARSE}^2 solve, when that "
        f"is under {TRIM_WORTH:.0%} of the blanket"
    )


def _comparison(scene, kernel):
    friction = scene.friction
    if friction.coefficient == 0.0:
        return False, "no friction"
    if friction.shift or friction.rolling:
        return False, f"regime = '{friction.regime}': the pressure is the frictionless problem's"
    if not friction.compare_frictionless:
        return False, "friction.compare_frictionless = false"
    if kernel.is_even:
        return False, "K2 = 0: the friction does not change the pressure"
    return True, "friction.compare_frictionless"


def _skipped(scene, kernel):
    skipped = []
    if scene.friction.sliding and kernel.is_even:
        skipped.append(
            "Cerruti term: K2 = 0 (the friction does not couple into the normal problem)"
        )
    if not scene.singular_edges:
        skipped.append("singular-edge coefficient table: constant edge elements")
    return tuple(skipped)


def _first_reason(conditions):
    return next((reason for condition, reason in conditions if condition), None)


def trim_coarse_scene(scene):
    """The coarse scene whose approach bounds a trimmed solve's: ``TRIM_COARSE`` patches a side on
    the same blanket, the FFT and the plan's method, neither trimmed nor mirror-reduced, contact on
    its edge a warning, ``rtol`` at most ``TRIM_COARSE_RTOL``."""
    grid, settings = scene.grid, scene.solver
    coarse_grid = Grid(
        TRIM_COARSE, TRIM_COARSE, grid.size_x, grid.size_y, grid.centre_x, grid.centre_y
    )
    coarse_solver = dataclasses.replace(
        settings,
        trim="none",
        symmetry="none",
        on_edge_contact="warn",
        operator="fft",
        method="auto",
        rtol=max(settings.rtol, TRIM_COARSE_RTOL),
    )
    return dataclasses.replace(scene, grid=coarse_grid, solver=coarse_solver)


def trim_box(possible_rows, possible_columns, margin=TRIM_MARGIN, worth=TRIM_WORTH):
    """``(i0, i1, j0, j1)`` of the rows and columns where contact is possible, with a margin, or
    None.

    ``possible_rows`` (length ``nx``) and ``possible_columns`` (length
    ``ny``) say whether contact is possible anywhere on that x-row or
    y-column.  Each side's count is made FFT-friendly (:func:`_fast_count`),
    so that the part's padded transforms are fast and the constrained CG can
    start from its nested half-grid solution; None when nothing is possible
    or the part is not under ``worth`` of the blanket.
    """
    nx, ny = len(possible_rows), len(possible_columns)
    rows, columns = np.flatnonzero(possible_rows), np.flatnonzero(possible_columns)
    if rows.size == 0:
        return None
    i0, i1 = _fast_span(max(rows[0] - margin, 0), min(rows[-1] + 1 + margin, nx), nx)
    j0, j1 = _fast_span(max(columns[0] - margin, 0), min(columns[-1] + 1 + margin, ny), ny)
    if (i1 - i0) * (j1 - j0) > worth * nx * ny:
        return None
    return int(i0), int(i1), int(j0), int(j1)


def _fast_count(needed, count):
    """The smallest count >= ``needed`` (and <= ``count``) whose padded FFT length ``2 n`` is
    5-smooth.

    Preferably a multiple of 16, so that four nested levels halve evenly; a
    prime factor in ``2 n`` (a part of 692 rows: 1384 = 8 * 173) makes the
    transforms several times slower.
    """
    candidates = [
        n for n in range(needed, count + 1) if n % 2 == 0 and next_fast_len(2 * n) == 2 * n
    ]
    preferred = [n for n in candidates if n % 16 == 0]
    return (preferred or candidates or [count])[0]


def _fast_span(start, stop, count):
    """Widen ``[start, stop)`` within ``[0, count)`` to a fast length (:func:`_fast_count`)."""
    length = _fast_count(stop - start, count)
    start = max(0, min(start - (length - (stop - start)) // 2, count - length))
    return start, start + length


__all__ = [
    "SolvePlan",
    "make_plan",
    "contact_kernel",
    "resolve_operator",
    "resolve_preconditioner",
    "cg_unavailable",
    "trim_box",
    "AUTO_DENSE_LIMIT",
]
