"""XDMF 3 + HDF5 writer (h5py): one quadrilateral cell per patch.

Heavy data go to ``<basename>.h5``; ``<basename>.xdmf`` describes them.
Opens in ParaView ("Xdmf3ReaderS"/"XDMF Reader") and reads with meshio.
"""
import os

import h5py
import numpy as np

from .mesh import blanket_points, blanket_quads, cell_array

_NUMBER_TYPE = {np.dtype(np.float64): ("Float", 8), np.dtype(np.int64): ("Int", 8)}

_TEMPLATE = """<?xml version="1.0"?>
<Xdmf Version="3.0" xmlns:xi="http://www.w3.org/2001/XInclude">
  <Domain>
    <Grid Name="{title}" GridType="Uniform">
      <Topology TopologyType="Quadrilateral" NumberOfElements="{cells}" NodesPerElement="4">
{topology}
      </Topology>
      <Geometry GeometryType="XYZ">
{geometry}
      </Geometry>
{attributes}
    </Grid>
  </Domain>
</Xdmf>
"""


def _data_item(h5_name, path, array, indent=8):
    kind, precision = _NUMBER_TYPE[array.dtype]
    dims = " ".join(str(d) for d in array.shape)
    pad = " " * indent
    return (f'{pad}<DataItem DataType="{kind}" Dimensions="{dims}" Format="HDF" '
            f'Precision="{precision}">{h5_name}:{path}</DataItem>')


def _xml_escape(text):
    return (text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace('"', "&quot;"))


def write_xdmf(directory, basename, grid, fields, title="contact"):
    """Write ``fields`` (name -> global ``(nx, ny)`` array) on one process.

    Returns the paths written.  Not collective.
    """
    h5_name = f"{basename}.h5"
    h5_path = os.path.join(directory, h5_name)
    xdmf_path = os.path.join(directory, f"{basename}.xdmf")
    points = blanket_points(grid)
    quads = blanket_quads(grid)
    with h5py.File(h5_path, "w") as h5:
        h5.create_dataset("mesh/points", data=points)
        h5.create_dataset("mesh/quads", data=quads)
        attributes = []
        for name, values in fields.items():
            data = cell_array(grid, values)
            path = f"fields/{name}"
            h5.create_dataset(path, data=data)
            kind = "Scalar" if data.ndim == 1 else "Vector"
            attributes.append(
                f'      <Attribute Name="{_xml_escape(name)}" AttributeType="{kind}" Center="Cell">\n'
                f"{_data_item(h5_name, '/' + path, data)}\n      </Attribute>")
    text = _TEMPLATE.format(title=_xml_escape(title), cells=len(quads),
                            topology=_data_item(h5_name, "/mesh/quads", quads),
                            geometry=_data_item(h5_name, "/mesh/points", points),
                            attributes="\n".join(attributes))
    with open(xdmf_path, "w") as stream:
        stream.write(text)
    return [xdmf_path, h5_path]
