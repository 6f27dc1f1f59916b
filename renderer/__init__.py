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

__version__ = "0.2.0"

# The public names are resolved on first use (PEP 562), not at import: ``import renderer`` — the first
# thing every ``shade`` start does — then pulls in neither NumPy nor wgpu, and the console entry
# (renderer/app/start.py) can set the process up (OpenBLAS's thread count) before NumPy is imported.
_EXPORTS = {
    "OUTPUTS": "renderer.api",
    "load": "renderer.api",
    "render": "renderer.api",
    "save": "renderer.api",
    "ShadeError": "renderer.errors",
    "Camera": "renderer.scene.camera",
    "DirectionalLight": "renderer.scene.lights",
    "PointLight": "renderer.scene.lights",
    "Interpolation": "renderer.scene.materials",
    "Material": "renderer.scene.materials",
    "ShadingModel": "renderer.scene.materials",
    "Mesh": "renderer.scene.meshes",
    "Node": "renderer.scene.scene",
    "Scene": "renderer.scene.scene",
}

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


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'renderer' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value  # once: later lookups are ordinary
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
