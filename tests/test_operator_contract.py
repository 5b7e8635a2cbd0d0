"""The contract every influence operator passes (issue 24), run over all of them; PyLops' dot test
is the model.

For each operator on a small blanket (7 x 6 patches, not square; one rank):

* its matrix, column by column from ``apply`` of unit vectors, equals an
  independently built reference: the kernel evaluated at every patch pair
  (``kernel(x_j - x_i, y_j - y_i, A_j, B_j)``; no offset table, no FFT) or,
  for the singular edge elements, ``K1 F''`` of every pair from
  :func:`singular_coefficients` (no table gather, no FFT, no near/far split);
* the dot test ``<K x, y> = <x, K^T y>`` with the transpose it has: ``K``
  itself where the operator claims symmetry (the claim is checked on its
  matrix too), the symmetric part minus the skew one for the split operator;
* the PETSc Mat's product equals ``apply``;
* ``matvec_count`` counts each product once (the split operator: one for
  each part).

A new operator is done when it is in :data:`OPERATORS` and passes.  Three
broken operators (a transposed table, a PETSc Mat of another operator, a
false symmetry claim) fail it.
"""

import numpy as np
import pytest
from mpi4py import MPI

from contactpetsc.grid import Grid
from contactpetsc.influence import ContactKernel, make_operator
from contactpetsc.influence.dense import DenseInfluence
from contactpetsc.influence.fft import FFTInfluence
from contactpetsc.influence.kernels import TangentialKernel
from contactpetsc.influence.periodic import (
    exact_cerruti_spectrum,
    exact_spectrum,
    grid_wavenumbers,
    spectral_spectrum,
)
from contactpetsc.influence.singular import (
    EdgeWeight,
    SingularDenseInfluence,
    SingularFFTInfluence,
    singular_coefficients,
)
from contactpetsc.influence.split import SplitInfluence
from contactpetsc.influence.tangential import TangentialInfluence

SELF = MPI.COMM_SELF
UNIFORM = Grid(7, 6, 3.5, 2.4)
GRADED = Grid(7, 6, 3.5, 2.4, spacing_y="cosine")
# the y-extent is the roller's length (the singular ends at y = -1.2, +1.2); 16 patches along y put
# pairs beyond the fast operator's exact band (4 patches), where its Gauss rule applies
ROLLER = Grid(12, 16, 3.5, 2.4)
FRICTIONLESS = ContactKernel(2.76e-6)
COUPLED = ContactKernel(2.76e-6, 0.9e-6, (0.6, 0.8))
# the products agree with the reference to this, relative to its largest entry (round-off of the
# sums and of the FFT; the quadrature of F'' is the same numbers on both sides)
TOLERANCE = 1e-12
# the fast singular operator's far part is a 4-point Gauss rule in y: its error bound (4 r)^(-2 G)
# with r = 4 (singular_fast's module doc), 2.3e-10 of a coefficient; measured 2.6e-12 here
FAR_RULE_TOLERANCE = 1e-10


def weight(grid):
    return EdgeWeight(0.5 * grid.size_y, grid.y_edges)


def pair_matrix(kernel, grid):
    """``K_ij = kernel(x_j - x_i, y_j - y_i, A_j, B_j)``, every pair evaluated: the reference of a
    plain kernel."""
    x, y = np.meshgrid(grid.x, grid.y, indexing="ij")
    half_x, half_y = np.meshgrid(0.5 * grid.sides_x, 0.5 * grid.sides_y, indexing="ij")
    x, y, half_x, half_y = (values.ravel() for values in (x, y, half_x, half_y))
    return kernel(
        x[None, :] - x[:, None], y[None, :] - y[:, None], half_x[None, :], half_y[None, :]
    )


def singular_matrix(kernel, grid):
    """``K1 F''`` of every pair from :func:`singular_coefficients` (x-offset ``|i - i'|``)."""
    nx, ny = grid.shape
    field_x, field_y = np.divmod(np.arange(grid.size), ny)
    matrix = np.empty((grid.size, grid.size))
    for i in range(grid.size):
        rows = np.abs(field_x - field_x[i])
        for m in np.unique(rows):
            columns = np.flatnonzero(rows == m)
            values = singular_coefficients(
                grid, weight(grid), [m], np.full(columns.size, field_y[i]), field_y[columns]
            )
            matrix[i, columns] = kernel.k1 * values[0]
    return matrix


def periodic_matrix(grid, spectrum):
    """The circulant of a periodic blanket's operator from its eigenvalues ``spectrum(qx, qy)`` on
    the grid's (signed) wavevectors: ``K_ij = (1/N) sum_q lambda(q) exp(i q . (r_i - r_j))``, every
    term summed (no FFT).  The exact kernel's eigenvalues are :func:`exact_spectrum`'s and
    :func:`exact_cerruti_spectrum`'s (checked against the alias sums in tests/test_periodic.py),
    so the matrix here tests the operator's transforms, its halved spectrum and its symmetry
    claim, not the eigenvalues."""
    nx, ny = grid.shape
    qx = grid_wavenumbers(nx, grid.patch_size_x)
    qy = grid_wavenumbers(ny, grid.patch_size_y)
    values = spectrum(qx, qy)
    ix, iy = np.divmod(np.arange(grid.size), ny)
    dx = (ix[:, None] - ix[None, :]) * grid.patch_size_x
    dy = (iy[:, None] - iy[None, :]) * grid.patch_size_y
    matrix = np.zeros((grid.size, grid.size), dtype=complex)
    for a, along_x in enumerate(qx):
        for b, along_y in enumerate(qy):
            matrix += values[a, b] * np.exp(1j * (along_x * dx + along_y * dy))
    assert np.abs(matrix.imag).max() <= 1e-12 * np.abs(matrix.real).max()  # a real circulant
    return matrix.real / grid.size


EXACT = Grid(7, 6, 3.5, 2.4, periodic="exact")
SPECTRAL = Grid(7, 6, 3.5, 2.4, periodic="spectral")


def _exact_values(qx, qy, kernel=FRICTIONLESS):
    hx, hy = EXACT.patch_size_x, EXACT.patch_size_y
    values = exact_spectrum(qx, qy, hx, hy, kernel.k1)
    if kernel.k2:
        values = values + exact_cerruti_spectrum(qx, qy, hx, hy, kernel.k2, kernel.direction)
    return values


# name -> (build the operator, its reference matrix[, the tolerance of its matrix])
OPERATORS = {
    "dense": (
        lambda: DenseInfluence(UNIFORM, SELF, FRICTIONLESS),
        lambda: pair_matrix(FRICTIONLESS, UNIFORM),
    ),
    "dense coupled": (
        lambda: DenseInfluence(UNIFORM, SELF, COUPLED),
        lambda: pair_matrix(COUPLED, UNIFORM),
    ),
    "dense graded": (
        lambda: DenseInfluence(GRADED, SELF, FRICTIONLESS),
        lambda: pair_matrix(FRICTIONLESS, GRADED),
    ),
    "fft": (
        lambda: FFTInfluence(UNIFORM, SELF, FRICTIONLESS),
        lambda: pair_matrix(FRICTIONLESS, UNIFORM),
    ),
    "fft coupled": (
        lambda: FFTInfluence(UNIFORM, SELF, COUPLED),
        lambda: pair_matrix(COUPLED, UNIFORM),
    ),
    "fft cerruti alone": (
        lambda: FFTInfluence(UNIFORM, SELF, COUPLED.cerruti_part()),
        lambda: pair_matrix(COUPLED.cerruti_part(), UNIFORM),
    ),
    "split fft": (
        lambda: make_operator("fft", UNIFORM, SELF, COUPLED, split=True),
        lambda: pair_matrix(COUPLED, UNIFORM),
    ),
    "split dense": (
        lambda: make_operator("dense", UNIFORM, SELF, COUPLED, split=True),
        lambda: pair_matrix(COUPLED, UNIFORM),
    ),
    "singular dense": (
        lambda: SingularDenseInfluence(ROLLER, SELF, FRICTIONLESS, weight(ROLLER)),
        lambda: singular_matrix(FRICTIONLESS, ROLLER),
    ),
    "singular table": (
        lambda: SingularFFTInfluence(ROLLER, SELF, FRICTIONLESS, weight(ROLLER)),
        lambda: singular_matrix(FRICTIONLESS, ROLLER),
    ),
    "periodic exact": (
        lambda: make_operator("fft", EXACT, SELF, FRICTIONLESS),
        lambda: periodic_matrix(EXACT, _exact_values),
    ),
    "periodic coupled": (
        lambda: make_operator("fft", EXACT, SELF, COUPLED),
        lambda: periodic_matrix(EXACT, lambda qx, qy: _exact_values(qx, qy, COUPLED)),
    ),
    "periodic split": (
        lambda: make_operator("fft", EXACT, SELF, COUPLED, split=True),
        lambda: periodic_matrix(EXACT, lambda qx, qy: _exact_values(qx, qy, COUPLED)),
    ),
    "periodic spectral": (
        lambda: make_operator("fft", SPECTRAL, SELF, FRICTIONLESS),
        lambda: periodic_matrix(SPECTRAL, lambda qx, qy: spectral_spectrum(qx, qy, 2.76e-6)),
    ),
    "singular fast": (
        lambda: make_operator("fft", ROLLER, SELF, FRICTIONLESS, edge_weight=weight(ROLLER)),
        lambda: singular_matrix(FRICTIONLESS, ROLLER),
        FAR_RULE_TOLERANCE,
    ),
}


def matrix_of(operator):
    size = operator.grid.size
    columns = [operator.apply(np.eye(1, size, j).ravel()).ravel() for j in range(size)]
    return np.array(columns).T


def contract_failures(operator, reference, tolerance=TOLERANCE):
    """What ``operator`` gets wrong of the contract, against its ``reference`` matrix (empty: it
    passes).

    ``tolerance``: of the matrix against the reference (relative to its largest entry); the dot test
    and the symmetry hold to :data:`TOLERANCE` whatever the operator's own approximation."""
    failures = []
    rng = np.random.default_rng(7)
    size = operator.grid.size
    scale = np.max(np.abs(reference))
    before = operator.matvec_count
    matrix = matrix_of(operator)
    per_product = 2 if isinstance(operator, SplitInfluence) else 1
    if operator.matvec_count - before != per_product * size:
        failures.append(
            f"matvec_count counted {operator.matvec_count - before} for {size} products"
        )
    difference = np.max(np.abs(matrix - reference)) / scale
    if not difference <= tolerance:
        failures.append(f"the matrix differs from the reference by {difference:.1e} (relative)")
    x, y = rng.standard_normal(size), rng.standard_normal(size)
    product = float(operator.apply(x).ravel() @ y)
    if operator.symmetric:
        asymmetry = np.max(np.abs(matrix - matrix.T)) / scale
        if not asymmetry <= TOLERANCE:
            failures.append(f"claims symmetry, but K - K^T is {asymmetry:.1e} (relative)")
        transpose_y = operator.apply(y).ravel()
    elif isinstance(operator, SplitInfluence):
        # K^T = K1 F - K2 F': the Cerruti part is antisymmetric
        transpose_y = operator.normal.apply(y).ravel() - operator.cerruti.apply(y).ravel()
    else:
        transpose_y = reference.T @ y
    dot = abs(product - float(x @ transpose_y)) / (np.linalg.norm(matrix @ x) * np.linalg.norm(y))
    if not dot <= TOLERANCE:
        failures.append(f"dot test <K x, y> = <x, K^T y> fails by {dot:.1e}")
    mat = operator.petsc_mat()
    vec_x, vec_y = mat.createVecs()
    vec_x.array[:] = x
    mat.mult(vec_x, vec_y)
    expected = operator.apply(x).ravel()
    petsc = np.max(np.abs(vec_y.array_r - expected)) / np.max(np.abs(expected))
    if not petsc <= 1e-14:
        failures.append(f"the PETSc Mat's product differs from apply by {petsc:.1e}")
    return failures


@pytest.mark.parametrize("name", sorted(OPERATORS))
def test_every_operator_passes_the_contract(name):
    build, reference, *tolerance = OPERATORS[name]
    assert contract_failures(build(), reference(), *tolerance) == []


def test_the_symmetric_operators_are_the_ones_the_cg_may_use():
    claims = {name: entry[0]().symmetric for name, entry in OPERATORS.items()}
    symmetric = {name for name, symmetric in claims.items() if symmetric}
    assert symmetric == {"dense", "fft", "periodic exact", "periodic spectral"}, claims


class _Transposed:
    """A kernel evaluated at the opposite offsets: the operator of ``K^T`` (a transposed table)."""

    def __init__(self, kernel):
        self.kernel, self.is_even, self.is_odd = kernel, kernel.is_even, kernel.is_odd

    def __call__(self, offset_x, offset_y, half_x, half_y):
        return self.kernel(-np.asarray(offset_x), -np.asarray(offset_y), half_x, half_y)


class _WrongMat(FFTInfluence):
    """An FFT operator whose PETSc Mat applies another operator (a kernel 1e-6 larger)."""

    def petsc_mat(self):
        return DenseInfluence(
            self.grid, self.comm, ContactKernel(self.kernel.k1 * (1 + 1e-6))
        ).petsc_mat()


class _FalselySymmetric(DenseInfluence):
    symmetric = True


@pytest.mark.parametrize(
    "broken, reference, words",
    [
        (
            lambda: FFTInfluence(UNIFORM, SELF, _Transposed(COUPLED)),
            lambda: pair_matrix(COUPLED, UNIFORM),
            "differs from the reference",
        ),
        (
            lambda: _WrongMat(UNIFORM, SELF, FRICTIONLESS),
            lambda: pair_matrix(FRICTIONLESS, UNIFORM),
            "PETSc Mat",
        ),
        (
            lambda: _FalselySymmetric(GRADED, SELF, FRICTIONLESS),
            lambda: pair_matrix(FRICTIONLESS, GRADED),
            "claims symmetry",
        ),
    ],
    ids=["transposed table", "wrong petsc_mat", "false symmetry claim"],
)
def test_a_broken_operator_fails_the_contract(broken, reference, words):
    failures = contract_failures(broken(), reference())
    assert any(words in failure for failure in failures), failures


# the tangential operator's blocks (issue 26) as scalar operators, and the 2 x 2 operator itself
TANGENTIAL_BLOCKS = {
    component: (
        lambda component=component: FFTInfluence(
            UNIFORM, SELF, TangentialKernel(8.0e4, 0.3, component)
        ),
        lambda component=component: pair_matrix(TangentialKernel(8.0e4, 0.3, component), UNIFORM),
    )
    for component in ("xx", "yy", "xy")
}


@pytest.mark.parametrize("component", sorted(TANGENTIAL_BLOCKS))
def test_every_tangential_block_passes_the_contract(component):
    build, reference = TANGENTIAL_BLOCKS[component]
    assert contract_failures(build(), reference()) == []


@pytest.mark.parametrize("kind", ["fft", "dense"])
def test_the_tangential_operator_is_its_blocks_every_pair_evaluated(kind):
    """``[[A_xx, A_xy], [A_xy, A_yy]]`` column by column (the FFT's product in Fourier space, or
    the dense blocks) against the kernels evaluated at every pair; symmetric; one count a product.
    It has no PETSc Mat: no KSP uses it."""
    operator = TangentialInfluence(kind, UNIFORM, SELF, 8.0e4, 0.3)
    blocks = {c: pair_matrix(TangentialKernel(8.0e4, 0.3, c), UNIFORM) for c in ("xx", "yy", "xy")}
    reference = np.block([[blocks["xx"], blocks["xy"]], [blocks["xy"], blocks["yy"]]])
    size = 2 * UNIFORM.size
    matrix = np.array([operator.apply(np.eye(1, size, j).ravel()).ravel() for j in range(size)]).T
    assert operator.matvec_count == size
    scale = np.max(np.abs(reference))
    assert np.max(np.abs(matrix - reference)) <= TOLERANCE * scale
    assert np.max(np.abs(matrix - matrix.T)) <= TOLERANCE * scale
