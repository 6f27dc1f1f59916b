"""Each model's exact image of an untextured scene in float64 (raster_reference's coverage, reference's
lighting), with both interpolations the renderers use: perspective-correct (the hardware rasterizer's
default) and screen-space linear (Gouraud's ``--interpolation linear`` and the scanline rasterizer, as
the course's slide interpolates). Also the distance from a pixel centre to the nearest projected edge of
any triangle, to say whether a pixel two rasterizers disagree on is an edge case.
"""

import numpy as np

from renderer.oracle import reference
from renderer.oracle.raster_reference import Raster, rasterize
from renderer.scene import transforms

# The float64 rasterizer loops over triangles in Python: beyond this it is too slow for a test.
MAX_TRIANGLES = 20_000


def world_corners(scene) -> tuple[np.ndarray, np.ndarray, list]:
    """(m, 3, 3) world positions and normals of every drawn triangle's corners, in draw order, and the
    material of each triangle."""
    pos, nrm, materials = [], [], []
    for node, world in scene.drawables():
        p = transforms.transform_points(world, node.mesh.positions)
        n = node.mesh.normals @ transforms.normal_from_model(world)[:3, :3].T
        pos.append(p[node.mesh.faces])
        nrm.append(n[node.mesh.faces])
        materials += [node.material] * node.mesh.triangle_count
    return np.concatenate(pos), np.concatenate(nrm), materials


def clip_corners(scene, size: tuple[int, int]) -> np.ndarray:
    """(m, 3, 4) float64 clip-space corners of every drawn triangle, in draw order."""
    pos = world_corners(scene)[0]
    homogeneous = np.concatenate([pos, np.ones((*pos.shape[:2], 1))], axis=-1)
    return homogeneous @ scene.camera.clip_from_world(size[0] / size[1], size=size).T


def float64_images(scene, size: tuple[int, int]) -> tuple[dict[str, np.ndarray], Raster] | None:
    """(images (H, W, 3) named flat, gouraud, gouraud-linear, phong, phong-linear; the Raster), or None
    where the oracle does not apply (a triangle behind the eye, or more than MAX_TRIANGLES). Back faces
    are not culled: use it on scenes where none is visible (closed meshes seen from outside)."""
    pos, nrm, materials = world_corners(scene)
    if len(pos) > MAX_TRIANGLES:
        return None
    clip = clip_corners(scene, size)
    if not (clip[..., 3] > 0).all():
        return None
    raster = rasterize(clip, size)
    tri = np.maximum(raster.tri, 0)
    covered = raster.tri >= 0
    names = ("flat", "gouraud", "gouraud-linear", "phong", "phong-linear")
    exact = {name: np.zeros((size[1], size[0], 3)) for name in names}
    face_n = np.cross(pos[:, 1] - pos[:, 0], pos[:, 2] - pos[:, 0])
    unit_n = nrm / np.linalg.norm(nrm, axis=-1, keepdims=True)
    owner = np.array([id(m) for m in materials])
    for material in {id(m): m for m in materials}.values():
        here = (owner == id(material))[tri] & covered

        def shade(p, n, material=material):
            with np.errstate(invalid="ignore", divide="ignore"):
                return reference.shade(p, n, scene.camera.eye, material, scene.lights, scene.ambient)

        corners = shade(pos, nrm)
        exact["flat"][here] = shade(pos.mean(axis=1), face_n)[tri][here]
        for suffix, bary in (("", raster.bary_persp), ("-linear", raster.bary_screen)):
            exact[f"gouraud{suffix}"][here] = np.einsum("hwk,hwkc->hwc", bary, corners[tri])[here]
            p = np.einsum("hwk,hwkc->hwc", bary, pos[tri])
            n = np.einsum("hwk,hwkc->hwc", bary, unit_n[tri])
            exact[f"phong{suffix}"][here] = shade(p, n)[here]
    return exact, raster


def edge_distance(clip: np.ndarray, size: tuple[int, int], pixels: np.ndarray) -> np.ndarray:
    """For pixel (row, column) pairs, the distance in pixels from each centre to the nearest projected
    triangle edge (segment) of any triangle in ``clip`` (all in front of the eye)."""
    w_px, h_px = size
    ndc = clip[..., :2] / clip[..., 3:4]
    xy = np.stack([(ndc[..., 0] * 0.5 + 0.5) * w_px, (0.5 - ndc[..., 1] * 0.5) * h_px], axis=-1)
    a = xy.reshape(-1, 2)
    b = np.roll(xy, -1, axis=1).reshape(-1, 2)
    out = np.empty(len(pixels))
    for k, (row, col) in enumerate(pixels):
        c = np.array([col + 0.5, row + 0.5])
        ab = b - a
        length2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
        t = np.clip(np.einsum("ij,ij->i", c - a, ab) / length2, 0.0, 1.0)
        out[k] = np.min(np.linalg.norm(a + t[:, None] * ab - c, axis=1))
    return out
