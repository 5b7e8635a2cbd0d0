"""Stresses under the surface: the volume below the contact from the converged surface tractions.

:func:`add_subsurface` computes what the scene's ``[subsurface]`` table
asks for (nothing without one): the summary block ``subsurface`` (maxima
with their locations, depths, time) and the volume's layers.
:func:`contactpetsc.solve` calls it, so the block comes back with the
result; a volume of at most :data:`KEPT_VOLUME_BYTES` a rank is kept in the
result (``result.subsurface_volume``) for the XDMF writer.  A larger one
is not held (it would cost more memory than the solve): the writer has its
layers computed again, one at a time, while it writes them
(:func:`contactpetsc.io.write_result`, which says so in its progress line).
"""

import dataclasses

from mpi4py import MPI

from .volume import compute_subsurface, layer_depths, output_arrays

# the largest volume a rank keeps in the result for the writer, bytes (the arrays of every layer,
# its rows)
KEPT_VOLUME_BYTES = 512 * 2**20


def surface_pressure(result):
    """The pressure the volume is loaded with, piecewise constant: each patch's mean (its force over
    its area).

    The centre values with constant elements; with singular edge elements
    ``p'`` times the weight's mean over the patch (eq. (29)), so that every
    patch keeps its load (the centre value of the square-root weight would
    lose part of the load of the end patches).  Local rows, MPa.
    """
    if result.load_factors is None:
        return result.fields["pressure"]
    return result.unknown * result.load_factors / result.grid.areas(result.layout.rows)


def surface_traction(result):
    """The stick-slip traction on body 2, ``(traction_x, traction_y)`` local rows MPa, under
    ``friction.regime = "shift"``; None otherwise (the sliding traction is ``mu p``)."""
    if not result.scene.friction.shift:
        return None
    return (result.fields["traction_x"], result.fields["traction_y"])


@dataclasses.dataclass
class SubsurfaceVolume:
    """The layers of a volume, as computed: ``layers[k]`` is ``{array name: local rows}`` at
    ``depths[k]``."""

    depths: list
    arrays: dict
    layers: list = dataclasses.field(default_factory=list)

    def write_layer(self, k, values):
        self.layers.append({name: values[name].copy() for name in self.arrays})


def volume_bytes(result):
    """What the volume's arrays take on the rank that holds the most rows, bytes. Collective."""
    settings = result.scene.subsurface
    components = sum(output_arrays(settings).values())
    largest = result.comm.allreduce(result.layout.local_size, op=MPI.MAX)
    return len(layer_depths(settings)) * components * 8 * largest


def add_subsurface(result, writer=None, progress=None, keep=False):
    """Add the summary block ``subsurface`` to ``result``; keep its volume or write it to
    ``writer``. Collective.

    With ``keep`` (and no ``writer``) the volume's layers are kept in ``result.subsurface_volume``
    when they fit in :data:`KEPT_VOLUME_BYTES` a rank (else it stays None). Returns the
    :class:`~contactpetsc.summary.SubsurfaceSummary`, or None when the scene has no ``[subsurface]``
    table.
    """
    settings = result.scene.subsurface
    if settings is None:
        return None
    if (
        keep
        and writer is None
        and output_arrays(settings)
        and volume_bytes(result) <= KEPT_VOLUME_BYTES
    ):
        writer = result.subsurface_volume = SubsurfaceVolume(
            list(layer_depths(settings)), output_arrays(settings)
        )
    block = compute_subsurface(
        result.scene,
        result.layout,
        result.comm,
        surface_pressure(result),
        writer,
        progress,
        traction=surface_traction(result),
    )
    result.summary = dataclasses.replace(result.summary, subsurface=block)
    return block


__all__ = [
    "add_subsurface",
    "surface_pressure",
    "surface_traction",
    "compute_subsurface",
    "layer_depths",
    "output_arrays",
    "SubsurfaceVolume",
    "KEPT_VOLUME_BYTES",
]
