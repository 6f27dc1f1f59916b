"""Vertex and index buffers for a mesh, holding only what each shading model reads.

Smooth models (Gouraud, Phong): position + vertex normal, indexed. Flat: no vertex normals; instead each
triangle's centroid and geometric normal (float64), stored on the triangle's *provoking* vertex — the
first index, whose output @interpolate(flat) hands to every fragment. Each triangle gets a distinct
provoking vertex where the mesh allows it (a greedy matching, vectorised in rounds); only the rest are
duplicated. A closed mesh has about twice as many triangles as vertices, so about half need a
duplicate: ~F vertices instead of the naive 3F, and ~F vertex-shader invocations instead of 3F.

Textured draws use their own layouts with two more attributes after those: the texture coordinate
(float32x2) and the tint, the vertex colour (float32x3, 1 where the mesh has none). Which layout a
pipeline reads, and its byte layout, are declared in renderer/shading/variants.py (VertexLayout).
"""

from dataclasses import dataclass

import numpy as np
import wgpu

from renderer.errors import ShadeError
from renderer.gpu.device import gpu_reason
from renderer.scene import memory
from renderer.scene.meshes import Mesh, face_normals
from renderer.shading.variants import VertexLayout


@dataclass
class GpuMesh:
    vertex_buffer: object
    index_buffer: object
    count: int  # indices to draw
    vertices: int  # vertices uploaded
    bytes_uploaded: int


def provoking_assignment(faces: np.ndarray, vertex_count: int) -> np.ndarray:
    """For each face, which corner (0..2) provokes it, or −1 where all its corners are taken.

    Greedy rounds: every unassigned face proposes its k-th corner; of the faces proposing one free
    vertex, the first wins it. Vectorised, so a million faces take a fraction of a second.
    """
    corner = np.full(len(faces), -1)
    used = np.zeros(vertex_count, dtype=bool)
    for _ in range(2):
        for k in range(3):
            open_faces = np.flatnonzero(corner < 0)
            candidates = faces[open_faces, k]
            free = ~used[candidates]
            open_faces, candidates = open_faces[free], candidates[free]
            won, first = np.unique(candidates, return_index=True)
            corner[open_faces[first]] = k
            used[won] = True
    return corner


def flat_buffers(mesh: Mesh, textured: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 9) float32: position, centroid, normal [, uv, tint: (n, 14)]; indices (m, 3) uint32,
    provoking first)."""
    faces, m = mesh.faces, len(mesh.faces)
    corner = provoking_assignment(faces, len(mesh.positions))
    spare = np.flatnonzero(corner < 0)
    # Faces left without a vertex of their own provoke a copy of their first corner.
    provoking = np.where(corner >= 0, faces[np.arange(m), np.maximum(corner, 0)], 0)
    provoking[spare] = len(mesh.positions) + np.arange(len(spare))
    positions = np.concatenate([mesh.positions, mesh.positions[faces[spare, 0]]])
    corner = np.maximum(corner, 0)
    # Rotate each face's corners so the provoking one comes first (a rotation keeps the winding).
    order = (corner[:, None] + np.arange(3)[None, :]) % 3
    rotated = np.take_along_axis(faces, order, axis=1)
    rotated[:, 0] = provoking
    out = np.zeros((len(positions), 14 if textured else 9), dtype=np.float32)
    out[:, 0:3] = positions
    tri = positions[rotated]
    out[provoking, 3:6] = tri.mean(axis=1)
    out[provoking, 6:9] = face_normals(positions, rotated)[0]
    if textured:
        source = np.concatenate([np.arange(len(mesh.positions)), faces[spare, 0]])  # copies' originals
        out[:, 9:14] = texture_attributes(mesh)[source]
    return out, rotated.astype(np.uint32)


def texture_attributes(mesh: Mesh) -> np.ndarray:
    """(n, 5) float64 per vertex: texture coordinate (0 where the mesh has none) and tint (1 if none)."""
    out = np.zeros((len(mesh.positions), 5))
    out[:, 2:] = 1.0
    if mesh.uvs is not None:
        out[:, :2] = mesh.uvs
    if mesh.colors is not None:
        out[:, 2:] = mesh.colors
    return out


def vertex_arrays(mesh: Mesh, layout: VertexLayout) -> tuple[np.ndarray, np.ndarray]:
    """(vertices float32 (n, stride / 4), indices uint32 (m, 3)) of ``mesh`` in ``layout``: what ``upload``
    puts on the GPU, and what the web page embeds."""
    if layout.flat:
        return flat_buffers(mesh, layout.textured)
    columns = [mesh.positions, mesh.normals] + ([texture_attributes(mesh)] if layout.textured else [])
    return np.concatenate(columns, axis=1).astype(np.float32), mesh.faces.astype(np.uint32)


def upload(device, mesh: Mesh, layout: VertexLayout, label: str) -> GpuMesh:
    """Vertex and index buffers of ``mesh`` in ``layout``; a one-line error when they exceed the device
    or the memory left (estimated before building them)."""
    per_triangle = FLAT_BYTES_PER_TRIANGLE if layout.flat else SMOOTH_BYTES_PER_TRIANGLE
    parts = {"vertex and index arrays": per_triangle * mesh.triangle_count}
    if device.adapter.info.get("adapter_type") == "CPU":  # lavapipe: GPU buffers live in host memory
        parts["GPU buffers"] = 36 * mesh.triangle_count
    memory.check_fits(
        f"{label}: uploading {mesh.triangle_count:,} triangles", parts, "use a coarser mesh or fewer nodes"
    )
    try:
        return _upload(device, mesh, layout, label)
    except MemoryError:
        raise ShadeError(f"{label}: out of memory building the vertex buffers; use a coarser mesh") from None
    except wgpu.GPUError as exc:
        raise ShadeError(f"{label}: the GPU could not allocate vertex buffers ({gpu_reason(exc)})") from None


# Peak host bytes per triangle while building the buffers (measured with tracemalloc on an icosphere):
# flat makes provoking-vertex copies and per-face centroids and normals; smooth only converts to float32.
FLAT_BYTES_PER_TRIANGLE = 400
SMOOTH_BYTES_PER_TRIANGLE = 80  # with texture coordinates and tint


def _upload(device, mesh: Mesh, layout: VertexLayout, label: str) -> GpuMesh:
    vertices, indices = vertex_arrays(mesh, layout)
    if layout.flat:
        label = f"{label} flat"
    if layout.textured:
        label = f"{label} textured"
    limit = device.limits["max-buffer-size"]
    if max(vertices.nbytes, indices.nbytes) > limit:
        raise ShadeError(
            f"{label}: a {max(vertices.nbytes, indices.nbytes) / 2**20:.0f} MiB buffer exceeds this device's "
            f"max-buffer-size of {limit / 2**20:.0f} MiB; split the mesh into several nodes"
        )
    vb = device.create_buffer_with_data(
        label=f"{label} vertices", data=vertices, usage=wgpu.BufferUsage.VERTEX
    )
    ib = device.create_buffer_with_data(label=f"{label} indices", data=indices, usage=wgpu.BufferUsage.INDEX)
    return GpuMesh(vb, ib, indices.size, len(vertices), vertices.nbytes + indices.nbytes)
