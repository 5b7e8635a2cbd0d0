"""Read and validate a scene file (TOML) into frozen dataclasses.

A scene describes one contact problem: the gap between the bodies, the two
materials, the load, the blanket, the solver and the outputs.  Units are mm,
N and MPa throughout (see README, "Units").  Every field is checked; a bad one
raises :class:`~contactpetsc.errors.SceneError` naming the field and what is
allowed.  Under MPI rank 0 reads the files and broadcasts their bytes, so all
ranks validate the same input and fail together.
"""

import dataclasses
import difflib
import importlib.util
import math
import os
import tomllib
from dataclasses import dataclass, field

import numpy as np

from .errors import SceneError
from .geometry import FiniteCylinderGap, FlatPunchGap, HeightMapGap, QuadraticGap
from .grid import SPACINGS, Grid
from .materials import Material, elastic_constant_k2
from .option_rules import scene_option_problem
from .periodic_scene import check_periodic, read_influence, read_self_affine, read_sinusoid
from .plan import METHOD_NAMES, cg_unavailable, resolve_operator
from .roller_scene import read_cylinder

OPERATORS = ("auto", "dense", "fft")
LINEAR_SOLVERS = ("gmres", "direct")
PRECONDITIONERS = ("auto", "fourier", "none")
EDGE_ELEMENTS = ("constant", "singular")
SYMMETRY = ("auto", "none")
METHODS = ("auto", *METHOD_NAMES)
EDGE_POLICIES = ("error", "warn")
RESOLUTION_POLICIES = ("warn", "error")
FORMATS = ("xdmf", "vtk", "summary", "boundary", "png")
# friction.regime: full sliding (the paper's) or stick and slip under a tangential load
REGIMES = ("sliding", "shift", "rolling")
# friction.coupling of dissimilar bodies under a shift: both ways (the Panagiotopoulos process),
# the pressure's tangential displacement alone (Goodman's approximation), or neither
COUPLINGS = ("full", "goodman", "decoupled")
# the picture (contact.png) is drawn with matplotlib: written by default where it is installed
HAS_MATPLOTLIB = importlib.util.find_spec("matplotlib") is not None
DEFAULT_FORMATS = FORMATS if HAS_MATPLOTLIB else tuple(name for name in FORMATS if name != "png")
FIELDS = (
    "pressure",
    "pressure_coefficient",
    "displacement",
    "gap",
    "initial_gap",
    "contact",
    "traction",
    # regime = "shift": the traction's components, stick (1) or slip (0) in the contact, the slip
    "traction_x",
    "traction_y",
    "stick",
    "slip_x",
    "slip_y",
    # regime = "rolling": q . s, the frictional power per rolling speed and area
    "power_density",
)
HEIGHT_MAP_SUFFIXES = (".npy", ".txt", ".csv", ".dat")
SUBSURFACE_FIELDS = (
    "von_mises",
    "tresca",
    "max_shear",
    "principal",
    "hydrostatic",
    "orthogonal_shear",
    "stress",
)
SUBSURFACE_SPACINGS = ("uniform", "geometric")
# how alike a key must be to a known one to be named as its misspelling (difflib's ratio)
SPELLING_CUTOFF = 0.8


@dataclass(frozen=True)
class SolverSettings:
    """How to solve (see README, "Solver")."""

    method: str = "auto"
    operator: str = "auto"
    linear_solver: str = "gmres"
    preconditioner: str = "auto"
    rtol: float = 1e-12
    max_linear_iterations: int = 5000
    gmres_restart: int = 200
    max_active_set_iterations: int = 100
    max_cg_iterations: int = 2000
    symmetry: str = "auto"
    trim: str = "auto"
    gap_tolerance: float = 1e-9
    on_edge_contact: str = "error"
    on_underresolved: str = "warn"
    petsc_options: dict = field(default_factory=dict)
    # the interface's hardness H (MPa, p <= H: elastic-perfectly plastic), from materials.hardness
    # (issue 29): the constrained CG's box constraint
    hardness: float = None


@dataclass(frozen=True)
class Friction:
    """Coulomb friction: full sliding (paper, eqs. (17)-(24)) or stick and slip under a tangential
    load (``regime = "shift"``, issue 26).

    Sliding: a shear traction ``coefficient * p`` acts on body 2 in the
    direction ``sliding_direction`` (degrees from +x in the contact plane:
    the direction in which body 1 slides over body 2), and the opposite one
    on body 1.  Shift: the traction follows from the ``[tangential]`` load
    (:class:`Tangential`), ``|q| <= coefficient * p`` on every patch;
    ``coupling`` says how the normal and tangential problems of dissimilar bodies act on each
    other: both ways (``"full"``), the pressure's tangential displacement alone (``"goodman"``,
    Goodman's approximation, CONTACT's "Johnson process"), or not at all (``"decoupled"``).
    """

    coefficient: float = 0.0
    sliding_direction: float = 0.0
    compare_frictionless: bool = True
    regime: str = "sliding"
    coupling: str = "full"

    @property
    def sliding(self):
        """True for full sliding with a friction coefficient (the traction ``mu p`` couples into
        the normal problem)."""
        return self.coefficient > 0.0 and self.regime == "sliding"

    @property
    def shift(self):
        """True for stick and slip under a tangential load."""
        return self.regime == "shift"

    @property
    def rolling(self):
        """True for steady rolling with creepage and spin (``[rolling]``, issue 27)."""
        return self.regime == "rolling"

    @property
    def direction_vector(self):
        angle = math.radians(self.sliding_direction)
        cos_t, sin_t = math.cos(angle), math.sin(angle)
        # exact zeros on the axes, so that 0/90/180/270 degrees use one Cerruti term
        return (0.0 if abs(cos_t) < 1e-15 else cos_t, 0.0 if abs(sin_t) < 1e-15 else sin_t)


@dataclass(frozen=True)
class Tangential:
    """The tangential load of a stationary contact (``[tangential]``, with ``friction.regime =
    "shift"``): the force ``(F_x, F_y)`` (N) that body 1 exerts on body 2, or the rigid shift
    ``(W_x, W_y)`` (mm) of body 1 against body 2 (the relative displacement of their distant
    points); one of the two.  A positive force gives a positive shift."""

    force: tuple = None
    shift: tuple = None


@dataclass(frozen=True)
class Rolling:
    """Steady rolling (``[rolling]``, with ``friction.regime = "rolling"``): along +x
    (``direction`` 0 degrees), with the creepages ``(xi, eta)`` of body 1 against body 2
    (dimensionless: their relative velocity over the rolling speed) and the spin ``phi`` (1/mm)
    about the blanket's origin; or, under force control, the creep force ``(F_x, F_y)`` (N) on
    body 2 instead of the creepages (then found)."""

    creepage: tuple = None
    spin: float = 0.0
    direction: float = 0.0
    force: tuple = None


@dataclass(frozen=True)
class HistoryStep:
    """One state of a load history (``[[history]]``): the normal force (N) and the tangential
    force ``(F_x, F_y)`` (N) or shift ``(W_x, W_y)`` (mm), solved from the previous state."""

    normal_force: float
    force: tuple = None
    shift: tuple = None


@dataclass(frozen=True)
class Analysis:
    """Extra computations around the solve (see README, "Analysis")."""

    critical_slope: bool = False
    critical_slope_rtol: float = 1e-3
    edge_extrapolation: bool = False


@dataclass(frozen=True)
class Subsurface:
    """The stresses under the surface (``[subsurface]``; README, "Stresses under the surface")."""

    depth: float
    layers: int = 32
    spacing: str = "uniform"
    fields: tuple = SUBSURFACE_FIELDS
    body: int = 2


@dataclass(frozen=True)
class OutputSettings:
    """What to write and where."""

    directory: str = "output"
    formats: tuple = DEFAULT_FORMATS
    fields: tuple = FIELDS
    basename: str = "contact"
    # a roller's slices along its axis (issue 28): their count, None when not asked for
    slices: int = None


@dataclass(frozen=True)
class Scene:
    """One validated contact problem."""

    title: str
    geometry: object
    body1: Material
    body2: Material
    normal_force: float
    grid: Grid
    solver: SolverSettings
    output: OutputSettings
    source: str = "<string>"
    friction: Friction = Friction()
    edge_elements: str = "constant"
    analysis: Analysis = Analysis()
    subsurface: Subsurface = None
    tangential: Tangential = None
    history: tuple = None
    rolling: Rolling = None

    @property
    def singular_edges(self):
        """True when the roller's ends carry square-root singular elements (eq. (25))."""
        return self.edge_elements == "singular"


class _Table:
    """A TOML table being validated; remembers which keys were read."""

    def __init__(self, data, path):
        if not isinstance(data, dict):
            raise SceneError(path or "<top>", f"must be a table, got {_type_name(data)}")
        self.data = data
        self.path = path
        self.seen = set()

    def key(self, name):
        return f"{self.path}.{name}" if self.path else name

    def has(self, name):
        return name in self.data

    def raw(self, name, default=None, required=False):
        self.seen.add(name)
        if name not in self.data:
            if required:
                self._missing(name)
            return default
        return self.data[name]

    def _missing(self, name):
        """A required field is absent: name a misspelling of it if the table has one, else say it is
        missing."""
        unread = [key for key in self.data if key not in self.seen]
        typo = difflib.get_close_matches(name, unread, n=1, cutoff=SPELLING_CUTOFF)
        if typo:
            raise SceneError(
                self.key(typo[0]),
                f"is not a known field: did you mean '{name}'? ('{self.key(name)}' is required)",
            )
        raise SceneError(self.key(name), "is required but missing")

    def table(self, name, required=True):
        value = self.raw(name, default=None, required=required)
        return None if value is None else _Table(value, self.key(name))

    def number(
        self,
        name,
        default=None,
        required=False,
        positive=False,
        minimum=None,
        maximum=None,
        below=None,
        allow_inf=False,
    ):
        value = self.raw(name, default=default, required=required)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(self.key(name), f"must be a number, got {_type_name(value)} {value!r}")
        value = float(value)
        if math.isnan(value):
            raise SceneError(self.key(name), "must be a number, got NaN")
        if math.isinf(value) and not allow_inf:
            raise SceneError(self.key(name), "must be finite, got inf")
        if positive and not value > 0:
            raise SceneError(self.key(name), f"must be > 0, got {value:g}")
        if minimum is not None and value < minimum:
            raise SceneError(self.key(name), f"must be >= {minimum:g}, got {value:g}")
        if maximum is not None and value > maximum:
            raise SceneError(self.key(name), f"must be <= {maximum:g}, got {value:g}")
        if below is not None and not value < below:
            raise SceneError(self.key(name), f"must be < {below:g}, got {value:g}")
        return value

    def integer(self, name, default=None, required=False, minimum=None):
        value = self.raw(name, default=default, required=required)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(
                self.key(name), f"must be an integer, got {_type_name(value)} {value!r}"
            )
        if minimum is not None and value < minimum:
            raise SceneError(self.key(name), f"must be an integer >= {minimum}, got {value}")
        return value

    def string(self, name, default=None, required=False, choices=None):
        value = self.raw(name, default=default, required=required)
        if value is None:
            return None
        if not isinstance(value, str):
            raise SceneError(self.key(name), f"must be a string, got {_type_name(value)} {value!r}")
        if choices is not None and value not in choices:
            raise SceneError(
                self.key(name), f"must be one of {', '.join(map(repr, choices))}; got {value!r}"
            )
        return value

    def boolean(self, name, default=None):
        value = self.raw(name, default=default)
        if value is not None and not isinstance(value, bool):
            raise SceneError(
                self.key(name), f"must be true or false, got {_type_name(value)} {value!r}"
            )
        return value

    def string_list(self, name, default, choices):
        value = self.raw(name, default=None)
        if value is None:
            return tuple(default)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise SceneError(self.key(name), f"must be a list of strings, got {value!r}")
        for item in value:
            if item not in choices:
                raise SceneError(
                    self.key(name), f"has {item!r}; allowed: {', '.join(map(repr, choices))}"
                )
        if len(set(value)) != len(value):
            raise SceneError(self.key(name), f"lists an entry twice: {value!r}")
        return tuple(value)

    def finish(self):
        unknown = sorted(set(self.data) - self.seen)
        if unknown:
            allowed = ", ".join(sorted(self.seen))
            nearest = difflib.get_close_matches(
                unknown[0], sorted(self.seen), n=1, cutoff=SPELLING_CUTOFF
            )
            hint = f"did you mean '{nearest[0]}'? " if nearest else ""
            others = (
                f" (and {', '.join(repr(self.key(name)) for name in unknown[1:])})"
                if unknown[1:]
                else ""
            )
            raise SceneError(
                self.key(unknown[0]), f"is not a known field{others}: {hint}known here: {allowed}"
            )


def _type_name(value):
    return {
        bool: "boolean",
        int: "integer",
        float: "number",
        str: "string",
        list: "list",
        dict: "table",
    }.get(type(value), type(value).__name__)


def _read_material(table):
    rigid = table.boolean("rigid", default=False)
    if rigid:
        for name in ("young_modulus", "poisson_ratio"):
            if table.has(name):
                raise SceneError(
                    table.key(name), "must not be given for a rigid body (rigid = true)"
                )
        table.finish()
        return Material.rigid()
    young = table.number("young_modulus", required=True, positive=True)
    nu = table.number("poisson_ratio", required=True, minimum=-1.0, below=0.5)
    if nu <= -1.0:
        raise SceneError(table.key("poisson_ratio"), f"must be > -1, got {nu:g}")
    table.finish()
    return Material(young, nu)


# lengths (mm) whose squares and products (patch areas, the kernels' r^2) double precision holds
# with room to spare; a mean pressure (MPa) it holds likewise
LENGTH_RANGE = (1e-100, 1e100)
PRESSURE_RANGE = (1e-200, 1e200)


def _check_length(table, name, size, what, patch):
    """Refuse a blanket whose size or patches fall outside :data:`LENGTH_RANGE` (their areas would
    under- or overflow), naming the field."""
    low, high = LENGTH_RANGE
    for value, label in ((size, f"{size:g} mm"), (patch, what)):
        if not low <= value <= high:
            raise SceneError(
                table.key(name),
                f"gives {label}, outside the {low:g} .. {high:g} mm that the patch areas and "
                "influence coefficients can be computed in (double precision); use lengths in mm",
            )


def _check_mean_pressure(grid, normal_force, key="load.normal_force"):
    """The load over the blanket must be a pressure double precision holds (a load of 1e-300 N on 1
    mm^2 is not): a scene error naming the load."""
    mean = normal_force / (grid.size_x * grid.size_y)
    low, high = PRESSURE_RANGE
    if not (math.isfinite(mean) and low <= mean <= high):
        raise SceneError(
            key,
            f"{normal_force:g} N over the {grid.size_x:g} x {grid.size_y:g} mm blanket is a mean "
            f"pressure of {mean:g} MPa, outside {low:g} .. {high:g} MPa: use N and mm",
        )


def _read_grid(table):
    size_x = table.number("size_x", required=True, positive=True)
    size_y = table.number("size_y", required=True, positive=True)
    counts = []
    for axis, size in (("x", size_x), ("y", size_y)):
        count_key, patch_key = f"patches_{axis}", f"patch_size_{axis}"
        if table.has(count_key) and table.has(patch_key):
            raise SceneError(
                table.key(patch_key), f"give either {count_key} or {patch_key}, not both"
            )
        if table.has(patch_key):
            patch = table.number(patch_key, positive=True)
            count = round(size / patch)
            if count < 1 or abs(count * patch - size) > 1e-9 * size:
                raise SceneError(
                    table.key(patch_key),
                    f"must divide size_{axis} = {size:g} into a whole number of patches, got "
                    f"{patch:g}",
                )
        else:
            count = table.integer(count_key, required=True, minimum=1)
        counts.append(count)
        _check_length(table, f"size_{axis}", size, f"patches of {size / count:g} mm", size / count)
    centre_x = table.number("centre_x", default=0.0)
    centre_y = table.number("centre_y", default=0.0)
    spacing_x = table.string("spacing_x", default="uniform", choices=SPACINGS)
    spacing_y = table.string("spacing_y", default="uniform", choices=SPACINGS)
    edge_elements = table.string("edge_elements", default="constant", choices=EDGE_ELEMENTS)
    # the kernel is [influence]'s (periodic_scene.read_influence)
    periodic = "exact" if table.boolean("periodic", default=False) else None
    table.finish()
    return Grid(
        counts[0], counts[1], size_x, size_y, centre_x, centre_y, spacing_x, spacing_y, periodic
    ), edge_elements


def _read_geometry(table, grid, base_dir, comm, bodies):
    kind = table.string(
        "type",
        required=True,
        choices=("quadratic", "cylinder", "flat_punch", "height_map", "sinusoid", "self_affine"),
    )
    if kind == "cylinder":
        return read_cylinder(table, grid, *bodies)
    if kind == "sinusoid":
        return read_sinusoid(table)
    if kind == "self_affine":
        return read_self_affine(table, grid)
    if kind == "flat_punch":
        table.finish()
        if abs(grid.centre_y) > 1e-12 * grid.size_y:
            raise SceneError(
                "blanket.centre_y", "must be 0 for a flat punch (its ends are at y = +-size_y/2)"
            )
        return FlatPunchGap(grid.size_y)
    if kind == "quadratic":
        radius_x = table.number("radius_x", required=True, positive=True, allow_inf=True)
        radius_y = table.number("radius_y", required=True, positive=True, allow_inf=True)
        origin_x = table.number("origin_x", default=0.0)
        origin_y = table.number("origin_y", default=0.0)
        table.finish()
        return QuadraticGap(radius_x, radius_y, origin_x, origin_y)
    if table.has("heights"):
        if table.has("file"):
            raise SceneError(table.key("heights"), "give either file or heights, not both")
        key = table.key("heights")
        values = _inline_heights(key, table.raw("heights"))
    else:
        key = table.key("file")
        values = _read_height_map(
            key, os.path.join(base_dir, table.string("file", required=True)), comm
        )
    scale = table.number("scale", default=1.0, positive=True)
    table.finish()
    if values.shape != grid.shape:
        raise SceneError(
            key,
            f"has shape {values.shape}; the blanket needs (patches_x, patches_y) = {grid.shape}",
        )
    if not _all_finite(values, comm):
        raise SceneError(key, "contains NaN or infinite values")
    return HeightMapGap(values, scale)


def _inline_heights(key, raw):
    """A height map given in the scene itself: a 2-D array of real numbers (or nested lists)."""
    try:
        values = np.asarray(raw)
    except ValueError as error:  # ragged nested lists
        raise SceneError(key, f"must be a 2-D array of numbers: {error}") from None
    if values.dtype.kind not in "iuf":
        raise SceneError(
            key, f"must be a 2-D array of real numbers, got values of type {values.dtype}"
        )
    if values.ndim != 2:
        raise SceneError(key, f"must hold a 2-D array, got {values.ndim} dimension(s)")
    return values.astype(float)


def _read_height_map(key, path, comm):
    """The array of a height-map file, checked to be 2-D.

    A ``.npy`` file is opened as a memory map on every rank (each rank later
    reads only its own rows); a text file is parsed on rank 0 and broadcast
    whole (text maps are for small grids).  Every rank gets the same error.
    """
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in HEIGHT_MAP_SUFFIXES:
        raise SceneError(key, f"must end in one of {', '.join(HEIGHT_MAP_SUFFIXES)}, got {path!r}")
    if suffix == ".npy":
        status, content = _open_npy(path)
        if comm is not None:  # one rank's failure is every rank's
            failed = [
                message
                for message in comm.allgather(content if status == "error" else None)
                if message
            ]
            if failed:
                status, content = "error", failed[0]
    else:
        payload = None
        if comm is None or comm.Get_rank() == 0:
            try:
                values = np.loadtxt(path, delimiter="," if suffix == ".csv" else None, ndmin=2)
                payload = ("ok", np.asarray(values, dtype=float))
            except (OSError, ValueError) as error:
                payload = ("error", f"cannot read {path!r}: {error}")
        if comm is not None:
            payload = comm.bcast(payload, root=0)
        status, content = payload
    if status == "error":
        raise SceneError(key, content)
    if content.ndim != 2:
        raise SceneError(key, f"must hold a 2-D array, got {content.ndim} dimension(s)")
    return content


def _open_npy(path):
    """``("ok", memory map)`` or ``("error", message)``."""
    try:
        values = np.load(path, mmap_mode="r", allow_pickle=False)
    except (OSError, ValueError) as error:
        return "error", f"cannot read {path!r}: {error}"
    if not np.issubdtype(values.dtype, np.floating) and not np.issubdtype(values.dtype, np.integer):
        return "error", f"cannot read {path!r}: holds {values.dtype} values, not real numbers"
    return "ok", values


def _all_finite(values, comm, block_bytes=8 << 20):
    """Whether every value is finite; each rank checks a share of the rows, a block at a time.
    Collective."""
    rank, size = (0, 1) if comm is None else (comm.Get_rank(), comm.Get_size())
    rows = values.shape[0]
    start, stop = rank * rows // size, (rank + 1) * rows // size
    step = max(1, block_bytes // max(1, values[0].nbytes))
    finite = all(
        np.all(np.isfinite(values[first : min(first + step, stop)]))
        for first in range(start, stop, step)
    )
    return finite if comm is None else comm.allreduce(0 if finite else 1) == 0


def _read_solver(table, hardness=None):
    """``[solver]``, with the hardness of ``[materials]`` (the CG's box constraint) added."""
    return dataclasses.replace(_read_solver_table(table), hardness=hardness)


def _read_solver_table(table):
    if table is None:
        return SolverSettings()
    defaults = SolverSettings()
    settings = SolverSettings(
        method=table.string("method", default=defaults.method, choices=METHODS),
        operator=table.string("operator", default=defaults.operator, choices=OPERATORS),
        linear_solver=table.string(
            "linear_solver", default=defaults.linear_solver, choices=LINEAR_SOLVERS
        ),
        preconditioner=table.string(
            "preconditioner", default=defaults.preconditioner, choices=PRECONDITIONERS
        ),
        rtol=table.number("rtol", default=defaults.rtol, positive=True, below=1.0),
        max_linear_iterations=table.integer(
            "max_linear_iterations", default=defaults.max_linear_iterations, minimum=1
        ),
        gmres_restart=table.integer("gmres_restart", default=defaults.gmres_restart, minimum=1),
        max_active_set_iterations=table.integer(
            "max_active_set_iterations", default=defaults.max_active_set_iterations, minimum=1
        ),
        max_cg_iterations=table.integer(
            "max_cg_iterations", default=defaults.max_cg_iterations, minimum=1
        ),
        symmetry=table.string("symmetry", default=defaults.symmetry, choices=SYMMETRY),
        trim=table.string("trim", default=defaults.trim, choices=SYMMETRY),
        gap_tolerance=table.number(
            "gap_tolerance", default=defaults.gap_tolerance, positive=True, below=1.0
        ),
        on_edge_contact=table.string(
            "on_edge_contact", default=defaults.on_edge_contact, choices=EDGE_POLICIES
        ),
        on_underresolved=table.string(
            "on_underresolved", default=defaults.on_underresolved, choices=RESOLUTION_POLICIES
        ),
        petsc_options=_read_petsc_options(table.table("petsc_options", required=False)),
    )
    table.finish()
    return settings


def _read_petsc_options(table):
    """PETSc options for the contact KSP, pushed under the prefix ``cs_``.

    Keys are option names without the prefix and leading dash (``ksp_type``,
    ``ksp_monitor``); values are strings, numbers or booleans (``true`` for a
    flag).  Only KSP and PC options apply to the contact solve.
    """
    if table is None:
        return {}
    options = {}
    for name, value in table.data.items():
        key = table.key(name)
        problem = scene_option_problem(name)
        if problem:
            raise SceneError(key, problem)
        if isinstance(value, bool):
            text = "" if value else None
        elif isinstance(value, (int, float, str)):
            if isinstance(value, float) and not math.isfinite(value):
                raise SceneError(key, f"must be finite, got {value!r}")
            text = str(value)
        else:
            raise SceneError(key, f"must be a string, number or boolean, got {_type_name(value)}")
        if text is not None:
            options[name] = text
        table.seen.add(name)
    return options


def _read_friction(table):
    if table is None:
        return Friction()
    regime = table.string("regime", default="sliding", choices=REGIMES)
    if regime != "sliding":
        for name in ("sliding_direction", "compare_frictionless"):
            if table.has(name):
                raise SceneError(
                    table.key(name),
                    f"applies to regime = 'sliding' only: under regime = '{regime}' the "
                    + ("[tangential] load" if regime == "shift" else "[rolling] creepage")
                    + " sets the traction's direction",
                )
    friction = Friction(
        coefficient=table.number("coefficient", required=True, minimum=0.0),
        sliding_direction=table.number("sliding_direction", default=0.0),
        compare_frictionless=table.boolean("compare_frictionless", default=True),
        regime=regime,
        coupling=table.string("coupling", default="full", choices=COUPLINGS),
    )
    table.finish()
    if regime != "sliding" and not friction.coefficient > 0.0:
        raise SceneError(
            table.key("coefficient"),
            f"must be > 0 with regime = '{regime}' (the discs |q| <= mu p), got "
            f"{friction.coefficient:g}",
        )
    return friction


def _read_rolling(table, friction, normal_force):
    """The ``[rolling]`` table (required with ``regime = "rolling"``, refused otherwise)."""
    if table is None:
        if friction.rolling:
            raise SceneError(
                "rolling",
                "is required with friction.regime = 'rolling': give creepage = [xi, eta] or "
                "force = [Fx, Fy] (N), and spin (1/mm)",
            )
        return None
    if not friction.rolling:
        raise SceneError(
            "rolling",
            f"applies to friction.regime = 'rolling' (steady rolling), not "
            f"'{friction.regime}'; set it in [friction]",
        )
    rolling = Rolling(
        creepage=_read_pair(table, "creepage"),
        spin=table.number("spin", default=0.0),
        direction=table.number("direction", default=0.0),
        force=_read_pair(table, "force"),
    )
    table.finish()
    if (rolling.creepage is None) == (rolling.force is None):
        raise SceneError(
            "rolling",
            "give one of creepage = [xi, eta] (creepage control) and force = [Fx, Fy] (N, force "
            "control: the creepages found), not "
            + ("both" if rolling.force is not None else "neither"),
        )
    if rolling.force is not None:
        _check_unsaturated(table.key("force"), rolling.force, friction.coefficient * normal_force)
    if rolling.direction != 0.0:
        raise SceneError(
            table.key("direction"),
            f"only 0 (rolling along +x) so far, got {rolling.direction:g}: turn the scene's "
            "geometry so that it rolls along +x",
        )
    return rolling


def _read_pair(table, name):
    """A field of two finite numbers ``[x, y]``, or None."""
    value = table.raw(name)
    if value is None:
        return None
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        or not all(math.isfinite(v) for v in value)
    ):
        raise SceneError(table.key(name), f"must be two finite numbers [x, y], got {value!r}")
    return (float(value[0]), float(value[1]))


def _read_loads(top, grid, friction):
    """``(normal force, tangential load, history)``: from ``[load]`` and ``[tangential]``, or from
    the ``[[history]]`` states that replace them (the normal force then the largest state's: the
    plan, the memory estimate and the checks size the blanket for it)."""
    history = _read_history(top.raw("history"), friction)
    if history is None:
        load = top.table("load")
        normal_force = load.number("normal_force", required=True, positive=True)
        load.finish()
        _check_mean_pressure(grid, normal_force)
        tangential = _read_tangential(
            top.table("tangential", required=False), friction, normal_force
        )
        return normal_force, tangential, None
    for name in ("load", "tangential"):
        if top.has(name):
            raise SceneError(
                name,
                "is replaced by the [[history]] steps (each with normal_force and "
                "tangential_force or shift): leave it out",
            )
    for k, step in enumerate(history):
        _check_mean_pressure(grid, step.normal_force, f"history[{k}].normal_force")
    return max(step.normal_force for step in history), None, history


def _read_history(data, friction):
    """The ``[[history]]`` steps, or None without the array."""
    if data is None:
        return None
    if not friction.shift:
        raise SceneError(
            "history",
            "applies to friction.regime = 'shift' (a load history of stick and slip); set it in "
            "[friction]",
        )
    if not isinstance(data, list) or not data:
        raise SceneError("history", "must be an array of tables [[history]], one per state")
    steps = []
    for k, entry in enumerate(data):
        table = _Table(entry, f"history[{k}]")
        step = HistoryStep(
            normal_force=table.number("normal_force", required=True, positive=True),
            force=_read_pair(table, "tangential_force"),
            shift=_read_pair(table, "shift"),
        )
        table.finish()
        if (step.force is None) == (step.shift is None):
            raise SceneError(
                table.path,
                "give one of tangential_force = [Fx, Fy] (N) and shift = [Wx, Wy] (mm), not "
                + ("both" if step.force is not None else "neither"),
            )
        if step.force is not None:
            _check_below_sliding(
                table.key("tangential_force"), step.force, friction.coefficient * step.normal_force
            )
        steps.append(step)
    return tuple(steps)


def _read_tangential(table, friction, normal_force):
    if table is None:
        if friction.shift:
            raise SceneError(
                "tangential",
                "is required with friction.regime = 'shift': give force = [Fx, Fy] (N) or "
                "shift = [Wx, Wy] (mm), or a load history [[history]]",
            )
        return None
    if not friction.shift:
        raise SceneError(
            "tangential",
            "applies to friction.regime = 'shift' (stick and slip under a tangential load); set "
            "it in [friction]",
        )
    tangential = Tangential(force=_read_pair(table, "force"), shift=_read_pair(table, "shift"))
    table.finish()
    if (tangential.force is None) == (tangential.shift is None):
        raise SceneError(
            "tangential",
            "give one of force = [Fx, Fy] (N) and shift = [Wx, Wy] (mm), not "
            + ("both" if tangential.force is not None else "neither"),
        )
    if tangential.force is not None:
        _check_below_sliding(
            "tangential.force", tangential.force, friction.coefficient * normal_force
        )
    return tangential


def _check_below_sliding(key, force, limit):
    """A tangential force must stay below ``mu P`` (``limit``), else the contact slides."""
    magnitude = math.hypot(*force)
    if magnitude >= limit:
        raise SceneError(
            key,
            f"|F| = {magnitude:.6g} N is not below mu P = {limit:.6g} N: the contact slides "
            "as a whole; use friction.regime = 'sliding' (full sliding)",
        )


def _check_unsaturated(key, force, limit):
    """A rolling contact's creep force under force control must stay below ``mu Fn``
    (``limit``): there it saturates, and the creepage is not determined."""
    magnitude = math.hypot(*force)
    if magnitude >= limit:
        raise SceneError(
            key,
            f"|F| = {magnitude:.6g} N is not below mu Fn = {limit:.6g} N: the creep force "
            "saturates there (the whole contact slides at any creepage past saturation's), so no "
            "creepage is determined; give a smaller force, or rolling.creepage",
        )


def _read_output(table, override_directory):
    defaults = OutputSettings()
    if table is None:
        return OutputSettings(directory=override_directory or defaults.directory)
    directory = table.string("directory", default=defaults.directory)
    settings = OutputSettings(
        directory=override_directory or directory,
        formats=table.string_list("formats", defaults.formats, FORMATS),
        fields=table.string_list("fields", defaults.fields, FIELDS),
        basename=table.string("basename", default=defaults.basename),
        slices=_read_slices(table),
    )
    if "png" in settings.formats and not HAS_MATPLOTLIB:
        raise SceneError(
            table.key("formats"),
            "'png' needs matplotlib (pip install matplotlib), which this environment lacks: leave "
            "'png' out, or install it",
        )
    if not settings.basename or os.sep in settings.basename:
        raise SceneError(
            table.key("basename"), f"must be a plain file name, got {settings.basename!r}"
        )
    table.finish()
    return settings


# output.slices = true: the slices a bearing engineer reads by default
DEFAULT_SLICES = 30


def _read_slices(table):
    """``output.slices``: a count, or ``true`` for :data:`DEFAULT_SLICES` (``false``: none)."""
    value = table.raw("slices")
    if isinstance(value, bool):
        return DEFAULT_SLICES if value else None
    return table.integer("slices", default=None, minimum=1)


def scene_from_text(text, base_dir=".", source="<string>", comm=None, output_directory=None):
    """Build a :class:`Scene` from TOML text (see :func:`scene_from_dict`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SceneError("<file>", f"is not valid TOML: {error}") from None
    return scene_from_dict(
        data, base_dir=base_dir, source=source, comm=comm, output_directory=output_directory
    )


def scene_from_dict(data, base_dir=".", source="<dict>", comm=None, output_directory=None):
    """Build a :class:`Scene` from nested tables, as a TOML file would give them.

    ``data`` maps the scene's tables (``geometry``, ``materials``, ``load``,
    ``blanket``, ...) to dicts of fields; every field is checked exactly as
    in a scene file.  A height map may be given inline as
    ``geometry.heights`` (a 2-D array or nested lists) instead of a file.
    The builders of :mod:`contactpetsc.builders` make such dicts.

    Collective on ``comm`` when the scene names a height-map file (rank 0
    reads it); ``comm=None`` reads it on the calling process.
    """
    top = _Table(data, "")
    title = top.string("title", default=os.path.basename(source))
    top.string("description", default="")
    grid, edge_elements = _read_grid(top.table("blanket"))
    grid = read_influence(top.table("influence", required=False), grid)
    body1, body2, hardness = _read_materials(top.table("materials"))
    friction = _read_friction(top.table("friction", required=False))
    normal_force, tangential, history = _read_loads(top, grid, friction)
    rolling = _read_rolling(top.table("rolling", required=False), friction, normal_force)
    geometry = _read_geometry(top.table("geometry"), grid, base_dir, comm, (body1, body2))
    analysis = _read_analysis(top.table("analysis", required=False), geometry)
    solver = _read_solver(top.table("solver", required=False), hardness)
    output = _read_output(top.table("output", required=False), output_directory)
    subsurface = _read_subsurface(top.table("subsurface", required=False), grid, body1, body2)
    top.finish()
    _check_together(
        dict(
            geometry=geometry,
            grid=grid,
            edge_elements=edge_elements,
            body1=body1,
            body2=body2,
            friction=friction,
            solver=solver,
            analysis=analysis,
            subsurface=subsurface,
            output=output,
            normal_force=normal_force,
        )
    )
    return Scene(
        title,
        geometry,
        body1,
        body2,
        normal_force,
        grid,
        solver,
        output,
        source,
        friction,
        edge_elements,
        analysis,
        subsurface,
        tangential,
        history,
        rolling,
    )


def _check_slices(output, geometry, grid):
    """Slices cut a roller along its axis, each at least one column of patches."""
    if output.slices is None:
        return
    if not isinstance(geometry, FiniteCylinderGap):
        raise SceneError(
            "output.slices", "needs geometry.type = 'cylinder' (slices run along a roller's axis)"
        )
    if output.slices > grid.ny:
        raise SceneError(
            "output.slices",
            f"must be at most blanket.patches_y = {grid.ny} (a slice is at least one column of "
            f"patches), got {output.slices}",
        )


def _check_together(parts):
    """The checks of fields that are valid alone but not together (``parts``: the scene's pieces
    by name, as ``scene_from_dict`` has read them)."""
    geometry, grid, edge_elements = parts["geometry"], parts["grid"], parts["edge_elements"]
    body1, body2, friction, solver = (
        parts["body1"],
        parts["body2"],
        parts["friction"],
        parts["solver"],
    )
    _check_combinations(geometry, grid, edge_elements, body1, body2, friction, solver)
    _check_shift(friction, grid, edge_elements, parts["analysis"])
    _check_rolling(friction, parts["subsurface"])
    _check_edge_extrapolation(parts["analysis"], grid, edge_elements)
    _check_slices(parts["output"], geometry, grid)
    _check_hardness(solver, grid, edge_elements, body1, body2, friction, parts["normal_force"])
    check_periodic(parts)


def _check_shift(friction, grid, edge_elements, analysis):
    """What the stick-slip and rolling solvers do not take (yet): say so, naming the field."""
    if not (friction.shift or friction.rolling):
        return
    regime = friction.regime
    if not grid.is_uniform:
        raise SceneError(
            "blanket",
            f"regime = '{regime}' needs a uniform blanket (spacing_x and spacing_y = 'uniform')",
        )
    if edge_elements != "constant":
        raise SceneError(
            "blanket.edge_elements",
            f"regime = '{regime}' takes constant edge elements only (the tangential solvers have "
            "no singular traction elements yet); use 'constant'",
        )
    if analysis.critical_slope or analysis.edge_extrapolation:
        raise SceneError("analysis", "its extra solves are for the normal problem alone")


def _check_rolling(friction, subsurface):
    """Rolling's stresses under the surface are not there yet: say so."""
    if not friction.rolling:
        return
    if subsurface is not None:
        raise SceneError(
            "subsurface", "under rolling is not available yet (the surface traction is)"
        )


def _read_subsurface(table, grid, body1, body2):
    if table is None:
        return None
    default_body = 1 if body2.is_rigid else 2
    settings = Subsurface(
        depth=table.number("depth", required=True, positive=True),
        layers=table.integer("layers", default=32, minimum=2),
        spacing=table.string("spacing", default="uniform", choices=SUBSURFACE_SPACINGS),
        fields=table.string_list("fields", SUBSURFACE_FIELDS, SUBSURFACE_FIELDS),
        body=table.integer("body", default=default_body, minimum=1),
    )
    table.finish()
    if settings.body not in (1, 2):
        raise SceneError(
            table.key("body"),
            f"must be 1 or 2 (the body whose stresses are computed), got {settings.body}",
        )
    if (body1, body2)[settings.body - 1].is_rigid:
        raise SceneError(
            table.key("body"),
            f"body {settings.body} is rigid: it has no stress field; choose the elastic body "
            f"({default_body})",
        )
    if settings.spacing == "geometric" and settings.layers < 3:
        raise SceneError(
            table.key("layers"),
            f"must be at least 3 with spacing = 'geometric', got {settings.layers}",
        )
    if not grid.is_uniform:
        raise SceneError(
            "subsurface",
            "needs a uniform blanket (blanket.spacing_x and blanket.spacing_y = 'uniform'): the "
            "stresses are convolutions by FFT",
        )
    return settings


def _read_materials(materials):
    body1 = _read_material(materials.table("body1"))
    body2 = _read_material(materials.table("body2"))
    # the interface's hardness (issue 29): read here, carried by the solver settings
    hardness = materials.number("hardness", default=None, positive=True)
    materials.finish()
    if body1.is_rigid and body2.is_rigid:
        raise SceneError("materials", "at most one body can be rigid")
    return body1, body2, hardness


def _check_hardness(solver, grid, edge_elements, body1, body2, friction, normal_force):
    """A hardness cap is the constrained CG's box constraint: the scene must be one it solves,
    and the cap on the whole blanket must carry more than the load."""
    if solver.hardness is None:
        return
    key = "materials.hardness"
    most = solver.hardness * grid.size_x * grid.size_y
    if normal_force >= most:
        raise SceneError(
            key,
            f"{solver.hardness:g} MPa over the {grid.size_x:g} x {grid.size_y:g} mm blanket "
            f"carries at most {most:g} N, not the load of {normal_force:g} N (every patch would "
            "flow): raise the hardness or the blanket, or lower the load",
        )
    if solver.method not in ("auto", "cg"):
        raise SceneError(
            key,
            f"is solved by the constrained CG (its box constraint): solver.method = "
            f"'{solver.method}' cannot; use 'auto' or 'cg'",
        )
    if friction.shift or friction.rolling:
        raise SceneError(key, f"takes friction.regime = 'sliding' only (not '{friction.regime}')")
    coupled = friction.sliding and elastic_constant_k2(body1, body2, friction.coefficient) != 0.0
    reason = cg_unavailable(solver, grid, edge_elements, coupled)
    if reason:
        raise SceneError(key, f"needs the constrained CG, which cannot solve this scene: {reason}")


def _check_combinations(geometry, grid, edge_elements, body1, body2, friction, solver):
    """Fields that are valid alone but not together."""
    if isinstance(geometry, FlatPunchGap) and not body1.is_rigid:
        raise SceneError(
            "materials.body1",
            "a punch (body 1) has sharp edges and must be rigid (set rigid = true for it): the "
            "half-space solution cannot describe the edge of an elastic body (the paper's remark; "
            "that needs a quarter-space solution); body 2 is the elastic half-space. An elastic "
            "roller is taken (geometry.type = 'cylinder'), in the bearing literature's "
            "half-space approximation",
        )
    if solver.linear_solver == "direct" and resolve_operator(solver, grid)[0] != "dense":
        raise SceneError(
            "solver.linear_solver",
            f"'direct' needs the dense operator, but solver.operator = '{solver.operator}' "
            f"resolves to 'fft' for {grid.size} patches: set solver.operator = 'dense'",
        )
    if not grid.is_uniform:
        if solver.operator == "fft":
            raise SceneError(
                "solver.operator",
                "'fft' needs a uniform blanket (blanket.spacing_x and blanket.spacing_y = "
                "'uniform'); use 'dense' or 'auto'",
            )
        if solver.preconditioner == "fourier":
            raise SceneError(
                "solver.preconditioner", "'fourier' needs a uniform blanket; use 'auto' or 'none'"
            )
    if edge_elements == "singular":
        _check_singular_edges(geometry, grid, body1, body2, friction)
    if solver.method == "cg":
        _check_cg(solver, grid, edge_elements, body1, body2, friction)
    if solver.method == "fixed-point":
        reason = cg_unavailable(solver, grid, edge_elements, coupled=False)
        if reason:
            raise SceneError(
                "solver.method",
                "'fixed-point' solves a constrained CG per step, which needs a symmetric "
                f"frictionless part: {reason}; use 'active-set' or 'auto'",
            )


def _read_analysis(table, geometry):
    if table is None:
        return Analysis()
    analysis = Analysis(
        critical_slope=table.boolean("critical_slope", default=False),
        critical_slope_rtol=table.number(
            "critical_slope_rtol", default=1e-3, positive=True, below=1.0
        ),
        edge_extrapolation=table.boolean("edge_extrapolation", default=False),
    )
    table.finish()
    if analysis.critical_slope and not isinstance(geometry, FiniteCylinderGap):
        raise SceneError(
            "analysis.critical_slope",
            "needs geometry.type = 'cylinder' (a roller whose axis is tilted)",
        )
    return analysis


def _check_edge_extrapolation(analysis, grid, edge_elements):
    if analysis.edge_extrapolation and (edge_elements != "singular" or grid.ny % 4 or grid.ny < 32):
        raise SceneError(
            "analysis.edge_extrapolation",
            "needs blanket.edge_elements = 'singular' and blanket.patches_y a multiple of 4, at "
            "least 32 (the stress intensity is also solved with patches_y / 2 and / 4); got "
            f"{edge_elements!r} with {grid.ny}",
        )


def _check_cg(solver, grid, edge_elements, body1, body2, friction):
    coupled = friction.sliding and elastic_constant_k2(body1, body2, friction.coefficient) != 0.0
    reason = cg_unavailable(solver, grid, edge_elements, coupled)
    if reason:
        raise SceneError(
            "solver.method",
            f"'cg' needs a symmetric operator: {reason}; use 'active-set' or 'auto'",
        )


def _check_singular_edges(geometry, grid, body1, body2, friction):
    key = "blanket.edge_elements"
    if not isinstance(geometry, (FiniteCylinderGap, FlatPunchGap)):
        raise SceneError(
            key,
            "'singular' needs geometry.type = 'cylinder' or 'flat_punch' (flat ends at y = +-l)",
        )
    if not grid.is_uniform:
        raise SceneError(
            key,
            "'singular' needs a uniform blanket: the singular elements replace the graded patches "
            "(blanket.spacing_y = 'cosine'); choose one of the two",
        )
    if friction.sliding and elastic_constant_k2(body1, body2, friction.coefficient) != 0.0:
        raise SceneError(
            key,
            "'singular' assumes the frictionless edge singularity (l^2 - y^2)^(-1/2) of eq. (25); "
            "with friction coupled into the normal problem (K2 != 0) the exponent differs: use "
            "'constant' edge elements",
        )


def load_scene(path, comm=None, output_directory=None):
    """Read and validate a scene file.

    Collective on ``comm`` (an mpi4py communicator, or None for one process):
    rank 0 reads the file and broadcasts its text, then every rank validates
    it, so an error is raised on all ranks alike.

    Parameters
    ----------
    path : str
        The TOML scene file.
    output_directory : str, optional
        Overrides ``output.directory`` (the command line's ``--output``).
    """
    payload = None
    if comm is None or comm.Get_rank() == 0:
        try:
            with open(path, "rb") as stream:
                payload = ("ok", stream.read().decode("utf-8"))
        except (OSError, UnicodeDecodeError) as error:
            payload = ("error", f"cannot read scene file {path!r}: {error}")
    if comm is not None:
        payload = comm.bcast(payload, root=0)
    status, content = payload
    if status == "error":
        raise SceneError("<file>", content)
    base_dir = os.path.dirname(os.path.abspath(path))
    return scene_from_text(
        content, base_dir=base_dir, source=path, comm=comm, output_directory=output_directory
    )
