"""The course's claims about the three models (the course notes), each measured on linear float output.

Figures measured on lavapipe are in the README's "Seeing the models" section.
"""

import numpy as np
import pytest

from renderer.gpu.offscreen_render import render_array
from renderer.measure.seeing import centred_highlight, edge_visibility, highlight_capture
from renderer.oracle import reference
from renderer.oracle.raster_reference import rasterize
from renderer.scene import transforms
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Material, ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene

SIZE = (256, 256)
MATERIAL = Material(
    ambient=(1.0, 1.0, 1.0), diffuse=(0.6, 0.45, 0.35), specular=(0.5, 0.5, 0.5), shininess=16.0
)


def _scene(mesh, lights=None, eye=(0.0, 0.5, 3.2), material=MATERIAL):
    scene = Scene(
        camera=Camera(eye=eye, near=0.5, far=20.0),
        lights=lights or [PointLight((2.0, 2.0, 3.0))],
        ambient=(0.05, 0.05, 0.05),
    )
    scene.add(Node("mesh", mesh, material=material))
    return scene


def _raster(scene):
    node, world = scene.drawables()[0]
    p = transforms.transform_points(world, node.mesh.positions)[node.mesh.faces]
    clip = np.concatenate([p, np.ones((*p.shape[:2], 1))], -1) @ scene.camera.clip_from_world(1.0).T
    return rasterize(clip, SIZE), p


@pytest.fixture(scope="module")
def coarse():
    scene = _scene(build_shape("icosphere", {"subdivisions": 2}))
    images = {m: render_array(scene, SIZE, model=m) for m in ShadingModel}
    edges = {m: edge_visibility(scene, images[m]) for m in ShadingModel}
    return scene, images, edges


def test_1_flat_one_colour_per_triangle_and_facets_visible(coarse):
    scene, images, edges = coarse
    r, _ = _raster(scene)
    img = images[ShadingModel.FLAT]
    inside = (r.tri >= 0) & (r.margin >= 0.75)
    for t in np.unique(r.tri[inside]):
        px = img[inside & (r.tri == t)][:, :3]
        assert (px == px[0]).all()
    e = edges[ShadingModel.FLAT]
    assert e.edges > 100
    # Adjacent faces with other orientations differ, except where both face away from the light and
    # show the same ambient term (measured: 84 % of visible edges jump by more than 1e-3).
    assert (e.intensity_jump > 1e-3).mean() > 0.75
    assert e.gradient_jump.max() < 1e-9  # and each face is constant


def test_2_gouraud_interior_never_exceeds_its_vertex_colours(coarse):
    scene, images, _ = coarse
    node, world = scene.drawables()[0]
    r, p = _raster(scene)
    n = node.mesh.normals @ transforms.normal_from_model(world)[:3, :3].T
    vertex_colours = reference.shade(
        p, n[node.mesh.faces], scene.camera.eye, MATERIAL, scene.lights, scene.ambient
    )
    inside = (r.tri >= 0) & (r.margin >= 1.0)
    tri = r.tri[inside]
    px = images[ShadingModel.GOURAUD][inside][:, :3]
    assert (px <= vertex_colours[tri].max(axis=1) + 1e-5).all()
    assert (px >= vertex_colours[tri].min(axis=1) - 1e-5).all()


def test_3_gouraud_is_continuous_across_edges_but_its_gradient_jumps(coarse):
    _, _, edges = coarse
    g, f = edges[ShadingModel.GOURAUD], edges[ShadingModel.FLAT]
    assert np.percentile(g.intensity_jump, 95) < 1e-3 < np.percentile(f.intensity_jump, 50)
    assert g.gradient_jump.mean() > 1e-3  # C0 but not C1: the Mach-band trigger


def test_4_phong_renders_a_highlight_inside_a_large_triangle_where_gouraud_misses_it():
    # Viewer and light both along a face's centroid direction of an 80-triangle sphere: H = N there.
    scene, exact = centred_highlight(build_shape("icosphere", {"subdivisions": 1}), 64.0, SIZE)
    phong = highlight_capture(render_array(scene, SIZE, model=ShadingModel.PHONG), exact)
    gouraud = highlight_capture(render_array(scene, SIZE, model=ShadingModel.GOURAUD), exact)
    assert phong > 0.97 and gouraud < 0.2, (phong, gouraud)


def test_5_phong_edges_are_less_visible_than_gouraud_at_equal_tessellation(coarse):
    _, _, edges = coarse
    ratio = edges[ShadingModel.GOURAUD].gradient_jump.mean() / edges[ShadingModel.PHONG].gradient_jump.mean()
    assert ratio >= 1.5, f"Gouraud/Phong gradient-jump ratio {ratio:.2f}"


def test_6_lambert_is_adequate_for_polyhedra():
    """On a cube, with the course's assumptions (light at infinity, no specular), flat equals Phong with
    face normals; a local light and a highlight break the equality (the assumptions matter)."""
    cube = build_shape("cube", {})
    matte = Material(diffuse=(0.7, 0.5, 0.3), specular=(0, 0, 0))
    scene = _scene(cube, [DirectionalLight((-0.4, -1.0, -0.6))], eye=(2.5, 2.0, 4.0), material=matte)
    r, _ = _raster(scene)
    inside = (r.tri >= 0) & (r.margin >= 1.0)
    flat, phong = (render_array(scene, SIZE, model=m) for m in (ShadingModel.FLAT, ShadingModel.PHONG))
    assert np.abs(flat - phong)[inside].max() < 1e-6
    local = _scene(cube, [PointLight((1.5, 1.8, 1.6))], eye=(2.5, 2.0, 4.0))
    flat, phong = (render_array(local, SIZE, model=m) for m in (ShadingModel.FLAT, ShadingModel.PHONG))
    assert np.abs(flat - phong)[inside].max() > 0.05


def test_7_the_two_lambert_implementations_differ_under_a_local_light():
    """Course slide 1: the face normal copied to all three vertices, colour per vertex and interpolated
    (normals = "flat" with Gouraud); slide 2: flat varyings. Only the second is one colour per face."""
    near_light = [PointLight((0.9, 0.9, 1.4), attenuation=(1.0, 0.3, 0.3))]
    copied = _scene(build_shape("icosphere", {"subdivisions": 2}, "flat"), near_light)
    varyings = _scene(build_shape("icosphere", {"subdivisions": 2}), near_light)
    a = render_array(copied, SIZE, model=ShadingModel.GOURAUD)
    b = render_array(varyings, SIZE, model=ShadingModel.FLAT)
    r, _ = _raster(varyings)
    inside = (r.tri >= 0) & (r.margin >= 1.0)
    spread_a = max(np.ptp(a[inside & (r.tri == t)][:, :3], axis=0).max() for t in np.unique(r.tri[inside]))
    spread_b = max(np.ptp(b[inside & (r.tri == t)][:, :3], axis=0).max() for t in np.unique(r.tri[inside]))
    assert spread_b == 0.0 and spread_a > 0.01, (spread_a, spread_b)


def test_gouraud_highlight_capture_falls_with_shininess_and_rises_with_tessellation():
    from renderer.measure.seeing import highlight_sweep

    rows = highlight_sweep(shininess=(8.0, 128.0), subdivisions=(1, 3), size=(96, 96))
    cap = {(r["shininess"], r["subdivisions"]): r for r in rows}
    assert cap[(8.0, 1)]["gouraud"] > cap[(128.0, 1)]["gouraud"]  # sharper highlights are missed more
    assert cap[(128.0, 3)]["gouraud"] > cap[(128.0, 1)]["gouraud"]  # finer meshes catch more of them
    assert min(r["phong"] for r in rows) > 0.99  # Phong catches every one
