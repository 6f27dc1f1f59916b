"""shade: flat, Gouraud and Phong shading on wgpu.

The scene side (scene, camera, lights, materials, meshes) is plain Python and NumPy; everything that
touches wgpu lives in ``renderer.gpu``.
"""

__version__ = "0.1.0"
