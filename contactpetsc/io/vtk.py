"""VTK XML unstructured-grid writer (through meshio).

One rank writes ``<basename>.vtu``.  Several ranks write the parallel form:
each rank its piece ``<basename>_<rank>.vtu`` (its cells and their corner
points), rank 0 the ``<basename>.pvtu`` that lists them; ParaView and VTK's
``vtkXMLPUnstructuredGridReader`` open it as one mesh.  Binary,
zlib-compressed appended data.
"""
import os

import meshio

from ..grid import RowLayout
from .mesh import blanket_points, blanket_quads, cell_array

_PVTU = """<?xml version="1.0"?>
<VTKFile type="PUnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <PUnstructuredGrid GhostLevel="0">
    <PPoints>
      <PDataArray type="Float64" NumberOfComponents="3"/>
    </PPoints>
    <PCellData>
{arrays}
    </PCellData>
{pieces}
  </PUnstructuredGrid>
</VTKFile>
"""


def _piece(path, grid, layout, fields):
    rows = layout.rows
    cells = layout.local_size
    cell_data = {name: [cell_array(values, cells)] for name, values in fields.items()}
    mesh = meshio.Mesh(blanket_points(grid, rows), [("quad", blanket_quads(grid, rows, layout.row_start * (grid.ny + 1)))],
                       cell_data=cell_data)
    meshio.write(path, mesh, file_format="vtu", binary=True, compression="zlib")


def write_vtk(directory, basename, grid, layout, comm, fields, title="contact"):
    """Write ``fields`` (name -> this rank's rows). Collective; returns ``(paths, error)`` as the XDMF writer."""
    size, rank = comm.Get_size(), comm.Get_rank()
    if size == 1:
        path = os.path.join(directory, f"{basename}.vtu")
        try:
            _piece(path, grid, layout, fields)
            return [path], None
        except OSError as failure:
            return [path], str(failure)
    # the ranks that own rows write a piece each
    pieces = [f"{basename}_{r}.vtu" for r in range(size) if RowLayout(grid, r, size).row_count]
    error = None
    try:
        if layout.row_count:
            _piece(os.path.join(directory, f"{basename}_{rank}.vtu"), grid, layout, fields)
        if rank == 0:
            arrays = "\n".join(
                f'      <PDataArray type="Float64" Name="{name}"'
                + (f' NumberOfComponents="{values.shape[-1]}"' if values.ndim > 2 else "") + "/>"
                for name, values in fields.items())
            listed = "\n".join(f'    <Piece Source="{piece}"/>' for piece in pieces)
            with open(os.path.join(directory, f"{basename}.pvtu"), "w") as stream:
                stream.write(_PVTU.format(arrays=arrays, pieces=listed))
    except OSError as failure:
        error = str(failure)
    return [os.path.join(directory, name) for name in [f"{basename}.pvtu"] + pieces], error
