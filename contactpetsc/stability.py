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
import time

import numpy as np
from mpi4py import MPI

from .builders import RIGID, build, hertz, rough_surface
from .errors import BlanketTooSmallError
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
    s = result.summary
    problems = []
    if not s["load_error"] < 1e-10:
        problems.append(f"load error {s['load_error']:.1e}")
    if s["min_pressure"] < 0:
        problems.append(f"negative pressure {s['min_pressure']:.3e}")
    if not s["relative_penetration"] < 1e-8:
        problems.append(f"penetration {s['relative_penetration']:.1e}")
    if not s["relative_complementarity"] < 1e-8:
        problems.append(f"p*gap {s['relative_complementarity']:.1e}")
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
        reference = cg.summary["reference"]
        if n <= 256:
            active = solve(scene(n=n, size_x=size, method="active-set"), comm=COMM)
            problems += compare(cg, active, 1e-8, "CG vs active set")
            if n <= 32:
                problems += compare(solve(scene(n=n, size_x=size, method="active-set", operator="dense"), comm=COMM),
                                    active, 1e-10, "dense vs FFT")
        elif not reference["error_max_pressure"] < 2.0 / n ** 2 * 64:
            # beyond the active set's reach: the O(h^2) convergence to Hertz is the check
            problems.append(f"p0 error against Hertz {reference['error_max_pressure']:.1e}")
        return cg, f"p0 error {reference['error_max_pressure']:.1e}", problems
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
    error = result.summary["reference"]["error_max_pressure"]
    if not error < 5e-3:
        problems.append(f"p0 error against Hertz {error:.1e}")
    return result, f"{label}p0 error {error:.1e}", problems


def case_poisson(nu):
    return f"nu = {nu:g}", lambda: _against_hertz(scene(n=32, nu=nu))


def case_load(factor):
    def run():
        # above the nominal load the blanket grows with the contact (P^(1/3)); x 1000 on the nominal
        # blanket is the edge case below
        # 33 patches: the first contact point is a patch centre, so the smallest load touches one patch
        size = 10.16 * max(1.0, factor) ** (1 / 3)
        result = solve(scene(n=33, size_x=size, force=NOMINAL * factor), comm=COMM)
        problems = residual_checks(result)
        note = f"{result.summary['contact_patches']} patches in contact"
        problems += compare(result, solve(scene(n=33, size_x=size, force=NOMINAL * factor, method="active-set"),
                                          comm=COMM), 1e-8, "CG vs active set")
        if factor <= 1e-6 and result.summary["contact_patches"] != 1:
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
        shift = result.summary["pressure_centre"][0]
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
        problems += compare(fast, reference, 1e-8, f"{fast.summary['method']} vs active set")
        ratio = fast.summary["friction"]["k2_over_k1"]
        fallback = " (fallback)" if fast.summary["fallback"] else ""
        return fast, f"K2/K1 = {ratio:+.3f}, {fast.summary['iterations']} outer iterations{fallback}", problems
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


def cases(reduced):
    if reduced:
        grids, aspects, nus, loads = (4, 8, 32), (0.1, 10.0), (0.0, 0.4999), (1e-6, 1e-3, 10.0)
        mus, radii, rough_sizes, scales = (0.0, 1.0), (5.08, 5080.0), (64,), (1e-3, 1e3)
        sliding = ((0.5, 0.3, 120.0), (1.0, 0.0, 210.0), (2.0, 0.0, 300.0))
    else:
        grids, aspects, nus, loads = (4, 8, 16, 32, 64, 128, 256, 512, 1024), (0.1, 0.25, 1.0, 4.0, 10.0), \
            (0.0, 0.25, 0.4, 0.49, 0.4999), (1e-6, 1e-4, 1e-2, 1.0, 10.0, 100.0)
        mus, radii, rough_sizes, scales = (0.0, 0.25, 0.5, 1.0), (0.508, 5.08, 508.0, 50800.0), (64, 256), \
            (1e-3, 1e3)
        sliding = tuple((mu, nu, direction) for mu in (0.1, 0.5, 1.0, 2.0) for nu in (0.3, 0.0)
                        for direction in (30.0, 120.0, 210.0, 300.0))
    return ([case_grid(n) for n in grids] + [case_aspect(r) for r in aspects] + [case_poisson(v) for v in nus]
            + [case_load(f) for f in loads] + [case_edge()] + [case_friction(m) for m in mus]
            + [case_curvature(r) for r in radii] + [case_rough(n) for n in rough_sizes]
            + [case_units(s) for s in scales] + [case_sliding(*case) for case in sliding])


def run_all(reduced=True, report=print):
    rows = []
    for name, run in cases(reduced):
        started = time.perf_counter()
        try:
            result, note, problems = run()
            status = "pass" if not problems else "FAIL"
        except Exception as error:  # anything else is a failure of the suite
            result, note, problems, status = None, "", [f"{type(error).__name__}: {error}"], "FAIL"
        row = {"case": name, "status": status, "note": note, "problems": problems,
               "time": time.perf_counter() - started}
        if result is not None:
            s = result.summary
            row.update(method=s["method"], iterations=s["iterations"], load_error=s["load_error"],
                       penetration=s["relative_penetration"], complementarity=s["relative_complementarity"],
                       min_pressure=s["min_pressure"])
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
        reference = result.summary["reference"]
        rows.append({"n": n, "condition": condition, "error_max_pressure": reference["error_max_pressure"],
                     "error_pressure_l2": reference["error_pressure_l2"],
                     "load_error": result.summary["load_error"],
                     "penetration": result.summary["relative_penetration"]})
    return rows


def markdown(rows, conditions, reduced):
    lines = ["# Numerical stability: the stress suite (generated by `scripts/stress.py`; cases in "
             "`contactpetsc/stability.py`)", "",
             f"{'Reduced' if reduced else 'Full'} suite, one process. Each case passes when its answer meets "
             "its checks (load error < 1e-10, p >= 0, relative penetration and p·gap < 1e-8, and its "
             "comparison: CG against active set to 1e-8, dense against FFT to 1e-10, rescaled lengths "
             "to 1e-9, or Hertz), or when it raises the clear error that is the right answer.", "",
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
