"""The one workload every side of ``shade bench speed`` draws, as plain data (no GPU): the mesh, the camera,
the light and the material, so shade, the moderngl peer, the raw wgpu-py floor and pygfx all render the
same scene the same way (the same culling, the same light count, the same readback format per use).

A workload is a small dict, sent as JSON to the peer processes:
``{"mesh": "icosphere", "subdivisions": 3, "model": "phong", "size": [512, 512], "readback": "float"}``;
``"mesh": "triangle"`` is one triangle (the fixed cost of a frame). ``readback`` is ``"float"`` (linear
RGBA float32, what measuring needs) or ``"display"`` (sRGB-encoded RGBA 8-bit, what a PNG needs).
"""

from dataclasses import dataclass

import numpy as np

from renderer.scene.camera import Camera
from renderer.scene.materials import Material
from renderer.scene.meshes import Mesh, icosphere, make_mesh

EYE = (0.0, 0.0, 3.2)
LIGHT_POSITION = (3.0, 3.0, 3.0)  # one point light, colour 1, attenuation (1, 0, 0)
AMBIENT = (0.1, 0.1, 0.1)  # Ia; the material's ka is 1
MATERIAL = Material()  # kd (0.7, 0.3, 0.2), ks 0.5, shininess 32, no emissive
BACKGROUND = (0.0, 0.0, 0.0)


def mesh_for(spec: dict) -> Mesh:
    if spec["mesh"] == "triangle":
        p = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
        return make_mesh(p, np.array([[0, 1, 2]]), np.tile([0.0, 0.0, 1.0], (3, 1)), "triangle")
    p, f, n = icosphere(int(spec["subdivisions"]))
    return Mesh(p, n, f)


def camera() -> Camera:
    return Camera(eye=EYE)


@dataclass
class Buffers:
    """What a peer uploads: float32 vertices and uint32 indices for the spec's model, and whether the
    mesh is closed (then every side culls back faces, as shade does)."""

    vertices: np.ndarray  # smooth: (n, 6) position, normal; flat: (n, 9) position, centroid, face normal
    indices: np.ndarray  # (m, 3), for flat with the provoking (first) vertex carrying the face's data
    closed: bool
    triangles: int


def buffers(spec: dict) -> Buffers:
    mesh = mesh_for(spec)
    if spec["model"] == "flat":
        # The same provoking-vertex layout shade draws flat shading with (no tripled vertices).
        from renderer.gpu.mesh_buffers import flat_buffers

        vertices, indices = flat_buffers(mesh)
    else:
        vertices = np.concatenate([mesh.positions, mesh.normals], axis=1).astype(np.float32)
        indices = mesh.faces.astype(np.uint32)
    return Buffers(vertices, indices, mesh.closed, mesh.triangle_count)


def label(spec: dict) -> str:
    w, h = spec["size"]
    tris = "1 triangle" if spec["mesh"] == "triangle" else f"{20 * 4 ** int(spec['subdivisions']):,} tris"
    return f"{spec['model']} {tris} {w}x{h} {spec['readback']}"
