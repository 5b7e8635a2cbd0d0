"""``contactpetsc stress``: the numerical-stability suite, hard cases each checked against another
answer.

Every case either passes all of its checks or raises one of contactpetsc's
clear errors where that is the right answer (a contact that reaches the
blanket's edge); anything else (an exception of another kind, a check that
fails) is a failure, and a failed check of a solve that returned is counted
apart as a silent wrong answer.  A solved case meets the residual checks
(relative load error below 1e-10; ``p >= 0``; relative penetration and
``p * gap`` below 1e-8) and one of:

* an exact solution: Hertz (elliptic, over aspect ratios and Poisson's
  ratios; the paper's bodies over radii and grids), the flat circular punch
  (approach and centre pressure), the plane line contact at the middle of a
  long roller (peak pressure and width for its line load);
* a solve on another :class:`Route`: each comparison names the operator,
  the method, the domain (mirror-reduced, trimmed) and the ranks of both
  sides, and the two plans differ (``tests/test_stress.py`` asserts it from
  the plans of every comparison of the full suite, without solving).

The suite also reports the condition number of the dense influence matrix as
the grid is refined, next to the error against Hertz on the same grids.
"""

import dataclasses
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from ..builders import RIGID, build, flat_punch, hertz, roller, rough_heights, rough_surface
from ..envcheck import launch_environment, mpi_launcher
from ..errors import BlanketTooSmallError
from ..geometry import HeightMapGap, QuadraticGap
from ..grid import Grid
from ..influence.kernels import ContactKernel
from ..materials import contact_modulus
from ..plan import make_plan
from ..reference import hertz_elliptic
from ..solver import solve

COMM = MPI.COMM_SELF
NOMINAL = 88960.0
STEEL_E = 2.099e5


@dataclass(frozen=True)
class Route:
    """How one side of a comparison is solved: the operator, the method and the domain, all
    explicit."""

    operator: str
    method: str
    symmetry: str = "none"
    trim: str = "none"

    def settings(self):
        return {
            "operator": self.operator,
            "method": self.method,
            "symmetry": self.symmetry,
            "trim": self.trim,
        }


DENSE_AS = Route("dense", "active-set")
FFT_CG = Route("fft", "cg")
FFT_AS = Route("fft", "active-set")
FFT_FP = Route("fft", "fixed-point")
FOLDED_AS = Route("dense", "active-set", symmetry="auto")


def planned_route(scene, ranks=1):
    """What the plan of ``scene`` does on ``ranks`` ranks:
    ``(operator, method, mirror axes, trimmed, singular, ranks)``."""
    plan = make_plan(scene, COMM)
    return (
        plan.operator,
        plan.method,
        tuple(plan.symmetry),
        bool(plan.trim),
        bool(plan.singular_edges),
        ranks,
    )


def route_label(route):
    operator, method, axes, trimmed, singular, ranks = route
    parts = [operator + ("-singular" if singular else ""), method]
    if axes:
        parts.append("mirror " + "".join(axes))
    if trimmed:
        parts.append("trimmed")
    if ranks > 1:
        parts.append(f"{ranks} ranks")
    return "/".join(parts)


def scene(
    n=16,
    ny=None,
    size_x=10.16,
    size_y=None,
    radius_x=50.8,
    radius_y=101.6,
    force=NOMINAL,
    nu=0.3,
    route=None,
    rigid2=False,
    on_edge="error",
    modulus=STEEL_E,
    friction=None,
):
    """A Hertz-type scene of the suite (:func:`contactpetsc.builders.hertz`), solved on ``route``
    (the plan's choices when None)."""
    body = {"young_modulus": modulus, "poisson_ratio": nu}
    solver = dict(route.settings() if route else {}, on_edge_contact=on_edge)
    return build(
        hertz(
            n,
            ny,
            size_x,
            size_y,
            radius_x,
            radius_y,
            force,
            body1=body,
            body2=RIGID if rigid2 else body,
            friction=friction,
            title="stress",
            solver=solver,
        )
    )


def residual_checks(result):
    normal, residuals = result.summary.normal, result.summary.residuals
    problems = []
    if not normal.load_error < 1e-10:
        problems.append(f"load error {normal.load_error:.1e}")
    if residuals.min_pressure < 0:
        problems.append(f"negative pressure {residuals.min_pressure:.3e}")
    if not residuals.relative_penetration < 1e-8:
        problems.append(f"penetration {residuals.relative_penetration:.1e}")
    if not residuals.relative_complementarity < 1e-8:
        problems.append(f"p*gap {residuals.relative_complementarity:.1e}")
    return problems


def relative_difference(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def compare(first, second, tolerance, label):
    difference = relative_difference(first.pressure, second.pressure)
    return [] if difference < tolerance else [f"{label}: pressures differ by {difference:.1e}"]


# -- the cases -------------------------------------------------------------------------------------


@dataclass
class Pair:
    """Two solves that must give the same pressures (``map_second`` takes the second's into the
    first's frame)."""

    label: str
    first: object
    second: object
    tolerance: float
    map_second: object = None
    second_ranks: int = 1


@dataclass
class Case:
    """One case: ``run() -> (result, note, problems)``; ``pairs()`` the comparisons it makes (their
    routes differ), or ``exact`` the name of the exact solution it is checked against."""

    name: str
    run: object
    pairs: object = None
    exact: str = None

    def routes(self):
        if self.pairs is None:
            return [] if self.exact is None else [f"exact: {self.exact}"]
        return [
            f"{route_label(planned_route(pair.first))} vs "
            f"{route_label(planned_route(pair.second, pair.second_ranks))}"
            for pair in self.pairs()
        ]


@dataclass
class Solved:
    """The pairs of a case and ``result_of(scene)``, the result of a scene of theirs."""

    pairs: list
    result_of: object


def solve_pairs(pairs):
    """Solve both sides of each pair (a scene object shared by pairs is solved once): the first
    pair's first result, the :class:`Solved` pairs and the problems."""
    solved, problems = {}, []

    def result_of(case_scene):
        if id(case_scene) not in solved:
            solved[id(case_scene)] = solve(case_scene, comm=COMM)
        return solved[id(case_scene)]

    for pair in pairs:
        first, second = result_of(pair.first), result_of(pair.second)
        reference = second.pressure if pair.map_second is None else pair.map_second(second.pressure)
        difference = relative_difference(first.pressure, reference)
        if not difference < pair.tolerance:
            problems.append(f"{pair.label}: pressures differ by {difference:.1e}")
    for result in solved.values():
        problems += residual_checks(result)
    return result_of(pairs[0].first), Solved(pairs, result_of), list(dict.fromkeys(problems))


def _compared(name, make_pairs, describe=lambda first, solved: "", extra=None):
    """A case made of comparisons: ``describe(first, solved)`` its note, ``extra(first, solved)``
    more problems (``first`` the first pair's first result, ``solved`` a :class:`Solved`)."""

    def run():
        first, solved, problems = solve_pairs(make_pairs())
        if extra is not None:
            problems += extra(first, solved)
        return first, describe(first, solved), problems

    return Case(name, run, pairs=make_pairs)


def case_grid(n):
    # a coarse grid's boundary patches are a large part of it: a larger blanket keeps the contact
    # inside
    size = 24.0 if n < 8 else 10.16
    if n > 256:

        def run():
            result = solve(scene(n=n, size_x=size, route=FFT_CG), comm=COMM)
            problems = residual_checks(result)
            error = result.summary.reference.error_max_pressure
            # beyond the active set's reach: the O(h^2) convergence to Hertz is the check
            if not error < 2.0 / n**2 * 64:
                problems.append(f"p0 error against Hertz {error:.1e}")
            return result, f"p0 error {error:.1e}", problems

        return Case(f"grid {n}x{n}", run, exact="Hertz, O(h^2)")

    def pairs():
        cg = scene(n=n, size_x=size, route=FFT_CG)
        reference = scene(n=n, size_x=size, route=DENSE_AS if n * n <= 4096 else FFT_AS)
        made = [Pair("CG vs active set", cg, reference, 1e-8)]
        if n <= 32:
            made.append(
                Pair("FFT vs dense", scene(n=n, size_x=size, route=FFT_AS), reference, 1e-10)
            )
        return made

    return _compared(
        f"grid {n}x{n}",
        pairs,
        lambda first, _: f"p0 error {first.summary.reference.error_max_pressure:.1e}",
    )


def case_aspect(ratio):
    # patches ratio:1 (x:y); the short side keeps 48 patches, the long one at least 6 over 2x the
    # size
    nx, ny = (max(6, round(48 / ratio)), 48) if ratio >= 1 else (48, max(6, round(48 * ratio)))
    size_x = 10.16 * (2.0 if nx < 12 else 1.0)
    size_y = 10.16 * (2.0 if ny < 12 else 1.0)

    def pairs():
        return [
            Pair(
                "CG vs active set",
                scene(n=nx, ny=ny, size_x=size_x, size_y=size_y, route=FFT_CG),
                scene(n=nx, ny=ny, size_x=size_x, size_y=size_y, route=DENSE_AS),
                1e-8,
            )
        ]

    def describe(first, _):
        grid = first.grid
        return f"patches {grid.patch_size_x:.3f} x {grid.patch_size_y:.3f} mm"

    return _compared(f"patch aspect {ratio:g}:1", pairs, describe)


def _against_hertz(case_scene, label=""):
    """Solve a Hertz case and check it, with the maximum pressure within 0.5 % of the exact one."""
    result = solve(case_scene, comm=COMM)
    problems = residual_checks(result)
    error = result.summary.reference.error_max_pressure
    if not error < 5e-3:
        problems.append(f"p0 error against Hertz {error:.1e}")
    return result, f"{label}p0 error {error:.1e}", problems


def case_poisson(nu):
    # the blanket follows the contact's size (E* = E / (2 (1 - nu^2)), a ~ E*^(-1/3)), so that every
    # nu has the same patches across the contact: nu = -0.9 makes the bodies five times stiffer
    size = 10.16 * ((1.0 - nu * nu) / (1.0 - 0.3 * 0.3)) ** (1.0 / 3.0)
    return Case(
        f"nu = {nu:g}", lambda: _against_hertz(scene(n=32, size_x=size, nu=nu)), exact="Hertz"
    )


def case_elliptic(ratio, nu, n):
    """Elliptic Hertz: relative radii ``Rx`` and ``ratio Rx`` (semi-axes up to 11:1), ``nu`` on body
    1 and 0.3 on body 2, on an ``n x n`` blanket 1.25 times the semi-axes each side: the peak
    pressure, the approach, the fitted semi-axes and the L2 pressure error against the exact
    solution."""

    def run():
        radius_x, force = 20.0, 1000.0
        bodies = (
            {"young_modulus": STEEL_E, "poisson_ratio": nu},
            {"young_modulus": 0.7e5, "poisson_ratio": 0.3},
        )
        data = hertz(
            n,
            n,
            1.0,
            1.0,
            radius_x,
            ratio * radius_x,
            force,
            body1=bodies[0],
            body2=bodies[1],
            title="stress",
            solver={"on_edge_contact": "error"},
        )
        probe = build(data)
        exact = hertz_elliptic(
            0.5 / radius_x,
            0.5 / (ratio * radius_x),
            force,
            contact_modulus(probe.body1, probe.body2),
        )
        data["blanket"].update(size_x=2.5 * exact.semi_axis_x, size_y=2.5 * exact.semi_axis_y)
        result = solve(build(data), comm=COMM)
        reference = result.summary.reference
        errors = {
            "p0": (reference.error_max_pressure, 5e-3),
            "approach": (reference.error_approach, 2e-3),
            "a": (reference.error_boundary_semi_axis_x, 1e-2),
            "b": (reference.error_boundary_semi_axis_y, 1e-2),
            "L2": (reference.error_pressure_l2, 3e-2),
        }
        problems = residual_checks(result) + [
            f"{name} error against Hertz {value:.1e} (limit {limit:g})"
            for name, (value, limit) in errors.items()
            if not abs(value) < limit
        ]
        note = f"b/a {exact.semi_axis_y / exact.semi_axis_x:.2f}: " + ", ".join(
            f"{name} {abs(value):.1e}" for name, (value, _) in errors.items()
        )
        return result, note, problems

    return Case(
        f"elliptic Hertz Ry/Rx = {ratio:g}, nu = {nu:g}, {n}^2", run, exact="Hertz (elliptic)"
    )


def case_circular_punch(n, radius, nu):
    """A rigid flat circular punch of ``radius`` on a half-space of ``nu``: the approach
    ``P / (2 a E*)`` within 2 % and the centre pressure ``P / (2 pi a^2)`` within 3 % (the face is a
    staircase of patches)."""

    def run():
        force = 1000.0
        data = hertz(
            n,
            n,
            2.4 * radius,
            2.4 * radius,
            1.0,
            1.0,
            force,
            body1=RIGID,
            body2={"young_modulus": STEEL_E, "poisson_ratio": nu},
            title="stress",
            solver={"on_edge_contact": "error"},
        )
        grid = build(data).grid
        inside = grid.x[:, None] ** 2 + grid.y[None, :] ** 2 < radius * radius
        data["geometry"] = {"type": "height_map", "heights": np.where(inside, 0.0, 1.0)}
        punch = build(data)
        result = solve(punch, comm=COMM)
        approach = force / (2.0 * radius * contact_modulus(punch.body1, punch.body2))
        pressure = result.allgather("pressure")
        middle = (
            slice(grid.nx // 2 - 1, grid.nx // 2 + 1),
            slice(grid.ny // 2 - 1, grid.ny // 2 + 1),
        )
        centre = float(pressure[middle].mean()) / (force / (2.0 * math.pi * radius**2)) - 1.0
        error = result.approach / approach - 1.0
        problems = residual_checks(result)
        if not abs(error) < 2e-2:
            problems.append(f"approach error against the punch solution {error:+.1e}")
        if not abs(centre) < 3e-2:
            problems.append(f"centre pressure error against the punch solution {centre:+.1e}")
        return result, f"approach {error:+.1e}, centre pressure {centre:+.1e}", problems

    return Case(
        f"circular punch a = {radius:g} mm, nu = {nu:g}, {n}^2", run, exact="flat circular punch"
    )


def case_line_contact(nx, radius, length, force, edge_elements):
    """The middle of a long rigid roller against the plane (2-D Hertz) solution for its own line
    load ``P'``: the peak pressure ``sqrt(P' E* / (pi R))`` and the width ``2 b``,
    ``b = sqrt(4 P' R / (pi E*))`` (from the pressure's second moment, ``b^2 / 4``), each within 0.5
    %."""

    def run():
        probe = build(roller(8, 8, radius=radius, length=length, force=force))
        modulus = contact_modulus(probe.body1, probe.body2)
        nominal = math.sqrt(4.0 * force / length * radius / (math.pi * modulus))
        result = solve(
            build(
                roller(
                    nx,
                    32,
                    size_x=2.6 * nominal,
                    length=length,
                    radius=radius,
                    force=force,
                    edge_elements=edge_elements,
                    title="stress",
                )
            ),
            comm=COMM,
        )
        grid = result.grid
        section = result.allgather("pressure")[:, grid.ny // 2 - 1 : grid.ny // 2 + 1].mean(axis=1)
        line_load = float(np.sum(section * grid.sides_x))
        peak = math.sqrt(line_load * modulus / (math.pi * radius))
        half_width = math.sqrt(4.0 * line_load * radius / (math.pi * modulus))
        fitted = 2.0 * math.sqrt(float(np.sum(section * grid.sides_x * grid.x**2)) / line_load)
        errors = {"p0": float(section.max()) / peak - 1.0, "b": fitted / half_width - 1.0}
        problems = residual_checks(result) + [
            f"{name} error against the plane solution {value:+.1e}"
            for name, value in errors.items()
            if not abs(value) < 5e-3
        ]
        note = (
            f"P'/(P/L) {line_load * length / force:.3f}, p0 {errors['p0']:+.1e}, b "
            f"{errors['b']:+.1e}"
        )
        return result, note, problems

    return Case(
        f"line contact R = {radius:g}, L = {length:g} mm, {edge_elements} ends",
        run,
        exact="plane line contact",
    )


def case_load(factor):
    # above the nominal load the blanket grows with the contact (P^(1/3)); x 1000 on the nominal
    # blanket is the edge case below
    # 33 patches: the first contact point is a patch centre, so the smallest load touches one patch
    size = 10.16 * max(1.0, factor) ** (1 / 3)

    def pairs():
        return [
            Pair(
                "CG vs active set",
                scene(n=33, size_x=size, force=NOMINAL * factor, route=FFT_CG),
                scene(n=33, size_x=size, force=NOMINAL * factor, route=DENSE_AS),
                1e-8,
            )
        ]

    def extra(first, _):
        if factor <= 1e-6 and first.summary.normal.contact_patches != 1:
            return ["the smallest load should touch one patch"]
        return []

    return _compared(
        f"load x {factor:g}",
        pairs,
        lambda first, _: f"{first.summary.normal.contact_patches} patches in contact",
        extra,
    )


def case_edge():
    def run():
        try:
            solve(scene(n=16, force=NOMINAL * 1e3), comm=COMM)
        except BlanketTooSmallError as error:
            return None, f"clear error: {str(error)[:60]}...", []
        return None, "", ["contact reaching the blanket edge was not reported"]

    return Case("load x 1000 (contact reaches the edge)", run)


def case_friction(mu):
    friction = {"coefficient": mu, "compare_frictionless": False}

    def pairs():
        return [
            Pair(
                "dense vs FFT",
                scene(n=24, rigid2=True, route=DENSE_AS, friction=friction),
                scene(n=24, rigid2=True, route=FFT_AS, friction=friction),
                1e-10,
            )
        ]

    return _compared(
        f"friction mu = {mu:g}",
        pairs,
        lambda first, _: f"pressure centre x {first.summary.normal.pressure_centre[0]:+.3f} mm",
    )


def case_sliding(mu, nu, direction):
    """Coupled full sliding: the Cerruti fixed point on the FFT (or its fallback) against the dense
    active set, for a rigid body 2 on a half-space of ``nu`` (|beta| = 0.5 at nu = 0)."""
    friction = {"coefficient": mu, "sliding_direction": direction, "compare_frictionless": False}

    def pairs():
        return [
            Pair(
                "fixed point vs active set",
                scene(n=32, nu=nu, rigid2=True, route=FFT_FP, friction=friction),
                scene(n=32, nu=nu, rigid2=True, route=DENSE_AS, friction=friction),
                1e-8,
            )
        ]

    def describe(first, _):
        fallback = " (fallback)" if first.summary.solve.fallback else ""
        return (
            f"K2/K1 = {first.summary.friction.k2_over_k1:+.3f}, {first.summary.solve.iterations} "
            f"outer iterations{fallback}"
        )

    return _compared(f"sliding mu = {mu:g}, nu = {nu:g}, {direction:g} deg", pairs, describe)


def case_curvature(radius):
    size = 10.16 * (radius / 50.8) ** (1 / 3)  # the contact scales like R^(1/3) at fixed load
    return Case(
        f"radius {radius:g} mm",
        lambda: _against_hertz(
            scene(n=32, radius_x=radius, radius_y=2 * radius, size_x=size), f"R = {radius:g} mm, "
        ),
        exact="Hertz",
    )


def _rough(n, route, rms=2e-3, exponent=None, seed=3, radius=2000.0):
    data = rough_surface(
        n,
        rms,
        radius_x=radius,
        radius_y=radius,
        force=2000.0,
        seed=seed,
        solver=route.settings(),
        title="stress",
    )
    if exponent is not None:
        grid = build(data).grid
        smooth = QuadraticGap(radius, radius).gap(grid.x[:, None], grid.y[None, :])
        data["geometry"]["heights"] = smooth + rough_heights(
            n, n, rms, exponent=exponent, seed=seed
        )
    return build(data)


def case_rough(n):
    def pairs():
        return [
            Pair(
                "CG vs active set",
                _rough(n, FFT_CG),
                _rough(n, DENSE_AS if n * n <= 4096 else FFT_AS),
                1e-8,
            )
        ]

    def spots(first):
        from scipy import ndimage

        return ndimage.label(first.contact)[1]

    def extra(first, _):
        return [] if spots(first) >= 20 else [f"only {spots(first)} contact spots"]

    return _compared(
        f"rough surface {n}x{n}",
        pairs,
        lambda first, _: f"{spots(first)} separate contact spots",
        extra,
    )


def case_rough_spectrum(rms, exponent, seed):
    """A multiscale rough surface (self-affine spectrum |k|^-exponent): CG against the active
    set."""

    def pairs():
        # 500 mm radii: the rough contact stays inside the blanket for every spectrum and seed
        return [
            Pair(
                "CG vs active set",
                _rough(64, FFT_CG, rms, exponent, seed, 500.0),
                _rough(64, DENSE_AS, rms, exponent, seed, 500.0),
                1e-8,
            )
        ]

    return _compared(
        f"rough rms {rms * 1e3:g} um, exponent {exponent:g}, seed {seed}",
        pairs,
        lambda first, _: f"{first.summary.normal.contact_patches} patches in contact",
    )


def case_units(scale):
    """Lengths times s, force times s^2: the same pressures, displacements times s."""

    def pairs():
        scaled = scene(
            n=32,
            radius_x=50.8 * scale,
            radius_y=101.6 * scale,
            size_x=10.16 * scale,
            force=NOMINAL * scale**2,
            route=FFT_CG,
        )
        return [Pair(f"lengths x {scale:g}", scaled, scene(n=32, route=DENSE_AS), 1e-9)]

    def approach_error(first, solved):
        base = solved.result_of(solved.pairs[0].second)
        return abs(first.approach / scale - base.approach) / base.approach

    def extra(first, solved):
        error = approach_error(first, solved)
        return [] if error < 1e-9 else [f"approach differs by {error:.1e}"]

    return _compared(
        f"lengths x {scale:g}",
        pairs,
        lambda first, solved: f"approach / s differs by {approach_error(first, solved):.1e}",
        extra,
    )


def case_unit_system(unit):
    """The same scene in another unit of length (moduli in N per unit^2): the pressures of another
    route, and the iterations of the same route."""

    def other(route):
        return scene(
            n=48,
            size_x=10.16 / unit,
            radius_x=50.8 / unit,
            radius_y=101.6 / unit,
            modulus=STEEL_E * unit**2,
            route=route,
        )

    def pairs():
        return [
            Pair(
                f"unit {unit:g} mm",
                other(FFT_CG),
                scene(n=48, route=DENSE_AS),
                1e-9,
                map_second=lambda pressure: pressure * unit**2,
            )
        ]

    def extra(first, _):
        same = solve(scene(n=48, route=FFT_CG), comm=COMM)
        if first.summary.solve.iterations != same.summary.solve.iterations:
            return [
                f"iterations {first.summary.solve.iterations} != {same.summary.solve.iterations}"
            ]
        return []

    return _compared(
        f"unit of length {unit:g} mm", pairs, lambda first, _: "pressures / unit^2 compared", extra
    )


def case_offset(offset, method):
    """Absolute heights: the gap as a height map with a constant ``offset`` (mm) added gives the
    same pressures as the plain heights on another route (to 1e5 times the rounding
    ``eps * offset / max u``, 1e-9 at least), and takes the same iterations as the plain heights on
    its own route where that rounding is 1000 times below ``rtol``."""
    route = FFT_CG if method == "cg" else FFT_AS

    def heights(case_route, value):
        base = scene(n=48, route=case_route)
        grid = base.grid
        return dataclasses.replace(
            base, geometry=HeightMapGap(base.geometry.gap(grid.x[:, None], grid.y[None, :]) + value)
        )

    def pairs():
        return [
            Pair(
                f"offset {offset:g} mm",
                heights(route, offset),
                heights(DENSE_AS, 0.0),
                _offset_tolerance(offset),
            )
        ]

    def extra(first, _):
        plain = solve(heights(route, 0.0), comm=COMM)
        problems = []
        shift = abs(first.approach - offset - plain.approach) / abs(plain.approach)
        if not shift < 10 * _offset_tolerance(offset):
            problems.append(f"approach - offset differs by {shift:.1e}")
        if (
            1e3 * _rounding(offset) < first.scene.solver.rtol
            and first.summary.solve.iterations != plain.summary.solve.iterations
        ):
            problems.append(
                f"iterations {first.summary.solve.iterations} != {plain.summary.solve.iterations}"
            )
        return problems

    return _compared(
        f"heights + {offset:g} mm, {method}",
        pairs,
        lambda first, _: f"pressures to {_offset_tolerance(offset):.0e}",
        extra,
    )


# the largest displacement of the 48^2 Hertz scene of case_offset, mm (the rounding's scale)
_OFFSET_SCALE = 0.021


def _rounding(offset):
    return np.finfo(float).eps * offset / _OFFSET_SCALE


def _offset_tolerance(offset):
    return max(1e-9, 1e5 * _rounding(offset))


def case_swapped(nx, ny, method):
    """The axes exchanged (patches, sizes, radii) on another route: the transposed pressure."""
    route = FFT_CG if method == "cg" else FFT_AS

    def pairs():
        second = scene(
            n=ny, ny=nx, size_x=12.0, size_y=10.16, radius_x=101.6, radius_y=50.8, route=route
        )
        first = scene(
            n=nx, ny=ny, size_x=10.16, size_y=12.0, radius_x=50.8, radius_y=101.6, route=DENSE_AS
        )
        return [Pair("swapped axes", second, first, 1e-9, map_second=lambda pressure: pressure.T)]

    return _compared(
        f"axes swapped {nx}x{ny}, {method}", pairs, lambda first, _: "transposed pressures compared"
    )


def case_symmetry(n, rigid2):
    """The symmetry-reduced dense solve against the whole blanket's on the FFT."""

    def pairs():
        return [
            Pair(
                "symmetry reduced vs whole",
                scene(n=n, route=FOLDED_AS, rigid2=rigid2),
                scene(n=n, route=FFT_AS, rigid2=rigid2),
                1e-10,
            )
        ]

    def describe(first, _):
        symmetry = first.summary.solve.symmetry
        return f"{symmetry.unknowns if symmetry is not None else n * n} unknowns of {n * n}"

    return _compared(f"symmetry {n}x{n}{', rigid body 2' if rigid2 else ''}", pairs, describe)


def case_trimmed(n, size):
    """The solve trimmed to where contact is possible against the whole blanket's."""

    def pairs():
        return [
            Pair(
                "trimmed vs whole",
                scene(n=n, size_x=size, route=Route("fft", "cg", trim="auto")),
                scene(n=n, size_x=size, route=FFT_CG),
                1e-9,
            )
        ]

    def describe(first, _):
        trim = first.summary.solve.trim
        return f"{trim.patches if trim is not None else n * n} of {n * n} patches solved"

    return _compared(f"trimmed {n}x{n} on {size:g} mm", pairs, describe)


def case_full_contact(nx, ny):
    """A flat punch whose face is the blanket: every patch in contact; dense against FFT."""

    def punch(route):
        return build(
            flat_punch(
                nx,
                ny,
                length=4.0,
                width=4.0 * ny / nx,
                edge_elements="constant",
                solver=route.settings(),
            )
        )

    def pairs():
        return [Pair("dense vs FFT", punch(DENSE_AS), punch(FFT_AS), 1e-10)]

    def extra(first, _):
        count = first.summary.normal.contact_patches
        return [] if count == nx * ny else [f"{count} of {nx * ny} patches in contact"]

    return _compared(
        f"full contact: flat punch {nx}x{ny}",
        pairs,
        lambda first, _: f"{first.summary.normal.contact_patches} of {nx * ny} patches in contact",
        extra,
    )


def case_roller_edges(slope, crown_radius):
    """A finite roller with singular edge elements (tilted, crowned): dense against FFT."""

    def pairs():
        def made(route):
            return build(
                roller(
                    16,
                    48,
                    edge_elements="singular",
                    slope=slope,
                    crown_radius=crown_radius,
                    solver=route.settings(),
                )
            )

        return [Pair("dense vs FFT", made(DENSE_AS), made(FFT_AS), 1e-9)]

    crown = "" if math.isinf(crown_radius) else f", crown {crown_radius:g} mm"
    return _compared(
        f"roller singular ends, slope {slope:g}{crown}",
        pairs,
        lambda first, _: f"{first.summary.normal.contact_patches} patches in contact",
    )


def case_two_ranks(kind):
    """The same scene on two ranks (mpiexec) against one: max pressure, approach and contact to
    1e-10."""

    def run():
        alone = solve(TWO_RANK_SCENES[kind](), comm=COMM).summary.normal
        command = [
            mpi_launcher(),
            "-n",
            "2",
            sys.executable,
            "-m",
            "contactpetsc.studies.stress",
            kind,
        ]
        completed = subprocess.run(
            command, capture_output=True, text=True, timeout=600, env=launch_environment()
        )
        if completed.returncode:
            return None, "", [f"two ranks failed: {completed.stderr[-300:]}"]
        many = json.loads(completed.stdout.strip().splitlines()[-1])
        problems = []
        for key in ("max_pressure", "approach", "total_load"):
            difference = abs(many[key] - getattr(alone, key)) / abs(getattr(alone, key))
            if not difference < 1e-10:
                problems.append(f"{key} on 2 ranks differs by {difference:.1e}")
        if many["contact_patches"] != alone.contact_patches:
            problems.append("the contact differs on 2 ranks")
        return None, f"2 ranks: max pressure {many['max_pressure']:.6g} MPa", problems

    def pairs():
        made = TWO_RANK_SCENES[kind]()
        return [Pair("2 ranks vs 1", made, made, 1e-10, second_ranks=2)]

    return Case(f"2 ranks: {kind}", run, pairs=pairs)


TWO_RANK_SCENES = {
    "hertz cg 64": lambda: scene(n=64, route=FFT_CG),
    "hertz active set 48x31": lambda: scene(n=48, ny=31, route=FFT_AS),
    "sliding mu 0.5 at 120 deg": lambda: scene(
        n=32,
        rigid2=True,
        friction={"coefficient": 0.5, "sliding_direction": 120.0, "compare_frictionless": False},
    ),
    "rough 64": lambda: build(
        rough_surface(64, 2e-3, radius_x=2000.0, radius_y=2000.0, force=2000.0, title="stress")
    ),
    "roller singular 16x48": lambda: build(
        roller(16, 48, edge_elements="singular", solver={"operator": "fft"})
    ),
    "nu -0.5": lambda: scene(n=48, nu=-0.5),
}

# the exact-solution families: elliptic Hertz over (Ry/Rx, nu) with the grid, the punch, the line
# contact
ELLIPTIC_RATIOS = (1.0, 2.0, 4.0, 10.0, 20.0, 40.0)
ELLIPTIC_NUS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.4999)
PUNCHES = tuple(
    (n, radius, nu) for n in (32, 48, 64, 96, 128) for radius, nu in ((1.0, 0.3), (5.0, 0.0))
)
LINE_CONTACTS = (
    (48, 10.0, 10.0, 2000.0, "constant"),
    (48, 50.8, 12.7, 26700.0, "singular"),
    (64, 25.0, 20.0, 5000.0, "singular"),
    (32, 5.0, 8.0, 800.0, "constant"),
    (48, 50.8, 12.7, 26700.0, "constant"),
    (64, 10.0, 30.0, 3000.0, "singular"),
    (40, 100.0, 25.0, 40000.0, "singular"),
    (40, 2.0, 4.0, 100.0, "constant"),
)


def _reduced_parameters():
    """The parameters of each family of the reduced set (the test suite's)."""
    return {
        "grids": (4, 8, 32),
        "aspects": (0.1, 10.0),
        "nus": (-0.9, 0.0, 0.4999),
        "elliptic": ((1.0, 0.0, 24), (10.0, 0.4999, 32), (40.0, 0.3, 28)),
        "punches": ((32, 1.0, 0.3),),
        "lines": (LINE_CONTACTS[3],),
        "loads": (1e-6, 1e-3, 10.0),
        "edge": ((),),
        "full": ((8, 8),),
        "mus": (0.0, 1.0),
        "radii": (5.08, 5080.0),
        "rough_sizes": (64,),
        "spectra": (),
        "scales": (1e-3, 1e3),
        "units": (1000.0,),
        "offsets": ((10.0, "cg"),),
        "swapped": ((24, 17, "cg"),),
        "symmetric": ((15, True),),
        "trimmed": (),
        "rollers": ((0.0003, math.inf),),
        "sliding": ((0.5, 0.3, 120.0), (1.0, 0.0, 210.0), (2.0, 0.0, 300.0)),
        "ranks": (),
    }


def _full_parameters():
    """The parameters of each family of the full set (docs/stability.md)."""
    return {
        "grids": (4, 8, 12, 16, 24, 32, 48, 64, 96, 128, 256, 512, 1024),
        "aspects": (0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 4.0, 5.0, 10.0),
        "nus": (-0.9, -0.5, 0.0, 0.25, 0.4, 0.49, 0.4999),
        "elliptic": tuple(
            (ratio, nu, 24 + 4 * k)
            for ratio in ELLIPTIC_RATIOS
            for k, nu in enumerate(ELLIPTIC_NUS)
        ),
        "punches": PUNCHES,
        "lines": LINE_CONTACTS,
        "loads": (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0),
        "edge": ((),),
        "full": ((8, 8), (12, 6)),
        "mus": (0.0, 0.25, 0.5, 1.0),
        "radii": (0.0508, 0.508, 5.08, 50.8, 508.0, 5080.0, 50800.0),
        "rough_sizes": (64, 256),
        "spectra": tuple(
            (rms, exponent, seed)
            for rms in (1e-3, 2e-3, 5e-3)
            for exponent in (1.2, 1.6, 2.0)
            for seed in (1, 2)
        ),
        "scales": (1e-3, 1e-2, 1e2, 1e3),
        "units": (1000.0, 1e-3),
        "offsets": tuple(
            (offset, method)
            for offset in (1e-3, 1.0, 10.0, 100.0, 1e3)
            for method in ("cg", "active-set")
        ),
        "swapped": tuple(
            (nx, ny, method)
            for nx, ny in ((32, 24), (40, 17), (17, 40), (64, 48), (33, 20), (48, 31), (20, 33))
            for method in ("cg", "active-set")
        ),
        "symmetric": tuple((n, rigid2) for n in (16, 24, 31) for rigid2 in (False, True)),
        "trimmed": ((128, 24.0), (256, 30.0), (192, 40.0), (512, 20.0)),
        "rollers": (
            (0.0, math.inf),
            (0.0003, math.inf),
            (0.0006, math.inf),
            (0.001, math.inf),
            (0.0, 500.0),
            (0.0003, 500.0),
            (0.0006, 500.0),
        ),
        "sliding": tuple(
            (mu, nu, direction)
            for mu in (0.1, 0.25, 0.5, 1.0, 2.0)
            for nu in (0.3, 0.0)
            for direction in (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
        ),
        "ranks": tuple(TWO_RANK_SCENES),
    }


# the families in the order of the report: (parameters' name, the case of one entry); a tuple
# entry is the case's arguments, any other its one argument
FAMILIES = (
    ("grids", case_grid),
    ("aspects", case_aspect),
    ("nus", case_poisson),
    ("elliptic", case_elliptic),
    ("punches", case_circular_punch),
    ("lines", case_line_contact),
    ("loads", case_load),
    ("edge", case_edge),
    ("full", case_full_contact),
    ("mus", case_friction),
    ("radii", case_curvature),
    ("rough_sizes", case_rough),
    ("spectra", case_rough_spectrum),
    ("scales", case_units),
    ("units", case_unit_system),
    ("offsets", case_offset),
    ("swapped", case_swapped),
    ("symmetric", case_symmetry),
    ("trimmed", case_trimmed),
    ("rollers", case_roller_edges),
    ("sliding", case_sliding),
    ("ranks", case_two_ranks),
)


def cases(reduced):
    """Every case of the reduced or the full set, in the report's order."""
    parameters = _reduced_parameters() if reduced else _full_parameters()
    return [
        case(*entry) if isinstance(entry, tuple) else case(entry)
        for name, case in FAMILIES
        for entry in parameters[name]
    ]


def run_all(reduced=True, report=print):
    """Run the cases (the reduced set by default); a row per case, each reported as it ends."""
    rows = []
    for case in cases(reduced):
        started = time.perf_counter()
        try:
            result, note, problems = case.run()
            status = "pass" if not problems else "FAIL"
            silent = bool(problems)  # the solve returned, and its answer is wrong
        except Exception as error:  # anything else is a failure of the suite (a loud one)
            result, note, problems, status = None, "", [f"{type(error).__name__}: {error}"], "FAIL"
            silent = False
        row = {
            "case": case.name,
            "status": status,
            "note": note,
            "problems": problems,
            "silent": silent,
            "time": time.perf_counter() - started,
            "routes": case.routes(),
            "exact": case.exact is not None,
        }
        if result is not None:
            solved, residuals = result.summary.solve, result.summary.residuals
            row.update(
                method=solved.method,
                iterations=solved.iterations,
                load_error=result.summary.normal.load_error,
                penetration=residuals.relative_penetration,
                complementarity=residuals.relative_complementarity,
                min_pressure=residuals.min_pressure,
            )
        rows.append(row)
        report(f"{status:4s}  {case.name:48s} {row['time']:6.2f} s  {note}  {'; '.join(problems)}")
    return rows


def condition_numbers(sizes):
    """cond(K1 F) of the dense matrix on the Hertz blanket, beside the error of the solve on it."""
    from ..influence.dense import DenseInfluence

    rows = []
    for n in sizes:
        matrix = DenseInfluence(Grid(n, n, 10.16, 10.16), COMM, ContactKernel(2.76e-6)).local_rows()
        condition = float(np.linalg.cond(matrix))
        result = solve(scene(n=n, route=DENSE_AS), comm=COMM)
        reference = result.summary.reference
        rows.append(
            {
                "n": n,
                "condition": condition,
                "error_max_pressure": reference.error_max_pressure,
                "error_pressure_l2": reference.error_pressure_l2,
                "load_error": result.summary.normal.load_error,
                "penetration": result.summary.residuals.relative_penetration,
            }
        )
    return rows


def markdown(rows, conditions, reduced):
    lines = [
        "# Numerical stability: the stress suite (generated by `contactpetsc stress`; cases in "
        "`contactpetsc/studies/stress.py`)",
        "",
        f"**{tally_line(rows)}.**",
        "",
        f"{'Reduced' if reduced else 'Full'} suite, one process (the two-rank cases under "
        "mpiexec). Each case passes when its answer meets its checks (load error < 1e-10, p >= 0, "
        "relative penetration and p·gap < 1e-8) and either an exact solution (elliptic Hertz: p0 "
        "within 0.5 %, the approach 0.2 %, the fitted semi-axes 1 %, the L2 pressure 3 %; the "
        "flat circular punch: the approach 2 %, the centre pressure 3 %; the plane line contact "
        "at a long roller's middle: p0 and the width 0.5 %; the paper's Hertz bodies: p0 0.5 %) "
        "or a solve on another route (the `routes` column: operator/method/domain/ranks of both "
        "sides, from their plans, never the same): CG or the fixed point against the active set "
        "to 1e-8, FFT against dense to 1e-10, rescaled lengths or another unit of length, swapped "
        "axes and absolute heights to 1e-9, the symmetry-reduced or trimmed solve against the "
        "whole blanket's, two ranks against one; or when it raises the clear error that is the "
        "right answer. A silent wrong answer is a failed check of a solve that returned.",
        "",
        "| case | status | routes | method | iterations | load error | penetration | p·gap "
        "| note |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:

        def value(key, fmt, row=row):
            return format(row[key], fmt) if key in row else ""

        problems = ("; " + "; ".join(row["problems"])) if row["problems"] else ""
        lines.append(
            f"| {row['case']} | {row['status']} | {'; '.join(row['routes'])} | "
            f"{row.get('method', '')} | {value('iterations', 'd')} | {value('load_error', '.1e')} "
            f"| {value('penetration', '.1e')} | {value('complementarity', '.1e')} | "
            f"{row['note']}{problems} |"
        )
    lines += [
        "",
        "## Condition number of the dense influence matrix",
        "",
        "The paper's patch coefficients on the Hertz blanket (10.16 mm square); the dense "
        "active-set solve on the same grid.",
        "",
        "| n x n | cond(K1 F) | error p0 vs Hertz | L2 error | load error | penetration |",
        "|---|---|---|---|---|---|",
    ]
    for row in conditions:
        lines.append(
            f"| {row['n']} | {row['condition']:.3g} | {row['error_max_pressure']:.2e} | "
            f"{row['error_pressure_l2']:.2e} | {row['load_error']:.1e} | {row['penetration']:.1e} |"
        )
    return "\n".join(lines) + "\n"


def tally(rows):
    """``(cases, passed, failed, silent)``: silent wrong answers are failures where the solve
    returned."""
    failed = [row for row in rows if row["status"] != "pass"]
    return (
        len(rows),
        len(rows) - len(failed),
        len(failed),
        sum(1 for row in failed if row["silent"]),
    )


def tally_line(rows):
    cases_run, passed, failed, silent = tally(rows)
    exact = sum(1 for row in rows if row.get("exact"))
    return (
        f"{cases_run} cases ({exact} against exact solutions): {passed} pass, {failed} fail; "
        f"silent wrong answers: {silent}"
    )


def _two_ranks_main(kind):
    """One of :data:`TWO_RANK_SCENES` on this job's ranks; rank 0 prints its summary scalars
    (JSON)."""
    comm = MPI.COMM_WORLD
    normal = solve(TWO_RANK_SCENES[kind](), comm=comm).summary.normal
    if comm.Get_rank() == 0:
        print(
            json.dumps(
                {
                    key: getattr(normal, key)
                    for key in ("max_pressure", "approach", "total_load", "contact_patches")
                }
            )
        )


if __name__ == "__main__":
    _two_ranks_main(sys.argv[1])
