"""How exact the depth, normal and id outputs and each camera are, against independent references: a unit
sphere ray-cast in float64 (depth and normal at each pixel centre), a plane the mesh represents exactly
(depth to float32 rounding, near and far), the OpenCV projection formula (the coverage centroid of a
tiny sphere) and the orthographic silhouette radius H/ortho_height. Printed by ``shade bench outputs``.
"""

import math

import numpy as np

from renderer.oracle.analytic import Surface, camera_rays, intersect
from renderer.scene import transforms
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight
from renderer.scene.materials import Material, ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene

SPHERE = Surface("sphere", np.eye(4), "sphere")


def _outputs(scene: Scene, size: tuple[int, int], model: ShadingModel):
    from renderer.gpu.offscreen_render import render_outputs

    frame = render_outputs(scene, size, model)
    return frame["depth"], frame["normal"], frame["id"]


def _coverage(scene: Scene, size: tuple[int, int]) -> np.ndarray:
    from renderer.gpu.offscreen_render import render_array

    return render_array(scene, size, msaa=4)[..., 3]


def cameras(size: tuple[int, int]) -> dict[str, Camera]:
    """One camera of each kind looking at the unit sphere from about 3.2 units."""
    pose = np.array([[1.0, 0, 0, 0.1], [0, -1, 0, 0.05], [0, 0, -1, 3.2], [0, 0, 0, 1]])
    w, h = size
    return {
        "perspective": Camera(eye=(0.6, 0.8, 3.0), near=0.5, far=10.0),
        "orthographic": Camera(
            eye=(0.6, 0.8, 3.0), projection="orthographic", ortho_height=2.6, near=0.5, far=10.0
        ),
        "intrinsics": Camera.from_pose(pose, fx=0.86 * w, fy=0.9 * h, cx=w * 0.47, cy=h * 0.52,
                                       intrinsics_size=size, near=0.5, far=10.0),
    }  # fmt: skip


def sagitta(mesh) -> float:
    """How far the flat triangles sink below the unit sphere: 1 − the nearest face plane's distance."""
    tri = mesh.positions[mesh.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return 1.0 - float(np.abs(np.sum(n * tri[:, 0], axis=1)).min())


def sphere_errors(camera: Camera, subdivisions: int, size: tuple[int, int]) -> dict:
    """Depth and normal errors per model on the pixels both the render and the exact sphere cover, away
    from the silhouette (cos(ray, normal) > 0.3), where the sagitta tilts into depth without bound."""
    scene = Scene(camera=camera, lights=[DirectionalLight((0.3, -1.0, -0.5))])
    mesh = build_shape("icosphere", {"subdivisions": subdivisions})
    scene.add(Node("sphere", mesh))
    dirs, origins = camera_rays(camera, size)
    p, n, hit = intersect(SPHERE, origins, dirs)
    exact_depth = np.sum((p - origins) * camera.forward(), axis=-1)
    facing = -np.sum(np.nan_to_num(n) * dirs, axis=-1)
    out = {"triangles": mesh.triangle_count, "sagitta": sagitta(mesh)}
    for model in ShadingModel:
        depth, normal, ids = _outputs(scene, size, model)
        both = hit & (depth > 0) & (facing > 0.3)
        err = np.abs(depth - exact_depth)[both]
        angle = np.degrees(np.arccos(np.clip(np.sum(normal * n, axis=-1), -1.0, 1.0)))[both]
        out[model.value] = {
            "depth_max": float(err.max()),
            "depth_rms": float(np.sqrt(np.mean(err**2))),
            "normal_max_deg": float(angle.max()),
            "normal_rms_deg": float(np.sqrt(np.mean(angle**2))),
            "unit_error": float(np.abs(np.linalg.norm(normal[depth > 0], axis=-1) - 1.0).max()),
            "coverage_mismatch": int(((depth > 0) != hit).sum()),
            "ids_ok": bool(((ids == 0) == (depth > 0)).all() and ((ids == -1) == (depth == 0)).all()),
        }
    return out


def plane_depth_error(distance: float, size: tuple[int, int]) -> float:
    """Largest relative depth error on a tilted plane (exactly its two triangles) seen from ``distance``."""
    cam = Camera(eye=(0.2, 0.3, distance), near=0.1, far=1e4, fov_y=30.0)
    scene = Scene(camera=cam, lights=[])
    tilt = transforms.rotate_xyz((60.0, 20.0, 0.0)) @ transforms.scale(distance * 2)
    scene.add(Node("plane", build_shape("plane", {}), matrix=tilt))
    depth = _outputs(scene, size, ShadingModel.PHONG)[0]
    n = transforms.normal_from_model(tilt)[:3, :3] @ [0.0, 1.0, 0.0]
    dirs, eye = camera_rays(cam, size)
    exact = -np.dot(n, eye) / (dirs @ n) * (dirs @ cam.forward())
    covered = depth > 0
    return float((np.abs(depth - exact)[covered] / exact[covered]).max())


def centroid_offsets(size: tuple[int, int]) -> list[float]:
    """Pixel distance between a tiny sphere's coverage centroid (4× MSAA) and u = fx·X/Z + cx, v = …."""
    cam = cameras(size)["intrinsics"]
    pose = np.diag([1.0, -1.0, -1.0, 1.0]) @ cam.view_from_world()  # back to OpenCV's camera_from_world
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w]
    out = []
    for centre in [(0.0, 0.0, 0.0), (0.6, 0.4, 0.3), (-0.7, -0.5, -0.4)]:
        scene = Scene(camera=cam, lights=[], ambient=(1.0, 1.0, 1.0))
        scene.add(Node("dot", build_shape("icosphere", {"subdivisions": 3}), translate=centre,
                       scale=(0.06,) * 3, material=Material(emissive=(1.0, 1.0, 1.0))))  # fmt: skip
        alpha = _coverage(scene, size)
        got = np.array([(alpha * xx).sum(), (alpha * yy).sum()]) / alpha.sum()
        pc = pose[:3, :3] @ centre + pose[:3, 3]
        uv = np.array([cam.fx * pc[0] / pc[2] + cam.cx, cam.fy * pc[1] / pc[2] + cam.cy])
        out.append(float(np.linalg.norm(got - uv)))
    return out


def ortho_radius(size: tuple[int, int], ortho_height: float) -> float:
    """The unit sphere's silhouette radius in pixels, from its 4× MSAA coverage area."""
    cam = Camera(
        eye=(0.3, 0.5, 5.0), projection="orthographic", ortho_height=ortho_height, near=1.0, far=10.0
    )
    scene = Scene(camera=cam, lights=[], ambient=(1.0, 1.0, 1.0))
    scene.add(Node("s", build_shape("icosphere", {"subdivisions": 5}), material=Material(emissive=(1, 1, 1))))
    return math.sqrt(float(_coverage(scene, size).sum()) / math.pi)


def report(size: tuple[int, int] = (256, 256), subdivisions=(3, 4, 5)) -> list[str]:
    """The table ``shade bench outputs`` prints."""
    lines = [f"unit sphere, {size[0]}x{size[1]}, pixels with cos(ray, normal) > 0.3; depth in world units "
             "(sphere radius 1, eye ~3.2 away), normals in degrees"]  # fmt: skip
    head = f"{'camera':<13}{'triangles':>10}{'sagitta':>10} {'model':<8}{'depth max':>10}{'depth rms':>10}"
    lines.append(head + f"{'normal max°':>12}{'normal rms°':>12}{'| |n|-1 |':>10}  ids")
    for name, cam in cameras(size).items():
        for s in subdivisions:
            r = sphere_errors(cam, s, size)
            for model in ShadingModel:
                m = r[model.value]
                lines.append(
                    f"{name:<13}{r['triangles']:>10,}{r['sagitta']:>10.2e} {model.value:<8}"
                    f"{m['depth_max']:>10.2e}"
                    f"{m['depth_rms']:>10.2e}{m['normal_max_deg']:>12.3f}{m['normal_rms_deg']:>12.3f}"
                    f"{m['unit_error']:>10.1e}  {'exact' if m['ids_ok'] else 'WRONG'}"
                )
    for d in (3.0, 1000.0):
        error = plane_depth_error(d, size)
        lines.append(f"plane (exact mesh) seen from {d:g}: largest relative depth error {error:.1e}")
    offsets = centroid_offsets((160, 120))
    lines.append(
        "intrinsics 160x120: tiny-sphere coverage centroid vs u = fx·X/Z + cx: "
        + ", ".join(f"{o:.3f}" for o in offsets)
        + " px"
    )
    for h, oh in ((200, 4.0), (120, 3.0)):
        lines.append(f"orthographic {h + 40}x{h}, ortho_height {oh:g}: silhouette radius "
                     f"{ortho_radius((h + 40, h), oh):.3f} px, H/ortho_height = {h / oh:.3f}")  # fmt: skip
    return lines
