"""The result of a contact solve; every global reduction happens here.

Fields are the local rows of the blanket (shape ``(row_count, ny)``); the
scalar summary is reduced over all ranks when the result is built, so every
rank holds the same numbers.
"""

import dataclasses
import math
import warnings
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from .boundary import boundary_from_points, points_along_x, points_along_y
from .clusters import clusters
from .errors import ContactWarning
from .geometry import FiniteCylinderGap, QuadraticGap
from .hardness import plastic_patches
from .influence.transpose import Transpose
from .materials import (
    combined_poisson_ratio,
    combined_shear_modulus,
    contact_modulus,
    dundurs_beta,
    elastic_constant_k1,
    elastic_constant_k2,
)
from .reference import hertz_elliptic
from .slices import roller_summary, slice_summary
from .summary import (
    BoundaryFit,
    Constants,
    Discretization,
    EdgeExtrapolation,
    Ellipse,
    EndExtrapolation,
    FrictionSummary,
    NormalSummary,
    PlasticSummary,
    ReferenceErrors,
    Residuals,
    RollingSummary,
    RoughSummary,
    SolveSummary,
    StressIntensity,
    Summary,
    TangentialSummary,
)
from .surfaces import rms_slope

FIELD_UNITS = {
    "pressure": "MPa",
    "pressure_coefficient": "MPa",
    "displacement": "mm",
    "gap": "mm",
    "initial_gap": "mm",
    "contact": "1",
    "traction": "MPa",
    "traction_x": "MPa",
    "traction_y": "MPa",
    "stick": "1",
    "slip_x": "mm",
    "slip_y": "mm",
}
# in steady rolling the slip is per rolled distance (a velocity over the rolling speed), and q . s
# a power per rolling speed and area (N/mm^2)
ROLLING_FIELD_UNITS = {"slip_x": "1", "slip_y": "1", "power_density": "MPa"}
# rolling in full adhesion (Kalker's creep coefficients reported): at most this fraction of the
# contact's patches slips (the leading edge's, where the pressure vanishes and the linear theory's
# traction is singular, slip at any creepage)
FULL_ADHESION = 0.01


def field_units(scene):
    """Each field's unit for ``scene``'s results (name -> unit)."""
    return {**FIELD_UNITS, **(ROLLING_FIELD_UNITS if scene.friction.rolling else {})}


@dataclass
class Result:
    """Pressures, displacements and contact state of a solved scene.

    Attributes
    ----------
    fields : dict of numpy.ndarray
        ``pressure`` (MPa), ``displacement`` (surface approach ``u1z + u2z``
        of eq. (5), mm), ``initial_gap`` ``f`` and deformed ``gap`` ``e`` of
        eq. (5) (mm), ``contact`` (1 in contact, 0 not); local rows.  With
        singular edge elements also ``pressure_coefficient``, the ``p'`` of
        eq. (25), and ``pressure`` is ``p'`` times the weight at the patch
        centres.
    load_factors : numpy.ndarray
        Force per unit unknown on each local patch (mm^2): the patch areas,
        or eq. (29) with singular edge elements.
    approach : float
        ``delta``, mm.
    summary : Summary
        Reduced results, identical on every rank (see :func:`summarize` and
        :mod:`contactpetsc.summary`).
    steps : list of IterationRecord
    subsurface_volume : SubsurfaceVolume or None
        The layers of the stresses under the surface, when the scene asks
        for them with XDMF output and they are small enough to keep
        (:mod:`contactpetsc.subsurface`).
    states : list of dict or None
        A load history's fields at each state (``pressure`` and the
        tangential ones, local rows), when the scene asks for XDMF output:
        the time series ``<basename>_history.xdmf``.
    normal_summary : Summary or None
        The normal solve's summary before the analyses added their blocks
        and the warnings theirs: a warm start's base
        (``solve(scene, start=result)``).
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
    load_factors: object = None
    method: str = "active-set"
    summary: Summary = None
    boundary_points: object = None
    subsurface_volume: object = None
    states: list = None
    normal_summary: Summary = None
    column_peaks: object = None

    @property
    def unknown(self):
        """The solved-for field: ``p'`` with singular edge elements, else the pressure."""
        return self.fields.get("pressure_coefficient", self.fields["pressure"])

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
        """The global field ``name`` (shape ``(nx, ny, ...)``, float) on ``root``, None elsewhere.
        Collective."""
        return self.layout.gather(self.comm, np.asarray(self.fields[name], dtype=float), root)

    def allgather(self, name):
        """The global field ``name`` (float) on every rank. Collective."""
        return self.layout.allgather(self.comm, np.asarray(self.fields[name], dtype=float))


# relative closeness to the largest value below which two values are a tie (_extreme_location): the
# mirror points of a symmetric roller solved to rtol 1e-12 differed by more than 1e-12; 1e-9 is
# below any solve's accuracy
TIE = 1e-9


def _extreme_location(comm, values, x, y, near=None):
    """Largest value and its (x, y) over all ranks.

    Values within :data:`TIE` (relative) of the largest are ties (the mirror
    points of a symmetric scene, equal but for round-off): the first of them
    in the global row-major order is taken, or with ``near = (x, y)`` the one
    nearest to that point (then the first), so that the location does not
    depend on the last bits of the sums (another BLAS, FFT or rank count).
    """
    top = comm.allreduce(float(np.max(values, initial=-math.inf)), op=MPI.MAX)
    # (distance, rank, x, y): the smallest wins
    best = (
        math.inf,
        comm.Get_size(),
        math.nan,
        math.nan,
    )
    if values.size and math.isfinite(top):
        rows, cols = np.nonzero(values >= top - TIE * abs(top))
        if rows.size:
            k = 0
            distance = 0.0
            if near is not None:
                squared = (x[rows] - near[0]) ** 2 + (y[cols] - near[1]) ** 2
                k = int(np.argmin(squared))  # the first of the nearest (row-major order)
                distance = float(squared[k])
            best = (distance, comm.Get_rank(), float(x[rows[k]]), float(y[cols[k]]))
    # the ranks hold consecutive rows: among equally near ties the lowest rank's is the first
    best = min(comm.allgather(best))
    return top, best[2], best[3]


def _extent(comm, coordinates):
    low = comm.allreduce(float(np.min(coordinates, initial=math.inf)), op=MPI.MIN)
    high = comm.allreduce(float(np.max(coordinates, initial=-math.inf)), op=MPI.MAX)
    return low, high


def _loads(result):
    """Row and column sums of the patch loads (no full-size temporaries on a uniform blanket)."""
    grid, layout = result.grid, result.layout
    sides_x, sides_y = grid.sides_x[layout.rows], grid.sides_y
    if result.load_factors is None:
        unknown = result.unknown
        return sides_x * (unknown @ sides_y), sides_y * (sides_x @ unknown)
    loads = result.unknown * result.load_factors
    return loads.sum(axis=1), loads.sum(axis=0)


def _contact_summary(result):
    """Load, contact area, pressure centre and the extent of the contact patches. Collective."""
    comm, grid, layout = result.comm, result.grid, result.layout
    contact, x, y = result.contact, layout.local_x(), grid.y
    row_loads, column_loads = _loads(result)
    contact_area = (
        float(grid.sides_x[layout.rows] @ (contact @ grid.sides_y))
        if not grid.is_uniform
        else np.count_nonzero(contact) * grid.patch_area
    )
    sums = comm.allreduce(
        np.array(
            [
                row_loads.sum(),
                np.count_nonzero(contact),
                contact_area,
                row_loads @ x,
                column_loads @ y,
            ]
        ),
        op=MPI.SUM,
    )
    total_load, n_contact = sums[0], int(round(sums[1]))
    # the extent of the contact patches, edge to edge
    rows = np.arange(layout.row_start, layout.row_start + layout.row_count)
    in_row, in_column = contact.any(axis=1), contact.any(axis=0)
    x_low, x_high = _extent(
        comm, np.concatenate([grid.x_edges[rows[in_row]], grid.x_edges[rows[in_row] + 1]])
    )
    y_columns = np.flatnonzero(in_column)
    y_low, y_high = _extent(
        comm, np.concatenate([grid.y_edges[y_columns], grid.y_edges[y_columns + 1]])
    )
    normal_force = result.scene.normal_force
    return dict(
        total_load=total_load,
        normal_force=normal_force,
        load_error=abs(total_load - normal_force) / normal_force,
        contact_area=float(sums[2]),
        contact_patches=n_contact,
        semi_axis_x=0.5 * (x_high - x_low) if n_contact else 0.0,
        semi_axis_y=0.5 * (y_high - y_low) if n_contact else 0.0,
        contact_centre=[0.5 * (x_low + x_high), 0.5 * (y_low + y_high)]
        if n_contact
        else [math.nan] * 2,
        pressure_centre=[sums[3] / sums[0], sums[4] / sums[0]] if sums[0] > 0 else [math.nan] * 2,
    )


def _residual_summary(result, gap_scale, max_pressure):
    """Penetration, complementarity and the smallest pressure, reduced. Collective."""
    comm, pressure, gap = result.comm, result.fields["pressure"], result.fields["gap"]
    # at the hardness cap the surfaces may overlap (and not open): those patches are measured by
    # how far they open
    elastic = ~plastic_patches(result.scene, pressure, pressure.shape)
    penetration = comm.allreduce(
        max(-float(np.min(gap, where=elastic, initial=0.0)), 0.0), op=MPI.MAX
    )
    product = pressure * gap
    complementarity = comm.allreduce(
        max(
            float(np.max(product, where=elastic, initial=0.0)),
            -float(np.min(product, where=elastic, initial=0.0)),
        ),
        op=MPI.MAX,
    )
    del product
    contact = result.fields["contact"].astype(bool)
    contact_gap = comm.allreduce(
        max(
            float(np.max(np.abs(gap), where=contact & elastic, initial=0.0)),
            float(np.max(gap, where=~elastic, initial=0.0)),
        ),
        op=MPI.MAX,
    )
    return Residuals(
        min_pressure=comm.allreduce(float(np.min(pressure, initial=math.inf)), op=MPI.MIN),
        max_contact_gap=contact_gap,
        relative_contact_gap=contact_gap / gap_scale if gap_scale > 0 else 0.0,
        max_penetration=penetration,
        relative_penetration=penetration / gap_scale if gap_scale > 0 else 0.0,
        relative_complementarity=complementarity / (max_pressure * gap_scale)
        if gap_scale > 0
        else 0.0,
    )


def _method_summary(result):
    """What the method did: iterations, its counters, products, and where its time went."""
    steps, timings = result.steps, result.timings
    return SolveSummary(
        method=result.method,
        iterations=len(steps),
        active_set_iterations=len(steps) if result.method == "active-set" else 0,
        ksp_iterations=sum(step.counters.get("ksp_iterations", 0) for step in steps),
        ksp_iterations_per_step=[step.counters.get("ksp_iterations", 0) for step in steps],
        matvecs=timings.get("matvecs"),
        preconditioner_applications=timings.get("preconditioner_applications", 0),
        coarse_iterations=timings.get("coarse_iterations", []),
        start=timings.get("start"),
        inner_iterations=timings.get("inner_iterations"),
        fallback=timings.get("fallback"),
        symmetry=timings.get("symmetry"),
        trim=timings.get("trim"),
        operator=result.operator_name,
        fallback_used=result.fallback_used,
        wall_time=timings.get("total"),
        setup_time=timings.get("setup"),
        solve_time=timings.get("solve"),
    )


def summarize(result, gap_scale):
    """Reduce the :class:`~contactpetsc.summary.Summary` of ``result`` over its communicator.
    Collective.

    Parameters
    ----------
    gap_scale : float
        Length against which gap residuals are made relative (mm).
    """
    comm, grid = result.comm, result.grid
    max_pressure, max_x, max_y = _extreme_location(
        comm, result.fields["pressure"], result.layout.local_x(), grid.y
    )
    normal = NormalSummary(
        title=result.scene.title,
        max_pressure=max_pressure,
        max_pressure_location=[max_x, max_y],
        approach=result.approach,
        **_contact_summary(result),
    )
    discretization = Discretization(
        grid=[grid.nx, grid.ny],
        patch_size=[grid.patch_size_x, grid.patch_size_y],
        spacing=[grid.spacing_x, grid.spacing_y],
        edge_elements=result.scene.edge_elements,
        mpi_ranks=comm.Get_size(),
    )
    boundary = boundary_summary(result)
    slices = result.scene.output.slices
    return Summary(
        normal=normal,
        residuals=_residual_summary(result, gap_scale, max_pressure),
        solve=_method_summary(result),
        discretization=discretization,
        constants=constants(result.scene),
        contact_boundary=boundary,
        reference=reference_errors(result, normal, boundary),
        roller=roller_summary(result.scene),
        plastic=_plastic_summary(result),
        rough=_rough_summary(result) if result.grid.periodic else None,
        slices=slice_summary(result, _loads(result)[1]) if slices else None,
    )


def _plastic_summary(result):
    """The ``plastic`` block of a scene with a hardness (None without). Collective."""
    hardness = result.scene.solver.hardness
    if hardness is None:
        return None
    plastic = plastic_patches(result.scene, result.pressure, result.pressure.shape)
    grid, layout = result.grid, result.layout
    area = grid.sides_x[layout.rows][:, None] * grid.sides_y[None, :]
    count, plastic_area, load = result.comm.allreduce(
        np.array(
            [
                np.count_nonzero(plastic),
                float(np.sum(area, where=plastic)),
                float(np.sum(result.pressure * area, where=plastic)),
            ]
        ),
        op=MPI.SUM,
    )
    return PlasticSummary(
        hardness=hardness,
        plastic_patches=int(round(count)),
        plastic_area=float(plastic_area),
        plastic_load=float(load),
    )


# the gap histogram's bins out of contact (issue 29's rough block)
GAP_BINS = 20


def _rough_summary(result):
    """The ``rough`` block of a periodic contact. Collective."""
    comm, grid, scene = result.comm, result.grid, result.scene
    gap = np.where(result.contact, 0.0, np.maximum(result.fields["gap"], 0.0))
    area = grid.size_x * grid.size_y
    mean_pressure = scene.normal_force / area
    modulus = contact_modulus(scene.body1, scene.body2)
    top = comm.allreduce(float(np.max(gap, initial=0.0)), op=MPI.MAX)
    edges = np.linspace(0.0, top if top > 0 else 1.0, GAP_BINS + 1)
    counts = np.histogram(gap[~result.contact], bins=edges)[0].astype(np.int64)
    total = np.empty_like(counts)
    comm.Allreduce(counts, total, op=MPI.SUM)
    count, spots = clusters(result.contact, result.layout, comm, periodic=True)
    # the surface's spectral rms slope, from the initial gap (-h up to a constant)
    slope = rms_slope(result.fields["initial_gap"], grid, comm)
    return RoughSummary(
        relative_area=comm.allreduce(int(np.count_nonzero(result.contact))) / grid.size,
        mean_pressure_over_modulus=mean_pressure / modulus,
        rms_slope=slope,
        mean_pressure_over_slope=mean_pressure / (modulus * slope) if slope > 0.0 else None,
        mean_gap=comm.allreduce(float(gap.sum())) / grid.size,
        gap_bins=edges.tolist(),
        gap_counts=total.tolist(),
        clusters=count,
        largest_cluster=spots[0] if spots else 0,
    )


def constants(scene):
    """The elastic constants of ``scene``'s bodies (a :class:`~contactpetsc.summary.Constants`)."""
    body1, body2 = scene.body1, scene.body2
    return Constants(
        contact_modulus=contact_modulus(body1, body2),
        k1=elastic_constant_k1(body1, body2),
        k2=elastic_constant_k2(body1, body2, scene.friction.coefficient) + 0.0,  # not -0.0
        combined_shear_modulus=combined_shear_modulus(body1, body2),
        combined_poisson_ratio=combined_poisson_ratio(body1, body2),
        dundurs_beta=dundurs_beta(body1, body2),
    )


def boundary_summary(result):
    """Fit the contact boundary (eqs. (31)-(32)); the points go to ``result.boundary_points``.
    Collective.

    Each rank fits the lines along y through its own x-rows and the lines
    along x through its columns of the transposed pressure; only the points
    travel to rank 0, which fits the ellipse.  Returns a
    :class:`~contactpetsc.summary.BoundaryFit`, or None.
    """
    geometry = result.scene.geometry
    along_x = not getattr(geometry, "physical_edges_x", False)
    along_y = not getattr(geometry, "physical_edges_y", False)
    comm, grid, layout = result.comm, result.grid, result.layout
    fitted = None
    if along_x or along_y:
        rows = np.ascontiguousarray(result.fields["pressure"], dtype=float).reshape(
            layout.local_shape
        )
        empty = np.empty((0, 2))
        from_y = points_along_y(grid, rows, layout.row_start) if along_y else empty
        from_x = empty
        if along_x:
            transpose = Transpose(comm, grid.shape, dtype=np.float64)
            columns = transpose.rows_to_columns(rows, np.empty((grid.nx, transpose.col_count)))
            from_x = points_along_x(grid, columns, transpose.col_start)
        from_x, from_y = comm.gather(from_x, root=0), comm.gather(from_y, root=0)
        if comm.Get_rank() == 0:
            fitted = boundary_from_points(
                np.concatenate(from_x), np.concatenate(from_y), along_x, along_y
            )
        fitted = comm.bcast(fitted, root=0)
    if fitted is None:
        result.boundary_points = np.empty((0, 2))
        return None
    result.boundary_points = fitted["points"]
    ellipse = fitted["ellipse"]
    return BoundaryFit(
        semi_axis_x=fitted["semi_axis_x"],
        semi_axis_y=fitted["semi_axis_y"],
        ellipse=Ellipse(**ellipse) if ellipse is not None else None,
        point_count=len(result.boundary_points),
        method="eqs. (31)-(32) with N = 2 per run of contact; ellipse: least squares through the "
        "points",
    )


def reference_errors(result, normal, boundary):
    """Errors against the exact solution, when the scene has one (else None). Collective.

    ``normal`` and ``boundary``: this result's :class:`NormalSummary` and :class:`BoundaryFit`.
    """
    scene = result.scene
    geometry, offset = _elliptic_gap(scene.geometry)
    if geometry is None:
        return None
    coupled = elastic_constant_k2(scene.body1, scene.body2, scene.friction.coefficient) != 0.0
    if scene.friction.sliding and coupled:
        return None  # friction couples into the normal problem: Hertz is no longer exact
    exact = hertz_elliptic(
        geometry.curvature_x,
        geometry.curvature_y,
        scene.normal_force,
        contact_modulus(scene.body1, scene.body2),
    )
    if isinstance(scene.geometry, FiniteCylinderGap) and not _clear_of_the_ends(
        scene, geometry, exact
    ):
        return None  # the ends cut the ellipse: not Hertz's contact
    squares = _pressure_squares(result, geometry, exact)

    def relative(value, reference):
        return abs(value - reference) / abs(reference)

    ellipse = boundary.ellipse if boundary is not None else None
    approach = exact.approach + offset
    centre = [geometry.origin_x, geometry.origin_y]
    return ReferenceErrors(
        solution="hertz",
        max_pressure=exact.max_pressure,
        approach=approach,
        contact_area=exact.contact_area,
        semi_axis_x=exact.semi_axis_x,
        semi_axis_y=exact.semi_axis_y,
        centre=centre,
        error_centre=math.hypot(
            (normal.pressure_centre[0] - centre[0]) / exact.semi_axis_x,
            (normal.pressure_centre[1] - centre[1]) / exact.semi_axis_y,
        ),
        error_max_pressure=relative(normal.max_pressure, exact.max_pressure),
        error_approach=relative(normal.approach, approach),
        error_contact_area=relative(normal.contact_area, exact.contact_area),
        error_semi_axis_x=relative(normal.semi_axis_x, exact.semi_axis_x),
        error_semi_axis_y=relative(normal.semi_axis_y, exact.semi_axis_y),
        # undefined (None) when no patch centre lies inside the exact contact (a load far below the
        # grid's reach; the resolution check says so)
        error_pressure_l2=math.sqrt(squares[0] / squares[1]) if squares[1] > 0 else None,
        error_boundary_semi_axis_x=relative(ellipse.semi_axis_x, exact.semi_axis_x)
        if ellipse
        else None,
        error_boundary_semi_axis_y=relative(ellipse.semi_axis_y, exact.semi_axis_y)
        if ellipse
        else None,
    )


def _pressure_squares(result, quadratic, exact):
    """``[sum (p_exact - p)^2, sum p_exact^2]`` over the blanket (Hertz's pressure centred on the
    quadratic gap's origin). Collective."""
    x = result.layout.local_x()[:, None] - quadratic.origin_x
    y = result.grid.y[None, :] - quadratic.origin_y
    exact_pressure = np.ascontiguousarray(exact.pressure(x, y)).ravel()
    reference_square = float(np.dot(exact_pressure, exact_pressure))
    exact_pressure -= result.pressure.ravel()
    return result.comm.allreduce(
        np.array([float(np.dot(exact_pressure, exact_pressure)), reference_square]), op=MPI.SUM
    )


def _elliptic_gap(geometry):
    """``(QuadraticGap, offset)`` of a gap that is an elliptic paraboloid plus ``offset`` (mm): a
    quadratic gap curved both ways, or a roller with a circular crown (its tilt moving the
    centre), else ``(None, 0)``."""
    if isinstance(geometry, FiniteCylinderGap):
        return geometry.hertz_equivalent() or (None, 0.0)
    if isinstance(geometry, QuadraticGap) and geometry.curvature_x > 0 and geometry.curvature_y > 0:
        return geometry, 0.0
    return None, 0.0


def _clear_of_the_ends(scene, quadratic, exact):
    """Whether Hertz's ellipse of a crowned roller lies a patch or more inside its ends."""
    margin = scene.grid.patch_size_y
    return abs(quadratic.origin_y) + exact.semi_axis_y <= scene.geometry.half_length - margin


def add_friction(result, kernel, frictionless=None):
    """Add the sliding traction and its summary block to ``result``. Collective.

    The traction on body 2 is ``mu p`` along the sliding direction (the
    opposite acts on body 1); it is stored as a 3-vector per patch so that
    ParaView can draw glyphs.

    Parameters
    ----------
    kernel : ContactKernel
        The kernel that was solved with (for ``K2``).
    frictionless : Result, optional
        The same scene solved without friction: the shifts of the pressure
        centre and of the maximum pressure are reported against it.
    """
    friction = result.scene.friction
    cos_t, sin_t = friction.direction_vector
    traction = friction.coefficient * result.pressure
    result.fields["traction"] = np.stack(
        [traction * cos_t, traction * sin_t, np.zeros_like(traction)], axis=-1
    )
    normal = result.summary.normal
    total = friction.coefficient * normal.total_load
    shifts = {}
    if frictionless is not None:
        reference = frictionless.summary.normal
        shifts = dict(
            frictionless_max_pressure=reference.max_pressure,
            frictionless_max_pressure_location=reference.max_pressure_location,
            frictionless_pressure_centre=reference.pressure_centre,
            frictionless_approach=reference.approach,
            # from the frictionless maximum nearest to this one (a symmetric frictionless maximum is
            # a tie of mirror points, and its reported location only the first of them)
            max_pressure_shift=[
                a - b
                for a, b in zip(
                    normal.max_pressure_location,
                    _nearest_maximum(frictionless, normal),
                    strict=True,
                )
            ],
            pressure_centre_shift=[
                a - b
                for a, b in zip(normal.pressure_centre, reference.pressure_centre, strict=True)
            ],
        )
    block = FrictionSummary(
        coefficient=friction.coefficient,
        sliding_direction=friction.sliding_direction,
        k2=kernel.k2,
        k2_over_k1=kernel.k2 / kernel.k1,
        tangential_force=[total * cos_t, total * sin_t],
        tangential_force_magnitude=total,
        **shifts,
    )
    result.summary = dataclasses.replace(result.summary, friction=block)


def add_tangential(result, outcome, operator_name, elapsed, box=None):
    """Add the stick-slip traction (``outcome``, a
    :class:`~contactpetsc.solver.stick_slip.StickSlipOutcome`), its fields and its summary block
    to ``result``. Collective.

    Fields: ``traction`` (a 3-vector per patch for ParaView's glyphs), ``traction_x``,
    ``traction_y``, ``stick`` (1 where the patch sticks, 0 where it slips, NaN outside the
    contact) and the slip since the unloaded state, ``slip_x``, ``slip_y`` (mm, 0 where the patch
    sticks or is out of contact).  ``box``: the rows and columns ``(i0, i1, j0, j1)`` of the part
    of the blanket the tangential problem was solved on (None: the whole blanket).
    """
    result.fields.update(tangential_fields(result, outcome))
    block = tangential_summary(result, outcome, operator_name, elapsed, box)
    result.summary = dataclasses.replace(result.summary, tangential=block)
    _warn_of_the_check(result, block.displacement_check)
    warn_of_the_floor(result, outcome)


def warn_of_the_floor(result, outcome, state=None):
    """A warning (in the summary and a :class:`~contactpetsc.errors.ContactWarning`) when the
    stick-slip CG stopped at its rounding floor above its tolerance (``outcome.floor``; ``state``:
    the history's state, counted from 1)."""
    if outcome.floor is None:
        return
    where = "" if state is None else f" (history state {state})"
    message = (
        f"the stick-slip CG stopped at a residual of {outcome.floor:.2e}{where}, above "
        f"solver.rtol = {result.scene.solver.rtol:.1e}: its rounding floor allows no better "
        "here (a displacement measured afresh did not confirm the lagged one's convergence, "
        "twice); loosen solver.rtol to silence this"
    )
    result.summary = result.summary.with_warning(message)
    warnings.warn(message, ContactWarning, stacklevel=3)


def _warn_of_the_check(result, check):
    """A warning when the traction's displacement on another route disagrees."""
    if check is not None and not check.passed:
        result.summary = result.summary.with_warning(
            f"the traction's displacement recomputed by direct sums differs from the method's by "
            f"{check.value:.2e} of the largest displacement (limit {check.limit:.0e}): the "
            "tangential operator is suspect"
        )


def tangential_fields(result, outcome):
    """The fields of a stick-slip ``outcome`` at ``result``'s pressure (local rows; see
    :func:`add_tangential`). The components are views of the outcome's traction and slip (an
    embedded outcome's, made for the result: no second copy of them is held)."""
    shape = result.layout.local_shape
    traction = outcome.traction.reshape((2,) + shape)
    contact = (result.pressure > 0.0).reshape(shape)
    slip = outcome.slip.reshape((2,) + shape)
    return {
        "traction": np.stack([traction[0], traction[1], np.zeros(shape)], axis=-1),
        "traction_x": traction[0],
        "traction_y": traction[1],
        "stick": np.where(contact, outcome.stick.reshape(shape).astype(float), np.nan),
        "slip_x": slip[0],
        "slip_y": slip[1],
    }


def tangential_summary(result, outcome, operator_name, elapsed, box=None, control=None):
    """The :class:`~contactpetsc.summary.TangentialSummary` of ``outcome`` at ``result``'s
    pressure (``control``: ``"force"`` or ``"shift"``, default the scene's). Collective."""
    scene = result.scene
    common, _ = _traction_block(result, outcome, operator_name, elapsed, box)
    return TangentialSummary(
        **common,
        shift=[float(value) for value in outcome.shift],
        control=control or ("force" if scene.tangential.force is not None else "shift"),
        method=outcome.steps[-1].method if outcome.steps else "stick-slip cg",
        preconditioner_applications=outcome.preconditioner_applications,
        residual=outcome.steps[-1].residual if outcome.steps else 0.0,
        coarse_iterations=list(outcome.coarse_iterations),
    )


def _traction_block(result, outcome, operator_name, elapsed, box, extra=()):
    """The fields that a shift's block and rolling's share (the force, the stick and slip
    areas, the largest traction, the combined constants, the solve's cost and part), and the
    sums over the ranks of the local numbers ``extra``. Collective."""
    comm, shape = result.comm, result.layout.local_shape
    traction = outcome.traction.reshape((2,) + shape)
    contact = (result.pressure > 0.0).reshape(shape)
    stick = outcome.stick.reshape(shape)
    area = result.grid.patch_area
    local = [
        traction[0].sum(),
        traction[1].sum(),
        np.count_nonzero(stick),
        np.count_nonzero(contact & ~stick),
        *extra,
    ]
    sums = comm.allreduce(np.array(local, dtype=float), op=MPI.SUM)
    scene = result.scene
    body1, body2 = scene.body1, scene.body2
    common = dict(
        force=[float(sums[0] * area), float(sums[1] * area)],
        coefficient=scene.friction.coefficient,
        stick_area=float(sums[2] * area),
        slip_area=float(sums[3] * area),
        stick_patches=int(sums[2]),
        slip_patches=int(sums[3]),
        max_traction=comm.allreduce(
            float(np.max(np.hypot(traction[0], traction[1]), initial=0.0)), op=MPI.MAX
        ),
        shear_modulus=combined_shear_modulus(body1, body2),
        poisson_ratio=combined_poisson_ratio(body1, body2),
        operator=operator_name,
        iterations=len(outcome.steps),
        products=outcome.products,
        time=comm.allreduce(elapsed, op=MPI.MAX),
        part=None if box is None else [int(value) for value in box],
        part_patches=result.grid.size if box is None else (box[1] - box[0]) * (box[3] - box[2]),
        displacement_check=outcome.check,
        coupling=scene.friction.coupling,
        coupling_passes=None if outcome.coupling is None else outcome.coupling.passes,
        coupling_change=None if outcome.coupling is None else outcome.coupling.change,
    )
    return common, sums[4:]


def add_rolling(result, outcome, operator_name, elapsed, box=None):
    """Add steady rolling's traction (``outcome``, a
    :class:`~contactpetsc.solver.rolling.RollingOutcome`), its fields and its summary block to
    ``result``. Collective.

    Fields: those of :func:`add_tangential` (``slip_x``, ``slip_y`` the slip per rolled distance,
    dimensionless) and ``power_density``, ``q . s`` (MPa: W per m/s and mm^2).
    """
    fields = tangential_fields(result, outcome)
    fields["power_density"] = np.sum(outcome.traction * outcome.slip, axis=0).reshape(
        result.layout.local_shape
    )
    result.fields.update(fields)
    block = rolling_summary(result, outcome, operator_name, elapsed, box)
    result.summary = dataclasses.replace(result.summary, rolling=block)
    _warn_of_the_check(result, block.displacement_check)


def rolling_summary(result, outcome, operator_name, elapsed, box=None):
    """The :class:`~contactpetsc.summary.RollingSummary` of ``outcome`` at ``result``'s pressure.
    Collective."""
    shape = result.layout.local_shape
    traction = outcome.traction.reshape((2,) + shape)
    x, y = result.layout.local_x()[:, None], result.grid.y[None, :]
    local = ((x * traction[1] - y * traction[0]).sum(), np.sum(outcome.traction * outcome.slip))
    common, (moment, power) = _traction_block(result, outcome, operator_name, elapsed, box, local)
    area, rolling = result.grid.patch_area, result.scene.rolling
    patches = common["stick_patches"] + common["slip_patches"]
    return RollingSummary(
        **common,
        creepage=list(outcome.creepage),
        control="creepage" if rolling.force is None else "force",
        creepage_steps=outcome.creepage_steps,
        spin=rolling.spin,
        direction=rolling.direction,
        spin_moment=float(moment * area),
        frictional_power=float(power * area),
        method=outcome.steps[-1].method if outcome.steps else "semi-smooth newton",
        linear_iterations=outcome.linear_iterations,
        residual=outcome.residual,
        coarse_iterations=list(outcome.coarse_steps),
        creep_coefficients=_creep_coefficients(
            result,
            outcome.creepage,
            rolling.spin,
            common["force"],
            common["shear_modulus"],
            common["slip_patches"] / max(patches, 1),
        ),
    )


def _creep_coefficients(result, creepage, phi, force, shear, slipping):
    """Kalker's ``C11``, ``C22``, ``C23`` of a contact in full adhesion (``slipping``, the
    fraction of its patches that slip, at most ``FULL_ADHESION``; None otherwise, or with no
    creepage): ``c = sqrt(a b)`` with Hertz's semi-axes where the scene has them (the exact
    solution's: the measured extent is a patch coarse), else the contact's extent."""
    summary = result.summary
    axes = summary.reference if summary.reference is not None else summary.normal
    xi, eta = creepage
    if slipping > FULL_ADHESION or not (xi or eta or phi):
        return None
    if not axes.semi_axis_x or not axes.semi_axis_y:
        return None
    c = math.sqrt(axes.semi_axis_x * axes.semi_axis_y)
    coefficients = {}
    if xi:
        coefficients["C11"] = force[0] / (shear * c**2 * xi)
    if eta and not phi:
        coefficients["C22"] = force[1] / (shear * c**2 * eta)
    if phi and not eta:
        coefficients["C23"] = force[1] / (shear * c**3 * phi)
    coefficients["c"] = c
    coefficients["semi_axes"] = "hertz" if summary.reference is not None else "contact extent"
    return coefficients


def _nearest_maximum(frictionless, normal):
    """The location of the frictionless result's largest pressure (of its ties) nearest to
    ``normal``'s."""
    _, x, y = _extreme_location(
        frictionless.comm,
        frictionless.fields["pressure"],
        frictionless.layout.local_x(),
        frictionless.grid.y,
        near=normal.max_pressure_location,
    )
    return [x, y]


def edge_intensity(unknown, y, half_length):
    """Stress intensity factors at the ends ``y = -l`` and ``y = +l`` of each local x-row.

    With ``p = p' l / sqrt(l^2 - y^2)`` (eq. (25)), ``K = lim sqrt(2 pi r) p
    = p'(edge) sqrt(pi l)`` with ``r`` the distance to the edge.  ``p'`` at
    the edge is extrapolated linearly from the two outermost patch centres
    (clipped at 0: a row whose contact ends before the edge has ``K = 0``).
    Returns ``(lower, upper)``, MPa mm^0.5.
    """
    root = math.sqrt(math.pi * half_length)
    if unknown.shape[1] < 2:
        edge = unknown[:, 0]
        return edge * root, edge * root

    def extrapolate(first, second, y_first, y_second, y_edge):
        return first + (first - second) * (y_edge - y_first) / (y_first - y_second)

    lower = extrapolate(unknown[:, 0], unknown[:, 1], y[0], y[1], -half_length)
    upper = extrapolate(unknown[:, -1], unknown[:, -2], y[-1], y[-2], half_length)
    # a patch out of contact next to the edge means the row does not reach it
    lower = np.where(unknown[:, 0] > 0, np.maximum(lower, 0.0), 0.0)
    upper = np.where(unknown[:, -1] > 0, np.maximum(upper, 0.0), 0.0)
    return lower * root, upper * root


def add_edge_intensity(result, half_length):
    """Add the stress intensity factors along both roller ends to the summary. Collective."""
    lower, upper = edge_intensity(result.unknown, result.grid.y, half_length)
    lower, upper = (result.layout.allgather(result.comm, values) for values in (lower, upper))
    block = StressIntensity(
        units="MPa mm^0.5",
        definition="K(x) = lim sqrt(2 pi r) p at y = -l (lower) and y = +l (upper)",
        x=result.grid.x.tolist(),
        lower=lower.tolist(),
        upper=upper.tolist(),
        max_lower=float(lower.max()),
        max_upper=float(upper.max()),
    )
    result.summary = dataclasses.replace(result.summary, stress_intensity=block)


def _middle(values):
    """The value at the middle of an end (x = 0 on a centred blanket): the mean of the central
    row(s)."""
    count = len(values)
    return float(np.mean(values[(count - 1) // 2 : count // 2 + 1]))


def add_edge_extrapolation(result, coarser):
    """Richardson-extrapolate the stress intensity factors in the patch length along the axis.

    ``coarser`` are the same scene solved with ``ny / 2`` and ``ny / 4``
    patches along y (same blanket, same x-rows).  ``p'`` is piecewise
    constant, so ``K`` converges to first order in the patch length ``h``
    (docs/edge_study.md): ``K* = 2 K(h) - K(2h)`` removes that term and
    converges at second order (measured: orders 2.0 and 1.8 over ny 128 to
    1024).  Per end, at its middle: the three grids' ``K``, the observed
    order of ``K`` from them (``asymptotic`` when within 0.5 to 1.5 of the
    expected 1; None where the differences change sign), and the error
    estimate of ``K*``, ``|K*(h) - K*(2h)| / 3`` (order 2).  Rows whose
    contact does not reach the end (K = 0 on a grid) are not extrapolated.
    Not collective (uses the summaries).
    """
    intensity = result.summary.stress_intensity
    half, quarter = (coarse.summary.stress_intensity for coarse in coarser)
    ends = {}
    for end in ("lower", "upper"):
        fine, middle, coarse = (np.asarray(getattr(k, end)) for k in (intensity, half, quarter))
        reached = (fine > 0) & (middle > 0) & (coarse > 0)
        extrapolated = np.where(reached, 2.0 * fine - middle, fine)
        values = [_middle(v) for v in (fine, middle, coarse)]
        first, second = values[0] - values[1], values[1] - values[2]
        order = math.log2(second / first) if first != 0.0 and second / first > 0.0 else None
        previous = 2.0 * values[1] - values[2]
        ends[end] = extrapolated.tolist()
        ends[f"middle_{end}"] = EndExtrapolation(
            value=_middle(extrapolated),
            grids=values,
            observed_order_of_k=order,
            asymptotic=order is not None and 0.5 <= order <= 1.5,
            error_estimate=abs(_middle(extrapolated) - previous) / 3.0,
        )
    block = EdgeExtrapolation(
        method="Richardson, order 1 in the patch length along y, from patches_y, /2 and /4",
        patches_y=[result.grid.ny, coarser[0].grid.ny, coarser[1].grid.ny],
        **ends,
    )
    result.summary = dataclasses.replace(
        result.summary, stress_intensity=dataclasses.replace(intensity, extrapolated=block)
    )
