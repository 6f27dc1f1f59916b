"""shade: flat, Gouraud and Phong shading on wgpu, offscreen, to NumPy.

The Python API (the README's "Python API" section)::

    import renderer as shade
    scene = shade.load("meshes/spot.obj", view=(200, 20))
    color, depth = shade.render(scene, size=(512, 512), model="phong", outputs=("color", "depth"))
    shade.save("spot.png", color)

Role folders, each importing only those before it (``tests/test_layering.py`` enforces it):
``scene`` (plain Python and NumPy), ``io`` (files), ``shading`` (the CPU half of the WGSL contract),
``oracle`` (float64 references), ``gpu`` (the only one importing wgpu), ``measure`` (metrics and
benchmarks), ``app`` (the command line, the demo, the turntable). ``api`` is the public surface.
"""

from renderer.api import OUTPUTS, load, render, save
from renderer.errors import ShadeError
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Interpolation, Material, ShadingModel
from renderer.scene.meshes import Mesh
from renderer.scene.scene import Node, Scene

__version__ = "0.2.0"

__all__ = [
    "OUTPUTS",
    "Camera",
    "DirectionalLight",
    "Interpolation",
    "Material",
    "Mesh",
    "Node",
    "PointLight",
    "Scene",
    "ShadeError",
    "ShadingModel",
    "load",
    "render",
    "save",
]
