"""Handing a frame to VTK or PyVista users (issue 15): one frame's points, cells and
arrays as a ``vtkUnstructuredGrid`` (VTK's ``vtk`` wheel) or a
``pyvista.UnstructuredGrid``, both imported only when asked for."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any, Mapping, cast

import numpy as np
import numpy.typing as npt

from ._arrays import CELL_POLYGON, CELL_TRIANGLE, Cells

if TYPE_CHECKING:
    import pyvista  # type: ignore[import-not-found, unused-ignore]
    from vtkmodules.vtkCommonDataModel import (  # type: ignore[import-not-found, unused-ignore]
        vtkUnstructuredGrid)

__all__ = ["grid", "pyvista_grid"]


def _import(name: str, package: str) -> Any:
    try:
        return importlib.import_module(name)
    except ImportError as e:
        extra = "vtk" if package == "vtk" else "pyvista"
        raise ImportError(f"this needs the {package} package, which is not installed: "
                          f"pip install {package} (or pip install 'pystm[{extra}]')") from e


def _vtk_array(values: npt.NDArray[Any], name: str, support: Any) -> Any:
    arr = np.ascontiguousarray(values)
    if arr.dtype.byteorder not in ("=", "|"):
        arr = arr.astype(arr.dtype.newbyteorder("="))
    out = support.numpy_to_vtk(arr, deep=True)
    out.SetName(name)
    return out


def grid(points: npt.NDArray[Any], cells: Cells, point_data: Mapping[str, npt.NDArray[Any]],
         cell_data: Mapping[str, npt.NDArray[Any]]) -> "vtkUnstructuredGrid":
    """A new ``vtkUnstructuredGrid`` of these points ([V, 3], float32 or float64, kept),
    cells (VTK types; types None: triangles for 3 points, else polygons) and arrays
    ([N] or [N, C] each, dtypes kept), every value copied."""
    core = _import("vtkmodules.vtkCommonCore", "vtk")
    model = _import("vtkmodules.vtkCommonDataModel", "vtk")
    support = _import("vtkmodules.util.numpy_support", "vtk")
    ug = model.vtkUnstructuredGrid()
    pts = core.vtkPoints()
    pts.SetData(_vtk_array(np.asarray(points).reshape(-1, 3), "Points", support))
    ug.SetPoints(pts)
    offsets = np.asarray(cells.offsets, np.int64)
    n = len(offsets) - 1
    if n:
        types = cells.types
        if types is None:
            types = np.where(np.diff(offsets) == 3, CELL_TRIANGLE, CELL_POLYGON)
        ca = model.vtkCellArray()
        ca.SetData(support.numpy_to_vtkIdTypeArray(offsets, deep=True),
                   support.numpy_to_vtkIdTypeArray(
                       np.asarray(cells.connectivity[: offsets[-1]], np.int64), deep=True))
        vtypes = support.numpy_to_vtk(np.ascontiguousarray(types, np.uint8), deep=True,
                                      array_type=core.VTK_UNSIGNED_CHAR)
        ug.SetCells(vtypes, ca)
    for assoc, arrays in ((ug.GetPointData(), point_data), (ug.GetCellData(), cell_data)):
        for name, values in arrays.items():
            assoc.AddArray(_vtk_array(values, name, support))
    return cast("vtkUnstructuredGrid", ug)


def pyvista_grid(points: npt.NDArray[Any], cells: Cells,
                 point_data: Mapping[str, npt.NDArray[Any]],
                 cell_data: Mapping[str, npt.NDArray[Any]]) -> "pyvista.UnstructuredGrid":
    """As :func:`grid`, wrapped as a ``pyvista.UnstructuredGrid`` (which shares the
    VTK grid's arrays)."""
    pv = _import("pyvista", "pyvista")  # first: without it, say pyvista, not vtk
    return cast("pyvista.UnstructuredGrid",
                pv.UnstructuredGrid(grid(points, cells, point_data, cell_data)))
