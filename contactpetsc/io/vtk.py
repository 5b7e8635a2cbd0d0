"""VTK XML unstructured-grid writer, streamed.

One rank writes ``<basename>.vtu``.  Several ranks write the parallel form:
each rank its piece ``<basename>_<rank>.vtu`` (its cells and their corner
points), rank 0 the ``<basename>.pvtu`` that lists them; ParaView and VTK's
``vtkXMLPUnstructuredGridReader`` open it as one mesh.

Binary appended data, zlib-compressed in blocks of ``ZLIB_BLOCK`` bytes
(VTK's ``vtkZLibDataCompressor`` layout: a UInt64 header ``[blocks, block
size, last block size, compressed sizes...]`` before each array).  Each
array is made a bounded block of rows at a time (:mod:`.mesh`) and
compressed as it goes, so that writing adds a few MiB to a rank's memory:
the header's offsets and the block sizes are filled in once known (the
offsets are padded to a fixed width, so the header keeps its length).
"""

import os
import zlib

import numpy as np

from ..grid import RowLayout
from .mesh import CornerField, field_blocks, point_blocks, quad_blocks, row_blocks
from .xdmf import dataset_units, xml_escape

# uncompressed bytes per zlib block, and the compression level (1: several times faster than 6,
# within 6 %)
ZLIB_BLOCK = 1 << 20
ZLIB_LEVEL = 1
VTK_QUAD = 9
_OFFSET_WIDTH = 20

_VTU_HEAD = """<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64" \
compressor="vtkZLibDataCompressor">
  <UnstructuredGrid>
    <FieldData>
{units}
    </FieldData>
    <Piece NumberOfPoints="{points}" NumberOfCells="{cells}">
      <Points>
{points_array}
      </Points>
      <Cells>
{cell_arrays}
      </Cells>
      <CellData>
{data_arrays}
      </CellData>
      <PointData>
{point_arrays}
      </PointData>
    </Piece>
  </UnstructuredGrid>
  <AppendedData encoding="raw">
   _"""
_VTU_TAIL = b"\n  </AppendedData>\n</VTKFile>\n"

_PVTU = """<?xml version="1.0"?>
<VTKFile type="PUnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <PUnstructuredGrid GhostLevel="0">
    <PPoints>
      <PDataArray type="Float64" NumberOfComponents="3"/>
    </PPoints>
    <PCellData>
{arrays}
    </PCellData>
    <PPointData>
{arrays}
    </PPointData>
{pieces}
  </PUnstructuredGrid>
</VTKFile>
"""

_VTK_TYPE = {
    np.dtype(np.float64): "Float64",
    np.dtype(np.int64): "Int64",
    np.dtype(np.uint8): "UInt8",
}


class _Array:
    """One DataArray: its name, dtype, components, value count and a generator of its data
    blocks."""

    def __init__(self, name, dtype, components, count, blocks):
        self.name, self.dtype, self.components, self.count, self.blocks = (
            name,
            np.dtype(dtype),
            components,
            count,
            blocks,
        )
        self.offset = 0

    @property
    def nbytes(self):
        return self.count * self.components * self.dtype.itemsize

    def tag(self, indent=8):
        components = f' NumberOfComponents="{self.components}"' if self.components > 1 else ""
        offset = f'offset="{self.offset}"'.ljust(_OFFSET_WIDTH + 9)
        return (
            f'{" " * indent}<DataArray type="{_VTK_TYPE[self.dtype]}" '
            f'Name="{xml_escape(self.name)}"{components} '
            f'format="appended" {offset}/>'
        )

    def write(self, stream):
        """Compress the blocks into ``stream`` after a header whose sizes are filled in at the
        end."""
        total = self.nbytes
        count = -(-total // ZLIB_BLOCK)
        header_at = stream.tell()
        stream.write(bytes(8 * (3 + count)))
        sizes, buffer, seen = [], bytearray(), 0
        for data in self.blocks():
            data = np.ascontiguousarray(data, dtype=self.dtype)
            seen += data.nbytes
            buffer += memoryview(data).cast("B")
            while len(buffer) >= ZLIB_BLOCK:
                sizes.append(stream.write(zlib.compress(buffer[:ZLIB_BLOCK], ZLIB_LEVEL)))
                del buffer[:ZLIB_BLOCK]
        if buffer:
            sizes.append(stream.write(zlib.compress(buffer, ZLIB_LEVEL)))
        if seen != total or len(sizes) != count:
            raise RuntimeError(f"VTK array {self.name!r}: {seen} bytes made, {total} expected")
        last = total - (count - 1) * ZLIB_BLOCK if count else 0
        end = stream.tell()
        stream.seek(header_at)
        stream.write(np.array([count, ZLIB_BLOCK, last] + sizes, dtype="<u8").tobytes())
        stream.seek(end)


def _cell_arrays(grid, start, stop):
    """Connectivity, offsets and types of cell rows ``start .. stop - 1`` (point indices local to
    the piece)."""
    cells = (stop - start) * grid.ny
    first_point = start * (grid.ny + 1)

    def connectivity():
        return (quads.ravel() for _, quads in quad_blocks(grid, start, stop, first_point))

    def offsets():
        for first, last in row_blocks(0, cells, 8):
            yield 4 * np.arange(first + 1, last + 1, dtype=np.int64)

    def types():
        for first, last in row_blocks(0, cells, 1):
            yield np.full(last - first, VTK_QUAD, dtype=np.uint8)

    return [
        _Array("connectivity", np.int64, 1, 4 * cells, connectivity),
        _Array("offsets", np.int64, 1, cells, offsets),
        _Array("types", np.uint8, 1, cells, types),
    ]


def _units(fields, units=None):
    """Field data ``units_<name>``: each field's unit (and the points', mm) as the ASCII codes of
    its text (UInt8: VTK's String arrays stop meshio's reader; ``bytes(array).decode()`` gives the
    text back)."""
    units = {
        "points": "mm",
        **{name: dataset_units(f"fields/{name}", units=units) for name in fields},
    }
    return "\n".join(
        f'      <DataArray type="UInt8" Name="units_{xml_escape(name)}" '
        f'NumberOfTuples="{len(unit)}" '
        f'format="ascii">{" ".join(str(code) for code in unit.encode("ascii"))}</DataArray>'
        for name, unit in units.items()
    )


def _piece(path, grid, layout, fields, corners, units=None):
    """Write the cells of this rank's rows and their corner points to ``path``, the fields as cell
    data and their corner means (``corners``: name -> :class:`~contactpetsc.io.mesh.CornerField`) as
    point data."""
    start, stop = layout.row_start, layout.row_start + layout.row_count
    point_count = (stop - start + 1) * (grid.ny + 1)
    points = _Array(
        "Points",
        np.float64,
        3,
        point_count,
        lambda: (block for _, block in point_blocks(grid, start, stop + 1)),
    )
    cells = _cell_arrays(grid, start, stop)
    data = [
        _Array(
            name,
            np.float64,
            int(np.prod(np.shape(values)[2:], dtype=int)),
            layout.local_size,
            lambda values=values: (block for _, block in field_blocks(values, start, grid.ny)),
        )
        for name, values in fields.items()
    ]
    point_data = [
        _Array(
            name,
            np.float64,
            int(np.prod(np.shape(values)[2:], dtype=int)),
            point_count,
            lambda name=name: (block for _, block in corners[name].blocks(start, stop + 1)),
        )
        for name, values in fields.items()
    ]

    def head():
        return _VTU_HEAD.format(
            units=_units(fields, units),
            points=points.count,
            cells=layout.local_size,
            points_array=points.tag(),
            cell_arrays="\n".join(array.tag() for array in cells),
            data_arrays="\n".join(array.tag() for array in data),
            point_arrays="\n".join(array.tag() for array in point_data),
        ).encode("ascii")

    with open(path, "wb") as stream:
        stream.write(head())
        appended = stream.tell()
        for array in [points] + cells + data + point_data:
            array.offset = stream.tell() - appended
            array.write(stream)
        stream.write(_VTU_TAIL)
        stream.seek(0)
        stream.write(head())  # the same length: the offsets are padded
        if stream.tell() != appended:
            raise RuntimeError("VTK header changed length")


def write_vtk(directory, basename, grid, layout, comm, fields, title="contact", units=None):
    """Write ``fields`` (name -> this rank's rows; ``units`` as the XDMF writer's). Collective;
    returns ``(paths, error)`` as the XDMF writer."""
    size, rank = comm.Get_size(), comm.Get_rank()
    # collective
    corners = {name: CornerField(values, layout, comm) for name, values in fields.items()}
    if size == 1:
        path = os.path.join(directory, f"{basename}.vtu")
        try:
            _piece(path, grid, layout, fields, corners, units)
            return [path], None
        except OSError as failure:
            return [path], str(failure)
    # the ranks that own rows write a piece each
    pieces = [f"{basename}_{r}.vtu" for r in range(size) if RowLayout(grid, r, size).row_count]
    error = None
    try:
        if layout.row_count:
            _piece(
                os.path.join(directory, f"{basename}_{rank}.vtu"),
                grid,
                layout,
                fields,
                corners,
                units,
            )
        if rank == 0:
            arrays = "\n".join(
                f'      <PDataArray type="Float64" Name="{xml_escape(name)}"'
                + (f' NumberOfComponents="{values.shape[-1]}"' if values.ndim > 2 else "")
                + "/>"
                for name, values in fields.items()
            )
            listed = "\n".join(f'    <Piece Source="{piece}"/>' for piece in pieces)
            with open(os.path.join(directory, f"{basename}.pvtu"), "w") as stream:
                stream.write(_PVTU.format(arrays=arrays, pieces=listed))
    except OSError as failure:
        error = str(failure)
    return [os.path.join(directory, name) for name in [f"{basename}.pvtu"] + pieces], error
