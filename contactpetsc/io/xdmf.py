"""XDMF 3 + HDF5 writer (h5py): one quadrilateral cell per patch.

Heavy data go to ``<basename>.h5``; ``<basename>.xdmf`` describes them.
Opens in ParaView ("Xdmf3ReaderS"/"XDMF Reader") and reads with meshio.

Each rank writes its own x-rows of every dataset (the cells of its rows,
their corner points), a bounded block at a time, so that no rank holds a
whole field and writing adds only a few MiB to a rank's memory: with an h5py
built on MPI (``h5py.get_config().mpi``) all ranks write one file at once
through the ``mpio`` driver; otherwise they take turns (rank 0 creates the
datasets, then each rank in turn opens the file and writes its rows).  The
file is the same either way, and the same as one rank's.
"""

import os

import h5py
import numpy as np

from ..results import FIELD_UNITS
from .mesh import CornerField, field_blocks, point_blocks, quad_blocks

_NUMBER_TYPE = {
    np.dtype(np.float64): ("Float", 8),
    np.dtype(np.int64): ("Int", 8),
    np.dtype(np.int32): ("Int", 4),
}

_DOCUMENT = """<?xml version="1.0"?>
<Xdmf Version="3.0" xmlns:xi="http://www.w3.org/2001/XInclude">
  <Domain>
{grids}
  </Domain>
</Xdmf>
"""
_GRID = """    <Grid Name="{title}" GridType="Uniform">{time}
      <Topology TopologyType="{topology_type}" NumberOfElements="{cells}" NodesPerElement="{nodes}">
{topology}
      </Topology>
      <Geometry GeometryType="XYZ">
{geometry}
      </Geometry>
{attributes}
    </Grid>"""
_SERIES = """    <Grid Name="{title}" GridType="Collection" CollectionType="Temporal">
{grids}
    </Grid>"""


def xdmf_document(h5_name, title, topology_type, nodes, topology, geometry, fields):
    """The XDMF text of one uniform grid whose heavy data are in ``h5_name``.

    ``topology`` and ``geometry``: ``(dataset path, dtype, shape)``;
    ``fields``: ``[(name, attribute type, dataset path, dtype, shape, centre)]``,
    the centre "Cell" or "Node".
    """
    return _DOCUMENT.format(
        grids=xdmf_grid(h5_name, title, topology_type, nodes, topology, geometry, fields)
    )


def xdmf_grid(h5_name, title, topology_type, nodes, topology, geometry, fields, time=None):
    """The ``<Grid>`` element of :func:`xdmf_document` (at ``time`` in a time series)."""
    attributes = "\n".join(
        f'      <Attribute Name="{xml_escape(name)}" AttributeType="{kind}" Center="{center}">\n'
        f"{data_item(h5_name, path, dtype, shape)}\n      </Attribute>"
        for name, kind, path, dtype, shape, center in fields
    )
    return _GRID.format(
        title=xml_escape(title),
        time="" if time is None else f'\n      <Time Value="{time!r}"/>',
        topology_type=topology_type,
        nodes=nodes,
        cells=topology[2][0],
        topology=data_item(h5_name, *topology),
        geometry=data_item(h5_name, *geometry),
        attributes=attributes,
    )


def dataset_units(path, field_units=None, units=None):
    """The ``units`` attribute of a dataset of the HDF5 files: mm for the points, 1 for the cells'
    indices, the field's own unit (``units``, name -> unit, default ``FIELD_UNITS``; or
    ``field_units`` for every field) for ``fields/<name>``.

    The XDMF files do not repeat them: an ``Information`` element in a grid stops meshio's XDMF
    reader.
    """
    if path == "mesh/points":
        return "mm"
    if path.startswith("mesh/"):
        return "1"
    name = path.split("/", 1)[1]  # fields/<name>, point_fields/<name>
    return field_units or (units or FIELD_UNITS).get(name, "1")


def parallel_hdf5():
    """Whether h5py can write one file from all ranks at once (the ``mpio`` driver)."""
    return bool(h5py.get_config().mpi)


def output_mode():
    """How a multi-rank run writes its HDF5 file (for ``contactpetsc info``)."""
    if parallel_hdf5():
        return "parallel HDF5: every rank writes its rows of one file at once (h5py with MPI)"
    import importlib.util

    if importlib.util.find_spec("h5py._debian_h5py_mpi") is not None:
        # Debian's h5py imports its MPI build only under a multi-rank launch
        return (
            "this process: h5py's serial build; under a multi-rank launch Debian's h5py loads its "
            "MPI build and every rank writes its rows of one file at once (parallel HDF5)"
        )
    return "ranks take turns: each writes its rows of one file (h5py without MPI)"


def data_item(h5_name, path, dtype, shape, indent=8):
    kind, precision = _NUMBER_TYPE[np.dtype(dtype)]
    dims = " ".join(str(d) for d in shape)
    pad = " " * indent
    return (
        f'{pad}<DataItem DataType="{kind}" Dimensions="{dims}" Format="HDF" '
        f'Precision="{precision}">{h5_name}:{path}</DataItem>'
    )


def xml_escape(text):
    return (
        text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
    )


class _Pieces:
    """This rank's rows of every dataset, made a bounded block at a time (no copy of a field).

    ``shapes``: ``path -> (global shape, dtype)``; :meth:`blocks` yields the
    ``(first global row, data)`` of a dataset's local part.
    """

    def __init__(self, grid, layout, fields, corners, units=None):
        self.grid, self.layout, self.fields, self.corners = grid, layout, fields, corners
        self.units = units
        points = (grid.nx + 1) * (grid.ny + 1)
        self.shapes = {
            "mesh/points": ((points, 3), np.float64),
            "mesh/quads": ((grid.size, 4), np.int64),
        }
        for name, values in fields.items():
            self.shapes[f"fields/{name}"] = ((grid.size,) + np.shape(values)[2:], np.float64)
        for name, values in fields.items():
            self.shapes[f"point_fields/{name}"] = ((points,) + np.shape(values)[2:], np.float64)

    def blocks(self, path):
        grid, layout = self.grid, self.layout
        if not layout.row_count:
            return iter(())
        start, stop = layout.row_start, layout.row_start + layout.row_count
        if path == "mesh/points":
            # the corner rows of the local cells; the next rank writes the shared row again (the
            # same values)
            return point_blocks(grid, start, stop + 1)
        if path == "mesh/quads":
            return quad_blocks(grid, start, stop)
        if path.startswith("point_fields/"):
            # like the points: the corner rows of the local cells (the shared row twice, the same
            # values)
            return self.corners[path[len("point_fields/") :]].blocks(start, stop + 1)
        return field_blocks(self.fields[path[len("fields/") :]], start, grid.ny)

    def create(self, h5):
        datasets = {
            path: h5.create_dataset(path, shape, dtype=dtype)
            for path, (shape, dtype) in self.shapes.items()
        }
        for path, dataset in datasets.items():
            dataset.attrs["units"] = dataset_units(path, units=self.units)
        return datasets

    def write(self, datasets):
        for path, dataset in datasets.items():
            for first, data in self.blocks(path):
                dataset[first : first + len(data)] = data


def write_xdmf(directory, basename, grid, layout, comm, fields, title="contact", units=None):
    """Write ``fields`` (name -> this rank's rows ``(row_count, ny[, k])``; ``units``: name ->
    unit, default ``FIELD_UNITS``). Collective.

    Returns ``(paths, error)``: the paths written, and this rank's OSError
    message or None (every rank takes part in every step even after an
    error, so that none waits for ever).
    """
    paths, error, _ = _write_one(
        directory, basename, grid, layout, comm, fields, title, units=units
    )
    return paths, error


def write_xdmf_series(directory, basename, grid, layout, comm, states, title="contact"):
    """A time series of ``states`` (a list of ``fields`` as :func:`write_xdmf` takes them): each
    state in ``<basename>_<k>.xdmf/.h5`` (k from 1) and ``<basename>.xdmf`` the temporal
    collection of their grids at times 1, 2, ... (ParaView plays it). Collective; ``(paths,
    error)``."""
    paths, grids, error = [], [], None
    for k, fields in enumerate(states, start=1):
        written, error, text = _write_one(
            directory, f"{basename}_{k:03d}", grid, layout, comm, fields, f"{title}: state {k}", k
        )
        paths += written
        failures = [message for message in comm.allgather(error) if message]
        if failures:
            return paths, failures[0]
        grids.append(text)
    series_path = os.path.join(directory, f"{basename}.xdmf")
    if comm.Get_rank() == 0:
        series = _SERIES.format(title=xml_escape(title), grids="\n".join(grids))
        try:
            with open(series_path, "w") as stream:
                stream.write(_DOCUMENT.format(grids=series))
        except OSError as failure:
            error = str(failure)
    return [series_path] + paths, comm.bcast(error, root=0)


def _write_one(directory, basename, grid, layout, comm, fields, title, time=None, units=None):
    """:func:`write_xdmf`, and the text of its ``<Grid>`` (on rank 0). Collective."""
    h5_name = f"{basename}.h5"
    h5_path = os.path.join(directory, h5_name)
    xdmf_path = os.path.join(directory, f"{basename}.xdmf")
    pieces = _Pieces(
        grid,
        layout,
        fields,
        {name: CornerField(values, layout, comm) for name, values in fields.items()},
        units,
    )
    error = _write_h5(h5_path, pieces, comm)
    grid_text = None
    if comm.Get_rank() == 0 and error is None:
        grid_text = _grid_text(h5_name, title, pieces, time)
        try:
            with open(xdmf_path, "w") as stream:
                stream.write(_DOCUMENT.format(grids=_grid_text(h5_name, title, pieces)))
        except OSError as failure:
            error = str(failure)
    return [xdmf_path, h5_path], error, grid_text


def _write_h5(h5_path, pieces, comm):
    """Write the pieces to ``h5_path``: by parallel HDF5 where the stack has it, else rank after
    rank. Collective; this rank's error message or None."""
    error = None
    if comm.Get_size() > 1 and parallel_hdf5():
        try:
            with h5py.File(h5_path, "w", driver="mpio", comm=comm) as h5:
                pieces.write(pieces.create(h5))
        except OSError as failure:
            error = str(failure)
    else:
        for turn in range(comm.Get_size()):
            if turn == comm.Get_rank() and error is None:
                try:
                    with h5py.File(h5_path, "w" if turn == 0 else "r+") as h5:
                        datasets = (
                            pieces.create(h5)
                            if turn == 0
                            else {path: h5[path] for path in pieces.shapes}
                        )
                        pieces.write(datasets)
                except (OSError, KeyError) as failure:
                    error = str(failure)
            # the next rank opens the file only after this one closed it (and hears of a failure)
            error = comm.bcast(error, root=turn) or error
    return error


def _grid_text(h5_name, title, pieces, time=None):
    """The ``<Grid>`` of the pieces written to ``h5_name`` (at ``time`` in a series)."""
    fields = [
        (
            path.split("/")[1],
            "Scalar" if len(shape) == 1 else "Vector",
            "/" + path,
            dtype,
            shape,
            "Node" if path.startswith("point_fields/") else "Cell",
        )
        for path, (shape, dtype) in pieces.shapes.items()
        if "fields/" in path
    ]
    (points, point_type), (quads, quad_type) = (
        pieces.shapes["mesh/points"],
        pieces.shapes["mesh/quads"],
    )
    return xdmf_grid(
        h5_name,
        title,
        "Quadrilateral",
        4,
        ("/mesh/quads", quad_type, quads),
        ("/mesh/points", point_type, points),
        fields,
        time,
    )
