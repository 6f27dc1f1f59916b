"""Which terms of the lighting equation a scene needs: the values of the WGSL override constants in
``wgsl/lighting.wgsl``, worked out from the scene graph (no GPU). A term is switched off only where it is
exactly zero (or its factor exactly one), so a specialised pipeline draws the same image. The values a
shader variant always sets (FINITE_INPUTS, FINITE_ALPHA) are declared with it: renderer/shading/variants.py.
"""

import numpy as np

from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Material
from renderer.scene.scene import Scene


def frame_constants(scene: Scene) -> dict[str, float]:
    points = [light for light in scene.lights if isinstance(light, PointLight)]
    return {
        "HAS_POINT_LIGHTS": float(bool(points)),
        "HAS_DIRECTIONAL_LIGHTS": float(any(isinstance(light, DirectionalLight) for light in scene.lights)),
        "HAS_ATTENUATION": float(any(tuple(light.attenuation) != (1.0, 0.0, 0.0) for light in points)),
        # A fixed light count lets the compiler unroll the loop; 0 lights would mean "read u_lights".
        "LIGHT_COUNT": float(len(scene.lights)) if scene.lights else 0.0,
    }


def node_constants(material: Material) -> dict[str, float]:
    return {
        "HAS_EMISSIVE": float(any(c != 0.0 for c in material.emissive)),
        "HAS_SPECULAR": float(any(c != 0.0 for c in material.specular)),
    }


def culling(closed: bool, world_from_model: np.ndarray) -> tuple[str, str]:
    """(cull mode, front face): back faces are skipped only on closed meshes, where no back face can be
    seen from outside; a mirroring transform flips the winding."""
    if not closed:
        return "none", "ccw"
    return "back", "ccw" if np.linalg.det(np.asarray(world_from_model)[:3, :3]) > 0 else "cw"
