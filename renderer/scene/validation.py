"""Checks of the scene's parts (meshes, textures, materials, lights) with the bounds of
``renderer.scene.checks``; ``Scene.validate`` runs them over a whole scene, nodes and camera included.

A mesh's contents are checked once per set of arrays (its ``Content``): the arrays are read-only, so a
scene rendered again in a loop does not pay for a million-triangle scan every frame.
"""

import numpy as np

from renderer.errors import ShadeError
from renderer.scene import checks
from renderer.scene.lights import SPACES, DirectionalLight, PointLight
from renderer.scene.materials import Material
from renderer.scene.meshes import FLOAT32_MAX, Mesh, validate
from renderer.scene.textures import WRAP_MODES, Texture


def check_texture(texture, what: str) -> Texture:
    checks.instance(texture, what, Texture, "a shade Texture or None")
    wrap = texture.wrap
    if not isinstance(wrap, tuple | list) or len(wrap) != 2:
        raise ShadeError(f"{what}.wrap: expected (u, v) wrap modes, got {checks.short(wrap)}")
    for axis, mode in zip("uv", wrap, strict=True):
        checks.choice(mode, f"{what}.wrap ({axis})", WRAP_MODES)
    if not isinstance(texture.source, str):
        raise ShadeError(f"{what}.source: expected a string, got {type(texture.source).__name__}")
    return texture


def check_material(material, what: str) -> Material:
    checks.instance(material, what, Material, "a shade.Material")
    for name in ("emissive", "ambient", "diffuse", "specular"):
        checks.color(getattr(material, name), f"{what}.{name}")
    checks.number(material.shininess, f"{what}.shininess", 0.0, checks.COLOR_MAX)
    if material.texture is not None:
        check_texture(material.texture, f"{what}.texture")
    return material


def check_mesh(mesh, what: str) -> Mesh:
    """Types, shapes, finiteness and index ranges of every array (once per Content)."""
    checks.instance(mesh, what, Mesh, "a shade.Mesh or None")
    if mesh.__dict__.get("_checked") is mesh.content:
        return mesh
    validate(mesh.positions, mesh.faces, what)
    n = len(mesh.positions)
    for name in ("normals", "uvs", "colors"):
        array = getattr(mesh, name)
        if array is None and name != "normals":
            continue
        if len(array) != n:
            raise ShadeError(f"{what}.{name}: {len(array)} rows for {n} vertex positions")
        bad = np.flatnonzero(~np.isfinite(array).all(axis=1))
        if len(bad):
            raise ShadeError(f"{what}.{name}: row {bad[0]} is not finite ({len(bad)} such rows)")
        top = checks.COLOR_MAX if name == "colors" else FLOAT32_MAX
        low = 0.0 if name == "colors" else -FLOAT32_MAX
        out = np.flatnonzero(((array < low) | (array > top)).any(axis=1))
        if len(out):
            raise ShadeError(f"{what}.{name}: row {out[0]} is outside [{low:g}, {top:g}]")
    mesh.__dict__["_checked"] = mesh.content
    return mesh


def check_light(light, what: str) -> None:
    checks.instance(light, what, PointLight | DirectionalLight, "a shade.PointLight or DirectionalLight")
    where = "position" if isinstance(light, PointLight) else "direction"
    point = checks.vector(getattr(light, where), f"{what}.{where}")
    if where == "direction" and not any(point):
        raise ShadeError(f"{what}.direction: must be non-zero and within ±1e30")
    color = checks.color(light.color, f"{what}.color")
    intensity = checks.number(light.intensity, f"{what}.intensity", 0.0, checks.COLOR_MAX)
    if max(color) * intensity > checks.COLOR_MAX:
        raise ShadeError(f"{what}.intensity: color × intensity must stay within {checks.COLOR_MAX:g}")
    checks.choice(light.space, f"{what}.space", SPACES)
    if isinstance(light, PointLight):
        c = checks.vector(light.attenuation, f"{what}.attenuation", 3, 0.0, checks.COORD_MAX)
        if not sum(c) > 0:
            raise ShadeError(f"{what}.attenuation: c0, c1, c2 must not all be 0")
