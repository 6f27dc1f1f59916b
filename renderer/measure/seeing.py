"""Measuring what the course says one sees: edge visibility (intensity and gradient jumps across mesh
edges — the Mach-band trigger), highlight capture, and error maps. Works on linear float images.

Edges come from the mesh and the camera, not from the image: an independent float64 rasterization
(``raster_reference``) says which triangle covers each pixel, so a profile across an edge samples only
pixels that really belong to the two triangles on either side, and occluded edges are skipped.
"""

from dataclasses import dataclass

import numpy as np

from renderer.oracle.raster_reference import rasterize
from renderer.scene import transforms
from renderer.scene.normals import weld
from renderer.scene.scene import Scene

LUMA = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709 weights, on linear RGB
OFFSETS = (1.0, 1.8, 2.6)  # pixels from the edge at which each side is sampled
ALONG = (0.3, 0.5, 0.7)  # where along the edge the profiles are taken


@dataclass
class EdgeReport:
    edges: int  # visible interior edges measured
    intensity_jump: np.ndarray  # per edge, |I₂(0) − I₁(0)| of lines fitted to each side
    gradient_jump: np.ndarray  # per edge, |slope₂ − slope₁| per pixel

    def summary(self) -> dict:
        def stats(a):
            return {
                "mean": float(a.mean()) if a.size else 0.0,
                "p95": float(np.percentile(a, 95)) if a.size else 0.0,
            }

        return {
            "edges": self.edges,
            "intensity_jump": stats(self.intensity_jump),
            "gradient_jump": stats(self.gradient_jump),
        }


def scene_triangles(scene: Scene):
    """World positions (m, 3, 3) of every drawn triangle and, per node, (first index, welded faces)."""
    tris, blocks, start = [], [], 0
    for node, world in scene.drawables():
        p = transforms.transform_points(world, node.mesh.positions)
        tris.append(p[node.mesh.faces])
        _, welded_faces, _ = weld(node.mesh.positions, node.mesh.faces)
        blocks.append((start, welded_faces))
        start += len(node.mesh.faces)
    return np.concatenate(tris), blocks


def interior_edges(welded_faces: np.ndarray) -> np.ndarray:
    """(k, 4): vertex a, vertex b, face 1, face 2 for every edge shared by exactly two faces."""
    m = len(welded_faces)
    e = np.concatenate([welded_faces[:, [0, 1]], welded_faces[:, [1, 2]], welded_faces[:, [2, 0]]])
    face = np.tile(np.arange(m), 3)
    key = np.sort(e, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, face = key[order], face[order]
    same = np.all(key[1:] == key[:-1], axis=1)
    single = same & ~np.r_[same[1:], False] & ~np.r_[False, same[:-1]]  # exactly two, not three+
    i = np.flatnonzero(single)
    return np.stack([key[i, 0], key[i, 1], face[i], face[i + 1]], axis=1)


def luminance(image: np.ndarray) -> np.ndarray:
    return image[..., :3].astype(np.float64) @ LUMA


@dataclass
class ScreenEdges:
    """Every interior mesh edge of a scene projected to an image of ``size`` pixels (x right, y down,
    pixel (i, j) covering [i, i+1) × [j, j+1)), and the float64 rasterization saying who owns each pixel."""

    a: np.ndarray  # (k, 2) one end of each edge, pixels
    b: np.ndarray  # (k, 2) the other end
    third: np.ndarray  # (k, 2) the third vertex of face 1 (which side face 1 lies on)
    face1: np.ndarray  # (k,) the two faces' indices among all drawn triangles
    face2: np.ndarray
    raster: object  # raster_reference.Raster: .tri[y, x] is the triangle covering a pixel, −1 none
    size: tuple[int, int]


def screen_edges(scene: Scene, size: tuple[int, int]) -> ScreenEdges:
    w, h = size
    tris, blocks = scene_triangles(scene)
    clip = (
        np.concatenate([tris, np.ones((*tris.shape[:2], 1))], axis=-1)
        @ scene.camera.clip_from_world(w / h, size=(w, h)).T
    )
    if (clip[..., 3] <= 0).any():
        keep = (clip[..., 3] > 0).all(axis=1)
        clip = np.where(keep[:, None, None], clip, np.array([0.0, 0.0, 0.0, 1.0]) * 0 + [2, 2, 0, 1])
    raster = rasterize(clip, (w, h))
    screen = np.stack(
        [(clip[..., 0] / clip[..., 3] * 0.5 + 0.5) * w, (0.5 - clip[..., 1] / clip[..., 3] * 0.5) * h], -1
    )
    a, b, third, f1s, f2s = [], [], [], [], []
    for start, welded_faces in blocks:
        for va, vb, f1, f2 in interior_edges(welded_faces):
            g1 = start + f1
            corners = list(welded_faces[f1])
            ka, kb = corners.index(va), corners.index(vb)
            a.append(screen[g1, ka])
            b.append(screen[g1, kb])
            third.append(screen[g1, 3 - ka - kb])
            f1s.append(g1)
            f2s.append(start + f2)
    k = len(a)

    def pts(v):
        return np.asarray(v, dtype=np.float64).reshape(k, 2)

    faces = (np.asarray(f1s, dtype=np.int64), np.asarray(f2s, dtype=np.int64))
    return ScreenEdges(pts(a), pts(b), pts(third), *faces, raster, size)


def measure_edge(
    tri: np.ndarray, lum: np.ndarray, pa: np.ndarray, pb: np.ndarray, third1: np.ndarray, g1: int, g2: int
) -> tuple[float, float] | None:
    """(intensity jump, gradient jump per pixel) across one edge from ``pa`` to ``pb`` between face ``g1``
    (on the side of ``third1``) and ``g2``, or None where a sample pixel is not one of the two faces
    (occluded, off the image, or too thin). ``tri``: the owner of each pixel; ``lum``: luminance."""
    h, w = lum.shape
    d = pb - pa
    length = float(np.hypot(*d))
    n = np.array([-d[1], d[0]]) / length
    if np.dot(third1 - pa, n) > 0:
        n = -n  # n points from face 1 into face 2
    mid = pa + 0.5 * d
    along = d / length
    samples = {g1: [], g2: []}
    for t in ALONG:
        base = pa + t * d
        for sign, face in ((-1, g1), (1, g2)):
            for off in OFFSETS:
                q = base + sign * off * n
                px, py = int(np.floor(q[0])), int(np.floor(q[1]))
                if not (0 <= px < w and 0 <= py < h) or tri[py, px] != face:
                    return None
                rel = np.array([px + 0.5, py + 0.5]) - mid
                samples[face].append((np.dot(rel, n), np.dot(rel, along), lum[py, px]))
    # A plane I = c + gx·x + gy·y per side (x across the edge, y along it): the pixel centres are not
    # exactly on the profile lines, so the gradient along the edge must be fitted too.
    (c1, gx1), (c2, gx2) = (_plane(samples[g])[:2] for g in (g1, g2))
    return abs(c2 - c1), abs(gx2 - gx1)


def edge_visibility(scene: Scene, image: np.ndarray, min_length_px: float = 6.0) -> EdgeReport:
    h, w = image.shape[:2]
    edges = screen_edges(scene, (w, h))
    lum = luminance(image)
    jumps, grads = [], []
    for i in range(len(edges.face1)):
        pa, pb = edges.a[i], edges.b[i]
        if float(np.hypot(*(pb - pa))) < min_length_px:
            continue
        m = measure_edge(edges.raster.tri, lum, pa, pb, edges.third[i], edges.face1[i], edges.face2[i])
        if m is not None:
            jumps.append(m[0])
            grads.append(m[1])
    return EdgeReport(len(jumps), np.array(jumps), np.array(grads))


def _plane(samples: list) -> np.ndarray:
    a = np.asarray(samples)
    design = np.stack([np.ones(len(a)), a[:, 0], a[:, 1]], axis=1)
    return np.linalg.lstsq(design, a[:, 2], rcond=None)[0]


def highlight_capture(image: np.ndarray, exact: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Peak luminance of the rendered image over the exact image's peak (1 = highlight fully captured)."""
    a, b = luminance(image), luminance(exact)
    if mask is not None:
        a, b = np.where(mask, a, 0.0), np.where(mask, b, 0.0)
    return float(a.max() / b.max())


def centred_highlight(mesh, shininess: float, size) -> tuple[Scene, np.ndarray]:
    """A specular-only scene whose exact highlight is centred on face 0 of ``mesh`` (viewer and light
    along that face's centroid direction, so H = N there), and the exact image of the unit sphere."""
    from renderer.oracle.analytic import Surface, exact_image
    from renderer.scene.camera import Camera
    from renderer.scene.lights import DirectionalLight
    from renderer.scene.materials import Material
    from renderer.scene.scene import Node

    c = mesh.positions[mesh.faces[0]].mean(axis=0)
    d = c / np.linalg.norm(c)
    material = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(1, 1, 1), shininess=shininess)
    scene = Scene(
        camera=Camera(eye=tuple(d * 3.5), near=0.5, far=10.0),
        lights=[DirectionalLight(tuple(-d))],
        ambient=(0.0, 0.0, 0.0),
    )
    scene.add(Node("sphere", mesh, material=material))
    sphere = Surface("sphere", np.eye(4), "sphere")
    return scene, exact_image(sphere, scene.camera, size, material, scene.lights, (0, 0, 0), (0, 0, 0))


def highlight_sweep(
    shininess=(8.0, 32.0, 128.0, 512.0), subdivisions=(1, 2, 3, 4), size=(192, 192)
) -> list[dict]:
    """Highlight capture of each model against the exact sphere, as a function of shininess and
    tessellation. The light and the viewer look along the centroid of one face of the coarsest sphere,
    so the exact highlight sits between vertices there (the case the course warns about)."""
    from renderer.gpu.offscreen_render import render_array
    from renderer.scene.materials import ShadingModel
    from renderer.scene.meshes import build_shape, triangle_count
    from renderer.scene.scene import Node

    coarse = build_shape("icosphere", {"subdivisions": 0})
    out = []
    for n in shininess:
        scene, exact = centred_highlight(coarse, n, size)
        material = scene.roots[0].material
        for s in subdivisions:
            scene.roots = [Node("sphere", build_shape("icosphere", {"subdivisions": s}), material=material)]
            tris = triangle_count("icosphere", {"subdivisions": s})
            row = {"shininess": n, "subdivisions": s, "triangles": tris}
            for model in ShadingModel:
                row[model.value] = highlight_capture(render_array(scene, size, model=model), exact)
            out.append(row)
    return out


def format_highlight_sweep(rows: list[dict]) -> list[str]:
    """``shade bench highlights``'s table: peak / exact peak per shininess and tessellation."""
    lines = [
        f"{'shininess':>9} {'triangles':>9} {'flat':>7} {'gouraud':>8} {'phong':>7}   (peak / exact peak)"
    ]
    for r in rows:
        row = f"{r['shininess']:>9g} {r['triangles']:>9,} {r['flat']:>7.3f} {r['gouraud']:>8.3f}"
        lines.append(f"{row} {r['phong']:>7.3f}")
    return lines
