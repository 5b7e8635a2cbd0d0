"""Numerical-stability stress suite: hard cases, each with its answer checked.

Every case either passes all of its checks or raises one of contactpetsc's
clear errors where that is the right answer (a contact that reaches the
blanket's edge); anything else (an exception of another kind, a check that
fails) is a failure.  The checks of a solved case:

* equilibrium: relative load error below 1e-10;
* complementarity: ``p >= 0``, relative penetration and ``p * gap`` below
  1e-8 (the solver's own tolerance is 1e-9);
* where an independent computation exists: dense against FFT operator, CG
  against the active set, a rescaled copy of the problem (the same answer in
  other length units), or the exact Hertz solution.

The suite also reports the condition number of the dense influence matrix as
the grid is refined, next to the error against Hertz on the same grids.
``scripts/stress.py`` runs it (``--markdown docs/stability.md``);
``tests/test_stress.py`` runs the reduced suite.
"""
import dataclasses
import json
import math
import subprocess
import sys
import time

import numpy as np
from mpi4py import MPI

from .builders import RIGID, build, flat_punch, hertz, roller, rough_heights, rough_surface
from .envcheck import launch_environment, mpi_launcher
from .errors import BlanketTooSmallError
from .geometry import HeightMapGap, QuadraticGap
from .grid import Grid
from .influence.kernels import ContactKernel
from .solver import solve

COMM = MPI.COMM_SELF
NOMINAL = 88960.0


def scene(n=16, ny=None, size_x=10.16, size_y=None, radius_x=50.8, radius_y=101.6, force=NOMINAL,
          nu=0.3, method="auto", operator="auto", rigid2=False, on_edge="error", modulus=2.099e5, friction=None):
    """A Hertz-type scene of the suite (:func:`contactpetsc.builders.hertz` with these parameters)."""
    body = {"young_modulus": modulus, "poisson_ratio": nu}
    return build(hertz(n, ny, size_x, size_y, radius_x, radius_y, force, body1=body,
                       body2=RIGID if rigid2 else body, friction=friction, title="stress",
                       solver={"method": method, "operator": operator, "on_edge_contact": on_edge}))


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


# -- the cases: (name, builder) where the builder returns (result or None, notes, problems) --

def case_grid(n):
    # a coarse grid's boundary patches are a large part of it: a larger blanket keeps the contact inside
    size = 24.0 if n < 8 else 10.16

    def run():
        cg = solve(scene(n=n, size_x=size), comm=COMM)
        problems = residual_checks(cg)
        reference = cg.summary.reference
        if n <= 256:
            active = solve(scene(n=n, size_x=size, method="active-set"), comm=COMM)
            problems += compare(cg, active, 1e-8, "CG vs active set")
            if n <= 32:
                problems += compare(solve(scene(n=n, size_x=size, method="active-set", operator="dense"), comm=COMM),
                                    active, 1e-10, "dense vs FFT")
        elif not reference.error_max_pressure < 2.0 / n ** 2 * 64:
            # beyond the active set's reach: the O(h^2) convergence to Hertz is the check
            problems.append(f"p0 error against Hertz {reference.error_max_pressure:.1e}")
        return cg, f"p0 error {reference.error_max_pressure:.1e}", problems
    return f"grid {n}x{n}", run


def case_aspect(ratio):
    def run():
        # patches ratio:1 (x:y); the short side keeps 48 patches, the long one at least 6 over 2x the size
        nx, ny = (max(6, round(48 / ratio)), 48) if ratio >= 1 else (48, max(6, round(48 * ratio)))
        size_x = 10.16 * (2.0 if nx < 12 else 1.0)
        size_y = 10.16 * (2.0 if ny < 12 else 1.0)
        result = solve(scene(n=nx, ny=ny, size_x=size_x, size_y=size_y), comm=COMM)
        problems = residual_checks(result)
        problems += compare(result, solve(scene(n=nx, ny=ny, size_x=size_x, size_y=size_y, method="active-set"),
                                          comm=COMM), 1e-8, "CG vs active set")
        grid = result.grid
        return result, f"patches {grid.patch_size_x:.3f} x {grid.patch_size_y:.3f} mm", problems
    return f"patch aspect {ratio:g}:1", run


def _against_hertz(case_scene, label=""):
    """Solve a Hertz case and check it, with the maximum pressure within 0.5 % of the exact one."""
    result = solve(case_scene, comm=COMM)
    problems = residual_checks(result)
    error = result.summary.reference.error_max_pressure
    if not error < 5e-3:
        problems.append(f"p0 error against Hertz {error:.1e}")
    return result, f"{label}p0 error {error:.1e}", problems


def case_poisson(nu):
    # the blanket follows the contact's size (E* = E / (2 (1 - nu^2)), a ~ E*^(-1/3)), so that every nu has
    # the same patches across the contact: nu = -0.9 makes the bodies five times stiffer
    size = 10.16 * ((1.0 - nu * nu) / (1.0 - 0.3 * 0.3)) ** (1.0 / 3.0)
    return f"nu = {nu:g}", lambda: _against_hertz(scene(n=32, size_x=size, nu=nu))


def case_load(factor):
    def run():
        # above the nominal load the blanket grows with the contact (P^(1/3)); x 1000 on the nominal
        # blanket is the edge case below
        # 33 patches: the first contact point is a patch centre, so the smallest load touches one patch
        size = 10.16 * max(1.0, factor) ** (1 / 3)
        result = solve(scene(n=33, size_x=size, force=NOMINAL * factor), comm=COMM)
        problems = residual_checks(result)
        note = f"{result.summary.normal.contact_patches} patches in contact"
        problems += compare(result, solve(scene(n=33, size_x=size, force=NOMINAL * factor, method="active-set"),
                                          comm=COMM), 1e-8, "CG vs active set")
        if factor <= 1e-6 and result.summary.normal.contact_patches != 1:
            problems.append("the smallest load should touch one patch")
        return result, note, problems
    return f"load x {factor:g}", run


def case_edge():
    def run():
        try:
            solve(scene(n=16, force=NOMINAL * 1e3), comm=COMM)
        except BlanketTooSmallError as error:
            return None, f"clear error: {str(error)[:60]}...", []
        return None, "", ["contact reaching the blanket edge was not reported"]
    return "load x 1000 (contact reaches the edge)", run


def case_friction(mu):
    def run():
        friction = {"coefficient": mu, "compare_frictionless": False}
        result = solve(scene(n=32, rigid2=True, method="active-set", friction=friction), comm=COMM)
        problems = residual_checks(result)
        dense = solve(scene(n=24, rigid2=True, method="active-set", operator="dense", friction=friction), comm=COMM)
        fft = solve(scene(n=24, rigid2=True, method="active-set", operator="fft", friction=friction), comm=COMM)
        problems += compare(dense, fft, 1e-10, "dense vs FFT")
        shift = result.summary.normal.pressure_centre[0]
        return result, f"pressure centre x {shift:+.3f} mm", problems
    return f"friction mu = {mu:g}", run


def case_sliding(mu, nu, direction):
    """Coupled full sliding: the method ``auto`` picks (the Cerruti fixed point, or its fallback) against the
    active set, for a rigid body 2 on a half-space of ``nu`` (|beta| = 0.5 at nu = 0)."""
    def run():
        friction = {"coefficient": mu, "sliding_direction": direction, "compare_frictionless": False}
        fast = solve(scene(n=32, nu=nu, rigid2=True, friction=friction), comm=COMM)
        problems = residual_checks(fast)
        reference = solve(scene(n=32, nu=nu, rigid2=True, method="active-set", friction=friction), comm=COMM)
        problems += compare(fast, reference, 1e-8, f"{fast.summary.solve.method} vs active set")
        ratio = fast.summary.friction.k2_over_k1
        fallback = " (fallback)" if fast.summary.solve.fallback else ""
        return fast, f"K2/K1 = {ratio:+.3f}, {fast.summary.solve.iterations} outer iterations{fallback}", problems
    return f"sliding mu = {mu:g}, nu = {nu:g}, {direction:g} deg", run


def case_curvature(radius):
    def run():
        size = 10.16 * (radius / 50.8) ** (1 / 3)  # the contact scales like R^(1/3) at fixed load
        return _against_hertz(scene(n=32, radius_x=radius, radius_y=2 * radius, size_x=size), f"R = {radius:g} mm, ")
    return f"radius {radius:g} mm", run


def case_rough(n):
    def run():
        def rough(method):
            return build(rough_surface(n, 2e-3, radius_x=2000.0, radius_y=2000.0, force=2000.0,
                                       solver={"method": method}, title="stress"))

        cg = solve(rough("auto"), comm=COMM)
        problems = residual_checks(cg)
        active = solve(rough("active-set"), comm=COMM)
        problems += compare(cg, active, 1e-8, "CG vs active set")
        from scipy import ndimage

        spots = ndimage.label(cg.contact)[1]
        if spots < 20:
            problems.append(f"only {spots} contact spots")
        return cg, f"{spots} separate contact spots", problems
    return f"rough surface {n}x{n}", run


def case_units(scale):
    def run():
        base = solve(scene(n=32), comm=COMM)
        # lengths times s, force times s^2: the same pressures, displacements times s
        scaled = solve(scene(n=32, radius_x=50.8 * scale, radius_y=101.6 * scale, size_x=10.16 * scale,
                             force=NOMINAL * scale ** 2), comm=COMM)
        problems = residual_checks(scaled)
        problems += compare(scaled, base, 1e-9, f"lengths x {scale:g}")
        approach = abs(scaled.approach / scale - base.approach) / base.approach
        if not approach < 1e-9:
            problems.append(f"approach differs by {approach:.1e}")
        return scaled, f"approach / s differs by {approach:.1e}", problems
    return f"lengths x {scale:g}", run


def _replace_solver(case_scene, **changes):
    return dataclasses.replace(case_scene, solver=dataclasses.replace(case_scene.solver, **changes))


def case_offset(offset, method):
    """Absolute heights: the gap as a height map with a constant ``offset`` (mm) added takes the same path to
    the same pressure, the approach shifted by the offset.  Far above the deformation double precision itself
    limits the gap residual (``eps * offset / max u``: 1e-11 for 1 m of heights against 20 um); the pressures
    are compared to 1e5 times that (1e-9 at least), the iterations only where it is 1000 times below ``rtol``."""
    def run():
        base = scene(n=48, method=method)
        grid = base.grid
        heights = base.geometry.gap(grid.x[:, None], grid.y[None, :])
        plain, shifted = (solve(dataclasses.replace(base, geometry=HeightMapGap(heights + value)), comm=COMM)
                          for value in (0.0, offset))
        precision = np.finfo(float).eps * offset / float(np.max(np.abs(plain.fields["displacement"])))
        tolerance = max(1e-9, 1e5 * precision)
        problems = residual_checks(shifted) + compare(shifted, plain, tolerance, f"offset {offset:g} mm")
        shift = abs(shifted.approach - offset - plain.approach) / abs(plain.approach)
        if not shift < 10 * tolerance:
            problems.append(f"approach - offset differs by {shift:.1e}")
        # the last iteration's test is within the rounding of the threshold unless that is far below rtol
        if 1e3 * precision < base.solver.rtol and shifted.summary.solve.iterations != plain.summary.solve.iterations:
            problems.append(f"iterations {shifted.summary.solve.iterations} != {plain.summary.solve.iterations}")
        return shifted, f"rounding {precision:.0e}, pressures to {tolerance:.0e}", problems
    return f"heights + {offset:g} mm, {method}", run


def case_swapped(nx, ny, method):
    """The axes exchanged (patches, sizes, radii): the transposed pressure."""
    def run():
        first = solve(scene(n=nx, ny=ny, size_x=10.16, size_y=12.0, radius_x=50.8, radius_y=101.6,
                            method=method), comm=COMM)
        second = solve(scene(n=ny, ny=nx, size_x=12.0, size_y=10.16, radius_x=101.6, radius_y=50.8,
                             method=method), comm=COMM)
        problems = residual_checks(second)
        difference = relative_difference(second.pressure, first.pressure.T)
        if not difference < 1e-9:
            problems.append(f"swapped axes: pressures differ by {difference:.1e}")
        return second, f"transposed pressures differ by {difference:.1e}", problems
    return f"axes swapped {nx}x{ny}, {method}", run


def _reduced_against_whole(base, setting, tolerance, label):
    """Solve ``base`` as the plan decides and with ``solver.<setting> = "none"``: the reduced result and the
    comparison."""
    reduced = solve(base, comm=COMM)
    whole = solve(_replace_solver(base, **{setting: "none"}), comm=COMM)
    return reduced, residual_checks(reduced) + compare(reduced, whole, tolerance, label)


def case_symmetry(n, rigid2):
    """The symmetry-reduced dense solve against the whole blanket's."""
    def run():
        base = scene(n=n, method="active-set", operator="dense", rigid2=rigid2)
        reduced, problems = _reduced_against_whole(base, "symmetry", 1e-10, "symmetry reduced vs whole")
        symmetry = reduced.summary.solve.symmetry
        unknowns = symmetry.unknowns if symmetry is not None else n * n
        return reduced, f"{unknowns} unknowns of {n * n}", problems
    return f"symmetry {n}x{n}{', rigid body 2' if rigid2 else ''}", run


def case_trimmed(n, size):
    """The solve trimmed to where contact is possible against the whole blanket's."""
    def run():
        trimmed, problems = _reduced_against_whole(scene(n=n, size_x=size), "trim", 1e-9, "trimmed vs whole")
        trim = trimmed.summary.solve.trim
        patches = trim.patches if trim is not None else n * n
        return trimmed, f"{patches} of {n * n} patches solved", problems
    return f"trimmed {n}x{n} on {size:g} mm", run


def case_rough_spectrum(rms, exponent, seed):
    """A multiscale rough surface (self-affine spectrum |k|^-exponent): CG against the active set."""
    def run():
        def rough(method):
            # 500 mm radii: the rough contact stays inside the blanket for every spectrum and seed
            data = rough_surface(64, rms, radius_x=500.0, radius_y=500.0, force=2000.0, seed=seed,
                                 solver={"method": method}, title="stress")
            grid = build(data).grid
            smooth = QuadraticGap(500.0, 500.0).gap(grid.x[:, None], grid.y[None, :])
            data["geometry"]["heights"] = smooth + rough_heights(64, 64, rms, exponent=exponent, seed=seed)
            return build(data)

        cg = solve(rough("auto"), comm=COMM)
        problems = residual_checks(cg) + compare(cg, solve(rough("active-set"), comm=COMM), 1e-8,
                                                 "CG vs active set")
        return cg, f"{cg.summary.normal.contact_patches} patches in contact", problems
    return f"rough rms {rms * 1e3:g} um, exponent {exponent:g}, seed {seed}", run


def case_unit_system(unit):
    """The same scene in another unit of length (moduli in N per unit^2): the same iterations and pressures."""
    def run():
        base = solve(scene(n=48), comm=COMM)
        other = solve(scene(n=48, size_x=10.16 / unit, radius_x=50.8 / unit, radius_y=101.6 / unit,
                            modulus=2.099e5 * unit ** 2), comm=COMM)
        problems = residual_checks(other)
        difference = relative_difference(other.pressure / unit ** 2, base.pressure)
        if not difference < 1e-9:
            problems.append(f"pressures differ by {difference:.1e}")
        if other.summary.solve.iterations != base.summary.solve.iterations:
            problems.append(f"iterations {other.summary.solve.iterations} != {base.summary.solve.iterations}")
        return other, f"pressures / unit^2 differ by {difference:.1e}", problems
    return f"unit of length {unit:g} mm", run


def _dense_against_fft(make, tolerance):
    """Solve ``make(operator)`` with the dense and the FFT operator: the dense result and the comparison."""
    dense = solve(make("dense"), comm=COMM)
    return dense, residual_checks(dense) + compare(dense, solve(make("fft"), comm=COMM), tolerance, "dense vs FFT")


def case_full_contact(nx, ny):
    """A flat punch whose face is the blanket: every patch in contact; dense against FFT."""
    def run():
        dense, problems = _dense_against_fft(
            lambda operator: build(flat_punch(nx, ny, length=4.0, width=4.0 * ny / nx, edge_elements="constant",
                                              solver={"method": "active-set", "operator": operator})), 1e-10)
        if dense.summary.normal.contact_patches != nx * ny:
            problems.append(f"{dense.summary.normal.contact_patches} of {nx * ny} patches in contact")
        return dense, f"{dense.summary.normal.contact_patches} of {nx * ny} patches in contact", problems
    return f"full contact: flat punch {nx}x{ny}", run


def case_roller_edges(slope, crown_radius):
    """A finite roller with singular edge elements (tilted, crowned): dense against FFT."""
    def run():
        dense, problems = _dense_against_fft(
            lambda operator: build(roller(16, 48, edge_elements="singular", slope=slope, crown_radius=crown_radius,
                                          solver={"method": "active-set", "operator": operator})), 1e-9)
        return dense, f"{dense.summary.normal.contact_patches} patches in contact", problems
    crown = "" if math.isinf(crown_radius) else f", crown {crown_radius:g} mm"
    return f"roller singular ends, slope {slope:g}{crown}", run


def case_two_ranks(kind):
    """The same scene on two ranks (mpiexec) against one: max pressure, approach and contact to 1e-10."""
    def run():
        alone = solve(TWO_RANK_SCENES[kind](), comm=COMM).summary.normal
        command = [mpi_launcher(), "-n", "2", sys.executable, "-m", "contactpetsc.stability", kind]
        completed = subprocess.run(command, capture_output=True, text=True, timeout=600, env=launch_environment())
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
    return f"2 ranks: {kind}", run


TWO_RANK_SCENES = {
    "hertz cg 64": lambda: scene(n=64, method="cg", operator="fft"),
    "hertz active set 48x31": lambda: scene(n=48, ny=31, method="active-set", operator="fft"),
    "sliding mu 0.5 at 120 deg": lambda: scene(n=32, rigid2=True, friction={
        "coefficient": 0.5, "sliding_direction": 120.0, "compare_frictionless": False}),
    "rough 64": lambda: build(rough_surface(64, 2e-3, radius_x=2000.0, radius_y=2000.0, force=2000.0,
                                            title="stress")),
    "roller singular 16x48": lambda: build(roller(16, 48, edge_elements="singular", solver={"operator": "fft"})),
    "nu -0.5": lambda: scene(n=48, nu=-0.5),
}


def cases(reduced):
    if reduced:
        grids, aspects, nus, loads = (4, 8, 32), (0.1, 10.0), (-0.9, 0.0, 0.4999), (1e-6, 1e-3, 10.0)
        mus, radii, rough_sizes, scales = (0.0, 1.0), (5.08, 5080.0), (64,), (1e-3, 1e3)
        sliding = ((0.5, 0.3, 120.0), (1.0, 0.0, 210.0), (2.0, 0.0, 300.0))
        offsets, swapped, symmetric, trimmed = ((10.0, "cg"),), ((24, 17, "cg"),), ((15, True),), ()
        spectra, units, full, rollers, ranks = (), (1000.0,), ((8, 8),), ((0.0003, math.inf),), ()
    else:
        grids = (4, 8, 12, 16, 24, 32, 48, 64, 96, 128, 256, 512, 1024)
        aspects = (0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 4.0, 5.0, 10.0)
        nus = (-0.9, -0.5, 0.0, 0.25, 0.4, 0.49, 0.4999)
        loads = (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0)
        mus, radii, rough_sizes = (0.0, 0.25, 0.5, 1.0), (0.0508, 0.508, 5.08, 50.8, 508.0, 5080.0, 50800.0), (64, 256)
        scales = (1e-3, 1e-2, 1e2, 1e3)
        sliding = tuple((mu, nu, direction) for mu in (0.1, 0.25, 0.5, 1.0, 2.0) for nu in (0.3, 0.0)
                        for direction in (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0))
        offsets = tuple((offset, method) for offset in (1e-3, 1.0, 10.0, 100.0, 1e3) for method in ("cg", "active-set"))
        swapped = tuple((nx, ny, method) for nx, ny in ((32, 24), (40, 17), (17, 40), (64, 48), (33, 20), (48, 31),
                                                        (20, 33))
                        for method in ("cg", "active-set"))
        symmetric = tuple((n, rigid2) for n in (16, 24, 31) for rigid2 in (False, True))
        trimmed = ((128, 24.0), (256, 30.0), (192, 40.0), (512, 20.0))
        spectra = tuple((rms, exponent, seed) for rms in (1e-3, 2e-3, 5e-3) for exponent in (1.2, 1.6, 2.0)
                        for seed in (1, 2))
        units, full = (1000.0, 1e-3), ((8, 8), (12, 6))
        rollers = ((0.0, math.inf), (0.0003, math.inf), (0.0006, math.inf), (0.001, math.inf), (0.0, 500.0),
                   (0.0003, 500.0), (0.0006, 500.0))
        ranks = tuple(TWO_RANK_SCENES)
    return ([case_grid(n) for n in grids] + [case_aspect(r) for r in aspects] + [case_poisson(v) for v in nus]
            + [case_load(f) for f in loads] + [case_edge()] + [case_full_contact(*shape) for shape in full]
            + [case_friction(m) for m in mus] + [case_curvature(r) for r in radii]
            + [case_rough(n) for n in rough_sizes] + [case_rough_spectrum(*spectrum) for spectrum in spectra]
            + [case_units(s) for s in scales] + [case_unit_system(unit) for unit in units]
            + [case_offset(*offset) for offset in offsets] + [case_swapped(*case) for case in swapped]
            + [case_symmetry(*case) for case in symmetric] + [case_trimmed(*case) for case in trimmed]
            + [case_roller_edges(*case) for case in rollers] + [case_sliding(*case) for case in sliding]
            + [case_two_ranks(kind) for kind in ranks])


def run_all(reduced=True, report=print):
    rows = []
    for name, run in cases(reduced):
        started = time.perf_counter()
        try:
            result, note, problems = run()
            status = "pass" if not problems else "FAIL"
            silent = bool(problems)  # the solve returned, and its answer is wrong
        except Exception as error:  # anything else is a failure of the suite (a loud one)
            result, note, problems, status = None, "", [f"{type(error).__name__}: {error}"], "FAIL"
            silent = False
        row = {"case": name, "status": status, "note": note, "problems": problems, "silent": silent,
               "time": time.perf_counter() - started}
        if result is not None:
            solved, residuals = result.summary.solve, result.summary.residuals
            row.update(method=solved.method, iterations=solved.iterations, load_error=result.summary.normal.load_error,
                       penetration=residuals.relative_penetration, complementarity=residuals.relative_complementarity,
                       min_pressure=residuals.min_pressure)
        rows.append(row)
        report(f"{status:4s}  {name:40s} {row['time']:6.2f} s  {note}  {'; '.join(problems)}")
    return rows


def condition_numbers(sizes):
    """cond(K1 F) of the dense matrix on the Hertz blanket, beside the error of the solve on it."""
    from .influence.dense import DenseInfluence

    rows = []
    for n in sizes:
        matrix = DenseInfluence(Grid(n, n, 10.16, 10.16), COMM, ContactKernel(2.76e-6)).local_rows()
        condition = float(np.linalg.cond(matrix))
        result = solve(scene(n=n, method="active-set", operator="dense"), comm=COMM)
        reference = result.summary.reference
        rows.append({"n": n, "condition": condition, "error_max_pressure": reference.error_max_pressure,
                     "error_pressure_l2": reference.error_pressure_l2,
                     "load_error": result.summary.normal.load_error,
                     "penetration": result.summary.residuals.relative_penetration})
    return rows


def markdown(rows, conditions, reduced):
    lines = ["# Numerical stability: the stress suite (generated by `scripts/stress.py`; cases in "
             "`contactpetsc/stability.py`)", "", f"**{tally_line(rows)}.**", "",
             f"{'Reduced' if reduced else 'Full'} suite, one process (the two-rank cases under mpiexec). Each case passes when its answer meets "
             "its checks (load error < 1e-10, p >= 0, relative penetration and p·gap < 1e-8, and its "
             "comparison: CG against active set to 1e-8, dense against FFT to 1e-10, rescaled lengths "
             "or another unit of length to 1e-9, the symmetry-reduced or trimmed solve against the whole "
             "blanket's, the axes swapped, absolute heights against relative ones, two ranks against one, "
             "or Hertz), or when it raises the clear error that is the right answer. A silent wrong answer "
             "is a failed check of a solve that returned.", "",
             "| case | status | method | iterations | load error | penetration | p·gap | note |",
             "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        def value(key, fmt):
            return format(row[key], fmt) if key in row else ""
        problems = ("; " + "; ".join(row["problems"])) if row["problems"] else ""
        lines.append(f"| {row['case']} | {row['status']} | {row.get('method', '')} | {value('iterations', 'd')} | "
                     f"{value('load_error', '.1e')} | {value('penetration', '.1e')} | "
                     f"{value('complementarity', '.1e')} | {row['note']}{problems} |")
    lines += ["", "## Condition number of the dense influence matrix", "",
              "The paper's patch coefficients on the Hertz blanket (10.16 mm square); the dense active-set "
              "solve on the same grid.", "",
              "| n x n | cond(K1 F) | error p0 vs Hertz | L2 error | load error | penetration |",
              "|---|---|---|---|---|---|"]
    for row in conditions:
        lines.append(f"| {row['n']} | {row['condition']:.3g} | {row['error_max_pressure']:.2e} | "
                     f"{row['error_pressure_l2']:.2e} | {row['load_error']:.1e} | {row['penetration']:.1e} |")
    return "\n".join(lines) + "\n"


def tally(rows):
    """``(cases, passed, failed, silent)``: silent wrong answers are failures where the solve returned."""
    failed = [row for row in rows if row["status"] != "pass"]
    return len(rows), len(rows) - len(failed), len(failed), sum(1 for row in failed if row["silent"])


def tally_line(rows):
    cases, passed, failed, silent = tally(rows)
    return f"{cases} cases: {passed} pass, {failed} fail; silent wrong answers: {silent}"


def _two_ranks_main(kind):
    """One of :data:`TWO_RANK_SCENES` on this job's ranks; rank 0 prints its summary scalars (JSON)."""
    comm = MPI.COMM_WORLD
    normal = solve(TWO_RANK_SCENES[kind](), comm=comm).summary.normal
    if comm.Get_rank() == 0:
        print(json.dumps({key: getattr(normal, key) for key in ("max_pressure", "approach", "total_load",
                                                         "contact_patches")}))


if __name__ == "__main__":
    _two_ranks_main(sys.argv[1])
