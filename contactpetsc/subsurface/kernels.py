"""Stresses below a uniformly loaded rectangular patch of an elastic half-space (no PETSc).

The body occupies ``z >= 0`` (``z`` is the depth); a patch of half-sizes
``(half_x, half_y)`` carries a uniform pressure ``p = 1`` (pressing into the
body) or a uniform shear traction ``q_x = 1`` along +x.  Love's (1929)
potentials of the load (Johnson, *Contact Mechanics*, sec. 3.2),

    Phi   = int int 1 / rho,          Psi = int int ln(rho + z),
    Omega = int int (z ln(rho + z) - rho),   rho = |field point - source point|,

are harmonic; the displacements are combinations of their derivatives
with only ``z`` as an explicit factor, so that every stress component is a
sum of second and third derivatives of the potentials (derived in
``docs/subsurface.md``):

    normal p:   s_xx = [2 nu Phi_z - (1 - 2 nu) Psi_xx - z Phi_xx] / 2 pi
                s_yy = [2 nu Phi_z - (1 - 2 nu) Psi_yy - z Phi_yy] / 2 pi
                s_zz = [Phi_z - z Phi_zz] / 2 pi
                s_xy = -[(1 - 2 nu) Psi_xy + z Phi_xy] / 2 pi
                s_xz = -z Phi_xz / 2 pi,      s_yz = -z Phi_yz / 2 pi
    shear q_x:  s_xx = [2 (1 + nu) Phi_x + 2 nu Omega_xxx - z Psi_xxx] / 2 pi
                s_yy = [2 nu Phi_x + 2 nu Omega_xyy - z Psi_xyy] / 2 pi
                s_zz = -z Phi_xz / 2 pi
                s_xy = [Phi_y + 2 nu Omega_xxy - z Psi_xxy] / 2 pi
                s_xz = [Phi_z - z Phi_xx] / 2 pi,     s_yz = -z Phi_xy / 2 pi

Over a rectangle each derivative is a signed sum over the four corners of
an elementary "corner function" of ``X = x - x_corner``, ``Y = y -
y_corner`` and ``z`` (:func:`_corners`).  Stresses are positive in tension;
at the surface under the patch ``s_zz = -p`` and ``s_xz = -q_x``.  The
shear ``q_y`` is the ``q_x`` case with the roles of x and y exchanged.

Components are returned in the order of :data:`COMPONENTS`.
"""

import numpy as np

COMPONENTS = ("xx", "yy", "zz", "xy", "xz", "yz")
_TWO_PI = 2.0 * np.pi

# each component of each unit load as (coefficient(z, nu), derivative) terms; Phi_zz = -(Phi_xx +
# Phi_yy)
TERMS = {
    "p": {
        "xx": (
            (lambda z, nu: 2 * nu, "Phi_z"),
            (lambda z, nu: -(1 - 2 * nu), "Psi_xx"),
            (lambda z, nu: -z, "Phi_xx"),
        ),
        "yy": (
            (lambda z, nu: 2 * nu, "Phi_z"),
            (lambda z, nu: -(1 - 2 * nu), "Psi_yy"),
            (lambda z, nu: -z, "Phi_yy"),
        ),
        "zz": (
            (lambda z, nu: 1.0, "Phi_z"),
            (lambda z, nu: z, "Phi_xx"),
            (lambda z, nu: z, "Phi_yy"),
        ),
        "xy": ((lambda z, nu: -(1 - 2 * nu), "Psi_xy"), (lambda z, nu: -z, "Phi_xy")),
        "xz": ((lambda z, nu: -z, "Phi_xz"),),
        "yz": ((lambda z, nu: -z, "Phi_yz"),),
    },
    "qx": {
        "xx": (
            (lambda z, nu: 2 * (1 + nu), "Phi_x"),
            (lambda z, nu: 2 * nu, "Omega_xxx"),
            (lambda z, nu: -z, "Psi_xxx"),
        ),
        "yy": (
            (lambda z, nu: 2 * nu, "Phi_x"),
            (lambda z, nu: 2 * nu, "Omega_xyy"),
            (lambda z, nu: -z, "Psi_xyy"),
        ),
        "zz": ((lambda z, nu: -z, "Phi_xz"),),
        "xy": (
            (lambda z, nu: 1.0, "Phi_y"),
            (lambda z, nu: 2 * nu, "Omega_xxy"),
            (lambda z, nu: -z, "Psi_xxy"),
        ),
        "xz": ((lambda z, nu: 1.0, "Phi_z"), (lambda z, nu: -z, "Phi_xx")),
        "yz": ((lambda z, nu: -z, "Phi_xy"),),
    },
}
# q_y is q_x with x and y exchanged: its component c is q_x's SWAP_COMPONENT[c] with each
# derivative's x and y exchanged (SWAP_DERIVATIVE)
SWAP_COMPONENT = {"xx": "yy", "yy": "xx", "zz": "zz", "xy": "xy", "xz": "yz", "yz": "xz"}
SWAP_DERIVATIVE = {
    "Phi_x": "Phi_y",
    "Phi_y": "Phi_x",
    "Phi_z": "Phi_z",
    "Phi_xx": "Phi_yy",
    "Phi_yy": "Phi_xx",
    "Phi_xy": "Phi_xy",
    "Phi_xz": "Phi_yz",
    "Phi_yz": "Phi_xz",
    "Psi_xx": "Psi_yy",
    "Psi_yy": "Psi_xx",
    "Psi_xy": "Psi_xy",
    "Psi_xxx": "Psi_yyy",
    "Psi_xyy": "Psi_xxy",
    "Psi_xxy": "Psi_xyy",
    "Omega_xxx": "Omega_yyy",
    "Omega_xyy": "Omega_xxy",
    "Omega_xxy": "Omega_xyy",
}


def component_terms(component, z, nu, load):
    """``{derivative: coefficient}`` of one stress component (times 2 pi) of the traction
    ``load = (p, q_x, q_y)``."""
    pressure, shear_x, shear_y = load
    terms = {}
    for factor, table, name, swap in (
        (pressure, TERMS["p"], component, False),
        (shear_x, TERMS["qx"], component, False),
        (shear_y, TERMS["qx"], SWAP_COMPONENT[component], True),
    ):
        if not factor:
            continue
        for coefficient, derivative in table[name]:
            key = SWAP_DERIVATIVE[derivative] if swap else derivative
            terms[key] = terms.get(key, 0.0) + factor * coefficient(z, nu)
    return terms


def _plus(a, rho, rest):
    """``a + rho`` without cancellation when ``a < 0`` (``rest = rho^2 - a^2``).

    ``a`` may be a broadcast row or column (the lattice's offsets): then only
    its negative entries' rows or columns are computed again.
    """
    total = np.array(a + rho, dtype=float)
    a = np.asarray(a, dtype=float)
    negative = a < 0.0
    if not negative.any():
        return total
    shape = total.shape
    long_axes = [k for k, size in enumerate(a.shape) if size != 1]
    if a.ndim == total.ndim and len(long_axes) == 1:
        index = [slice(None)] * total.ndim
        index[long_axes[0]] = np.flatnonzero(negative)
        index = tuple(index)
    else:
        index = np.broadcast_to(negative, shape)

    def pick(array):
        return np.broadcast_to(array, shape)[index]

    total[index] = pick(rest) / (pick(rho) - pick(a))
    return total


class CornerFunctions:
    """The corner functions of the potentials' derivatives at corner offsets ``(X, Y)`` and depth
    ``z``.

    Evaluated on demand (:meth:`value`) and sharing the common terms; the
    derivatives with three y's (``Psi_yyy``, ``Omega_yyy``) are the x ones
    with X and Y exchanged.
    """

    def __init__(self, X, Y, z):
        self.X, self.Y, self.z = X, Y, z
        self._cache = {}
        self._swapped = None

    def _get(self, name, make):
        if name not in self._cache:
            self._cache[name] = make()
        return self._cache[name]

    @property
    def rho(self):
        return self._get(
            "rho", lambda: np.sqrt(self.X * self.X + self.Y * self.Y + self.z * self.z)
        )

    @property
    def y_rho(self):  # Y + rho
        return self._get(
            "y_rho", lambda: _plus(self.Y, self.rho, self.X * self.X + self.z * self.z)
        )

    @property
    def x_rho(self):  # X + rho
        return self._get(
            "x_rho", lambda: _plus(self.X, self.rho, self.Y * self.Y + self.z * self.z)
        )

    @property
    def rho_z(self):
        return self._get("rho_z", lambda: self.rho + self.z)

    @property
    def xy(self):  # X Y (an outer product on the lattice)
        return self._get("xy", lambda: self.X * self.Y)

    @property
    def inv_rho_y(self):  # 1 / (rho (Y + rho))
        return self._get("inv_rho_y", lambda: 1.0 / (self.rho * self.y_rho))

    @property
    def inv_rho_x(self):  # 1 / (rho (X + rho))
        return self._get("inv_rho_x", lambda: 1.0 / (self.rho * self.x_rho))

    @property
    def inv_rho_rho_z(self):  # 1 / (rho (rho + z))
        return self._get("inv_rho_rho_z", lambda: 1.0 / (self.rho * self.rho_z))

    def value(self, name):
        if name in ("Psi_yyy", "Omega_yyy"):
            if self._swapped is None:
                self._swapped = CornerFunctions(self.Y, self.X, self.z)
            return self._swapped.value(name.replace("yyy", "xxx"))
        return self._get(name, lambda: getattr(self, "_" + name)())

    def _Phi_x(self):
        return np.log(self.y_rho)

    def _Phi_y(self):
        return np.log(self.x_rho)

    def _Phi_z(self):
        return np.arctan2(-self.X * self.Y, self.z * self.rho)

    def _Phi_xx(self):
        return self.X * self.inv_rho_y

    def _Phi_yy(self):
        return self.Y * self.inv_rho_x

    def _Phi_xy(self):
        return 1.0 / self.rho

    def _Phi_xz(self):
        return self.z * self.inv_rho_y

    def _Phi_yz(self):
        return self.z * self.inv_rho_x

    def _xy_rho_minus_z(self):  # X Y (rho - z)
        return self._get(
            "xy_rho_minus_z", lambda: self.xy * ((self.X * self.X + self.Y * self.Y) / self.rho_z)
        )

    def _Psi_xx(self):
        X, Y, z = self.X, self.Y, self.z
        return np.arctan2(self._xy_rho_minus_z(), X * X * self.rho + z * Y * Y)

    def _Psi_yy(self):
        # Psi is harmonic and Psi_zz = Phi_z: Psi_yy = -Phi_z - Psi_xx, up to terms that the corner
        # differences cancel (one arctangent less than its own closed form)
        total = np.add(self.value("Phi_z"), self.value("Psi_xx"))
        return np.negative(total, out=total) if isinstance(total, np.ndarray) else -total

    def _Psi_xy(self):
        return np.log(self.rho_z)

    def _Psi_xxx(self):
        X, Y, z = self.X, self.Y, self.z
        return -Y * (X * X - z * self.rho) / (self.rho * self.rho_z * (X * X + z * z))

    def _Psi_xyy(self):
        return self.Y * self.inv_rho_rho_z

    def _Psi_xxy(self):
        return self.X * self.inv_rho_rho_z

    def _Omega_xyy(self):
        return -self.Y / self.rho_z

    def _Omega_xxy(self):
        return -self.X / self.rho_z

    def _Omega_xxx(self):
        return (
            -self.value("Phi_x") - self.X * self.X * self.inv_rho_y + self.z * self.value("Psi_xxx")
        )


def patch_stresses(offset_x, offset_y, z, half_x, half_y, nu, load=(1.0, 0.0, 0.0)):
    """Stress at ``(offset_x, offset_y, z)`` from the patch centre of a uniform traction ``load``.

    ``load = (p, q_x, q_y)``: the pressure (into the body) and the shear
    traction components on the body's surface, MPa.  Returns a float array
    of shape ``(6,) + broadcast shape`` in the order of :data:`COMPONENTS`,
    MPa.  ``z >= 0``; at ``z = 0`` only away from the patch's edges.
    """
    offset_x, offset_y, z = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (offset_x, offset_y, z))
    )
    load = tuple(float(value) for value in load)
    out = np.zeros((6,) + offset_x.shape)
    corners = [
        (sx * sy, CornerFunctions(offset_x + sx * half_x, offset_y + sy * half_y, z))
        for sx in (1.0, -1.0)
        for sy in (1.0, -1.0)
    ]
    for k, component in enumerate(COMPONENTS):
        # the coefficients are per depth; with an array z they broadcast
        for name, coefficient in component_terms(component, z, nu, load).items():
            out[k] += coefficient * sum(sign * functions.value(name) for sign, functions in corners)
    return out / _TWO_PI


def parity(derivative):
    """``(x, y)`` parities (+1 even, -1 odd) in the field-minus-source offset of a derivative of a
    patch's potentials: the potentials are even in x and y, so each is that of the derivative's
    count of x's or y's."""
    counts = derivative.split("_")[1]
    return tuple(-1 if counts.count(axis) % 2 else 1 for axis in "xy")


def parity_classes(terms):
    """``{(x parity, y parity): {derivative: coefficient}}``: the terms of a component split by
    parity."""
    classes = {}
    for name, coefficient in terms.items():
        classes.setdefault(parity(name), {})[name] = coefficient
    return classes


def quarter_tables(groups, z, first, count, ny, spacing_x, spacing_y, out=None):
    """The tables (times 2 pi) of several groups of terms at the offsets
    ``i = first .. first + count - 1`` patches along x and ``j = 0 .. ny`` along y (field minus
    source, both >= 0). Shape ``(count, ny + 1)``.

    Each group is ``{derivative: coefficient}`` (one parity class of a
    component, :func:`parity_classes`); its table over all offsets is the
    quarter mirrored with the class's parities.  The corner functions are
    evaluated once per corner of the lattice of patch corners for all groups
    (each corner is shared by four patches and the functions by the
    components) and differenced.  ``out``: arrays to write the tables into.
    """
    lattice_x = (np.arange(first, first + count + 1) - 0.5) * spacing_x
    lattice_y = (np.arange(ny + 2) - 0.5) * spacing_y
    functions = CornerFunctions(lattice_x[:, None], lattice_y[None, :], z)
    tables = [np.empty((count, ny + 1)) for _ in groups] if out is None else out
    for group, table in zip(groups, tables, strict=True):
        values = None
        for name, coefficient in group.items():
            term = coefficient * functions.value(name)
            values = term if values is None else np.add(values, term, out=term)
        if values is None or np.ndim(values) < 2:
            table[...] = 0.0
            continue
        along_x = values[1:] - values[:-1]
        np.subtract(along_x[:, 1:], along_x[:, :-1], out=table)
    return tables
