"""Vertex and index buffers for a mesh, in the layout each shading model reads.

Smooth models (Gouraud, Phong) read position + vertex normal through an index buffer. Flat reads, per
triangle corner, the position plus the triangle's centroid and geometric normal (computed in float64),
so every vertex of a triangle evaluates exactly the same colour.
"""

from dataclasses import dataclass

import numpy as np
import wgpu

from renderer.materials import ShadingModel
from renderer.meshes import Mesh, face_normals

SMOOTH_LAYOUT = {
    "array_stride": 24,
    "step_mode": "vertex",
    "attributes": [
        {"shader_location": 0, "offset": 0, "format": "float32x3"},
        {"shader_location": 1, "offset": 12, "format": "float32x3"},
    ],
}

FLAT_LAYOUT = {
    "array_stride": 36,
    "step_mode": "vertex",
    "attributes": [
        {"shader_location": 0, "offset": 0, "format": "float32x3"},
        {"shader_location": 1, "offset": 12, "format": "float32x3"},
        {"shader_location": 2, "offset": 24, "format": "float32x3"},
    ],
}


@dataclass
class GpuMesh:
    vertex_buffer: object
    index_buffer: object | None  # None: draw non-indexed
    count: int  # indices (or vertices) to draw
    bytes_uploaded: int


def flat_vertices(mesh: Mesh) -> np.ndarray:
    """(3·m, 9) float32: per corner its position, its triangle's centroid and unit geometric normal."""
    m = len(mesh.faces)
    out = np.empty((m, 3, 9), dtype=np.float32)  # filled in place: no float64 copy of the whole buffer
    corners = mesh.positions[mesh.faces]  # (m, 3, 3) float64, for an exact centroid
    out[:, :, 0:3] = corners
    out[:, :, 3:6] = corners.mean(axis=1)[:, None, :]
    del corners
    out[:, :, 6:9] = face_normals(mesh.positions, mesh.faces)[0][:, None, :]
    return out.reshape(-1, 9)


def upload(device, mesh: Mesh, model: ShadingModel, label: str) -> GpuMesh:
    usage = wgpu.BufferUsage.VERTEX
    if model is ShadingModel.FLAT:
        data = flat_vertices(mesh)
        vb = device.create_buffer_with_data(label=f"{label} flat vertices", data=data, usage=usage)
        return GpuMesh(vb, None, len(data), data.nbytes)
    vertices = np.concatenate([mesh.positions, mesh.normals], axis=1).astype(np.float32)
    indices = mesh.faces.astype(np.uint32).reshape(-1)
    vb = device.create_buffer_with_data(label=f"{label} vertices", data=vertices, usage=usage)
    ib = device.create_buffer_with_data(label=f"{label} indices", data=indices, usage=wgpu.BufferUsage.INDEX)
    return GpuMesh(vb, ib, len(indices), vertices.nbytes + indices.nbytes)
