"""The typed summary of a solve: one keyword-only dataclass per block, each with ``as_dict()``.

``summary.json`` is ``Summary.as_dict()`` (plus what the writer adds: the
versions, units and the iteration history).  Package code reads the blocks
by attribute (``result.summary.normal.max_pressure``,
``result.summary.friction.k2``); only :meth:`Block.as_dict` turns them into
the JSON's keys.  The four blocks that describe every solve (``normal``,
``residuals``, ``solve``, ``discretization``) are flattened into the JSON's
top level, as they always were; the others are nested under their field
name.  A field marked :data:`OPTIONAL` is left out of the JSON when it is
None (a key that only some scenes have); every other None is written as
``null``.

Blocks are frozen: a step that adds to the summary makes a new one with
:func:`dataclasses.replace` (``Summary.with_warning`` for a warning).
Not collective: everything here is already reduced.
"""

import dataclasses
from dataclasses import dataclass, field

# field metadata: left out of the JSON when None
OPTIONAL = {"optional": True}
# field metadata: the block's keys go into its parent's level
FLATTEN = {"flatten": True}


def _optional():
    return field(default=None, metadata=OPTIONAL)


def plain(value):
    """``value`` with every block turned into its dict and tuples into lists (for JSON)."""
    if isinstance(value, Block):
        return value.as_dict()
    if isinstance(value, dict):
        return {key: plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(item) for item in value]
    return value


class Block:
    """A summary block: ``as_dict()`` gives its JSON keys, in field order."""

    def as_dict(self):
        document = {}
        for item in dataclasses.fields(self):
            value = getattr(self, item.name)
            if item.metadata.get("flatten"):
                document.update(value.as_dict())
            elif not (value is None and item.metadata.get("optional")):
                document[item.name] = plain(value)
        return document


@dataclass(frozen=True, kw_only=True)
class NormalSummary(Block):
    """The normal contact: pressure, approach, load and extent (mm, N, MPa)."""

    title: str
    max_pressure: float
    max_pressure_location: list
    approach: float
    total_load: float
    normal_force: float
    load_error: float
    contact_area: float
    contact_patches: int
    semi_axis_x: float
    semi_axis_y: float
    contact_centre: list
    pressure_centre: list


@dataclass(frozen=True, kw_only=True)
class Residuals(Block):
    """How far the final state is from the contact conditions (relative to the largest
    displacement)."""

    min_pressure: float
    max_contact_gap: float
    relative_contact_gap: float
    max_penetration: float
    relative_penetration: float
    relative_complementarity: float


@dataclass(frozen=True, kw_only=True)
class FallbackDetails(Block):
    """The plan's method gave up and its fallback solved (``from`` is a keyword: ``source``
    here)."""

    source: str
    to: str
    reason: str

    def as_dict(self):
        return {"from": self.source, "to": self.to, "reason": self.reason}


@dataclass(frozen=True, kw_only=True)
class SymmetryDetails(Block):
    """The mirror reduction that was solved: its axes and unknowns of the whole blanket's
    patches."""

    axes: list
    unknowns: int
    patches: int


@dataclass(frozen=True, kw_only=True)
class TrimDetails(Block):
    """The trimmed part that was solved: its rows and columns of the blanket, and the bound's
    solve."""

    rows: list
    columns: list
    patches: int
    of: int
    approach_bound: float
    method: str
    operator: str


@dataclass(frozen=True, kw_only=True)
class SolveSummary(Block):
    """What the method did: iterations, products, the domain it solved on, and its times (s)."""

    method: str
    iterations: int
    active_set_iterations: int
    ksp_iterations: int
    ksp_iterations_per_step: list
    matvecs: int
    preconditioner_applications: int
    coarse_iterations: list
    start: str = None
    inner_iterations: int = None
    fallback: FallbackDetails = None
    symmetry: SymmetryDetails = None
    trim: TrimDetails = None
    operator: str
    fallback_used: bool
    wall_time: float
    setup_time: float
    solve_time: float


@dataclass(frozen=True, kw_only=True)
class Discretization(Block):
    """The blanket's patches and the ranks that solved."""

    grid: list
    patch_size: list
    spacing: list
    edge_elements: str
    mpi_ranks: int


@dataclass(frozen=True, kw_only=True)
class Ellipse(Block):
    """An axis-aligned ellipse fitted to the boundary points, with the RMS of the relative radial
    residual."""

    centre: list
    semi_axis_x: float
    semi_axis_y: float
    rms_residual: float


@dataclass(frozen=True, kw_only=True)
class BoundaryFit(Block):
    """The contact boundary of eqs. (31)-(32): half extents of its points and the fitted ellipse."""

    semi_axis_x: float
    semi_axis_y: float
    ellipse: Ellipse
    point_count: int
    method: str


@dataclass(frozen=True, kw_only=True)
class ReferenceErrors(Block):
    """The exact solution's values and the relative errors against it (Hertz's: of a quadratic
    gap, or of a crowned roller whose contact stays clear of its ends, issue 28)."""

    solution: str
    max_pressure: float
    approach: float
    contact_area: float
    semi_axis_x: float
    semi_axis_y: float
    error_max_pressure: float
    error_approach: float
    error_contact_area: float
    error_semi_axis_x: float
    error_semi_axis_y: float
    error_pressure_l2: float
    error_boundary_semi_axis_x: float = _optional()
    error_boundary_semi_axis_y: float = _optional()
    # the ellipse's centre (mm) and the pressure centre's distance from it in semi-axes
    centre: list = _optional()
    error_centre: float = _optional()


@dataclass(frozen=True, kw_only=True)
class PlanChoice(Block):
    choice: object
    reason: str


@dataclass(frozen=True, kw_only=True)
class PlanReport(Block):
    """Each choice of the plan with its reason, and the costly work skipped."""

    operator: PlanChoice
    preconditioner: PlanChoice
    method: PlanChoice
    fallback: PlanChoice
    symmetry: PlanChoice
    trim: PlanChoice
    frictionless_comparison: PlanChoice
    skipped: list
    tangential: PlanChoice = _optional()
    coupling: PlanChoice = _optional()


@dataclass(frozen=True, kw_only=True)
class Check(Block):
    value: float
    limit: float
    passed: bool


@dataclass(frozen=True, kw_only=True)
class RouteCheck(Check):
    """The method's final displacement against the one recomputed on ``route``
    (``solver/verify.py``): ``value`` is their largest difference relative to the largest
    displacement."""

    route: str


@dataclass(frozen=True, kw_only=True)
class Resolution(Block):
    """How many patches the contact spans: x-rows and y-columns with contact, patches in contact;
    ``passed`` when the fewer of rows and columns is at least ``limit``
    (``solver/checks.RESOLUTION_ACROSS``)."""

    rows: int
    columns: int
    patches: int
    limit: int
    passed: bool


@dataclass(frozen=True, kw_only=True)
class Checks(Block):
    """What the final state must satisfy (``solver/checks.py``); ``fallback_penetration`` after a
    fallback; ``displacement`` the method's displacement against an independent product
    (``solver/verify.py``), whose displacement ``penetration`` and ``contact_gap`` then measure."""

    penetration: Check
    contact_gap: Check
    load_error: Check
    min_pressure: Check
    displacement: RouteCheck = _optional()
    fallback_penetration: Check = _optional()
    resolution: Resolution = _optional()

    def items(self):
        """``(name, check)`` of the checks made, in order."""
        return [
            (item.name, getattr(self, item.name))
            for item in dataclasses.fields(self)
            if getattr(self, item.name) is not None
        ]


@dataclass(frozen=True, kw_only=True)
class FrictionSummary(Block):
    """Full sliding: the traction's force and, with the frictionless comparison, the shifts it
    causes."""

    coefficient: float
    sliding_direction: float
    k2: float
    k2_over_k1: float
    tangential_force: list
    tangential_force_magnitude: float
    frictionless_max_pressure: float = _optional()
    frictionless_max_pressure_location: list = _optional()
    frictionless_pressure_centre: list = _optional()
    frictionless_approach: float = _optional()
    max_pressure_shift: list = _optional()
    pressure_centre_shift: list = _optional()


@dataclass(frozen=True, kw_only=True)
class TangentialSummary(Block):
    """Stick and slip under a tangential load (``friction.regime = "shift"``): the force that body
    1 exerts on body 2 through the traction, the rigid shift of body 1 against body 2, the stick
    and slip areas, and how the tangential problem was solved."""

    force: list
    shift: list
    control: str
    coefficient: float
    coupling: str
    stick_area: float
    slip_area: float
    stick_patches: int
    slip_patches: int
    max_traction: float
    shear_modulus: float
    poisson_ratio: float
    method: str
    operator: str
    iterations: int
    products: int
    preconditioner_applications: int
    residual: float
    time: float
    coarse_iterations: list
    part_patches: int
    # the rows and columns [i0, i1, j0, j1] of the contact's box it was solved on
    part: list = _optional()
    # the traction's displacement recomputed by direct sums against the method's product
    displacement_check: RouteCheck = _optional()
    # fully coupled (the Panagiotopoulos process): its passes and the last one's relative change
    coupling_passes: int = _optional()
    coupling_change: float = _optional()


@dataclass(frozen=True, kw_only=True)
class RollingSummary(Block):
    """Steady rolling (``friction.regime = "rolling"``): the creepages (given under
    ``control = "creepage"``, found for the force given under ``"force"``, in
    ``creepage_steps`` Newton steps) and spin, the creep force and spin moment that body 1
    exerts on body 2 through the traction, the stick and slip areas, the frictional power per
    rolling speed (``sum q . s dA``, N: W per m/s) and how the problem was solved.
    ``creep_coefficients`` in full adhesion (at most 1 % of the contact's patches slip: those
    at the leading edge, where the pressure vanishes; Kalker's linear theory):
    ``C11 = Fx / (G c^2 xi)``, ``C22 = Fy / (G c^2 eta)`` (no spin), ``C23 = Fy / (G c^3 phi)``
    (no lateral creepage), ``c = sqrt(a b)`` with the contact's semi-axes; the force on body 2
    is minus Kalker's on body 1, so these are his table's values."""

    creepage: list
    control: str
    creepage_steps: int
    spin: float
    direction: float
    force: list
    spin_moment: float
    coefficient: float
    stick_area: float
    slip_area: float
    stick_patches: int
    slip_patches: int
    max_traction: float
    frictional_power: float
    shear_modulus: float
    poisson_ratio: float
    method: str
    operator: str
    iterations: int
    products: int
    linear_iterations: int
    residual: float
    time: float
    coarse_iterations: list
    part_patches: int
    creep_coefficients: dict = _optional()
    part: list = _optional()
    displacement_check: RouteCheck = _optional()
    coupling: str = _optional()
    coupling_passes: int = _optional()
    coupling_change: float = _optional()


@dataclass(frozen=True, kw_only=True)
class HistoryStepSummary(Block):
    """One state of a load history: its normal problem's numbers, the energy its slip dissipated
    (``sum q . s dA`` with the step's slip ``s``, N mm) and its tangential block."""

    step: int
    normal_force: float
    approach: float
    max_pressure: float
    dissipated_energy: float
    tangential: TangentialSummary


@dataclass(frozen=True, kw_only=True)
class EndExtrapolation(Block):
    """An end's stress intensity at its middle: the three grids, the observed order, the
    estimate."""

    value: float
    grids: list
    observed_order_of_k: float
    asymptotic: bool
    error_estimate: float


@dataclass(frozen=True, kw_only=True)
class EdgeExtrapolation(Block):
    method: str
    patches_y: list
    lower: list
    middle_lower: EndExtrapolation
    upper: list
    middle_upper: EndExtrapolation


@dataclass(frozen=True, kw_only=True)
class StressIntensity(Block):
    """The stress intensity factors along both roller ends (MPa mm^0.5)."""

    units: str
    definition: str
    x: list
    lower: list
    upper: list
    max_lower: float
    max_upper: float
    extrapolated: EdgeExtrapolation = _optional()


@dataclass(frozen=True, kw_only=True)
class SlopeTrial(Block):
    slope: float
    end_measure: float
    end_in_contact: bool
    recession: float
    approach: float


@dataclass(frozen=True, kw_only=True)
class CriticalSlope(Block):
    """The slope at which the end ``y = +l`` unloads, with its bracket and trials."""

    value: float
    bracket: list
    rtol: float
    trials: list
    unloaded_end: str
    end_measure: str
    operators_built: int = _optional()


@dataclass(frozen=True, kw_only=True)
class RangeLocation(Block):
    y: float
    z: float


@dataclass(frozen=True, kw_only=True)
class SubsurfaceMaximum(Block):
    """A derived field's extreme with its location ``(x, y, z)`` (mm)."""

    value: float
    location: list
    range_along_x: float = _optional()
    range_location: RangeLocation = _optional()


@dataclass(frozen=True, kw_only=True)
class SubsurfaceSummary(Block):
    """The stresses under the surface: the layers computed and each tracked field's extreme."""

    body: int
    poisson_ratio: float
    shear_traction_per_pressure: list
    layers: int
    spacing: str
    depths: list
    fields: list
    maxima: dict
    time: float
    time_per_layer: float
    transforms_per_layer: int
    pressure_model: str


@dataclass(frozen=True, kw_only=True)
class Constants(Block):
    """The elastic constants the solve used (``materials.py``): ``E*`` (MPa), ``K1 = 1/(pi E*)`` and
    ``K2`` (1/MPa, eqs. (9), (19)), Kalker's combined ``G`` (MPa) and ``nu``, Dundurs' ``beta``."""

    contact_modulus: float
    k1: float
    k2: float
    combined_shear_modulus: float
    combined_poisson_ratio: float
    dundurs_beta: float


@dataclass(frozen=True, kw_only=True)
class RollerSummary(Block):
    """What a roller scene (``geometry.type = "cylinder"``) was (issue 28): its crown profile and
    largest drop (mm), the relative radius across the contact line at mid-length with the
    raceway's curvature in it (mm), the raceway, and the approximation of the bodies."""

    profile: str
    max_drop: float
    relative_radius: float
    raceway: str = _optional()
    raceway_diameter: float = _optional()
    approximation: str


@dataclass(frozen=True, kw_only=True)
class IsoSliceModel(Block):
    """ISO/TS 16281's slice model of the same roller, profile, tilt and load: slice loads
    ``c_k delta_k^(10/9)`` (N) with ``c_k = 35948 L_we^(8/9) w_k / L_we`` (``c_s`` for equal
    slices), ``delta_k`` the approach less the slice's drop and tilt; its Hertz line-contact peak
    pressures (MPa); its approach (mm) and edge stress ratio."""

    load: list
    load_per_length: list
    max_pressure: list
    approach: float
    edge_stress_ratio: float
    constant: float


@dataclass(frozen=True, kw_only=True)
class SlicesSummary(Block):
    """The roller cut into ``count`` slices along its axis (issue 28): each slice's centre ``y``
    and width along the axis ``length`` (mm), its load (N) and load per length (N/mm), its
    largest pressure (MPa), its contact width across the axis (mm, 0 where it carries no load),
    whether it carries load; the loaded length (mm, the slices' columns in contact), the edge
    stress ratio (the larger end slice's peak over the mid-length peak), and ISO/TS 16281's model
    beside them."""

    count: int
    y: list
    length: list
    load: list
    load_per_length: list
    max_pressure: list
    width: list
    loaded: list
    loaded_length: float
    edge_stress_ratio: float
    iso: IsoSliceModel


@dataclass(frozen=True, kw_only=True)
class PlasticSummary(Block):
    """The patches at the hardness cap ``p = H`` (issue 29): their count, area (mm^2) and load
    (N), the hardness (MPa)."""

    hardness: float
    plastic_patches: int
    plastic_area: float
    plastic_load: float


@dataclass(frozen=True, kw_only=True)
class RoughSummary(Block):
    """A periodic contact's quantities (issue 29): the relative contact area, the surface's
    spectral rms slope ``h'_rms`` (``surfaces.rms_slope``, of the initial gap), the mean pressure
    over E* and over E* h'_rms (None for a flat surface), the mean gap
    (mm, over the blanket, 0 in contact), the histogram of the gap out of contact (``gap_bins``
    edges, mm, and ``gap_counts``), the contact clusters (patches joined through their sides and
    across the period) and the largest's patches."""

    relative_area: float
    mean_pressure_over_modulus: float
    rms_slope: float
    mean_pressure_over_slope: float = _optional()
    mean_gap: float
    gap_bins: list
    gap_counts: list
    clusters: int
    largest_cluster: int


@dataclass(frozen=True, kw_only=True)
class MemorySummary(Block):
    """The memory a rank was estimated to need before the solve (``memory.estimate``), bytes: the
    process and each stage (``solve``, ``comparison``, ``extrapolation``, ``subsurface``,
    ``output``); the peak is the process and the largest stage; ``fallback`` the process and the
    fallback method's set, checked before the fallback starts."""

    estimate: float
    process: float
    peak_stage: str
    stages: dict
    fallback: float = _optional()


@dataclass(frozen=True, kw_only=True)
class Summary(Block):
    """Everything reduced of one solve, the same on every rank."""

    normal: NormalSummary = field(metadata=FLATTEN)
    residuals: Residuals = field(metadata=FLATTEN)
    solve: SolveSummary = field(metadata=FLATTEN)
    discretization: Discretization = field(metadata=FLATTEN)
    constants: Constants = _optional()
    contact_boundary: BoundaryFit = None
    reference: ReferenceErrors = None
    plan: PlanReport = _optional()
    stress_intensity: StressIntensity = _optional()
    checks: Checks = _optional()
    warnings: tuple = ()
    # what stopped the run after its solve (the contact on the blanket's edge)
    error: str = _optional()
    friction: FrictionSummary = _optional()
    tangential: TangentialSummary = _optional()
    rolling: RollingSummary = _optional()
    history: list = _optional()
    critical_slope: CriticalSlope = _optional()
    subsurface: SubsurfaceSummary = _optional()
    memory: MemorySummary = _optional()
    roller: RollerSummary = _optional()
    plastic: PlasticSummary = _optional()
    rough: RoughSummary = _optional()
    slices: SlicesSummary = _optional()

    def with_warning(self, message):
        """This summary with one more warning."""
        return dataclasses.replace(self, warnings=self.warnings + (message,))

    def as_dict(self):
        document = super().as_dict()
        if not self.warnings:
            del document["warnings"]  # only a run that warned has the key
        return document
