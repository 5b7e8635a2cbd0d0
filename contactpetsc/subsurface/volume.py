"""The stress field below the contact, one depth layer at a time (issue 13).

For the converged surface tractions (the pressure ``p`` and, when sliding,
the shear ``q = mu p s`` on body 2, ``-q`` on body 1) each of the six stress
components at depth ``z`` is a discrete linear convolution of ``p`` with
the exact stress of a uniformly loaded patch
(:mod:`contactpetsc.subsurface.kernels`): translation-invariant in x and y
at each depth.  So per layer and component: the table of the combined
normal + tangential kernel (one table: friction costs no extra transform),
its padded 2-D FFT, the product with the traction's spectrum (transformed
once for all layers) and one inverse FFT; the FFT operator's transposes
distribute it over the ranks like the surface solve.  Each layer's fields
go to the writer and are dropped: the volume is never in memory.

Components are in the body's frame: x, y those of the blanket and z the
depth into the body (for body 1 that frame is the mirror image of the
blanket's, in which body 1 is loaded like body 2 by ``p`` and ``-q``).
"""

import dataclasses
import math
import time

import numpy as np
import scipy.fft
from mpi4py import MPI

from ..influence.fft import FFTInfluence, row_block
from ..influence.transpose import StreamedTranspose
from ..results import TIE
from ..summary import RangeLocation, SubsurfaceMaximum, SubsurfaceSummary
from .derived import Deviator, hydrostatic, principal, tresca, von_mises
from .kernels import COMPONENTS, component_terms, parity_classes, quarter_tables

# geometric layers: the last spacing is this many times the first
GEOMETRIC_RATIO = 20.0
# the order of XDMF's "Tensor6" attribute
TENSOR6 = ("xx", "xy", "xz", "yy", "yz", "zz")
# the largest block of a derived field made at a time
BLOCK_BYTES = 1 << 18
# the summary's maxima: field -> (sense, what)
# corner lattice values per block of quarter-table rows (a few arrays of them stay in cache)
QUARTER_BLOCK_VALUES = 1 << 16
# the most quarter tables (each (nx + 1) x (ny + 1) values / ranks) one pass over the corner lattice
# makes: six, a layer's worth (one class a component without friction, so one pass; two or three
# with)
TABLES_PER_PASS = 6
# the load fields of a shear traction of its own: q_x and q_y, each a unit traction per unit field
UNIT_SHEARS = ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
MAXIMA = {
    "max_shear": "max",
    "von_mises": "max",
    "tresca": "max",
    "hydrostatic": "min",
    "orthogonal_shear": "abs",
}


def layer_depths(settings):
    """The depths ``z_k`` (mm) of the layers, from the surface (``z_0 = 0``) to
    ``settings.depth``."""
    count = settings.layers
    steps = np.arange(count, dtype=float)
    if settings.spacing == "uniform":
        return settings.depth * steps / (count - 1)
    ratio = GEOMETRIC_RATIO ** (1.0 / (count - 2))
    return settings.depth * (ratio**steps - 1.0) / (ratio ** (count - 1) - 1.0)


def output_arrays(settings):
    """The arrays a volume file holds for the requested fields: ``name -> components`` (1, 3 or
    6)."""
    arrays = {}
    for name in settings.fields:
        if name == "principal":
            arrays["principal"] = 3
        elif name == "stress":
            arrays["stress"] = 6
        elif name == "orthogonal_shear":
            arrays["orthogonal_shear_xz"] = 1
            arrays["orthogonal_shear_yz"] = 1
        else:
            arrays[name] = 1
    return arrays


class StressLayers:
    """The six stress components on the local rows of the blanket at any depth. Collective.

    ``pressure``: the local rows of ``p`` (MPa, into the body); ``shear``:
    the shear traction on the body per unit pressure, ``(q_x / p, q_y / p)`` (full sliding); or
    ``traction``: the shear traction's components on the body, ``(2, local rows)`` MPa, a field
    of its own (stick and slip: ``friction.regime = "shift"``).  A load proportional to ``p`` is
    one field, whose products with every term of a component are one; a traction of its own adds
    two fields, each with its own spectrum, and a component's products with the three are summed
    before its inverse transform (one a component either way).

    Per layer and component the table of the combined normal + tangential
    kernel is made for the offsets ``dx, dy >= 0`` only, split by parity in
    x and y (:func:`~contactpetsc.subsurface.kernels.parity_classes`: one
    class without friction, two with a shear along x or y): the padded
    table is each class's quarter mirrored, so its transform is a cosine or
    sine transform (DCT-I, DST-I) of the quarter, real, in place: along y on
    this rank's rows of the quarter, then (the quarters sent to x-aligned
    columns, the FFT operator's distribution) along x.  The corner functions
    are evaluated once a block of rows for several components (a pass holds
    at most :data:`TABLES_PER_PASS` quarters).
    """

    def __init__(self, grid, comm, poisson_ratio, pressure, shear=(0.0, 0.0), traction=None):
        self.grid, self.comm, self.nu = grid, comm, poisson_ratio
        self.operator = FFTInfluence(grid, comm, None)
        self.layout = self.operator.layout
        # each load field with its traction per unit field, (p, q_x, q_y)
        if traction is None:
            fields = [(pressure, (1.0,) + tuple(float(value) for value in shear))]
        else:
            fields = [(pressure, (1.0, 0.0, 0.0))]
            fields += [(part, unit) for part, unit in zip(traction, UNIT_SHEARS, strict=True)]
        self.units = [unit for _, unit in fields]
        # the conjugate of each field's spectrum, once for all layers and components (the products
        # are formed conjugated, which saves the inverse transform a pass)
        self.loads_conj = [
            np.conjugate(
                self.operator.transform(
                    np.ascontiguousarray(values, dtype=float).reshape(self.layout.local_shape)
                )
            )
            for values, _ in fields
        ]
        # a component's products with several fields are summed here
        self._sum = None if len(fields) == 1 else np.empty_like(self.loads_conj[0])
        nx, ny = grid.shape
        self._quarter = StreamedTranspose(comm, (nx + 1, ny + 1), row_block(ny), dtype=float)
        if self._quarter.col_count != self.loads_conj[0].shape[1]:
            raise RuntimeError(
                "the quarter tables' columns are distributed unlike the traction's spectrum"
            )

    def __call__(self, z):
        """``(6, row_count, ny)``: the components of
        :data:`~contactpetsc.subsurface.kernels.COMPONENTS`, MPa."""
        out = np.empty((6,) + self.layout.local_shape)
        # a component's terms by load field and parity class, {(field, parity): terms}; the tables
        # are linear in the coefficients: the 1 / (2 pi) of the stresses goes there
        classes = [
            {
                (field, key): terms
                for field, unit in enumerate(self.units)
                for key, terms in parity_classes(
                    {
                        name: coefficient / (2.0 * math.pi)
                        for name, coefficient in component_terms(
                            component, z, self.nu, unit
                        ).items()
                    }
                ).items()
            }
            for component in COMPONENTS
        ]
        for group in _passes([len(component) for component in classes]):
            rows = self._quarter_rows(z, {k: classes[k] for k in group})
            for k in group:
                columns = {key: self._columns(rows.pop((k, key))) for key in classes[k]}
                self.operator.transform_back(self._products(columns), out[k], conjugated=True)
        return out

    def _products(self, columns):
        """The conjugate of a component's padded spectrum times the load's, summed over the load
        fields (``columns``: ``{(field, parity): x-aligned columns}``); in ``operator.work`` for
        one field. Collective."""
        fields = sorted({field for field, _ in columns})
        work = self.operator.work
        if self._sum is not None:
            self._sum[...] = 0.0
        for field in fields:
            self._product(
                {key: values for (owner, key), values in columns.items() if owner == field},
                self.loads_conj[field],
            )
            if self._sum is None:
                return work
            self._sum += work
        return work if self._sum is None else self._sum

    def _quarter_rows(self, z, classes):
        """``{(component, parity): this rank's quarter rows, transformed along y}``."""
        grid, quarter = self.grid, self._quarter
        ny = grid.ny
        keys = [(k, key) for k, component in classes.items() for key in component]
        groups = [classes[k][key] for k, key in keys]
        rows = {k_key: np.empty((quarter.row_count, ny + 1)) for k_key in keys}
        step = max(1, QUARTER_BLOCK_VALUES // (ny + 2))
        for lo in range(0, quarter.row_count, step):
            count = min(step, quarter.row_count - lo)
            blocks = [rows[k_key][lo : lo + count] for k_key in keys]
            quarter_tables(
                groups,
                z,
                quarter.row_start + lo,
                count,
                ny,
                grid.patch_size_x,
                grid.patch_size_y,
                out=blocks,
            )
            for (_, (_, (_, py))), block in zip(keys, blocks, strict=True):
                _sine_or_cosine(block, py, axis=1)
        return rows

    def _columns(self, rows):
        """The quarter's x-aligned columns of this rank, ``(nx + 1, col_count)``. Collective."""
        if self.comm.Get_size() == 1:
            return rows
        columns = np.empty((self.grid.nx + 1, self._quarter.col_count))
        return self._quarter.forward(lambda lo, hi: rows[lo:hi], columns)

    def _product(self, columns, load):
        """``operator.work`` = the conjugate of (the component's padded spectrum times a load
        field's; ``load`` its conjugate spectrum).

        From the columns of the component's parity classes ``(px, py)``: with
        ``S`` a class's sine/cosine transform along x, the spectrum at the
        x-frequencies ``m = 0 .. nx`` is ``sum phase * S`` (``phase =
        (-i)^(number of odd parities)``) and at ``2 nx - m`` ``sum phase * px * S``.
        """
        nx = self.grid.nx
        work = self.operator.work
        parts = [
            (_sine_or_cosine(values, px, axis=0), np.conjugate((-1j) ** ((px < 0) + (py < 0))), px)
            for (px, py), values in columns.items()
        ]
        if len(parts) == 1:
            ((spectrum, phase, px),) = parts
            _times(work[: nx + 1], load[: nx + 1], spectrum, phase)
            _times(work[nx + 1 :], load[nx + 1 :], spectrum[nx - 1 : 0 : -1], phase * px)
            return
        # each part (real, imaginary) is written by its first class and added to by the others: no
        # zeroing
        written = set()
        for spectrum, phase, px in parts:
            first = (phase.imag == 0.0) not in written
            written.add(phase.imag == 0.0)
            _add(work[: nx + 1], spectrum, phase, first)
            _add(work[nx + 1 :], spectrum[nx - 1 : 0 : -1], phase * px, first)
        for real in {True, False} - written:
            (work.real if real else work.imag)[...] = 0.0
        work *= load


def _passes(counts):
    """Groups of consecutive components whose tables are made in one pass, at most
    :data:`TABLES_PER_PASS` quarters each (``counts``: each component's number of parity
    classes)."""
    passes, current, held = [], [], 0
    for k, count in enumerate(counts):
        if current and held + count > TABLES_PER_PASS:
            passes.append(current)
            current, held = [], 0
        current.append(k)
        held += count
    return passes + [current]


def _sine_or_cosine(values, parity, axis):
    """In place along ``axis``: the transform of the padded table mirrored with ``parity`` from its
    offsets ``0 .. n``, a DCT-I (even: the real rFFT) or a DST-I (odd: minus the imaginary part; 0
    at 0 and n)."""
    n = values.shape[axis] - 1

    def along(index):
        return tuple(index if k == axis else slice(None) for k in range(values.ndim))

    if parity > 0:
        target, result = values, scipy.fft.dct(values, type=1, axis=axis, overwrite_x=True)
    else:
        values[along([0, n])] = 0.0
        if n < 2:
            return values
        target = values[along(slice(1, n))]
        result = scipy.fft.dst(target, type=1, axis=axis, overwrite_x=True)
    if not np.shares_memory(result, target):
        target[...] = result
    return values


def _times(out, load, values, phase):
    """``out = phase * values * load`` for a real array ``values`` and ``phase`` one of 1, -1, i,
    -i."""
    if phase.imag == 0.0:
        np.multiply(load, values if phase.real > 0 else -values, out=out)
        return
    # i (a + i b) = -b + i a, -i (a + i b) = b - i a: the products, then the sign of one part (no
    # temporaries)
    np.multiply(load.imag, values, out=out.real)
    np.multiply(load.real, values, out=out.imag)
    negated = out.real if phase.imag > 0 else out.imag
    np.negative(negated, out=negated)


def _add(out, values, phase, first=False):
    """``out += phase * values`` for a real array ``values`` and ``phase`` one of 1, -1, i, -i;
    ``first``: ``out``'s part that the phase names (real or imaginary) is set, not added to."""
    part = out.real if phase.imag == 0.0 else out.imag
    sign = phase.real if phase.imag == 0.0 else phase.imag
    if first:
        np.multiply(values, sign, out=part)
    elif sign > 0:
        np.add(part, values, out=part)
    else:
        np.subtract(part, values, out=part)


def _first_tie(values):
    """The largest of ``values`` and the flat index of the first value within :data:`TIE` of it
    (row-major)."""
    top = float(np.max(values))
    return top, int(np.flatnonzero(values.ravel() >= top - TIE * abs(top))[0])


def _beyond_tie(value, best):
    """Whether ``value`` is larger than ``best`` by more than a tie (round-off between mirror
    points)."""
    return best is None or value > best + TIE * abs(best)


class _Maxima:
    """Running extremes of the derived fields with their locations, reduced over the ranks at the
    end.

    Values within :data:`~contactpetsc.results.TIE` of each other are ties (the mirror points of a
    symmetric scene, equal but for round-off): the first in row-major order, the shallower layer,
    the lower rank wins, so that the location does not depend on the last bits of the sums (another
    stack, another rank count)."""

    def __init__(self, layout, grid, names):
        self.x, self.y = layout.local_x(), grid.y
        self.best = {name: None for name in names}
        self.range = None

    def update(self, name, values, z):
        sense = MAXIMA[name]
        if values.size == 0:
            return
        key = np.abs(values) if sense == "abs" else (-values if sense == "min" else values)
        top, first = _first_tie(key)
        index = np.unravel_index(first, values.shape)
        best = self.best[name]
        if _beyond_tie(top, None if best is None else best[0]):
            self.best[name] = (
                top,
                float(values[index]),
                [float(self.x[index[0]]), float(self.y[index[1]]), float(z)],
            )

    def update_range(self, comm, shear_xz, z):
        """The range of tau_xz along x (the rolling direction) on each line of constant y at this
        depth."""
        ny = self.y.size
        high = np.max(shear_xz, axis=0) if shear_xz.size else np.full(ny, -np.inf)
        low = np.min(shear_xz, axis=0) if shear_xz.size else np.full(ny, np.inf)
        comm.Allreduce(MPI.IN_PLACE, high, op=MPI.MAX)
        comm.Allreduce(MPI.IN_PLACE, low, op=MPI.MIN)
        top, j = _first_tie(high - low)
        if _beyond_tie(top, None if self.range is None else self.range[0]):
            self.range = (top, [float(self.y[j]), float(z)])

    def reduce(self, comm):
        gathered = comm.allgather(self.best)
        maxima = {}
        for name in self.best:
            # in rank order
            candidates = [best[name] for best in gathered if best[name] is not None]
            top = max(candidate[0] for candidate in candidates)
            key, value, location = next(
                candidate for candidate in candidates if candidate[0] >= top - TIE * abs(top)
            )
            maxima[name] = SubsurfaceMaximum(value=value, location=location)
        if "orthogonal_shear" in maxima and self.range is not None:
            maxima["orthogonal_shear"] = dataclasses.replace(
                maxima["orthogonal_shear"],
                range_along_x=self.range[0],
                range_location=RangeLocation(y=self.range[1][0], z=self.range[1][1]),
            )
        return maxima


def layer_fields(stress, arrays):
    """The output arrays of one layer (local rows) from its six components, and the derived scalars.

    Made a block of rows at a time (:data:`BLOCK_BYTES`), so that the
    temporaries of the invariants stay small (and in cache).
    """
    rows, ny = stress.shape[1:]
    values = {}
    for name in arrays:
        if name == "orthogonal_shear_xz":
            values[name] = stress[4]
        elif name == "orthogonal_shear_yz":
            values[name] = stress[5]
        else:
            components = 3 if name == "principal" else 6 if name == "stress" else 1
            values[name] = np.empty((rows, ny) if components == 1 else (rows, ny, components))
    need_angle = any(name in arrays for name in ("principal", "tresca", "max_shear"))
    need_size = need_angle or "von_mises" in arrays
    step = max(1, BLOCK_BYTES // (8 * max(ny, 1)))
    for first in range(0, rows, step):
        block = stress[:, first : first + step]
        invariants = Deviator(block, angle=need_angle) if need_size else None
        principal_stresses = principal(block, invariants) if "principal" in arrays else None
        difference = (
            tresca(block, invariants) if "tresca" in arrays or "max_shear" in arrays else None
        )
        for name, out in values.items():
            part = out[first : first + step]
            if name == "von_mises":
                part[...] = von_mises(block, invariants)
            elif name == "tresca":
                part[...] = difference
            elif name == "max_shear":
                np.multiply(difference, 0.5, out=part)
            elif name == "hydrostatic":
                part[...] = hydrostatic(block, invariants)
            elif name == "principal":
                for k in range(3):
                    part[..., k] = principal_stresses[k]
            elif name == "stress":
                for k, component in enumerate(TENSOR6):
                    part[..., k] = block[COMPONENTS.index(component)]
    return values


def load_fields(scene):
    """The load fields of ``scene``'s volume: the pressure (with the sliding shear folded in), and
    under a shift the traction's two components."""
    return 3 if scene.friction.shift else 1


def spectra_bytes(grid, ranks, fields=1):
    """A rank's share of the load fields' spectra and the work buffer (complex, padded; with
    several fields, their sum too)."""
    return (fields + 1 + (fields > 1)) * 16 * 2 * grid.nx * (grid.ny + 1) / ranks


def layer_bytes(grid, layout, comm, fields=1):
    """What a rank holds for the layers: the spectra (:func:`spectra_bytes`), a pass's quarter
    tables and one layer of six components."""
    spectra = spectra_bytes(grid, comm.Get_size(), fields)
    quarters = TABLES_PER_PASS * 8 * (grid.nx + 1) * (grid.ny + 1) / comm.Get_size()
    return spectra + quarters + 6 * 8 * layout.local_size


def _shear_per_pressure(friction, body):
    """The sliding traction over the pressure on ``body`` (1 or 2): ``mu`` times the sliding
    direction on body 2, the opposite on body 1; zero without friction."""
    if friction.coefficient <= 0.0:
        return (0.0, 0.0)
    cos_t, sin_t = friction.direction_vector
    sign = 1.0 if body == 2 else -1.0
    return (sign * friction.coefficient * cos_t, sign * friction.coefficient * sin_t)


def _track(maxima, tracked, comm, stress, values, depth):
    """Update the tracked maxima with one layer (collective for the orthogonal shear's range)."""
    for name in tracked:
        if name == "orthogonal_shear":
            maxima.update(name, stress[4], depth)
            maxima.update_range(comm, stress[4], depth)
        else:
            maxima.update(name, values[name], depth)


def _stress_layers(scene, comm, pressure, traction):
    """The layers of the chosen body's load, and its sliding shear over the pressure (None for a
    stick-slip ``traction`` on body 2, of which body 1 carries the opposite)."""
    settings = scene.subsurface
    nu = (scene.body1, scene.body2)[settings.body - 1].poisson_ratio
    if traction is None:
        shear = _shear_per_pressure(scene.friction, settings.body)
        return StressLayers(scene.grid, comm, nu, pressure, shear), shear
    sign = 1.0 if settings.body == 2 else -1.0
    on_body = [sign * np.asarray(part, dtype=float) for part in traction]
    return StressLayers(scene.grid, comm, nu, pressure, traction=on_body), None


def compute_subsurface(scene, layout, comm, pressure, writer=None, progress=None, traction=None):
    """The subsurface summary block of ``scene.subsurface``; each layer's fields to ``writer``.
    Collective.

    ``pressure``: the local rows of the surface pressure (MPa); ``traction``: the stick-slip
    traction on body 2, ``(2, local rows)`` MPa (``friction.regime = "shift"``; body 1 carries its
    opposite), or None: the sliding traction ``mu p`` (none without friction).
    """
    settings = scene.subsurface
    started = time.perf_counter()
    body = (scene.body1, scene.body2)[settings.body - 1]
    depths = layer_depths(settings)
    arrays = output_arrays(settings)
    layers, shear = _stress_layers(scene, comm, pressure, traction)
    tracked = [name for name in MAXIMA if name in settings.fields]
    maxima = _Maxima(layout, scene.grid, tracked)
    report = max(1, len(depths) // 8)
    if progress is not None:
        grid = scene.grid
        progress(
            f"  subsurface: body {settings.body}, {len(depths)} layers to {settings.depth:g} mm on "
            f"{grid.nx} x {grid.ny} points, about "
            f"{layer_bytes(grid, layout, comm, len(layers.units)) / 2**20:.0f} MiB a rank"
        )
    for k, z in enumerate(depths):
        stress = layers(float(z))
        values = layer_fields(
            stress, set(arrays) | set(name for name in tracked if name != "orthogonal_shear")
        )
        _track(maxima, tracked, comm, stress, values, z)
        if writer is not None:
            writer.write_layer(k, {name: values[name] for name in arrays})
        del stress, values
        if progress is not None and ((k + 1) % report == 0 or k + 1 == len(depths)):
            progress(
                f"  subsurface: layer {k + 1}/{len(depths)} (z = {z:.4g} mm), "
                f"{time.perf_counter() - started:.1f} s"
            )
    elapsed = comm.allreduce(time.perf_counter() - started, op=MPI.MAX)
    return SubsurfaceSummary(
        body=settings.body,
        poisson_ratio=body.poisson_ratio,
        shear_traction_per_pressure=None if shear is None else list(shear),
        layers=len(depths),
        spacing=settings.spacing,
        depths=[float(z) for z in depths],
        fields=list(arrays),
        maxima=maxima.reduce(comm),
        time=elapsed,
        time_per_layer=elapsed / len(depths),
        transforms_per_layer=6,
        pressure_model=(
            "piecewise constant: each patch's mean pressure (with singular edge elements p' times "
            "the weight's mean over the patch, an approximation of the square-root pressure within "
            "a few patches of the ends: docs/subsurface_edge.md)"
        ),
    )
