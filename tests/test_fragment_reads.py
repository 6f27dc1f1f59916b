"""What the fragment stage reads from uniform blocks. On llvmpipe (Mesa 22.3) each uniform component a
fragment stage reads is a bounds-checked per-lane gather, so the renderer leaves out the reads whose
values it knows: EYE_AT_ORIGIN, where positions are eye-relative and the Camera block's eye is exactly
the origin; UNIT_AMBIENT, where ka is exactly 1 (Ia·ka is Ia); GREY_AMBIENT and GREY_SPECULAR, where Ia's
or ks's three components are equal (one is read). Every output must equal the general path's byte for
byte."""

import numpy as np
import pytest

import renderer as shade
from renderer.gpu.frame import Renderer
from renderer.gpu.offscreen_render import get_renderer, new_target, render_array, render_outputs
from renderer.scene.meshes import build_shape
from renderer.shading import specialize

SIZE = (80, 60)


def _scene() -> shade.Scene:
    scene = shade.Scene(
        camera=shade.Camera(eye=(0.3, 1.1, 7.0), target=(0.0, 0.0, 0.0)),
        lights=[shade.PointLight(position=(3.0, 4.0, 6.0)), shade.DirectionalLight(direction=(-1, -0.5, -1))],
    )
    ball = build_shape("icosphere", {"subdivisions": 2})
    for i, model in enumerate(("flat", "gouraud", "phong")):
        scene.add(shade.Node(model, ball, translate=(2.2 * i - 2.2, 0.0, 0.0), model=model))
    scene.add(shade.Node("turned", ball, translate=(0.0, 2.0, -1.0), rotate=(20.0, 35.0, 0.0), model="phong"))
    return scene


def _display(renderer, scene):
    target = new_target(renderer.device, SIZE, 1, display=True, srgb=True).read_in_frame()
    stats = renderer.render(scene, target.target)
    return stats, target.read_display()


def _eye_at_origin(stats) -> set:
    return {dict(key.constants).get("EYE_AT_ORIGIN") for key in stats.pipeline_keys}


def test_eye_at_origin_is_set_where_positions_are_eye_relative_and_draws_the_same_bytes(monkeypatch):
    scene = _scene()
    device = get_renderer().device
    special = Renderer(device)
    stats, display = _display(special, scene)
    assert _eye_at_origin(stats) == {1.0}
    floats = render_array(scene, SIZE, renderer=special)
    outputs = render_outputs(scene, SIZE, renderer=special)
    # The general path: the same renderer state, the constant off (the shader reads u_camera.eye).
    general = Renderer(device)
    original = general._frame_constants
    monkeypatch.setattr(general, "_frame_constants", lambda s: {**original(s), "EYE_AT_ORIGIN": 0.0})
    stats, display0 = _display(general, scene)
    assert _eye_at_origin(stats) == {0.0}
    np.testing.assert_array_equal(display, display0)
    assert floats.tobytes() == render_array(scene, SIZE, renderer=general).tobytes()
    outputs0 = render_outputs(scene, SIZE, renderer=general)
    for name in ("color", "depth", "normal", "id"):
        assert outputs[name].tobytes() == outputs0[name].tobytes(), name


def test_the_naive_world_space_mode_reads_the_eye():
    stats, _ = _display(Renderer(get_renderer().device, camera_relative=False), _scene())
    assert _eye_at_origin(stats) == {0.0}
    stats, _ = _display(Renderer(get_renderer().device, skip_terms=False), _scene())
    assert _eye_at_origin(stats) == {None}  # the full equation: no constants at all


READS = ("UNIT_AMBIENT", "GREY_AMBIENT", "GREY_SPECULAR")


def test_the_reads_left_out_need_exactly_equal_values():
    assert specialize.node_reads(shade.Material()) == {"UNIT_AMBIENT": 1.0, "GREY_SPECULAR": 1.0}
    nearly = shade.Material(ambient=(1.0, 1.0, 1.0 - 2**-52), specular=(0.5, 0.5, 0.5 + 2**-50))
    assert specialize.node_reads(nearly) == {"UNIT_AMBIENT": 0.0, "GREY_SPECULAR": 0.0}
    scene = shade.Scene(ambient=(0.1, 0.1, 0.1))
    assert specialize.frame_reads(scene) == {"GREY_AMBIENT": 1.0}
    assert specialize.frame_reads(shade.Scene(ambient=(0.1, 0.1, 0.2))) == {"GREY_AMBIENT": 0.0}
    # The web page's constants stay the terms alone (its data is unchanged).
    assert not set(READS) & (set(specialize.node_constants(nearly)) | set(specialize.frame_constants(scene)))


def _materials_scene(ambient) -> shade.Scene:
    scene = shade.Scene(
        camera=shade.Camera(eye=(0.3, 1.1, 7.0), target=(0.0, 0.0, 0.0)),
        lights=[shade.PointLight(position=(3.0, 4.0, 6.0)), shade.DirectionalLight(direction=(-1, -0.5, -1))],
        ambient=ambient,
    )
    materials = [
        shade.Material(),  # ka 1, ks grey: both on
        shade.Material(ambient=(0.5, 0.2, 1.0), diffuse=(0.2, 0.6, 0.3), specular=(0.6, 0.2, 0.9)),
        shade.Material(ambient=(0.3, 0.3, 0.3), specular=(0.25, 0.25, 0.25), emissive=(0.1, 0.0, 0.05)),
        shade.Material(ambient=(1.0, 1.0, 1.0), specular=(0.0, 0.4, 0.4), shininess=5.0),
    ]
    ball = build_shape("icosphere", {"subdivisions": 2})
    places = [(-2.2, 1.0, 0.0), (0.0, 1.0, 0.0), (2.2, 1.0, 0.0), (0.0, -1.2, 0.0)]
    for i, (material, place) in enumerate(zip(materials, places, strict=True)):
        scene.add(shade.Node(f"phong{i}", ball, translate=place, model="phong", material=material))
    scene.add(
        shade.Node("gouraud", ball, translate=(-2.2, -1.2, 0.0), model="gouraud", material=materials[1])
    )
    return scene


def _reads(stats) -> set:
    return {tuple(dict(key.constants).get(name) for name in READS) for key in stats.pipeline_keys}


@pytest.mark.parametrize("ambient", [(0.2, 0.2, 0.2), (0.3, 0.1, 0.2)])
def test_reads_left_out_draw_the_same_bytes(monkeypatch, ambient):
    device = get_renderer().device
    scene = _materials_scene(ambient)
    special = Renderer(device)
    stats, display = _display(special, scene)
    grey = float(ambient[0] == ambient[2])
    assert _reads(stats) >= {(1.0, grey, 1.0), (0.0, grey, 0.0), (0.0, grey, 1.0), (1.0, grey, 0.0)}
    floats = render_array(scene, SIZE, renderer=special)
    outputs = render_outputs(scene, SIZE, renderer=special)
    general = Renderer(device)
    off = dict.fromkeys(READS, 0.0)
    frame, node = general._frame_constants, general._material_constants_of
    monkeypatch.setattr(general, "_frame_constants", lambda s: {**frame(s), **off})
    monkeypatch.setattr(general, "_material_constants_of", lambda m: {**node(m), **off})
    stats, display0 = _display(general, scene)
    assert _reads(stats) == {(0.0, 0.0, 0.0)}
    np.testing.assert_array_equal(display, display0)
    assert floats.tobytes() == render_array(scene, SIZE, renderer=general).tobytes()
    outputs0 = render_outputs(scene, SIZE, renderer=general)
    for name in ("color", "depth", "normal", "id"):
        assert outputs[name].tobytes() == outputs0[name].tobytes(), name
