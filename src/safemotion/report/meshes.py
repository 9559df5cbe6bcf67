"""Visual meshes light enough to embed in a report: each mesh's vertices merged on a grid (vertex
clustering), so a G1's 290k triangles (24 MB of STL) become ≈ 57k (≈ 1 MB) with the same silhouette."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

CELLS_ACROSS = 24  # grid cells across a mesh's largest extent: ≈ 5 mm on a G1's thigh


def _triangles(shape: coal.BVHModelBase) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) m, triangles (m, 3) vertex indices) of a mesh."""
    faces = [(t[0], t[1], t[2]) for t in (shape.tri_indices(k) for k in range(shape.num_tris))]
    return np.asarray(shape.vertices(), float), np.asarray(faces, dtype=np.int64).reshape(-1, 3)


def clustered(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """The mesh with the vertices in each `cell`-sized grid cube (m) merged into their mean; triangles
    collapsed to an edge or a point, and repeated ones, dropped."""
    key = np.round(vertices / cell).astype(np.int64)
    _, merged = np.unique(key, axis=0, return_inverse=True)
    merged = merged.ravel()
    count = np.bincount(merged)
    points = np.zeros((len(count), 3))
    np.add.at(points, merged, vertices)
    points /= count[:, None]
    tri = merged[faces]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
    _, first = np.unique(np.sort(tri, axis=1), axis=0, return_index=True)
    tri = tri[np.sort(first)]
    used = np.unique(tri)
    index = np.full(len(points), -1)
    index[used] = np.arange(len(used))
    return points[used], index[tri]


def coarse_visual(visual: pin.GeometryModel, cells_across: int = CELLS_ACROSS) -> pin.GeometryModel:
    """A copy of `visual` with each mesh clustered (`clustered`, cell = its largest extent / `cells_across`)
    and its scale applied; primitives (boxes, cylinders, spheres) unchanged."""
    out = pin.GeometryModel()
    for obj in visual.geometryObjects:
        obj = obj.copy()
        if isinstance(obj.geometry, coal.BVHModelBase) and obj.geometry.num_tris > 0:
            vertices, faces = _triangles(obj.geometry)
            vertices = vertices * np.asarray(obj.meshScale, float)
            cell = float(np.ptp(vertices, axis=0).max()) / cells_across
            if cell > 0:
                vertices, faces = clustered(vertices, faces, cell)
            mesh = coal.BVHModelOBBRSS()
            mesh.beginModel(len(faces), len(vertices))
            mesh.addVertices(vertices)
            mesh.addTriangles(faces)
            mesh.endModel()
            obj.geometry, obj.meshPath, obj.meshScale = mesh, "", np.ones(3)
        out.addGeometryObject(obj)
    return out
