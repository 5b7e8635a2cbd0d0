"""VTK XML unstructured-grid writer (``.vtu``, through meshio)."""
import os

import meshio

from .mesh import blanket_points, blanket_quads, cell_array


def write_vtk(directory, basename, grid, fields, title="contact"):
    """Write ``fields`` (name -> global ``(nx, ny)`` array) as ``<basename>.vtu``.

    Binary, zlib-compressed appended data.  Not collective.
    """
    path = os.path.join(directory, f"{basename}.vtu")
    cell_data = {name: [cell_array(grid, values)] for name, values in fields.items()}
    mesh = meshio.Mesh(blanket_points(grid), [("quad", blanket_quads(grid))], cell_data=cell_data)
    meshio.write(path, mesh, file_format="vtu", binary=True, compression="zlib")
    return [path]
