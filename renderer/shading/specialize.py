"""Which terms of the lighting equation a scene needs: the values of the WGSL override constants in
``wgsl/lighting.wgsl``, worked out from the scene graph (no GPU). A term is switched off only where it is
exactly zero (or its factor exactly one), so a specialised pipeline draws the same image. The values a
shader variant always sets (FINITE_INPUTS, FINITE_ALPHA) are declared with it: renderer/shading/variants.py.
One value is not a term left out: BOUNDED_REACH (reach_constants) picks the shorter unit-vector code where
the renderer has bounded the lengths it meets, which rounds differently in the last bits. The vertex
stage's (vertex_constants) skip a product by the identity and a finiteness test that cannot fail.
"""

import math
from dataclasses import dataclass

import numpy as np

from renderer.scene.lights import DirectionalLight, PointLight, in_world
from renderer.scene.materials import Material
from renderer.scene.meshes import Mesh
from renderer.scene.scene import Scene


def frame_constants(scene: Scene) -> dict[str, float]:
    points = [light for light in scene.lights if isinstance(light, PointLight)]
    return {
        "HAS_POINT_LIGHTS": float(bool(points)),
        "HAS_DIRECTIONAL_LIGHTS": float(any(isinstance(light, DirectionalLight) for light in scene.lights)),
        "HAS_ATTENUATION": float(any(tuple(light.attenuation) != (1.0, 0.0, 0.0) for light in points)),
        # A fixed light count lets the compiler unroll the loop; 0 lights would mean "read u_lights".
        "LIGHT_COUNT": float(len(scene.lights)) if scene.lights else 0.0,
        # Is as the shader gets it (intensity folded into color): multiplying by exactly 1 changes no bit.
        "WHITE_LIGHTS": float(
            all(tuple(light.color) == (1.0, 1.0, 1.0) for light in in_world(scene.lights, scene.camera))
        ),
    }


def node_constants(material: Material) -> dict[str, float]:
    return {
        "HAS_EMISSIVE": float(any(c != 0.0 for c in material.emissive)),
        "HAS_SPECULAR": float(any(c != 0.0 for c in material.specular)),
        # n > 0: the 0⁰ = 1 test always picks pow's value.
        "POSITIVE_SHININESS": float(material.shininess > 0.0),
    }


def frame_reads(scene: Scene) -> dict[str, float]:
    """Uniform components the fragment stage need not read, exactly (on llvmpipe each one it reads is a
    per-lane gather: docs/floor-vs-moderngl.md): Ia grey, so one component stands for three. Native
    pipelines only: the web page's constants are frame_constants' and node_constants' alone."""
    ia = tuple(scene.ambient)
    return {"GREY_AMBIENT": float(ia[0] == ia[1] == ia[2])}


def node_reads(material: Material) -> dict[str, float]:
    """The same for a node: ka exactly (1, 1, 1), so Ia·ka is Ia (x·1 = x, bit for bit) and ka is not
    read; ks grey, so one component stands for three."""
    ks = tuple(material.specular)
    return {
        "UNIT_AMBIENT": float(all(c == 1.0 for c in material.ambient)),
        "GREY_SPECULAR": float(ks[0] == ks[1] == ks[2]),
    }


# Between these lengths |v|² of a float32 vector is a normal float (1e-30 … 1e30, far inside 1.2e-38 …
# 3.4e38), so v · inverseSqrt(|v|²) is exact to float32 rounding; the margin of 1e4 on each side takes up
# how far float32 positions and their interpolation may be from the float64 bounds worked out here.
SHORTEST, LONGEST = 1e-11, 1e11


@dataclass(frozen=True)
class Reach:
    """What bounds the lengths of a frame's V = E − P and L: the eye, the near plane (every drawn
    fragment lies at least that far in front of the eye), each point light's world position and each
    directional light's direction length."""

    eye: tuple[float, float, float]
    near: float
    points: tuple[tuple[float, float, float], ...]
    directions: tuple[float, ...]


def frame_reach(scene: Scene) -> Reach:
    lights = in_world(scene.lights, scene.camera)
    return Reach(
        eye=tuple(float(x) for x in scene.camera.eye),
        near=float(scene.camera.near),
        points=tuple(
            tuple(float(x) for x in light.position) for light in lights if isinstance(light, PointLight)
        ),
        directions=tuple(
            math.hypot(*light.direction) for light in lights if isinstance(light, DirectionalLight)
        ),
    )


def reach_constants(reach: Reach, centre, radius: float) -> dict[str, float]:
    """BOUNDED_REACH of a node whose vertices lie in the world-space sphere (``centre``, ``radius``): 1
    where every V and L of its fragments (points of that sphere, in front of the near plane) is between
    SHORTEST and LONGEST long. A light inside the sphere, an eye on the surface or a far-flung scene keep
    the prescaled path."""
    c = tuple(float(x) for x in centre)
    to_eye = math.dist(c, reach.eye)
    shortest = max(to_eye - radius, reach.near)
    longest = to_eye + radius
    for point in reach.points:
        to_light = math.dist(c, point)
        shortest, longest = min(shortest, to_light - radius), max(longest, to_light + radius)
    lengths = (shortest, longest, *reach.directions)
    return {"BOUNDED_REACH": float(all(SHORTEST <= x <= LONGEST for x in lengths))}


def reach_flags(reach: Reach, centres: np.ndarray, radii: np.ndarray) -> list[float]:
    """``reach_constants``' BOUNDED_REACH for many spheres at once: the lengths from stacked arrays, and
    each sphere whose lengths come within rounding (1e-13 of the distances involved) of SHORTEST or
    LONGEST worked out by ``reach_constants`` itself, so every value is the one it gives."""
    c, r = np.asarray(centres, dtype=np.float64), np.asarray(radii, dtype=np.float64)
    to_eye = np.linalg.norm(c - np.asarray(reach.eye), axis=1)
    shortest, longest = np.maximum(to_eye - r, reach.near), to_eye + r
    scale = to_eye + r
    for point in reach.points:
        to_light = np.linalg.norm(c - np.asarray(point), axis=1)
        shortest, longest = np.minimum(shortest, to_light - r), np.maximum(longest, to_light + r)
        scale = np.maximum(scale, to_light + r)
    margin = 1e-13 * scale + 1e-300
    near = np.zeros(len(c), dtype=bool)
    inside = np.ones(len(c), dtype=bool)
    for x in (shortest, longest):
        near |= (np.abs(x - SHORTEST) <= margin) | (np.abs(x - LONGEST) <= margin)
        inside &= (x >= SHORTEST) & (x <= LONGEST)
    fixed = all(SHORTEST <= x <= LONGEST for x in reach.directions)
    flags = np.where(inside & fixed, 1.0, 0.0).tolist()
    for i in np.flatnonzero(near):
        flags[i] = reach_constants(reach, c[i], float(r[i]))["BOUNDED_REACH"]
    return flags


# |N·n| of float32 normals stays below the float32 range where 3·max|Nᵢⱼ|·max|nⱼ| does (with a factor 2
# for the rounding of the partial sums and of N's float32 copy).
_NORMAL_ROOM = float(np.finfo(np.float32).max) / 6.0
_IDENTITY = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
_OFF = {"IDENTITY_LINEAR": 0.0, "FINITE_NORMALS": 0.0}


def _cofactor_sizes(row0, row1, row2):
    """The bound of each cofactor of a 3×3 matrix (|p| + |q| of its two products), the determinant and
    the size of the determinant's own terms, from the rows' entries: plain floats (one node) or NumPy
    arrays of many nodes' entries, by the same float64 operations in the same order, so both give the
    same values (vertex_constants, vertex_flags)."""
    (a, b, c), (d, e, f), (g, h, i) = row0, row1, row2
    minors = (
        (e * i, f * h), (d * i, f * g), (d * h, e * g),
        (b * i, c * h), (a * i, c * g), (a * h, b * g),
        (b * f, c * e), (a * f, c * d), (a * e, b * d),
    )  # fmt: skip
    det = (
        a * (minors[0][0] - minors[0][1])
        - b * (minors[1][0] - minors[1][1])
        + c * (minors[2][0] - minors[2][1])
    )
    sizes = [abs(p) + abs(q) for p, q in minors]
    terms = abs(a) * sizes[0] + abs(b) * sizes[1] + abs(c) * sizes[2]
    return sizes, det, terms


def vertex_constants(world_from_model: np.ndarray, mesh: Mesh) -> dict[str, float]:
    """The vertex stage's constants for a node drawn from its mesh's positions and normals (the SMOOTH
    layouts; flat's centroids and face normals are not checked, so flat pipelines leave them off), both
    exact (the image is the same with them off):

    - IDENTITY_LINEAR where the linear part is exactly the identity (then so is its inverse transpose, the
      normal matrix) and the mesh's float32 coordinates are +0 or normal numbers: wgsl/bindings.wgsl says
      why the product is then the vector bit for bit;
    - FINITE_NORMALS where no world normal can overflow: the normal matrix is cofactor / det, each
      |cofactor| at most the sum of its two products' sizes, taken only where det is far above the rounding
      of its own terms (then it is known to 1e-9).

    Plain floats, not NumPy: this runs for every node whose matrix changed, 10,000 nodes a frame at most
    (docs/many-nodes.md)."""
    rows = np.asarray(world_from_model, dtype=np.float64)[:3, :3].tolist()
    sizes, det, terms = _cofactor_sizes(*rows)
    if not (math.isfinite(terms) and abs(det) > 1e-6 * terms):
        return dict(_OFF)
    largest = max(sizes) / abs(det) * (1.0 + 1e-6)
    facts = mesh.float32_facts
    return {
        "IDENTITY_LINEAR": float(facts.plain and rows == _IDENTITY),
        "FINITE_NORMALS": float(largest * facts.largest_normal < _NORMAL_ROOM),
    }


def vertex_flags(linear: np.ndarray, facts: list) -> list[dict[str, float]]:
    """``vertex_constants`` of many nodes at once: their stacked (n, 3, 3) linear parts and each one's
    ``mesh.float32_facts``, by the same float64 operations in the same order, elementwise (so the same
    values: tests/test_vertex_constants.py)."""
    m = np.asarray(linear, dtype=np.float64)
    sizes, det, terms = _cofactor_sizes(*(tuple(m[:, r, k] for k in range(3)) for r in range(3)))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ok = np.isfinite(terms) & (np.abs(det) > 1e-6 * terms)
        largest = np.max(sizes, axis=0) / np.abs(det) * (1.0 + 1e-6)
        room = largest * np.array([x.largest_normal for x in facts]) < _NORMAL_ROOM
    identity = ok & (m == np.eye(3)).all(axis=(1, 2)) & np.array([x.plain for x in facts], dtype=bool)
    finite = ok & room
    return [
        {"IDENTITY_LINEAR": float(x), "FINITE_NORMALS": float(y)}
        for x, y in zip(identity.tolist(), finite.tolist(), strict=True)
    ]


def culling(closed: bool, world_from_model: np.ndarray) -> tuple[str, str]:
    """(cull mode, front face): back faces are skipped only on closed meshes, where no back face can be
    seen from outside; a mirroring transform flips the winding."""
    if not closed:
        return "none", "ccw"
    return "back", "ccw" if np.linalg.det(np.asarray(world_from_model)[:3, :3]) > 0 else "cw"
