"""The lighting equation in float64 NumPy: the independent oracle the GPU output is measured against.

It mirrors ``wgsl/lighting.wgsl`` term by term; the README states the equation both implement.
``shade_parts`` splits it as textured pipelines do: colour = T · modulated + added.
"""

import numpy as np

from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Material


def _normalize(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def shade(
    p: np.ndarray,
    n: np.ndarray,
    eye,
    material: Material,
    lights: list,
    ambient,
) -> np.ndarray:
    """Colour at points ``p`` (…, 3) with unit normals ``n`` seen from ``eye`` (world space)."""
    modulated, added = shade_parts(p, n, eye, material, lights, ambient)
    return modulated + added


def shade_parts(
    p: np.ndarray,
    n: np.ndarray,
    eye,
    material: Material,
    lights: list,
    ambient,
) -> tuple[np.ndarray, np.ndarray]:
    """(modulated, added): Ia·ka + Σ fatt·Is·kd·max(N·L, 0), the part a texture T multiplies, and
    ke + Σ fatt·Is·ks·spec, the part it does not."""
    p = np.asarray(p, dtype=np.float64)
    n = _normalize(np.asarray(n, dtype=np.float64))
    v = _normalize(np.asarray(eye, dtype=np.float64) - p)
    ke, ka, kd, ks = (np.asarray(c, dtype=np.float64) for c in (
        material.emissive, material.ambient, material.diffuse, material.specular))  # fmt: skip
    modulated = np.broadcast_to(np.asarray(ambient, dtype=np.float64) * ka, p.shape).copy()
    added = np.broadcast_to(ke, p.shape).copy()
    for light in lights:
        if light.space != "world":
            raise ValueError("the reference takes world-space lights: place them with lights.in_world")
        if isinstance(light, PointLight):
            to_light = np.asarray(light.position, dtype=np.float64) - p
            d = np.linalg.norm(to_light, axis=-1, keepdims=True)
            l_dir = to_light / d
            c0, c1, c2 = light.attenuation
            fatt = np.minimum(1.0, 1.0 / (c0 + c1 * d + c2 * d * d))
        elif isinstance(light, DirectionalLight):
            l_dir = np.broadcast_to(-_normalize(np.asarray(light.direction, dtype=np.float64)), p.shape)
            fatt = 1.0
        else:
            raise TypeError(light)
        h = _normalize(l_dir + v)
        ndotl = np.sum(n * l_dir, axis=-1, keepdims=True)
        ndoth = np.maximum(np.sum(n * h, axis=-1, keepdims=True), 0.0)
        spec = np.where(ndotl > 0.0, ndoth**material.shininess if material.shininess > 0 else 1.0, 0.0)
        intensity = fatt * np.asarray(light.color, dtype=np.float64) * light.intensity
        modulated += intensity * kd * np.maximum(ndotl, 0.0)
        added += intensity * ks * spec
    return modulated, added
