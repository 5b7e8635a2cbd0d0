"""The subsurface stress volume as XDMF 3 + HDF5, written one depth layer at a time.

``<basename>_subsurface.xdmf`` + ``.h5``: the sample points (the patch
centres of the blanket at every depth; ``z = -depth`` below body 2's
surface, ``+depth`` above for body 1) joined into hexahedra, with the
fields as point data ("Node" attributes): scalars, ``principal`` (a
3-vector ``s1 >= s2 >= s3``) and ``stress`` (XDMF's "Tensor6": xx, xy, xz,
yy, yz, zz).  Point ``(k, i, j)`` (layer, x-row, y-column) has index
``(k nx + i) ny + j``.  Opens in ParaView and reads with meshio.

Each rank writes its own x-rows of every layer (parallel HDF5 when h5py
has MPI, else the ranks take turns on the file for each layer), so that no
rank holds more than one layer of its own rows.
"""

import os

import h5py
import numpy as np

from .mesh import row_blocks
from .xdmf import dataset_units, parallel_hdf5, xdmf_document

_KIND = {1: "Scalar", 3: "Vector", 6: "Tensor6"}


class VolumeWriter:
    """Collective: :meth:`open` (mesh), :meth:`write_layer` per layer, :meth:`close` (the XDMF)."""

    def __init__(
        self, directory, basename, grid, layout, comm, depths, arrays, body=2, title="subsurface"
    ):
        self.grid, self.layout, self.comm = grid, layout, comm
        self.depths = np.asarray(depths, dtype=float)
        self.arrays, self.title = arrays, title
        self.sign = -1.0 if body == 2 else 1.0
        self.h5_name = f"{basename}_subsurface.h5"
        self.h5_path = os.path.join(directory, self.h5_name)
        self.xdmf_path = os.path.join(directory, f"{basename}_subsurface.xdmf")
        self.parallel = comm.Get_size() > 1 and parallel_hdf5()
        nx, ny, layers = grid.nx, grid.ny, len(self.depths)
        self.points = layers * nx * ny
        self.cells = (layers - 1) * max(nx - 1, 0) * max(ny - 1, 0)
        self.index_type = np.int32 if self.points < 2**31 else np.int64
        self.shapes = {
            "mesh/points": ((self.points, 3), np.float64),
            "mesh/hexahedra": ((self.cells, 8), self.index_type),
        }
        for name, components in arrays.items():
            shape = (self.points,) if components == 1 else (self.points, components)
            self.shapes[f"fields/{name}"] = (shape, np.float64)
        self.error = None
        self._h5 = None

    @property
    def nbytes(self):
        """The size of the HDF5 datasets, bytes."""
        return sum(
            int(np.prod(shape)) * np.dtype(dtype).itemsize for shape, dtype in self.shapes.values()
        )

    @property
    def paths(self):
        return [self.xdmf_path, self.h5_path]

    # --- the file, opened by all ranks at once or by each in turn
    def _turns(self, write):
        """Run ``write(h5)`` on every rank with the file open; errors are every rank's.
        Collective."""
        comm = self.comm
        if self.parallel:
            if self.error is None:
                try:
                    write(self._h5)
                except (OSError, KeyError, ValueError) as failure:
                    self.error = str(failure)
        else:
            for turn in range(comm.Get_size()):
                if turn == comm.Get_rank() and self.error is None:
                    try:
                        with h5py.File(self.h5_path, "r+") as h5:
                            write(h5)
                    except (OSError, KeyError, ValueError) as failure:
                        self.error = str(failure)
                self.error = comm.bcast(self.error, root=turn) or self.error
        failures = [message for message in self.comm.allgather(self.error) if message]
        self.error = failures[0] if failures else None

    def _create(self, h5):
        for path, (shape, dtype) in self.shapes.items():
            h5.create_dataset(path, shape, dtype=dtype).attrs["units"] = dataset_units(
                path, field_units="MPa"
            )

    def open(self):
        """Create the datasets and write the points and hexahedra. Collective."""
        comm = self.comm
        try:
            if self.parallel:
                self._h5 = h5py.File(self.h5_path, "w", driver="mpio", comm=comm)
                self._create(self._h5)
            elif comm.Get_rank() == 0:
                with h5py.File(self.h5_path, "w") as h5:
                    self._create(h5)
        except OSError as failure:
            self.error = str(failure)
        failures = [message for message in comm.allgather(self.error) if message]
        self.error = failures[0] if failures else None
        if self.error is None:
            self._turns(self._write_mesh)

    def _write_mesh(self, h5):
        grid, layout = self.grid, self.layout
        nx, ny = grid.nx, grid.ny
        start, stop = layout.row_start, layout.row_start + layout.row_count
        points, hexahedra = h5["mesh/points"], h5["mesh/hexahedra"]
        for k, depth in enumerate(self.depths):
            for first, last in row_blocks(start, stop, ny * 24):
                x, y = np.meshgrid(grid.x[first:last], grid.y, indexing="ij")
                block = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, self.sign * depth)])
                offset = (k * nx + first) * ny
                points[offset : offset + len(block)] = block
            if k + 1 == len(self.depths):
                continue
            # the hexahedra of x-rows [start, min(stop, nx - 1)) between layers k and k + 1
            for first, last in row_blocks(start, min(stop, nx - 1), (ny - 1) * 64):
                i, j = np.meshgrid(np.arange(first, last), np.arange(ny - 1), indexing="ij")
                upper = (k * nx + i.ravel()) * ny + j.ravel()
                lower = upper + nx * ny
                face = lambda base: [base, base + ny, base + ny + 1, base + 1]  # noqa: E731
                # the first face on the lower z, so that the hexahedra have a positive volume
                bottom, top = (lower, upper) if self.sign < 0 else (upper, lower)
                block = np.column_stack(face(bottom) + face(top)).astype(self.index_type)
                offset = (k * (nx - 1) + first) * (ny - 1)
                hexahedra[offset : offset + len(block)] = block

    def write_layer(self, k, values):
        """Write layer ``k``'s fields (name -> local rows ``(row_count, ny[, c])``). Collective."""
        if self.error is not None:
            return
        layout, grid = self.layout, self.grid
        offset = (k * grid.nx + layout.row_start) * grid.ny
        count = layout.local_size

        def write(h5):
            for name, data in values.items():
                data = np.ascontiguousarray(data, dtype=np.float64)
                h5[f"fields/{name}"][offset : offset + count] = data.reshape(
                    (count,) + data.shape[2:]
                )

        self._turns(write)

    def close(self):
        """Close the file and write the XDMF (rank 0). Collective; returns the error message or
        None."""
        if self._h5 is not None:
            try:
                self._h5.close()
            except OSError as failure:
                self.error = self.error or str(failure)
            self._h5 = None
        if self.comm.Get_rank() == 0 and self.error is None:
            fields = [
                (name, _KIND[components], f"/fields/{name}")
                + self.shapes[f"fields/{name}"][::-1]
                + ("Node",)
                for name, components in self.arrays.items()
            ]
            text = xdmf_document(
                self.h5_name,
                self.title,
                "Hexahedron",
                8,
                ("/mesh/hexahedra", self.index_type, self.shapes["mesh/hexahedra"][0]),
                ("/mesh/points", np.float64, self.shapes["mesh/points"][0]),
                fields,
            )
            try:
                with open(self.xdmf_path, "w") as stream:
                    stream.write(text)
            except OSError as failure:
                self.error = str(failure)
        failures = [message for message in self.comm.allgather(self.error) if message]
        return failures[0] if failures else None
