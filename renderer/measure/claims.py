"""The course's seven claims about flat, Gouraud and Phong shading, measured: the scenes, the figures
``shade bench claims`` prints and the README quotes, and that ``tests/test_course_claims.py`` bounds.

All on linear float output at 256×256: an icosphere of 320 triangles under a point light with a local
viewer (claims 1, 2, 3, 5), an 80-triangle sphere with the highlight centred on a face (4), a cube (6)
and a near light (7).
"""

from dataclasses import dataclass

import numpy as np

from renderer.measure.seeing import EdgeReport, centred_highlight, edge_visibility, highlight_capture
from renderer.oracle.raster_reference import Raster, rasterize
from renderer.scene import transforms
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Interpolation, Material, ShadingModel
from renderer.scene.meshes import Mesh, build_shape
from renderer.scene.scene import Node, Scene

SIZE = (256, 256)
MATERIAL = Material(
    ambient=(1.0, 1.0, 1.0), diffuse=(0.6, 0.45, 0.35), specular=(0.5, 0.5, 0.5), shininess=16.0
)
HIGHLIGHT_SHININESS = 64.0


def claim_scene(mesh: Mesh, lights=None, eye=(0.0, 0.5, 3.2), material: Material = MATERIAL) -> Scene:
    scene = Scene(
        camera=Camera(eye=eye, near=0.5, far=20.0),
        lights=lights or [PointLight((2.0, 2.0, 3.0))],
        ambient=(0.05, 0.05, 0.05),
    )
    scene.add(Node("mesh", mesh, material=material))
    return scene


def raster(scene: Scene) -> tuple[Raster, np.ndarray]:
    """The float64 rasterization of the scene's one node (which triangle owns each pixel), and its
    world-space triangles."""
    node, world = scene.drawables()[0]
    p = transforms.transform_points(world, node.mesh.positions)[node.mesh.faces]
    clip = np.concatenate([p, np.ones((*p.shape[:2], 1))], -1) @ scene.camera.clip_from_world(1.0).T
    return rasterize(clip, SIZE), p


def interior(r: Raster, margin: float = 1.0) -> np.ndarray:
    """Pixels inside a triangle by at least ``margin`` pixels (no edge or silhouette pixels)."""
    return (r.tri >= 0) & (r.margin >= margin)


@dataclass
class Coarse:
    """The 320-triangle icosphere rendered with every model (and Gouraud-linear), with edge reports."""

    scene: Scene
    images: dict[str, np.ndarray]  # by variant name: flat, gouraud, gouraud-linear, phong
    edges: dict[str, EdgeReport]


def coarse() -> Coarse:
    from renderer.gpu.offscreen_render import render_array

    scene = claim_scene(build_shape("icosphere", {"subdivisions": 2}))
    images = {m.value: render_array(scene, SIZE, model=m) for m in ShadingModel}
    images["gouraud-linear"] = render_array(
        scene, SIZE, model=ShadingModel.GOURAUD, interpolation=Interpolation.LINEAR
    )
    return Coarse(scene, images, {k: edge_visibility(scene, im) for k, im in images.items()})


def _spread(image: np.ndarray, r: Raster) -> float:
    """The largest per-channel range of colours inside any one triangle."""
    inside = interior(r)
    return float(
        max(np.ptp(image[inside & (r.tri == t)][:, :3], axis=0).max() for t in np.unique(r.tri[inside]))
    )


def figures(c: Coarse | None = None) -> dict:
    """Every figure of the claims, by name (see ``format_figures`` for what each is)."""
    from renderer.gpu.offscreen_render import render_array

    c = c or coarse()
    f, g, gl, p = (c.edges[k] for k in ("flat", "gouraud", "gouraud-linear", "phong"))
    out = {
        "edges": int(f.edges),
        "flat_jumping_share": float((f.intensity_jump > 1e-3).mean()),
        "flat_jump_mean": float(f.intensity_jump.mean()),
        "flat_gradient_max": float(f.gradient_jump.max()),
        "gouraud_jump_p95": float(np.percentile(g.intensity_jump, 95)),
        "gouraud_linear_jump_p95": float(np.percentile(gl.intensity_jump, 95)),
        "gouraud_gradient_mean": float(g.gradient_jump.mean()),
        "phong_gradient_mean": float(p.gradient_jump.mean()),
    }
    out["mach_ratio"] = out["gouraud_gradient_mean"] / out["phong_gradient_mean"]
    scene, exact = centred_highlight(build_shape("icosphere", {"subdivisions": 1}), HIGHLIGHT_SHININESS, SIZE)
    for m in ShadingModel:
        out[f"capture_{m.value}"] = highlight_capture(render_array(scene, SIZE, model=m), exact)
    cube = build_shape("cube", {})
    matte = Material(diffuse=(0.7, 0.5, 0.3), specular=(0, 0, 0))
    far = claim_scene(cube, [DirectionalLight((-0.4, -1.0, -0.6))], eye=(2.5, 2.0, 4.0), material=matte)
    local = claim_scene(cube, [PointLight((1.5, 1.8, 1.6))], eye=(2.5, 2.0, 4.0))
    inside = interior(raster(far)[0])
    for name, s in (("lambert_directional_max", far), ("lambert_local_max", local)):
        flat, phong = (render_array(s, SIZE, model=m) for m in (ShadingModel.FLAT, ShadingModel.PHONG))
        out[name] = float(np.abs(flat - phong)[inside].max())
    near_light = [PointLight((0.9, 0.9, 1.4), attenuation=(1.0, 0.3, 0.3))]
    copied = claim_scene(build_shape("icosphere", {"subdivisions": 2}, "flat"), near_light)
    varyings = claim_scene(build_shape("icosphere", {"subdivisions": 2}), near_light)
    r = raster(varyings)[0]
    out["copied_normal_spread"] = _spread(render_array(copied, SIZE, model=ShadingModel.GOURAUD), r)
    out["flat_varyings_spread"] = _spread(render_array(varyings, SIZE, model=ShadingModel.FLAT), r)
    return out


def format_figures(f: dict) -> list[str]:
    """The lines ``shade bench claims`` prints."""
    return [
        f"1 flat: {f['flat_jumping_share']:.1%} of {f['edges']} visible edges jump by > 1e-3 (mean jump "
        f"{f['flat_jump_mean']:.3f}); gradient jump max {f['flat_gradient_max']:.1e}",
        "2 Gouraud: interior never exceeds the vertex colours (checked per pixel by the tests)",
        f"3 Gouraud: intensity jump p95 {f['gouraud_jump_p95']:.1e} (linear interpolation "
        f"{f['gouraud_linear_jump_p95']:.1e}), gradient jump mean {f['gouraud_gradient_mean']:.2e}",
        f"4 highlight capture (n = {HIGHLIGHT_SHININESS:g}, 80 triangles): Phong {f['capture_phong']:.2%}, "
        f"Gouraud {f['capture_gouraud']:.1%}, flat {f['capture_flat']:.1%}",
        f"5 Mach bands: gradient jump Gouraud / Phong {f['mach_ratio']:.2f} "
        f"({f['gouraud_gradient_mean']:.2e} vs {f['phong_gradient_mean']:.2e})",
        f"6 Lambert on a cube: flat vs Phong max {f['lambert_directional_max']:.1e} (directional, no "
        f"specular); {f['lambert_local_max']:.2f} (local light, highlight)",
        f"7 copied face normal, Gouraud: up to {f['copied_normal_spread']:.2f} within one triangle; "
        f"@interpolate(flat): {f['flat_varyings_spread']:g}",
    ]
