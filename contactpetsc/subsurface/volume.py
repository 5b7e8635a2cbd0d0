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
import math
import time

import numpy as np
from mpi4py import MPI

from ..influence.fft import FFTInfluence
from .derived import hydrostatic, principal, tresca, von_mises
from .kernels import COMPONENTS, component_terms, table_rows

# geometric layers: the last spacing is this many times the first
GEOMETRIC_RATIO = 20.0
# the order of XDMF's "Tensor6" attribute
TENSOR6 = ("xx", "xy", "xz", "yy", "yz", "zz")
# the largest block of a derived field made at a time
BLOCK_BYTES = 4 << 20
# the summary's maxima: field -> (sense, what)
MAXIMA = {"max_shear": "max", "von_mises": "max", "tresca": "max", "hydrostatic": "min", "orthogonal_shear": "abs"}


def layer_depths(settings):
    """The depths ``z_k`` (mm) of the layers, from the surface (``z_0 = 0``) to ``settings.depth``."""
    count = settings.layers
    steps = np.arange(count, dtype=float)
    if settings.spacing == "uniform":
        return settings.depth * steps / (count - 1)
    ratio = GEOMETRIC_RATIO ** (1.0 / (count - 2))
    return settings.depth * (ratio ** steps - 1.0) / (ratio ** (count - 1) - 1.0)


def output_arrays(settings):
    """The arrays a volume file holds for the requested fields: ``name -> components`` (1, 3 or 6)."""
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
    the shear traction on the body per unit pressure, ``(q_x / p, q_y / p)``.
    """

    def __init__(self, grid, comm, poisson_ratio, pressure, shear=(0.0, 0.0)):
        self.grid, self.nu, self.shear = grid, poisson_ratio, tuple(float(value) for value in shear)
        self.operator = FFTInfluence(grid, comm, None)
        self.layout = self.operator.layout
        # the traction's spectrum, once for all layers and components
        self.load_hat = np.array(self.operator.transform(np.ascontiguousarray(pressure, dtype=float)))

    def __call__(self, z):
        """``(6, row_count, ny)``: the components of :data:`~contactpetsc.subsurface.kernels.COMPONENTS`, MPa."""
        grid, operator = self.grid, self.operator
        out = np.empty((6,) + self.layout.local_shape)
        for k, component in enumerate(COMPONENTS):
            terms = component_terms(component, z, self.nu, (1.0,) + self.shear)
            work = operator.work
            operator.kernel_transform(
                lambda first, offsets_x: table_rows(terms, z, offsets_x, grid.ny, grid.patch_size_x,
                                                    grid.patch_size_y), work)
            work *= self.load_hat
            operator.transform_back(work, out[k])
        out *= 1.0 / (2.0 * math.pi)
        return out


class _Maxima:
    """Running extremes of the derived fields with their locations, reduced over the ranks at the end."""

    def __init__(self, layout, grid, names):
        self.x, self.y = layout.local_x(), grid.y
        self.best = {name: None for name in names}
        self.range = None

    def update(self, name, values, z):
        sense = MAXIMA[name]
        if values.size == 0:
            return
        key = np.abs(values) if sense == "abs" else (-values if sense == "min" else values)
        index = np.unravel_index(int(np.argmax(key)), values.shape)
        candidate = (float(key[index]), float(values[index]), [float(self.x[index[0]]), float(self.y[index[1]]), float(z)])
        if self.best[name] is None or candidate[0] > self.best[name][0]:
            self.best[name] = candidate

    def update_range(self, comm, shear_xz, z):
        """The range of tau_xz along x (the rolling direction) on each line of constant y at this depth."""
        ny = self.y.size
        high = np.max(shear_xz, axis=0) if shear_xz.size else np.full(ny, -np.inf)
        low = np.min(shear_xz, axis=0) if shear_xz.size else np.full(ny, np.inf)
        comm.Allreduce(MPI.IN_PLACE, high, op=MPI.MAX)
        comm.Allreduce(MPI.IN_PLACE, low, op=MPI.MIN)
        spread = high - low
        j = int(np.argmax(spread))
        if self.range is None or spread[j] > self.range[0]:
            self.range = (float(spread[j]), [float(self.y[j]), float(z)])

    def reduce(self, comm):
        gathered = comm.allgather(self.best)
        maxima = {}
        for name in self.best:
            candidates = [best[name] for best in gathered if best[name] is not None]
            key, value, location = max(candidates, key=lambda candidate: candidate[0])
            maxima[name] = {"value": value, "location": location}
        if "orthogonal_shear" in maxima and self.range is not None:
            maxima["orthogonal_shear"]["range_along_x"] = self.range[0]
            maxima["orthogonal_shear"]["range_location"] = {"y": self.range[1][0], "z": self.range[1][1]}
        return maxima


def layer_fields(stress, arrays):
    """The output arrays of one layer (local rows) from its six components, and the derived scalars.

    Made a block of rows at a time (:data:`BLOCK_BYTES`), so that the
    temporaries of the principal stresses stay small.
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
    need_principal = any(name in arrays for name in ("principal", "tresca", "max_shear"))
    step = max(1, BLOCK_BYTES // (8 * max(ny, 1)))
    for first in range(0, rows, step):
        block = stress[:, first:first + step]
        principal_stresses = principal(block) if need_principal else None
        for name, out in values.items():
            part = out[first:first + step]
            if name == "von_mises":
                part[...] = von_mises(block)
            elif name == "tresca":
                part[...] = tresca(principal_stresses)
            elif name == "max_shear":
                part[...] = 0.5 * tresca(principal_stresses)
            elif name == "hydrostatic":
                part[...] = hydrostatic(block)
            elif name == "principal":
                for k in range(3):
                    part[..., k] = principal_stresses[k]
            elif name == "stress":
                for k, component in enumerate(TENSOR6):
                    part[..., k] = block[COMPONENTS.index(component)]
    return values


def compute_subsurface(scene, layout, comm, pressure, writer=None, progress=None):
    """The subsurface summary block of ``scene.subsurface``; each layer's fields to ``writer``. Collective.

    ``pressure``: the local rows of the surface pressure (MPa).
    """
    settings = scene.subsurface
    started = time.perf_counter()
    body = (scene.body1, scene.body2)[settings.body - 1]
    friction = scene.friction
    shear = (0.0, 0.0)
    if friction.coefficient > 0.0:
        cos_t, sin_t = friction.direction_vector
        sign = 1.0 if settings.body == 2 else -1.0  # the traction on body 1 is the opposite of body 2's
        shear = (sign * friction.coefficient * cos_t, sign * friction.coefficient * sin_t)
    depths = layer_depths(settings)
    arrays = output_arrays(settings)
    layers = StressLayers(scene.grid, comm, body.poisson_ratio, pressure, shear)
    tracked = [name for name in MAXIMA if name in settings.fields]
    maxima = _Maxima(layout, scene.grid, tracked)
    report = max(1, len(depths) // 8)
    if progress is not None:
        grid = scene.grid
        # a rank: the traction's spectrum and the work buffer (complex, padded), one layer of six components
        spectra = 2 * 16 * 2 * grid.nx * (grid.ny + 1) / comm.Get_size()
        progress(f"  subsurface: body {settings.body}, {len(depths)} layers to {settings.depth:g} mm on "
                 f"{grid.nx} x {grid.ny} points, about {(spectra + 6 * 8 * layout.local_size) / 2 ** 20:.0f} MiB "
                 f"a rank")
    for k, z in enumerate(depths):
        stress = layers(float(z))
        values = layer_fields(stress, set(arrays) | set(name for name in tracked if name != "orthogonal_shear"))
        for name in tracked:
            if name == "orthogonal_shear":
                maxima.update(name, stress[4], z)
                maxima.update_range(comm, stress[4], z)
            else:
                maxima.update(name, values[name], z)
        if writer is not None:
            writer.write_layer(k, {name: values[name] for name in arrays})
        del stress, values
        if progress is not None and ((k + 1) % report == 0 or k + 1 == len(depths)):
            progress(f"  subsurface: layer {k + 1}/{len(depths)} (z = {z:.4g} mm), "
                     f"{time.perf_counter() - started:.1f} s")
    elapsed = comm.allreduce(time.perf_counter() - started, op=MPI.MAX)
    return {
        "body": settings.body,
        "poisson_ratio": body.poisson_ratio,
        "shear_traction_per_pressure": list(shear),
        "layers": len(depths),
        "spacing": settings.spacing,
        "depths": [float(z) for z in depths],
        "fields": list(arrays),
        "maxima": maxima.reduce(comm),
        "time": elapsed,
        "time_per_layer": elapsed / len(depths),
        "transforms_per_layer": 6,
        "pressure_model": ("piecewise constant: each patch's mean pressure (with singular edge elements p' times "
                           "the weight's mean over the patch, an approximation of the square-root pressure "
                           "within a few patches of the ends: docs/subsurface_edge.md)"),
    }
