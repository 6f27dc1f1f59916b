"""The course's claims about the three models (the course notes), each measured on linear float output.

The scenes and figures are renderer/measure/claims.py's: `shade bench claims` prints them and the README's
"Seeing the models" section quotes them.
"""

import numpy as np
import pytest

from renderer.measure import claims
from renderer.oracle import reference
from renderer.scene import transforms

MATERIAL, _raster = claims.MATERIAL, claims.raster

# Each bound is the figure measured on lavapipe (printed by `shade bench claims`, quoted in the README)
# with a stated margin: renders are deterministic on one driver, so the margins allow for another
# LLVM/Mesa rounding differently, not for noise.


@pytest.fixture(scope="module")
def coarse():
    return claims.coarse()


@pytest.fixture(scope="module")
def figures(coarse):
    return claims.figures(coarse)


def test_1_flat_one_colour_per_triangle_and_facets_visible(coarse, figures):
    r, _ = _raster(coarse.scene)
    img = coarse.images["flat"]
    inside = (r.tri >= 0) & (r.margin >= 0.75)
    for t in np.unique(r.tri[inside]):
        px = img[inside & (r.tri == t)][:, :3]
        assert (px == px[0]).all()
    assert figures["edges"] == 116  # the visible interior edges of this view: geometry, not shading
    # Adjacent faces with other orientations differ, except where both face away from the light and
    # show the same ambient term. Measured 84.5 % (98 of 116), mean jump 0.060: bounds 3 edges lower.
    assert figures["flat_jumping_share"] >= 95 / 116
    assert 0.055 < figures["flat_jump_mean"] < 0.065
    assert figures["flat_gradient_max"] < 1e-9  # and each face is constant


def test_2_gouraud_interior_never_exceeds_its_vertex_colours(coarse):
    scene = coarse.scene
    node, world = scene.drawables()[0]
    r, p = _raster(scene)
    n = node.mesh.normals @ transforms.normal_from_model(world)[:3, :3].T
    vertex_colours = reference.shade(
        p, n[node.mesh.faces], scene.camera.eye, MATERIAL, scene.lights, scene.ambient
    )
    inside = (r.tri >= 0) & (r.margin >= 1.0)
    tri = r.tri[inside]
    px = coarse.images["gouraud"][inside][:, :3]
    assert (px <= vertex_colours[tri].max(axis=1) + 1e-5).all()
    assert (px >= vertex_colours[tri].min(axis=1) - 1e-5).all()


def test_3_gouraud_is_continuous_across_edges_but_its_gradient_jumps(coarse, figures):
    # Measured: p95 1.8e-4 with perspective-correct interpolation (the residue is perspective: a
    # colour linear in screen space is not linear along the edge in 3D), 1.5e-7 (float32 rounding) with
    # screen-space linear interpolation; flat's median jump is 0.055. Bounds: 1.5x and 7x the figures.
    assert (
        figures["gouraud_jump_p95"] < 2.7e-4 < 1e-2 < np.percentile(coarse.edges["flat"].intensity_jump, 50)
    )
    assert figures["gouraud_linear_jump_p95"] < 1e-6
    # C0 but not C1: the Mach-band trigger. Measured mean 2.71e-3 (both interpolations alike).
    assert 2.4e-3 < figures["gouraud_gradient_mean"] < 3.0e-3
    assert 2.4e-3 < coarse.edges["gouraud-linear"].gradient_jump.mean() < 3.0e-3


def test_4_phong_renders_a_highlight_inside_a_large_triangle_where_gouraud_misses_it(figures):
    # Viewer and light both along a face's centroid direction of an 80-triangle sphere: H = N there.
    # Measured: Phong 99.98 %, Gouraud 1.3 %, flat (evaluated at that very centroid) 96.8 %.
    assert figures["capture_phong"] > 0.999
    assert figures["capture_gouraud"] < 0.02
    assert 0.95 < figures["capture_flat"] < 0.98


def test_5_phong_edges_are_less_visible_than_gouraud_at_equal_tessellation(figures):
    # Measured 2.15 (gradient jump mean 2.71e-3 vs 1.26e-3); bound 10 % lower.
    assert figures["mach_ratio"] >= 1.95, f"Gouraud/Phong gradient-jump ratio {figures['mach_ratio']:.2f}"


def test_6_lambert_is_adequate_for_polyhedra(figures):
    """On a cube, with the course's assumptions (light at infinity, no specular), flat equals Phong with
    face normals; a local light and a highlight break the equality (the assumptions matter)."""
    assert figures["lambert_directional_max"] < 1e-6  # measured: exactly 0
    assert figures["lambert_local_max"] > 0.15  # measured 0.21


def test_7_the_two_lambert_implementations_differ_under_a_local_light(figures):
    """Course slide 1: the face normal copied to all three vertices, colour per vertex and interpolated
    (normals = "flat" with Gouraud); slide 2: flat varyings. Only the second is one colour per face."""
    assert figures["flat_varyings_spread"] == 0.0
    assert 0.17 < figures["copied_normal_spread"] < 0.21  # measured 0.19


def test_gouraud_highlight_capture_falls_with_shininess_and_rises_with_tessellation():
    from renderer.measure.seeing import highlight_sweep

    rows = highlight_sweep(shininess=(8.0, 128.0), subdivisions=(1, 3), size=(96, 96))
    cap = {(r["shininess"], r["subdivisions"]): r for r in rows}
    assert cap[(8.0, 1)]["gouraud"] > cap[(128.0, 1)]["gouraud"]  # sharper highlights are missed more
    assert cap[(128.0, 3)]["gouraud"] > cap[(128.0, 1)]["gouraud"]  # finer meshes catch more of them
    assert min(r["phong"] for r in rows) > 0.99  # Phong catches every one
