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

# each component of each unit load as (coefficient(z, nu), derivative) terms; Phi_zz = -(Phi_xx + Phi_yy)
TERMS = {
    "p": {
        "xx": ((lambda z, nu: 2 * nu, "Phi_z"), (lambda z, nu: -(1 - 2 * nu), "Psi_xx"), (lambda z, nu: -z, "Phi_xx")),
        "yy": ((lambda z, nu: 2 * nu, "Phi_z"), (lambda z, nu: -(1 - 2 * nu), "Psi_yy"), (lambda z, nu: -z, "Phi_yy")),
        "zz": ((lambda z, nu: 1.0, "Phi_z"), (lambda z, nu: z, "Phi_xx"), (lambda z, nu: z, "Phi_yy")),
        "xy": ((lambda z, nu: -(1 - 2 * nu), "Psi_xy"), (lambda z, nu: -z, "Phi_xy")),
        "xz": ((lambda z, nu: -z, "Phi_xz"),),
        "yz": ((lambda z, nu: -z, "Phi_yz"),),
    },
    "qx": {
        "xx": ((lambda z, nu: 2 * (1 + nu), "Phi_x"), (lambda z, nu: 2 * nu, "Omega_xxx"), (lambda z, nu: -z, "Psi_xxx")),
        "yy": ((lambda z, nu: 2 * nu, "Phi_x"), (lambda z, nu: 2 * nu, "Omega_xyy"), (lambda z, nu: -z, "Psi_xyy")),
        "zz": ((lambda z, nu: -z, "Phi_xz"),),
        "xy": ((lambda z, nu: 1.0, "Phi_y"), (lambda z, nu: 2 * nu, "Omega_xxy"), (lambda z, nu: -z, "Psi_xxy")),
        "xz": ((lambda z, nu: 1.0, "Phi_z"), (lambda z, nu: -z, "Phi_xx")),
        "yz": ((lambda z, nu: -z, "Phi_xy"),),
    },
}
# q_y is q_x with x and y exchanged: its component c is q_x's SWAP_COMPONENT[c] with each derivative's
# x and y exchanged (SWAP_DERIVATIVE)
SWAP_COMPONENT = {"xx": "yy", "yy": "xx", "zz": "zz", "xy": "xy", "xz": "yz", "yz": "xz"}
SWAP_DERIVATIVE = {"Phi_x": "Phi_y", "Phi_y": "Phi_x", "Phi_z": "Phi_z", "Phi_xx": "Phi_yy", "Phi_yy": "Phi_xx",
                   "Phi_xy": "Phi_xy", "Phi_xz": "Phi_yz", "Phi_yz": "Phi_xz", "Psi_xx": "Psi_yy",
                   "Psi_yy": "Psi_xx", "Psi_xy": "Psi_xy", "Psi_xxx": "Psi_yyy", "Psi_xyy": "Psi_xxy",
                   "Psi_xxy": "Psi_xyy", "Omega_xxx": "Omega_yyy", "Omega_xyy": "Omega_xxy",
                   "Omega_xxy": "Omega_xyy"}


def component_terms(component, z, nu, load):
    """``{derivative: coefficient}`` of one stress component (times 2 pi) of the traction ``load = (p, q_x, q_y)``."""
    pressure, shear_x, shear_y = load
    terms = {}
    for factor, table, name, swap in ((pressure, TERMS["p"], component, False),
                                      (shear_x, TERMS["qx"], component, False),
                                      (shear_y, TERMS["qx"], SWAP_COMPONENT[component], True)):
        if not factor:
            continue
        for coefficient, derivative in table[name]:
            key = SWAP_DERIVATIVE[derivative] if swap else derivative
            terms[key] = terms.get(key, 0.0) + factor * coefficient(z, nu)
    return terms


def _plus(a, rho, rest):
    """``a + rho`` without cancellation when ``a < 0`` (``rest = rho^2 - a^2``)."""
    total = np.array(a + rho, dtype=float)
    negative = np.broadcast_to(a < 0.0, total.shape)
    if negative.any():
        shape = total.shape
        total[negative] = (np.broadcast_to(rest, shape)[negative]
                           / (np.broadcast_to(rho, shape)[negative] - np.broadcast_to(a, shape)[negative]))
    return total


class CornerFunctions:
    """The corner functions of the potentials' derivatives at corner offsets ``(X, Y)`` and depth ``z``.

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
        return self._get("rho", lambda: np.sqrt(self.X * self.X + self.Y * self.Y + self.z * self.z))

    @property
    def y_rho(self):  # Y + rho
        return self._get("y_rho", lambda: _plus(self.Y, self.rho, self.X * self.X + self.z * self.z))

    @property
    def x_rho(self):  # X + rho
        return self._get("x_rho", lambda: _plus(self.X, self.rho, self.Y * self.Y + self.z * self.z))

    @property
    def rho_z(self):
        return self._get("rho_z", lambda: self.rho + self.z)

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
        return -np.arctan2(self.X * self.Y, self.z * self.rho)

    def _Phi_xx(self):
        return self.X / (self.rho * self.y_rho)

    def _Phi_yy(self):
        return self.Y / (self.rho * self.x_rho)

    def _Phi_xy(self):
        return 1.0 / self.rho

    def _Phi_xz(self):
        return self.z / (self.rho * self.y_rho)

    def _Phi_yz(self):
        return self.z / (self.rho * self.x_rho)

    def _rho_minus_z(self):
        return (self.X * self.X + self.Y * self.Y) / self.rho_z

    def _Psi_xx(self):
        X, Y, z = self.X, self.Y, self.z
        return np.arctan2(X * Y * self._rho_minus_z(), X * X * self.rho + z * Y * Y)

    def _Psi_yy(self):
        X, Y, z = self.X, self.Y, self.z
        return np.arctan2(X * Y * self._rho_minus_z(), Y * Y * self.rho + z * X * X)

    def _Psi_xy(self):
        return np.log(self.rho_z)

    def _Psi_xxx(self):
        X, Y, z = self.X, self.Y, self.z
        return -Y * (X * X - z * self.rho) / (self.rho * self.rho_z * (X * X + z * z))

    def _Psi_xyy(self):
        return self.Y / (self.rho * self.rho_z)

    def _Psi_xxy(self):
        return self.X / (self.rho * self.rho_z)

    def _Omega_xyy(self):
        return -self.Y / self.rho_z

    def _Omega_xxy(self):
        return -self.X / self.rho_z

    def _Omega_xxx(self):
        return -self.value("Phi_x") - self.X * self.X / (self.rho * self.y_rho) + self.z * self.value("Psi_xxx")


def combined_corner_values(terms, X, Y, z):
    """``sum coefficient * corner function`` of ``terms`` at the corner offsets ``(X, Y)`` (broadcast)."""
    functions = CornerFunctions(X, Y, z)
    total = 0.0
    for name, coefficient in terms.items():
        total = total + coefficient * functions.value(name)
    return total


def patch_stresses(offset_x, offset_y, z, half_x, half_y, nu, load=(1.0, 0.0, 0.0)):
    """Stress at ``(offset_x, offset_y, z)`` from the patch centre of a uniform traction ``load``.

    ``load = (p, q_x, q_y)``: the pressure (into the body) and the shear
    traction components on the body's surface, MPa.  Returns a float array
    of shape ``(6,) + broadcast shape`` in the order of :data:`COMPONENTS`,
    MPa.  ``z >= 0``; at ``z = 0`` only away from the patch's edges.
    """
    offset_x, offset_y, z = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (offset_x, offset_y, z)))
    load = tuple(float(value) for value in load)
    out = np.zeros((6,) + offset_x.shape)
    corners = [(sx * sy, CornerFunctions(offset_x + sx * half_x, offset_y + sy * half_y, z))
               for sx in (1.0, -1.0) for sy in (1.0, -1.0)]
    for k, component in enumerate(COMPONENTS):
        # the coefficients are per depth; with an array z they broadcast
        for name, coefficient in component_terms(component, z, nu, load).items():
            out[k] += coefficient * sum(sign * functions.value(name) for sign, functions in corners)
    return out / _TWO_PI


def y_parity(derivative):
    """+1 or -1: a patch's potentials are even in x and y, so a derivative has the parity of its count of y's."""
    return -1.0 if derivative.split("_")[1].count("y") % 2 else 1.0


def table_rows(terms, z, dx, ny, spacing_x, spacing_y):
    """Rows of the padded convolution table of one stress component (times 2 pi) at depth ``z``.

    ``dx``: the field-minus-source x-offsets of the rows (runs of constant
    step ``+-spacing_x``, as the FFT's circular layout gives them); the
    columns are the ``2 ny`` field-minus-source y-offsets of the circular
    layout (column ``n`` holds ``n`` patches for ``n < ny``, ``n - 2 ny``
    beyond; column ``ny``, never reached by a linear convolution, ``-ny``).
    The corner functions are evaluated once per corner of the lattice of
    patch corners and differenced (each corner is shared by four patches),
    and only for the offsets ``dy >= 0``: the terms even and odd in y are
    summed apart and mirrored.  Shape ``(len(dx), 2 ny)``.
    """
    half_x = 0.5 * spacing_x
    lattice_y = (np.arange(ny + 2) - 0.5) * spacing_y  # the corners of the offsets 0 .. ny patches
    groups = [{name: c for name, c in terms.items() if y_parity(name) == sign} for sign in (1.0, -1.0)]
    out = np.empty((len(dx), 2 * ny))
    start = 0
    while start < len(dx):
        stop = start + 1
        step = dx[stop] - dx[start] if stop < len(dx) else -spacing_x
        if abs(abs(step) - spacing_x) > 1e-9 * spacing_x:  # a lone row (the circular layout's jump)
            step = -spacing_x
        while stop < len(dx) and abs(dx[stop] - dx[stop - 1] - step) <= 1e-9 * spacing_x:
            stop += 1
        count = stop - start
        first = dx[start] + (half_x if step < 0 else -half_x)
        lattice_x = first + step * np.arange(count + 1)
        functions = CornerFunctions(lattice_x[:, None], lattice_y[None, :], z)
        halves = []
        for group in groups:
            values = 0.0
            for name, coefficient in group.items():
                values = values + coefficient * functions.value(name)
            if np.ndim(values) == 0:
                halves.append(np.zeros((count, ny + 1)))
                continue
            along_x = values[:-1] - values[1:] if step < 0 else values[1:] - values[:-1]
            halves.append(along_x[:, 1:] - along_x[:, :-1])  # offsets 0 .. ny
        even, odd = halves
        out[start:stop, :ny + 1] = even + odd
        out[start:stop, ny + 1:] = (even - odd)[:, ny - 1:0:-1]  # offsets -(ny - 1) .. -1
        out[start:stop, ny] = (even - odd)[:, ny]  # never reached; the mirror keeps the table's parity
        start = stop
    return out
