"""The surface meshes an OpenSim model names (its bones), found as OpenSim finds them and read with VTK.

Search rule (OpenSim's ``ModelVisualizer::findGeometryFile``, less the install's own folder): a ``mesh_file``
given as an absolute path is that file; a relative one is looked for in the model file's folder, then in its
``Geometry/`` subfolder, then in each folder of ``search`` in order. The first file that exists is used.

Reading: VTK's own readers (the ``vtk`` package, imported only when a mesh is read): VTK XML PolyData
(``.vtp``, OpenSim's format: ascii, binary, compressed or appended data), ``.stl`` and ``.obj``; polygons and
triangle strips become triangles (``vtkTriangleFilter``), lines and vertices are dropped, and the vertex
normals are computed (``vtkPolyDataNormals``, no splitting, consistent orientation). A mesh over
``max_triangles`` triangles is decimated to about that many (``vtkQuadricDecimation``), which keeps a replay's
file small.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..errors import DataError

#: the mesh formats read, by file suffix, and the VTK reader class of each (module vtkmodules.vtkIOXML etc.)
READERS = {".vtp": ("vtkIOXML", "vtkXMLPolyDataReader"), ".stl": ("vtkIOGeometry", "vtkSTLReader"),
           ".obj": ("vtkIOGeometry", "vtkOBJReader")}


class SurfaceMesh(NamedTuple):
    """A triangle mesh: ``vertices`` (V, 3) float32 and ``normals`` (V, 3) float32 in the mesh file's units
    (OpenSim's: metres, before the model's scale factors), ``faces`` (F, 3) uint32 vertex indices, and the
    ``path`` it was read from."""

    vertices: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    path: Path


def find_mesh_file(name: str, model_path: Path | None, search=()) -> Path | None:
    """The file a model's ``mesh_file`` ``name`` refers to, by the search rule above; None if none exists."""
    given = Path(name)
    if given.is_absolute():
        return given if given.is_file() else None
    folders = []
    if model_path is not None:
        folder = Path(model_path).resolve().parent
        folders += [folder, folder / "Geometry"]
    folders += [Path(f) for f in search]
    for folder in folders:
        candidate = folder / given
        if candidate.is_file():
            return candidate
    return None


def _vtk_reader(path: Path):
    """A VTK reader of the file, its output up to date."""
    import importlib

    kind = READERS.get(path.suffix.lower())
    if kind is None:
        raise DataError(f"{path.name}: not a mesh format pinleg reads ({', '.join(READERS)})")
    try:
        module = importlib.import_module(f"vtkmodules.{kind[0]}")
    except ImportError:
        raise DataError(f"{path.name}: the vtk package is not installed (pip install vtk)") from None
    from vtkmodules.vtkCommonCore import vtkCommand, vtkObject

    reader = getattr(module, kind[1])()
    errors: list[str] = []
    reader.AddObserver(vtkCommand.ErrorEvent, lambda _obj, _event: errors.append("error"))
    shown = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()  # VTK's messages would go to stderr: the error is raised here instead
    try:
        reader.SetFileName(str(path))
        reader.Update()
    finally:
        vtkObject.SetGlobalWarningDisplay(shown)
    if errors:
        raise DataError(f"{path.name}: VTK cannot read it as a {path.suffix} mesh (malformed or truncated)")
    return reader


def read_surface(path: Path, max_triangles: int = 20000) -> SurfaceMesh:
    """The triangle mesh in ``path`` (see the module docstring); raises :class:`~pinleg.errors.DataError`
    naming the file and why when it holds no triangles or cannot be read."""
    path = Path(path)
    reader = _vtk_reader(path)
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersCore import vtkPolyDataNormals, vtkQuadricDecimation, vtkTriangleFilter

    triangles = vtkTriangleFilter()
    triangles.SetInputConnection(reader.GetOutputPort())
    triangles.PassVertsOff()
    triangles.PassLinesOff()
    triangles.Update()
    last: Any = triangles
    if triangles.GetOutput().GetNumberOfCells() > max_triangles:
        decimate = vtkQuadricDecimation()
        decimate.SetInputConnection(triangles.GetOutputPort())
        decimate.SetTargetReduction(1.0 - max_triangles / triangles.GetOutput().GetNumberOfCells())
        last = decimate
    normals = vtkPolyDataNormals()
    normals.SetInputConnection(last.GetOutputPort())
    normals.SplittingOff()
    normals.ConsistencyOn()
    normals.Update()
    data = normals.GetOutput()
    if data.GetPoints() is None or data.GetPolys().GetNumberOfCells() == 0:
        raise DataError(f"{path.name}: no triangles in the file (not a surface mesh, or not readable)")
    faces = vtk_to_numpy(data.GetPolys().GetConnectivityArray()).reshape(-1, 3)
    vertices = vtk_to_numpy(data.GetPoints().GetData()).astype(np.float32)
    return SurfaceMesh(vertices, vtk_to_numpy(data.GetPointData().GetNormals()).astype(np.float32),
                       faces.astype(np.uint32), path)


__all__ = ["SurfaceMesh", "find_mesh_file", "read_surface", "READERS"]
