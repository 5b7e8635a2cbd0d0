"""Stresses under the surface: the volume below the contact from the converged surface tractions.

:func:`add_subsurface` computes what the scene's ``[subsurface]`` table
asks for (nothing without one): the summary block ``subsurface`` (maxima
with their locations, depths, time) and, with a writer, the volume file a
layer at a time.  :func:`contactpetsc.io.write_result` calls it with the
XDMF writer when the scene writes XDMF.
"""
from .volume import compute_subsurface, layer_depths, output_arrays


def surface_pressure(result):
    """The pressure the volume is loaded with, piecewise constant: each patch's mean (its force over its area).

    The centre values with constant elements; with singular edge elements
    ``p'`` times the weight's mean over the patch (eq. (29)), so that every
    patch keeps its load (the centre value of the square-root weight would
    lose part of the load of the end patches).  Local rows, MPa.
    """
    if result.load_factors is None:
        return result.fields["pressure"]
    return result.unknown * result.load_factors / result.grid.areas(result.layout.rows)


def add_subsurface(result, writer=None, progress=None):
    """Add ``summary["subsurface"]`` to ``result`` (and write the layers to ``writer``). Collective.

    Returns the block, or None when the scene has no ``[subsurface]`` table.
    """
    if result.scene.subsurface is None:
        return None
    block = compute_subsurface(result.scene, result.layout, result.comm, surface_pressure(result), writer, progress)
    result.summary["subsurface"] = block
    return block


__all__ = ["add_subsurface", "surface_pressure", "compute_subsurface", "layer_depths", "output_arrays"]
