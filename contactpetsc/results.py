"""The result of a contact solve; every global reduction happens here.

Fields are the local rows of the blanket (shape ``(row_count, ny)``); the
scalar summary is reduced over all ranks when the result is built, so every
rank holds the same numbers.
"""
import math
from dataclasses import dataclass, field

import numpy as np
from mpi4py import MPI

from .geometry import QuadraticGap
from .materials import contact_modulus
from .reference import hertz_elliptic

FIELD_UNITS = {
    "pressure": "MPa",
    "displacement": "mm",
    "gap": "mm",
    "initial_gap": "mm",
    "contact": "1",
}


@dataclass
class Result:
    """Pressures, displacements and contact state of a solved scene.

    Attributes
    ----------
    fields : dict of numpy.ndarray
        ``pressure`` (MPa), ``displacement`` (surface approach ``u1z + u2z``
        of eq. (5), mm), ``initial_gap`` ``f`` and deformed ``gap`` ``e`` of
        eq. (5) (mm), ``contact`` (1 in contact, 0 not); local rows.
    approach : float
        ``delta``, mm.
    summary : dict
        Reduced scalars, identical on every rank (see :func:`summarize`).
    steps : list of StepRecord
    """

    scene: object
    layout: object
    comm: object
    fields: dict
    approach: float
    steps: list
    timings: dict
    operator_name: str
    fallback_used: bool = False
    summary: dict = field(default_factory=dict)

    @property
    def grid(self):
        return self.layout.grid

    @property
    def pressure(self):
        return self.fields["pressure"]

    @property
    def contact(self):
        return self.fields["contact"].astype(bool)

    def gather(self, name, root=0):
        """The global field ``name`` (shape ``(nx, ny)``) on ``root``, None elsewhere. Collective."""
        local = np.ascontiguousarray(self.fields[name], dtype=float).ravel()
        counts = self.layout.counts()
        whole = np.empty(self.grid.size) if self.comm.Get_rank() == root else None
        self.comm.Gatherv(local, (whole, counts) if whole is not None else None, root=root)
        return None if whole is None else whole.reshape(self.grid.shape)

    def allgather(self, name):
        """The global field ``name`` on every rank. Collective."""
        local = np.ascontiguousarray(self.fields[name], dtype=float).ravel()
        whole = np.empty(self.grid.size)
        self.comm.Allgatherv(local, (whole, self.layout.counts()))
        return whole.reshape(self.grid.shape)


def _extreme_location(comm, values, x, y):
    """Largest value and its (x, y) over all ranks; ties go to the lowest rank."""
    if values.size:
        index = np.unravel_index(int(np.argmax(values)), values.shape)
        local = (float(values[index]), -comm.Get_rank(), float(x[index[0]]), float(y[index[1]]))
    else:
        local = (-math.inf, -comm.Get_rank(), math.nan, math.nan)
    best = max(comm.allgather(local))
    return best[0], best[2], best[3]


def _extent(comm, coordinates):
    low = comm.allreduce(float(np.min(coordinates, initial=math.inf)), op=MPI.MIN)
    high = comm.allreduce(float(np.max(coordinates, initial=-math.inf)), op=MPI.MAX)
    return low, high


def summarize(result, gap_scale):
    """Reduce the scalar summary of ``result`` over its communicator. Collective.

    Parameters
    ----------
    gap_scale : float
        Length against which gap residuals are made relative (mm).
    """
    comm, grid, layout = result.comm, result.grid, result.layout
    pressure, gap, contact = result.fields["pressure"], result.fields["gap"], result.contact
    x, y = layout.local_x(), grid.y
    max_pressure, max_x, max_y = _extreme_location(comm, pressure, x, y)
    sums = comm.allreduce(np.array([pressure.sum(), np.count_nonzero(contact)], dtype=float), op=MPI.SUM)
    total_load = sums[0] * grid.patch_area
    n_contact = int(round(sums[1]))
    xs = np.broadcast_to(x[:, None], pressure.shape)[contact]
    ys = np.broadcast_to(y[None, :], pressure.shape)[contact]
    x_low, x_high = _extent(comm, xs)
    y_low, y_high = _extent(comm, ys)
    penetration = comm.allreduce(float(np.max(-gap, initial=0.0)), op=MPI.MAX)
    complementarity = comm.allreduce(float(np.max(np.abs(pressure * gap), initial=0.0)), op=MPI.MAX)
    min_pressure = comm.allreduce(float(np.min(pressure, initial=math.inf)), op=MPI.MIN)
    normal_force = result.scene.normal_force
    ksp_iterations = sum(step.ksp_iterations for step in result.steps)
    summary = {
        "title": result.scene.title,
        "max_pressure": max_pressure,
        "max_pressure_location": [max_x, max_y],
        "approach": result.approach,
        "total_load": total_load,
        "normal_force": normal_force,
        "load_error": abs(total_load - normal_force) / normal_force,
        "contact_area": n_contact * grid.patch_area,
        "contact_patches": n_contact,
        "semi_axis_x": 0.5 * (x_high - x_low) + grid.half_x if n_contact else 0.0,
        "semi_axis_y": 0.5 * (y_high - y_low) + grid.half_y if n_contact else 0.0,
        "contact_centre": [0.5 * (x_low + x_high), 0.5 * (y_low + y_high)] if n_contact else [math.nan] * 2,
        "min_pressure": min_pressure,
        "max_penetration": penetration,
        "relative_penetration": penetration / gap_scale if gap_scale > 0 else 0.0,
        "relative_complementarity": complementarity / (max_pressure * gap_scale) if gap_scale > 0 else 0.0,
        "active_set_iterations": len(result.steps),
        "ksp_iterations": ksp_iterations,
        "ksp_iterations_per_step": [step.ksp_iterations for step in result.steps],
        "matvecs": result.timings.get("matvecs"),
        "operator": result.operator_name,
        "grid": [grid.nx, grid.ny],
        "patch_size": [grid.patch_size_x, grid.patch_size_y],
        "fallback_used": result.fallback_used,
        "mpi_ranks": comm.Get_size(),
        "wall_time": result.timings.get("total"),
        "setup_time": result.timings.get("setup"),
        "solve_time": result.timings.get("solve"),
    }
    summary["reference"] = reference_errors(result, summary)
    return summary


def reference_errors(result, summary):
    """Errors against the exact solution, when the scene has one (else None). Collective."""
    scene = result.scene
    geometry = scene.geometry
    if not (isinstance(geometry, QuadraticGap) and geometry.curvature_x > 0 and geometry.curvature_y > 0):
        return None
    exact = hertz_elliptic(geometry.curvature_x, geometry.curvature_y, scene.normal_force,
                           contact_modulus(scene.body1, scene.body2))
    x = result.layout.local_x()[:, None] - geometry.origin_x
    y = result.grid.y[None, :] - geometry.origin_y
    exact_pressure = exact.pressure(x, y)
    squares = result.comm.allreduce(
        np.array([np.sum((result.pressure - exact_pressure) ** 2), np.sum(exact_pressure ** 2)]), op=MPI.SUM)

    def relative(value, reference):
        return abs(value - reference) / abs(reference)

    return {
        "solution": "hertz",
        "max_pressure": exact.max_pressure,
        "approach": exact.approach,
        "contact_area": exact.contact_area,
        "semi_axis_x": exact.semi_axis_x,
        "semi_axis_y": exact.semi_axis_y,
        "error_max_pressure": relative(summary["max_pressure"], exact.max_pressure),
        "error_approach": relative(summary["approach"], exact.approach),
        "error_contact_area": relative(summary["contact_area"], exact.contact_area),
        "error_semi_axis_x": relative(summary["semi_axis_x"], exact.semi_axis_x),
        "error_semi_axis_y": relative(summary["semi_axis_y"], exact.semi_axis_y),
        "error_pressure_l2": math.sqrt(squares[0] / squares[1]),
    }
